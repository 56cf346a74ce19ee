"""``python -m nmb_lightning.preprocess``: see :mod:`nmb_lightning.commands.preprocess`."""

from .commands.preprocess import main

if __name__ == "__main__":
    main()
