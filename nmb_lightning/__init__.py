"""nmb-lightning: Neural Motion Blending across arbitrary character topologies."""

import sys as _sys

__version__ = "0.1.0"

if _sys.argv[:1] == ["-m"]:  # `python -m nmb_lightning.<cli>` is locating its module
    from .utils.allocator import reexec_cli as _reexec_cli

    _reexec_cli()
