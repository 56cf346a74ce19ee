"""NMB — neural motion blending inside Blender (3D View ▸ Sidebar ▸ NMB).

The add-on only uses Blender's own Python: it exports the chosen actions to BVH, runs
``python -m nmb_lightning.blend`` in a subprocess of the Python named in the add-on's
preferences (the venv where nmb-lightning is installed), imports the result as a new action on
the reference armature, marks the transition on the timeline and lays the action out in the
NLA next to Blender's own crossfade of the same two actions. Errors from the command line
arrive as one line in Blender's report area; the scene is not touched until the result is in.

Built into a zip by ``python -m nmb_lightning.commands.addon build``; never imported by
nmb_lightning itself.
"""

import json
import math
import os
import queue
import re
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import bpy
from bpy.props import (
    BoolProperty,
    EnumProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)
from mathutils import Matrix, Quaternion, Vector

bl_info = {
    "name": "NMB: Neural Motion Blending",
    "author": "nmb-lightning",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > NMB",
    "description": "Blend two actions (same or different skeletons) with a trained NMB model",
    "category": "Animation",
}

TRACK = "NMB blend"
PROGRESS = re.compile(r"^progress (\w+) (\d+)/(\d+)")
# Y-up armature space → BVH's Y-up, or Blender's Z-up → Y-up (a -90° turn about X)
Z_TO_Y = Matrix.Rotation(-math.pi / 2, 4, "X")


# --- preferences and settings ------------------------------------------------------------
class NMBPreferences(bpy.types.AddonPreferences):
    bl_idname = __name__

    python: StringProperty(
        name="Python",
        description="The Python of the environment where nmb-lightning is installed "
        "(e.g. <venv>/bin/python)",
        subtype="FILE_PATH",
        default="",
    )
    keep_files: BoolProperty(
        name="Keep exchange files",
        description="Keep the exported BVHs and the command's outputs (their folder is stored "
        "on the new action as 'nmb_output_dir')",
        default=True,
    )

    def draw(self, context):
        self.layout.prop(self, "python")
        self.layout.prop(self, "keep_files")


def _armature_poll(_self, obj):
    return obj.type == "ARMATURE"


class NMBSettings(bpy.types.PropertyGroup):
    ref_armature: PointerProperty(name="Reference", type=bpy.types.Object, poll=_armature_poll)
    ref_action: PointerProperty(name="Reference action", type=bpy.types.Action)
    tgt_armature: PointerProperty(
        name="Target",
        type=bpy.types.Object,
        poll=_armature_poll,
        description="Leave empty to blend two actions of the reference armature",
    )
    tgt_action: PointerProperty(name="Target action", type=bpy.types.Action)
    ref_character: StringProperty(
        name="Reference character",
        description="The character's name as the model and its face-joint tables know it "
        "(Truebones: e.g. Chicken); empty: the armature's name",
        default="",
    )
    tgt_character: StringProperty(name="Target character", default="")
    face_joints: StringProperty(
        name="Face joints",
        description="For a skeleton no table knows: right hip, left hip, right shoulder, left "
        "shoulder bone names, comma-separated (they define the facing direction)",
        default="",
    )
    checkpoint: StringProperty(
        name="Checkpoint",
        subtype="FILE_PATH",
        description="A training checkpoint, or pretrained:zoo for the model shipped with "
        "nmb_lightning",
        default="pretrained:zoo",
    )
    overlap: IntProperty(name="Overlap", default=30, min=1, description="Transition frames")
    schedule: EnumProperty(
        name="Schedule",
        items=[(k, k, "") for k in ("ease", "linear", "ease2", "constant")],
        default="ease",
    )
    steps: IntProperty(name="Steps", default=20, min=1, max=1000)
    sampler: EnumProperty(
        name="Sampler",
        items=[
            ("auto", "auto", "DDIM for blends, DDPM for retargeting"),
            ("ddim", "DDIM", ""),
            ("ddpm", "DDPM", ""),
        ],
        default="auto",
    )
    mode: EnumProperty(
        name="Mode",
        items=[
            ("auto", "auto", "in-skeleton when one skeleton, else cross-skeleton"),
            ("in_skel", "in-skeleton", ""),
            ("cross", "cross-skeleton", ""),
            ("retarget", "retarget", "the target's motion on the reference skeleton"),
        ],
        default="auto",
    )
    seed: IntProperty(name="Seed", default=0, min=0)
    repetitions: IntProperty(name="Repetitions", default=1, min=1, max=16)
    up_axis: EnumProperty(
        name="Up axis",
        description="The armatures' up axis: Z (Blender's convention, a BVH imported with "
        "the default axes) or Y (BVH axes kept: forward Y, up Z on import)",
        items=[("Z", "Z (Blender)", ""), ("Y", "Y (BVH axes)", "")],
        default="Z",
    )


