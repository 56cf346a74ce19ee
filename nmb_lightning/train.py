"""``python -m nmb_lightning.train``: see :mod:`nmb_lightning.commands.train`."""

from .commands.train import main

if __name__ == "__main__":
    main()
