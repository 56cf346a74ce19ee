"""Run inside Blender: NLA crossfade of two BVH clips; dump world bone heads per frame.

Usage: blender -b --factory-startup --python nla_crossfade.py -- ref.bvh tgt.bvh TGT_START
       weight.json out.json
Both clips are imported with the bundled importer (scale 1, axis_forward='Y', axis_up='Z',
NATIVE rotations); the target's action goes on a REPLACE strip above the reference's, starting
at TGT_START (0-based output frame), its influence keyed on every frame to weight.json.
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
ref_path, tgt_path, tgt_start, weight_path, out_path = (
    argv[0],
    argv[1],
    int(argv[2]),
    argv[3],
    argv[4],
)
with _open(weight_path) as fh:
    weight = json.load(fh)


def load(path):
    before = set(bpy.data.objects)
    bpy.ops.import_anim.bvh(
        filepath=path,
        global_scale=1.0,
        axis_forward="Y",
        axis_up="Z",
        use_fps_scale=False,
        rotate_mode="NATIVE",
        frame_start=1,
    )
    ob = next(o for o in bpy.data.objects if o not in before and o.type == "ARMATURE")
    return ob, ob.animation_data.action


arm, act_ref = load(ref_path)
other, act_tgt = load(tgt_path)
act_tgt.use_fake_user = True
bpy.data.objects.remove(other, do_unlink=True)
ad = arm.animation_data
ad.action = None
low = ad.nla_tracks.new()
s_ref = low.strips.new("REF", 1, act_ref)
s_ref.blend_type = "REPLACE"
s_ref.extrapolation = "HOLD"
high = ad.nla_tracks.new()
s_tgt = high.strips.new("TGT", 1 + tgt_start, act_tgt)
s_tgt.blend_type = "REPLACE"
s_tgt.extrapolation = "HOLD"
s_tgt.use_animated_influence = True
for f, w in enumerate(weight):
    s_tgt.influence = w
    s_tgt.keyframe_insert("influence", frame=1 + f)
for fc in ad.nla_tracks[1].strips[0].fcurves or []:
    for kp in fc.keyframe_points:
        kp.interpolation = "LINEAR"
scene = bpy.context.scene
names = [b.name for b in arm.pose.bones]
heads = []
for f in range(len(weight)):
    scene.frame_set(1 + f)
    heads.append([list(arm.matrix_world @ arm.pose.bones[n].head) for n in names])
with _open(out_path, "w") as fh:
    json.dump({"bones": names, "heads": heads}, fh)