# --- BVH exchange --------------------------------------------------------------------------
_open = open


def _open_without_rU(file, mode="r", *args, **kwargs):
    # Blender 3.4's BVH importer opens files with mode 'rU', which Python 3.11 rejects.
    return _open(file, mode.replace("U", ""), *args, **kwargs)


def _import_bvh(path: str, up_axis: str):
    import builtins

    axes = (
        dict(axis_forward="-Z", axis_up="Y")
        if up_axis == "Z"
        else dict(axis_forward="Y", axis_up="Z")
    )
    before = set(bpy.data.objects)
    builtins.open, saved = _open_without_rU, builtins.open
    try:
        bpy.ops.import_anim.bvh(
            filepath=path,
            global_scale=1.0,
            use_fps_scale=False,
            rotate_mode="NATIVE",
            frame_start=1,
            update_scene_fps=False,
            update_scene_duration=False,
            **axes,
        )
    finally:
        builtins.open = saved
    return next(o for o in bpy.data.objects if o not in before and o.type == "ARMATURE")


def _select_only(context, obj):
    for o in context.view_layer.objects:
        o.select_set(False)
    obj.select_set(True)
    context.view_layer.objects.active = obj


BONE_PATH = re.compile(r'pose\.bones\["((?:[^"\\]|\\.)*)"\]')


def _foreign_action(arm, action) -> str | None:
    """An action made for another armature would export this one standing still (Blender
    skips the bones it lacks): refused when most bones it animates are not on ``arm``."""
    if action is None:
        return None
    bones = {m.group(1) for fc in action.fcurves if (m := BONE_PATH.match(fc.data_path))}
    missing = sorted(bones - set(arm.pose.bones.keys()))
    if bones and 2 * len(missing) > len(bones):
        return (
            f"action '{action.name}' animates bones armature '{arm.name}' does not have "
            f"({len(missing)} of {len(bones)}, e.g. '{missing[0]}'): choose an action of "
            f"'{arm.name}'"
        )
    return None


def _export_bvh(context, arm, action, path: Path, up_axis: str) -> None:
    """``action`` on ``arm`` (or its rest pose when None) to a Y-up BVH file; the armature is
    left as it was, animation data included (none is left behind where there was none)."""
    had_data = arm.animation_data is not None
    ad = arm.animation_data_create()
    saved = (ad.action, context.view_layer.objects.active, context.scene.frame_current)
    saved_basis = {pb.name: pb.matrix_basis.copy() for pb in arm.pose.bones}
    try:
        ad.action = action
        if action is None:
            for pb in arm.pose.bones:
                pb.matrix_basis = Matrix.Identity(4)
            start, end = 1, 2
        else:
            start, end = (int(round(f)) for f in action.frame_range)
        _select_only(context, arm)
        bpy.ops.export_anim.bvh(
            filepath=str(path),
            frame_start=start,
            frame_end=end,
            rotate_mode="NATIVE",
            root_transform_only=False,
            global_scale=1.0,
        )
    finally:
        ad.action = saved[0]
        if saved[0] is None:
            for pb in arm.pose.bones:
                pb.matrix_basis = saved_basis[pb.name]
        if not had_data:
            arm.animation_data_clear()
        context.view_layer.objects.active = saved[1]
        context.scene.frame_set(saved[2])
    if up_axis == "Z":
        _rotate_bvh(path, Z_TO_Y)


