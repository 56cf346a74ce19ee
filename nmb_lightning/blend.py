"""``python -m nmb_lightning.blend``: see :mod:`nmb_lightning.commands.blend`."""

from .commands.blend import main

if __name__ == "__main__":
    main()
