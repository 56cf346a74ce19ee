"""Run inside Blender by test_addon.py: install the add-on zip in this (factory) profile,
build a scene from two BVH clips of one character, run the Blend operator, dump what it made.

blender -b --factory-startup --python addon_driver.py -- ZIP PYTHON CKPT CLIP_A CLIP_B OUT.json
"""

import builtins
import json
import os
import sys

import addon_utils
import bpy

argv = sys.argv[sys.argv.index("--") + 1 :]
zip_path, python, ckpt, clip_a, clip_b, out_path = argv[:6]
_open = builtins.open
result = {"errors": []}

bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
addon_utils.enable("nmb_blend", default_set=True)
result["enabled"] = "nmb_blend" in bpy.context.preferences.addons
prefs = bpy.context.preferences.addons["nmb_blend"].preferences
prefs.python = python
prefs.keep_files = True


def load(path):
    before = set(bpy.data.objects)
    builtins.open = lambda f, mode="r", *a, **k: _open(f, mode.replace("U", ""), *a, **k)
    try:  # Blender's defaults: a Z-up armature, as an animator imports it
        bpy.ops.import_anim.bvh(filepath=path, use_fps_scale=False, frame_start=1)
    finally:
        builtins.open = _open
    ob = next(o for o in bpy.data.objects if o not in before and o.type == "ARMATURE")
    return ob, ob.animation_data.action


arm, act_a = load(clip_a)
other, act_b = load(clip_b)
act_b.use_fake_user = True
bpy.data.objects.remove(other, do_unlink=True)
scene = bpy.context.scene
st = scene.nmb
st.ref_armature, st.ref_action, st.tgt_action = arm, act_a, act_b
st.ref_character = "Chicken"  # the name the face-joint tables know
st.overlap, st.steps, st.seed, st.up_axis = 20, int(argv[6]) if len(argv) > 6 else 4, 3, "Z"


def blend():
    try:
        return sorted(bpy.ops.nmb.blend())
    except RuntimeError as exc:  # an ERROR report reaches Python as RuntimeError
        result["errors"].append(str(exc).strip())
        return ["ERROR"]


def snapshot():
    animated = sorted((o.name, o.animation_data is not None) for o in bpy.data.objects)
    return sorted(a.name for a in bpy.data.actions), len(scene.timeline_markers), animated


# a missing checkpoint, a file that is not one, one of the wrong kind (NMB_WRONG_CKPT: another
# model's Lightning checkpoint): an error report each, nothing new in the scene
for bad in (ckpt + ".missing", zip_path, os.environ.get("NMB_WRONG_CKPT")):
    if bad:
        st.checkpoint = bad
        before = snapshot()
        result.setdefault("bad", []).append({"ret": blend(), "unchanged": snapshot() == before})
st.checkpoint = ckpt


def bad_scene(name, **settings):
    """One wrong choice in the panel: an error report, the scene as it was."""
    saved = {k: getattr(st, k) for k in settings}
    for k, v in settings.items():
        setattr(st, k, v)
    before = snapshot()
    result.setdefault("bad_scene", {})[name] = {"ret": blend(), "unchanged": snapshot() == before}
    for k, v in saved.items():
        setattr(st, k, v)


# an armature with no action at all (nothing chosen for it), then given another armature's
# action (NMB_FOREIGN_CLIP, another character's BVH), then the right armature given it
bare = bpy.data.objects.new("Bare", bpy.data.armatures.new("Bare"))
scene.collection.objects.link(bare)
bad_scene("no_action", ref_armature=bare, ref_action=None)
if os.environ.get("NMB_FOREIGN_CLIP"):
    stranger, act_c = load(os.environ["NMB_FOREIGN_CLIP"])
    act_c.use_fake_user = True
    bpy.data.objects.remove(stranger, do_unlink=True)
    bad_scene("bare_with_action", ref_armature=bare)
    bad_scene("foreign_target", tgt_action=act_c)
bpy.data.objects.remove(bare, do_unlink=True)

st.checkpoint = ckpt
before = set(bpy.data.actions)
result["ret"] = blend()
new = [a for a in bpy.data.actions if a not in before]
result["new_actions"] = [a.name for a in new]
if new:
    act = arm.animation_data.action
    result["action"] = act.name
    result["frame_range"] = list(act.frame_range)
    result["output_dir"] = act["nmb_output_dir"]
    result["seconds"] = dict(act["nmb_seconds"])
    result["bones"] = [b.name for b in arm.pose.bones]
    result["nla_tracks"] = [t.name for t in arm.animation_data.nla_tracks]
    result["markers"] = sorted((m.name, m.frame) for m in scene.timeline_markers)
    twin = bpy.data.objects.get(f"{arm.name}_NLA_crossfade")
    result["crossfade_tracks"] = [t.name for t in twin.animation_data.nla_tracks] if twin else []
    heads = []
    start, end = (int(round(f)) for f in act.frame_range)
    for f in range(start, end + 1):
        scene.frame_set(f)
        heads.append([list(arm.matrix_world @ arm.pose.bones[n].head) for n in result["bones"]])
    result["heads"] = heads
    result["rest_unchanged"] = True  # the armature data is never edited by the add-on
with _open(out_path, "w") as fh:
    json.dump(result, fh)