def _rotate_bvh(path: Path, turn: Matrix) -> None:
    """Rewrite a BVH in place turned by ``turn``: every offset and translation channel turned,
    every rotation conjugated (R → T R Tᵀ), so world positions turn rigidly."""
    lines = path.read_text().splitlines()
    t3 = turn.to_3x3()
    t3_inv = t3.transposed()
    joints = []  # per joint: list of channel names
    out = []
    i = 0
    while i < len(lines) and not lines[i].strip().startswith("MOTION"):
        s = lines[i].strip()
        if s.startswith("OFFSET"):
            v = t3 @ Vector([float(x) for x in s.split()[1:4]])
            indent = lines[i][: len(lines[i]) - len(lines[i].lstrip())]
            out.append(f"{indent}OFFSET {v.x:.6f} {v.y:.6f} {v.z:.6f}")
        else:
            if s.startswith("CHANNELS"):
                joints.append(s.split()[2:])
            out.append(lines[i])
        i += 1
    out += lines[i : i + 3]  # MOTION, Frames:, Frame Time:
    for line in lines[i + 3 :]:
        if not line.strip():
            continue
        vals = [float(x) for x in line.split()]
        k = 0
        row = []
        for chans in joints:
            v = dict(zip(chans, vals[k : k + len(chans)], strict=True))
            k += len(chans)
            rot_order = "".join(c[0] for c in chans if c.endswith("rotation"))
            r = Matrix.Identity(3)
            for axis in rot_order:  # BVH: rotations applied left to right in channel order
                r = r @ Matrix.Rotation(math.radians(v[axis + "rotation"]), 3, axis)
            r = t3 @ r @ t3_inv
            eul = r.to_euler(rot_order[::-1])  # mathutils' order is the application order
            pos = t3 @ Vector(
                [v.get("Xposition", 0.0), v.get("Yposition", 0.0), v.get("Zposition", 0.0)]
            )
            for c in chans:
                if c.endswith("position"):
                    row.append(getattr(pos, c[0].lower()))
                else:
                    row.append(math.degrees(getattr(eul, c[0].lower())))
        out.append(" ".join(f"{x:.6f}" for x in row))
    path.write_text("\n".join(out) + "\n")


# --- the result onto the reference armature -----------------------------------------------
def _depth(bone) -> int:
    return 0 if bone.parent is None else 1 + _depth(bone.parent)


def _bake_onto(context, src, dst, name: str):
    """A new action on ``dst`` reproducing ``src``'s animation bone by bone, in armature space
    (so ``dst``'s own rest pose, bone rolls and rotation modes are kept)."""
    scene = context.scene
    start, end = (int(round(f)) for f in src.animation_data.action.frame_range)
    bones = sorted(
        (b for b in dst.pose.bones if b.name in src.pose.bones), key=lambda b: _depth(b.bone)
    )
    if not bones:
        raise RuntimeError(f"{dst.name}: no bone of the result's skeleton")
    rest = {b.name: b.bone.matrix_local.copy() for b in bones}
    frames = list(range(start, end + 1))
    values = {b.name: [] for b in bones}
    prev = {}
    for f in frames:
        scene.frame_set(f)
        pose = {b.name: src.pose.bones[b.name].matrix.copy() for b in bones}
        for b in bones:
            parent = b.parent.name if b.parent is not None and b.parent.name in pose else None
            if parent is None:
                basis = rest[b.name].inverted() @ pose[b.name]
            else:
                rel = rest[parent].inverted() @ rest[b.name]
                basis = rel.inverted() @ pose[parent].inverted() @ pose[b.name]
            loc, rot, _ = basis.decompose()
            mode = b.rotation_mode
            if mode == "QUATERNION":
                q = rot
                if b.name in prev and prev[b.name].dot(q) < 0:
                    q = Quaternion([-c for c in q])
                prev[b.name] = q
                r = list(q)
            elif mode == "AXIS_ANGLE":
                axis, angle = rot.to_axis_angle()
                r = [angle, *axis]
            else:
                e = rot.to_euler(mode, prev[b.name]) if b.name in prev else rot.to_euler(mode)
                prev[b.name] = e
                r = list(e)
            values[b.name].append((list(loc), r))
    # bones the result does not have (e.g. a static dummy root the data pipeline drops) are
    # keyed at rest, so they do not keep whatever pose the previous action left
    still = [b for b in dst.pose.bones if b.name not in values]
    for b in still:
        r = {"QUATERNION": [1.0, 0, 0, 0], "AXIS_ANGLE": [0.0, 0, 1, 0]}.get(b.rotation_mode)
        values[b.name] = [([0.0, 0.0, 0.0], r or [0.0, 0.0, 0.0])] * len(frames)
    action = bpy.data.actions.new(name)
    for b in bones + still:
        path_rot = {
            "QUATERNION": "rotation_quaternion",
            "AXIS_ANGLE": "rotation_axis_angle",
        }.get(b.rotation_mode, "rotation_euler")
        seq = values[b.name]
        for data_path, comp in (("location", 0), (path_rot, 1)):
            width = len(seq[0][comp])
            for i in range(width):
                fc = action.fcurves.new(
                    f'pose.bones["{b.name}"].{data_path}', index=i, action_group=b.name
                )
                fc.keyframe_points.add(len(frames))
                co = []
                for f, v in zip(frames, seq, strict=True):
                    co += [f, v[comp][i]]
                fc.keyframe_points.foreach_set("co", co)
                for kp in fc.keyframe_points:
                    kp.interpolation = "LINEAR"
                fc.update()
    return action


