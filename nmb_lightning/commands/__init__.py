"""The command-line programs, one module each, and their shared plumbing (``common``).

Library rooms never import from here. Each program is a ``[project.scripts]`` entry
(``nmb-train``, ``nmb-blend``, ...) and ``python -m nmb_lightning.commands.<name>``; the four
Hydra apps also keep their short ``python -m nmb_lightning.<train|blend|evaluate|preprocess>``.
"""
