"""``python -m nmb_lightning.evaluate``: see :mod:`nmb_lightning.commands.evaluate`."""

from .commands.evaluate import main

if __name__ == "__main__":
    main()