def _nla_crossfade(context, arm, ref_action, tgt_action, zones: dict, offset: float):
    """A linked duplicate of ``arm`` beside it playing Blender's own NLA crossfade of the two
    actions, the target's influence keyed to the blend's own weights (the paper's baseline)."""
    twin = arm.copy()  # shares the armature data: same bones, same rest pose
    twin.name = f"{arm.name}_NLA_crossfade"
    twin.animation_data_clear()
    twin.location = arm.location.copy()
    twin.location.x += offset
    for coll in arm.users_collection:
        coll.objects.link(twin)
    ad = twin.animation_data_create()
    low = ad.nla_tracks.new()
    low.name = "crossfade reference"
    s_ref = low.strips.new(ref_action.name, 1, ref_action)
    s_ref.extrapolation = "HOLD"
    high = ad.nla_tracks.new()
    high.name = "crossfade target"
    s_tgt = high.strips.new(tgt_action.name, 1 + zones["tgt"][0], tgt_action)
    s_tgt.blend_type = "REPLACE"
    s_tgt.extrapolation = "HOLD"
    s_tgt.use_animated_influence = True
    for f, w in enumerate(zones["alpha"]):
        s_tgt.influence = w
        s_tgt.keyframe_insert("influence", frame=1 + f)
    return twin


