"""Classical baseline: Blender's NLA crossfade, in numpy, and the real thing (spec F.8).

Blender's BVH importer stores each joint's rotation in bone space, B = M⁻¹ R M (M the bone's
rest matrix: the minimal rotation from +Y to the bone's head→tail direction, roll 0), as
continuous Euler angles in the bone's mode (NATIVE: the reversed BVH order), and its NLA
crossfade mixes every channel linearly under the influence curve. ``euler`` reproduces that
exactly (the importer's tail rules, zero-length fix and Euler continuity included);
``quaternion`` interpolates hemisphere-aligned quaternions instead (no spinning joints).
:func:`blender_crossfade` runs Blender itself when it is installed.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..blending.subjects import Subject
from ..blending.timeline import Timeline
from ..motion import Motion, save_bvh
from ..motion.features import extract_features
from ..motion.kinematics import forward_kinematics
from ..motion.motion import rotation_order
from ..motion.reconstruct import canonical_motion, positions_of, reconstruct
from ..motion.skeleton import same_topology

VARIANTS = ("euler", "quaternion")


def blender_rest_matrices(motion: Motion) -> np.ndarray:
    """(J, 3, 3) rest matrices Blender's importer gives the bones of ``motion`` written by our
    writer (End Site joints are not bones; their rows are identity)."""
    import torch

    from ..motion.ik import swing

    n = motion.n_joints
    kids = motion.skeleton.children
    head = forward_kinematics(
        np.broadcast_to(np.eye(3), (n, 3, 3)), motion.offsets, motion.parents
    )[1]
    is_bone = [bool(motion.channels[j]) or bool(kids[j]) or j == 0 for j in range(n)]
    tail: dict[int, np.ndarray] = {}
    last = [0]

    def walk(j: int) -> None:  # the writer's emission order, as the importer parses it
        if not is_bone[j]:  # an End Site block: sets the tail of the last joint parsed
            tail[last[0]] = head[last[0]] + motion.offsets[j]
            return
        last[0] = j
        for k in kids[j]:
            walk(k)
        if not kids[j]:
            tail[j] = head[j].copy()  # our writer closes childless joints with a zero End Site

    walk(0)
    mats = np.repeat(np.eye(3)[None], n, axis=0)
    for j in range(n):
        if not is_bone[j]:
            continue
        if j in tail:
            t = tail[j]
        else:
            bone_kids = [k for k in kids[j] if is_bone[k]]
            t = np.mean([head[k] for k in bone_kids], axis=0) if bone_kids else head[j]
        d = t - head[j]
        if np.linalg.norm(d) <= 0.001:
            d = d + np.array([0.0, 0.1, 0.0])
        y = torch.tensor([[0.0, 1.0, 0.0]], dtype=torch.float64)
        u = torch.from_numpy(d / np.linalg.norm(d))[None]
        mats[j] = swing(y, u)[0].numpy()
    return mats


def _compatible(eul: np.ndarray, old: np.ndarray) -> np.ndarray:
    """Blender's compatible_eul: the same rotation's angles moved next to ``old``."""
    eul = eul.copy()
    deul = eul - old
    for i in range(3):
        if deul[i] > 5.1:
            eul[i] -= np.floor(deul[i] / (2 * np.pi) + 0.5) * 2 * np.pi
        elif deul[i] < -5.1:
            eul[i] += np.floor(-deul[i] / (2 * np.pi) + 0.5) * 2 * np.pi
        deul[i] = eul[i] - old[i]
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        if abs(deul[i]) > 3.2 and abs(deul[j]) < 1.6 and abs(deul[k]) < 1.6:
            eul[i] += -2 * np.pi if deul[i] > 0 else 2 * np.pi
    return eul


def _bone_eulers(rots: np.ndarray, order: str) -> np.ndarray:
    """Continuous Euler angles (F, 3) of bone-space rotations, as Blender keys them: each
    frame the one of the two solutions nearest the previous frame (from 0 at frame 0)."""
    a = Rotation.from_matrix(rots).as_euler(order)  # (F, 3) in order's axes
    b = np.stack([a[:, 0] + np.pi, np.pi - a[:, 1], a[:, 2] + np.pi], -1)
    out = np.empty_like(a)
    prev = np.zeros(3)
    for f in range(len(a)):
        c1, c2 = _compatible(a[f], prev), _compatible(b[f], prev)
        prev = c1 if np.abs(c1 - prev).sum() <= np.abs(c2 - prev).sum() else c2
        out[f] = prev
    return out


def nla_crossfade(
    ref: Motion, tgt: Motion, tgt_start: int, weight: np.ndarray, variant: str = "euler"
) -> Motion:
    """``ref`` on frames [0, len(ref)), ``tgt`` from ``tgt_start``, mixed with ``weight`` (n,)
    of the target (0 before the overlap, 1 after the reference) on ``ref``'s skeleton."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown crossfade variant {variant!r} (choose {', '.join(VARIANTS)})")
    if not same_topology(ref.names, ref.parents, tgt.names, tgt.parents):
        raise ValueError("the NLA crossfade needs one skeleton (in-skeleton pairs only)")
    n = len(weight)
    ia = np.clip(np.arange(n), 0, ref.n_frames - 1)  # a strip holds its end pose
    ib = np.clip(np.arange(n) - tgt_start, 0, tgt.n_frames - 1)
    w = np.asarray(weight, dtype=np.float64)
    root = (1 - w)[:, None] * ref.translations[ia, 0] + w[:, None] * tgt.translations[ib, 0]
    rot = np.empty((n, ref.n_joints, 3, 3))
    if variant == "euler":
        mats = blender_rest_matrices(ref)
        for j in range(ref.n_joints):
            bvh = rotation_order(ref.channels[j])
            if not bvh:
                rot[:, j] = ref.rotations[ia, j]
                continue
            order = bvh[::-1].upper()  # Blender's NATIVE mode, as scipy intrinsic axes
            m, mt = mats[j], mats[j].T
            ea = _bone_eulers(mt @ ref.rotations[:, j] @ m, order)[ia]
            eb = _bone_eulers(mt @ tgt.rotations[:, j] @ m, order)[ib]
            mix = (1 - w)[:, None] * ea + w[:, None] * eb
            rot[:, j] = m @ Rotation.from_euler(order, mix).as_matrix() @ mt
    else:
        qa = Rotation.from_matrix(ref.rotations[ia].reshape(-1, 3, 3)).as_quat()
        qb = Rotation.from_matrix(tgt.rotations[ib].reshape(-1, 3, 3)).as_quat()
        qb = np.where(((qa * qb).sum(-1) < 0)[:, None], -qb, qb)
        ww = np.repeat(w, ref.n_joints)[:, None]
        q = (1 - ww) * qa + ww * qb
        rot = (
            Rotation.from_quat(q / np.linalg.norm(q, axis=-1, keepdims=True))
            .as_matrix()
            .reshape(n, ref.n_joints, 3, 3)
        )
    trans = np.repeat(ref.offsets[None], n, axis=0)
    trans[:, 0] = root
    return ref.replace(rotations=rot, translations=trans)


