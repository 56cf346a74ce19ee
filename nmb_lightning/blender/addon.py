"""``python -m nmb_lightning.commands.addon build``: the Blender add-on as an installable zip.

The add-on's source is the folder ``nmb_blend/`` beside this module (Blender's Python only; it
calls our command line in a subprocess of the venv named in its preferences). Install the zip
with Edit ▸ Preferences ▸ Add-ons ▸ Install…, or ``blender --command extension``-free:
``blender -b --python-expr "import bpy; bpy.ops.preferences.addon_install(filepath=ZIP)"``.
"""

from __future__ import annotations

import zipfile
from importlib import resources
from pathlib import Path

MODULE = "nmb_blend"  # the add-on's module name inside Blender
DEFAULT_OUT = Path("dist") / "nmb_blend_addon.zip"


def source_files() -> list[tuple[str, bytes]]:
    """(path inside the zip, bytes) of every file of the add-on."""
    root = resources.files("nmb_lightning.blender").joinpath(MODULE)
    return [
        (f"{MODULE}/{p.name}", p.read_bytes())
        for p in sorted(root.iterdir(), key=lambda p: p.name)
        if p.name.endswith(".py")
    ]


def build(out: Path = DEFAULT_OUT) -> Path:
    """Write the zip atomically (a half-written zip is never left at ``out``)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".part")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in source_files():
            info = zipfile.ZipInfo(name, date_time=(2026, 1, 1, 0, 0, 0))  # reproducible
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data)
    tmp.replace(out)
    return out
