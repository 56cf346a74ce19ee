"""Run inside Blender: import a BVH with its bundled importer and dump bone head positions.

Usage: blender -b --factory-startup --python import_check.py -- in.bvh out.json [frame ...]
Imported with axis_forward='Y', axis_up='Z' and scale 1, so Blender's world axes equal the BVH's.
"""

import builtins
import json
import sys

import bpy

_open = builtins.open


def _open_without_rU(file, mode="r", *args, **kwargs):
    # Blender 3.4's BVH importer opens files with mode 'rU', which Python 3.11 rejects.
    return _open(file, mode.replace("U", ""), *args, **kwargs)


builtins.open = _open_without_rU
argv = sys.argv[sys.argv.index("--") + 1 :]
src, dst, frames = argv[0], argv[1], [int(f) for f in argv[2:]] or [0]
bpy.ops.import_anim.bvh(
    filepath=src,
    global_scale=1.0,
    axis_forward="Y",
    axis_up="Z",
    use_fps_scale=False,
    update_scene_duration=True,
)
arm = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
scene = bpy.context.scene
action = arm.animation_data.action
out = {
    "bones": [b.name for b in arm.pose.bones],
    "frame_range": list(action.frame_range),
    "frame_start": scene.frame_start,
    "heads": {},
}
for f in frames:
    scene.frame_set(scene.frame_start + f)
    out["heads"][str(f)] = {b.name: list(arm.matrix_world @ b.head) for b in arm.pose.bones}
with _open(dst, "w") as fh:
    json.dump(out, fh)