def _motion(s: Subject) -> Motion:
    c = s.character
    r = reconstruct(s.features, c.parents, c.offsets, "rotations")
    return canonical_motion(r, c.names, c.parents, c.offsets, s.frame_time)


def crossfade(
    ref: Subject, tgt: Subject, tl: Timeline, alpha: np.ndarray, variant: str = "euler"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local rotations (T, J, 3, 3), positions (T, J, 3) and features (T-1, J, 13) of the NLA
    crossfade of two cached clips on the blend timeline."""
    out = nla_crossfade(_motion(ref), _motion(tgt), tl.tgt_s, alpha, variant)
    pos = positions_of(out)
    c = ref.character
    feats = extract_features(
        pos, out.rotations, out.parents, list(c.face_joints), list(c.foot_joints), yaw_deg=c.yaw_deg
    )
    return out.rotations, pos, feats


def blender_crossfade(
    ref: Motion, tgt: Motion, tgt_start: int, weight: np.ndarray, timeout: float = 600.0
) -> np.ndarray:
    """Positions (n, J, 3) of Blender's own NLA crossfade (headless Blender on PATH): both
    clips imported with its BVH importer, a REPLACE strip of ``tgt`` over ``ref`` whose
    influence is keyed to ``weight`` on every frame; joint heads read back per frame."""
    from ..blender import run_script

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        save_bvh(ref, d / "ref.bvh")
        save_bvh(tgt, d / "tgt.bvh")
        (d / "weight.json").write_text(json.dumps([float(x) for x in weight]))
        run_script(
            "nla_crossfade.py",
            [
                str(d / "ref.bvh"),
                str(d / "tgt.bvh"),
                str(tgt_start),
                str(d / "weight.json"),
                str(d / "out.json"),
            ],
            timeout=timeout,
        )
        heads = json.loads((d / "out.json").read_text())
    out = np.full((len(weight), ref.n_joints, 3), np.nan)
    arr = np.asarray(heads["heads"])  # (n, bones, 3) in heads["bones"] order
    for k, name in enumerate(heads["bones"]):
        out[:, ref.names.index(name)] = arr[:, k]
    return out


__all__ = ["VARIANTS", "blender_crossfade", "blender_rest_matrices", "crossfade", "nla_crossfade"]
