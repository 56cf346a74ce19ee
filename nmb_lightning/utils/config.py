"""Where the Hydra config tree is: conf/ at the repository's top level is what users edit; the
package reaches it through the link nmb_lightning/conf, which an installed wheel holds as a
real folder."""

from __future__ import annotations

from pathlib import Path

CONFIG_DIR = str(Path(__file__).resolve().parents[1] / "conf")
