"""Classical baseline: an NLA-style crossfade of the two clips' joint channels (spec F.8).

Blender's NLA crossfade mixes every F-curve channel linearly under the influence curve:
``euler`` lerps each joint's continuous Euler angles and the root position (Blender's default
import), ``quaternion`` interpolates joint rotations on the sphere (hemisphere-aligned). Here
the channels are the clips' canonical local rotations; reproducing Blender's bone-space
re-decomposition (its rest matrices) is not done, so the Euler variant is close to, not equal
to, Blender's baked export.
"""

from __future__ import annotations

import numpy as np

from ..blending.subjects import Subject
from ..blending.timeline import Timeline
from ..motion.features import extract_features
from ..motion.kinematics import forward_kinematics
from ..motion.reconstruct import reconstruct
from ..motion.rotations import euler_to_matrix, matrix_to_euler

VARIANTS = ("euler", "quaternion")


def _clip_channels(s: Subject) -> tuple[np.ndarray, np.ndarray]:
    a = s.character.arrays
    rec = reconstruct(s.features, a["parents"], a["offsets"], "rotations")
    return rec.local_rotations, rec.root


def _quat(m: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(m.reshape(-1, 3, 3)).as_quat()
    return q.reshape(*m.shape[:-2], 4)


def crossfade(ref: Subject, tgt: Subject, tl: Timeline, alpha: np.ndarray,
              variant: str = "euler") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local rotations (T, J, 3, 3), positions (T, J, 3) and features (T-1, J, 13) of the
    crossfade of ``ref`` into ``tgt`` (same skeleton) on the blend timeline."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown crossfade variant {variant!r} (choose {', '.join(VARIANTS)})")
    if not ref.character.same_skeleton(tgt.character):
        raise ValueError("the NLA crossfade needs one skeleton (in-skeleton pairs only)")
    r_rot, r_root = _clip_channels(ref)
    t_rot, t_root = _clip_channels(tgt)
    n, s, e = tl.n_out, *tl.transition
    rot = np.empty((n, *r_rot.shape[1:]))
    root = np.empty((n, 3))
    rot[:s], root[:s] = r_rot[:s], r_root[:s]
    rot[e:], root[e:] = t_rot[e - s:], t_root[e - s:]
    w = alpha[s:e]
    a_rot, b_rot = r_rot[s:e], t_rot[: e - s]
    if variant == "euler":
        ea = np.unwrap(matrix_to_euler(r_rot, "ZYX"), period=360.0, axis=0)[s:e]
        eb = np.unwrap(matrix_to_euler(t_rot, "ZYX"), period=360.0, axis=0)[: e - s]
        rot[s:e] = euler_to_matrix((1 - w)[:, None, None] * ea + w[:, None, None] * eb, "ZYX")
    else:
        from scipy.spatial.transform import Rotation

        qa, qb = _quat(a_rot), _quat(b_rot)
        qb = np.where(((qa * qb).sum(-1) < 0)[..., None], -qb, qb)
        q = (1 - w)[:, None, None] * qa + w[:, None, None] * qb
        q /= np.linalg.norm(q, axis=-1, keepdims=True)
        rot[s:e] = Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(a_rot.shape)
    root[s:e] = (1 - w)[:, None] * r_root[s:e] + w[:, None] * t_root[: e - s]
    c = ref.character
    a = c.arrays
    trans = np.repeat(a["offsets"][None].astype(np.float64), n, 0)
    trans[:, 0] = root
    pos = forward_kinematics(rot, trans, a["parents"])[1]
    rec = c.record
    feats = extract_features(pos, rot, a["parents"], rec.face_joints, rec.foot_joints,
                             yaw_deg=rec.yaw_deg)
    return rot, pos, feats