# --- the operator ---------------------------------------------------------------------------
class _Job:
    """The command line running in the background, its output read by a thread."""

    def __init__(self, cmd: list[str], env: dict):
        self.proc = subprocess.Popen(
            cmd,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.lines: queue.Queue = queue.Queue()
        self.stderr: list[str] = []
        self.stdout: list[str] = []
        threading.Thread(
            target=self._read, args=(self.proc.stdout, self.stdout), daemon=True
        ).start()
        threading.Thread(
            target=self._read, args=(self.proc.stderr, self.stderr), daemon=True
        ).start()

    def _read(self, stream, keep: list[str]) -> None:
        for line in stream:
            keep.append(line.rstrip("\n"))
            self.lines.put(line)

    def error_line(self) -> str:
        errs = [ln for ln in self.stderr if ln.lower().startswith("error")]
        last = (errs or [ln for ln in self.stderr if ln.strip()] or ["no output"])[-1]
        return f"nmb_lightning.blend failed: {last.strip()[:300]}"


def _python(context) -> str:
    prefs = context.preferences.addons[__name__].preferences
    return bpy.path.abspath(prefs.python) if prefs.python else ""


class NMB_OT_blend(bpy.types.Operator):
    """Blend the two actions with the NMB checkpoint; the result becomes a new action"""

    bl_idname = "nmb.blend"
    bl_label = "Blend"
    bl_options = {"REGISTER", "UNDO"}

    _timer = None
    _job = None

    # --- checks and export (nothing in the scene changes) -------------------------------
    def _prepare(self, context) -> str | None:
        st = context.scene.nmb
        python = _python(context)
        shipped = st.checkpoint.startswith("pretrained:")
        ckpt = st.checkpoint if shipped else bpy.path.abspath(st.checkpoint)
        if not python or not os.path.isfile(python):
            return "set the add-on's Python (Preferences > Add-ons > NMB) to your venv's python"
        if not shipped and (not ckpt or not os.path.isfile(ckpt)):
            return f"checkpoint not found: {ckpt or '(none set)'}"
        if st.ref_armature is None or st.ref_armature.type != "ARMATURE":
            return "choose the reference armature"
        tgt_arm = st.tgt_armature or st.ref_armature
        if st.tgt_action is None or (st.ref_action is None and st.mode != "retarget"):
            return "choose the reference and target actions"
        for arm, action in ((st.ref_armature, st.ref_action), (tgt_arm, st.tgt_action)):
            err = _foreign_action(arm, action)
            if err:
                return err
        self.st, self.tgt_arm = st, tgt_arm
        prefs = context.preferences.addons[__name__].preferences
        self.workdir = Path(tempfile.mkdtemp(prefix="nmb_blend_"))
        self.keep = prefs.keep_files
        t_export = time.perf_counter()
        folders = {}
        names = {tgt_arm: st.tgt_character, st.ref_armature: st.ref_character}
        for arm in (st.ref_armature, tgt_arm):
            if arm in folders:
                continue
            folder = self.workdir / re.sub(r"[^A-Za-z0-9_]+", "_", names[arm] or arm.name)
            if folder.exists():
                folder = folder.with_name(folder.name + "_target")
            folder.mkdir()
            _export_bvh(context, arm, None, folder / f"{folder.name}_TPOSE.bvh", st.up_axis)
            folders[arm] = folder

        def clip(arm, action):
            p = folders[arm] / (re.sub(r"[^A-Za-z0-9_]+", "_", action.name) + ".bvh")
            if not p.exists():
                _export_bvh(context, arm, action, p, st.up_axis)
            return p

        ref = (
            folders[st.ref_armature] / f"{folders[st.ref_armature].name}_TPOSE.bvh"
            if st.mode == "retarget" and st.ref_action is None
            else clip(st.ref_armature, st.ref_action)
        )
        tgt = clip(tgt_arm, st.tgt_action)
        self.out_dir = self.workdir / "out"
        self.t_export = time.perf_counter() - t_export
        cmd = [
            python,
            "-m",
            "nmb_lightning.blend",
            f"ckpt_path={ckpt}",
            f"ref={ref}",
            f"tgt={tgt}",
            f"out_dir={self.out_dir}",
            f"overlap={st.overlap}",
            f"steps={st.steps}",
            f"schedule.kind={st.schedule}",
            f"mode={st.mode}",
            f"seed={st.seed}",
            f"repetitions={st.repetitions}",
            "space=original",
            "gif=false",
            "progress=true",
            f"hydra.run.dir={self.workdir / 'hydra'}",
        ]
        if st.sampler != "auto":
            cmd.append(f"sampler={st.sampler}")
        faces = [f.strip() for f in st.face_joints.split(",") if f.strip()]
        if faces:
            if len(faces) != 4:
                return "face joints: four bone names (r_hip, l_hip, r_shoulder, l_shoulder)"
            cmd.append("face_joints=[" + ",".join(faces) + "]")
        env = dict(os.environ)
        env.setdefault("HF_HUB_OFFLINE", "1")
        env.setdefault("WANDB_MODE", "offline")
        self.t_start = time.perf_counter()
        self._job = _Job(cmd, env)
        self.total = 0
        return None

    # --- the result into the scene --------------------------------------------------------
    def _finish(self, context) -> set:
        job = self._job
        t_cli = time.perf_counter() - self.t_start
        if job.proc.returncode != 0:
            self.report({"ERROR"}, job.error_line())
            self._cleanup()
            return {"CANCELLED"}
        t0 = time.perf_counter()
        st, arm = self.st, self.st.ref_armature
        bvhs = sorted(self.out_dir.glob("blend*.bvh"))
        zones = json.loads((self.out_dir / (bvhs[0].stem + ".zones.json")).read_text())
        created = []
        saved_frame = context.scene.frame_current
        try:
            for k, bvh in enumerate(bvhs):
                tmp = _import_bvh(str(bvh), st.up_axis)
                try:
                    tag = "" if len(bvhs) == 1 else f"_r{k}"
                    src = st.ref_action.name if st.ref_action else arm.name
                    name = f"NMB_{src}_to_{st.tgt_action.name}{tag}"
                    created.append(_bake_onto(context, tmp, arm, name))
                finally:
                    tmp_action = tmp.animation_data.action if tmp.animation_data else None
                    data = tmp.data
                    bpy.data.objects.remove(tmp, do_unlink=True)
                    bpy.data.armatures.remove(data)
                    if tmp_action is not None and tmp_action.users == 0:
                        bpy.data.actions.remove(tmp_action)
        except Exception as exc:  # noqa: BLE001 - one line in Blender, the scene as it was
            for a in created:
                bpy.data.actions.remove(a)
            self.report({"ERROR"}, f"importing the blend failed: {exc}")
            self._cleanup()
            return {"CANCELLED"}
        finally:
            context.scene.frame_set(saved_frame)
        ad = arm.animation_data_create()
        for a in created:
            a.use_fake_user = True
            a["nmb_output_dir"] = str(self.out_dir) if self.keep else ""
            a["nmb_zones"] = json.dumps({k: zones[k] for k in ("mode", "frames", "overlap")})
        track = ad.nla_tracks.new()
        track.name = TRACK
        track.strips.new(created[0].name, 1, created[0])
        ad.action = created[0]
        s, e = zones["overlap"]
        if zones["mode"] != "retarget":
            context.scene.timeline_markers.new(f"{created[0].name} transition start", frame=1 + s)
            context.scene.timeline_markers.new(f"{created[0].name} transition end", frame=e)
        if zones["mode"] == "in_skel" and st.ref_action is not None:
            width = max(arm.dimensions) or 1.0
            _nla_crossfade(context, arm, st.ref_action, st.tgt_action, zones, 1.5 * width)
        context.scene.frame_end = max(context.scene.frame_end, zones["frames"])
        t_import = time.perf_counter() - t0
        created[0]["nmb_seconds"] = {
            "export": self.t_export,
            "command": t_cli,
            "import": t_import,
        }
        self.report(
            {"INFO"},
            f"NMB: {created[0].name}, {zones['frames']} frames (export {self.t_export:.1f} s, "
            f"command {t_cli:.1f} s, import {t_import:.1f} s)",
        )
        self._cleanup()
        return {"FINISHED"}

    def _cleanup(self) -> None:
        if self._job is not None and self._job.proc.poll() is None:
            self._job.proc.kill()
        if not getattr(self, "keep", False) and getattr(self, "workdir", None):
            import shutil

            shutil.rmtree(self.workdir, ignore_errors=True)

    def _progress(self, context) -> None:
        while True:
            try:
                line = self._job.lines.get_nowait()
            except queue.Empty:
                return
            m = PROGRESS.match(line)
            if m:
                stage, k, n = m.group(1), int(m.group(2)), int(m.group(3))
                context.window_manager.progress_update(int(100 * k / max(n, 1)))
                if context.workspace is not None:
                    context.workspace.status_text_set(f"NMB {stage}: {k}/{n} (Esc cancels)")

    # --- entry points ---------------------------------------------------------------------
    def execute(self, context):
        """Blocking: scripts and background Blender (``blender -b``)."""
        err = self._prepare(context)
        if err:
            self.report({"ERROR"}, err)
            self._cleanup()
            return {"CANCELLED"}
        context.window_manager.progress_begin(0, 100)
        try:
            self._job.proc.wait()
            time.sleep(0.05)  # the reader threads drain the pipes
            self._progress(context)
        finally:
            context.window_manager.progress_end()
        return self._finish(context)

    def invoke(self, context, event):
        """Interactive: runs in the background with a progress bar; Esc cancels."""
        if context.window is None:
            return self.execute(context)
        err = self._prepare(context)
        if err:
            self.report({"ERROR"}, err)
            self._cleanup()
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.2, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._stop(context)
            self._cleanup()
            self.report({"WARNING"}, "NMB blend cancelled; the scene is unchanged")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        self._progress(context)
        if self._job.proc.poll() is None:
            return {"RUNNING_MODAL"}
        time.sleep(0.05)
        self._progress(context)
        self._stop(context)
        return self._finish(context)

    def _stop(self, context) -> None:
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        if context.workspace is not None:
            context.workspace.status_text_set(None)


class NMB_PT_panel(bpy.types.Panel):
    bl_label = "Neural Motion Blending"
    bl_idname = "NMB_PT_panel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "NMB"

    def draw(self, context):
        st = context.scene.nmb
        col = self.layout.column()
        col.prop(st, "ref_armature")
        col.prop(st, "ref_action")
        col.prop(st, "tgt_armature")
        col.prop(st, "tgt_action")
        col.prop(st, "ref_character")
        col.prop(st, "tgt_character")
        col.prop(st, "face_joints")
        col.separator()
        col.prop(st, "checkpoint")
        col.prop(st, "mode")
        col.prop(st, "overlap")
        col.prop(st, "schedule")
        row = col.row(align=True)
        row.prop(st, "steps")
        row.prop(st, "sampler", text="")
        row = col.row(align=True)
        row.prop(st, "seed")
        row.prop(st, "repetitions")
        col.prop(st, "up_axis")
        col.separator()
        col.operator(NMB_OT_blend.bl_idname, icon="ACTION")


CLASSES = (NMBPreferences, NMBSettings, NMB_OT_blend, NMB_PT_panel)


def register():
    for c in CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.nmb = PointerProperty(type=NMBSettings)


def unregister():
    del bpy.types.Scene.nmb
    for c in reversed(CLASSES):
        bpy.utils.unregister_class(c)


if __name__ == "__main__" and "bpy" in sys.modules:
    register()
