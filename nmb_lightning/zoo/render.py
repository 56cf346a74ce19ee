"""Rendering gait tracks on a rig: root path, secondary motion, footfalls and two-bone leg IK.

Everything is computed in the rig's design frame (forward +Z at heading 0) over the extended
timeline of the tracks, vectorised over frames; the clip is then cropped and rotated to the
character's raw facing. The body follows a base path (speed and curvature from the gait); each
foot's landing spot is predicted at lift-off and the legs are solved analytically for it, so
stance feet are exactly still and on the ground. Every step is causal in time.
"""

from __future__ import annotations

import numpy as np

from ..motion.kinematics import forward_kinematics
from ..motion.motion import Motion
from ..motion.rotations import axis_rotation, euler_to_matrix, yaw_matrix
from .gaits import Tracks, smoothstep
from .rigs import Leg, _Rig

FRAME_TIME = 0.0333333  # Truebones' 30 fps, as their files write it
REACH = 0.95  # fraction of a leg's length the IK is planned to use at most
STRETCH = 0.98  # a planted foot farther than this fraction of its leg lifts off early
MAX_REPLANS = 8  # passes of early lift-offs per leg and clip
SNAKE_UNDULATION = 4.5  # snake wave amplitude per degree of sway
SNAKE_WALK_STRIDE = 0.5  # the stride at which a snake's wave does not slip
_STYLE = {  # per degree of sway: pelvis yaw, roll, side shift, spine counter-turn and wave;
    # lean: share of the body pitch (long bodies would pitch their front into the ground)
    "biped": {
        "hip_yaw": 0.6,
        "roll": 0.4,
        "shift": 0.004,
        "counter": 0.5,
        "wave": 0.0,
        "lean": 1.0,
    },
    "quadruped": {
        "hip_yaw": 0.3,
        "roll": 0.2,
        "shift": 0.0,
        "counter": 0.0,
        "wave": 0.25,
        "lean": 0.3,
    },
    "arthropod": {
        "hip_yaw": 0.2,
        "roll": 0.1,
        "shift": 0.0,
        "counter": 0.0,
        "wave": 0.0,
        "lean": 0.0,
    },
}
_FOLD = (70.0, -140.0, 120.0)  # wing folding yaw per wing joint (deg, left side)
_ARMS = {  # carry-down (deg), swing share, strike raise (deg), elbow axis, gain, mirrored
    "human": (70.0, 1.0, 75.0, "Y", -1.0, True),  # T-pose arms hang down and swing
    "small": (0.0, 0.5, 40.0, "X", -0.5, False),  # a raptor's forelimbs
    "claws": (0.0, 0.15, 35.0, "Y", 0.5, True),  # a scorpion's pedipalps
}


def render_tracks(rig: _Rig, tracks: Tracks, frame_time: float = FRAME_TIME) -> Motion:
    """The clip that ``tracks`` describe, on ``rig``, as a raw-frame :class:`Motion`."""
    pad, n = tracks.pad, tracks.n_frames
    freq = tracks["frequency"] * rig.spec.cadence
    phi = tracks.start.phase + integrate(freq, pad, frame_time)
    speed = speeds(rig, tracks)
    psi = np.deg2rad(tracks.start.heading) + integrate(
        speed * tracks["curvature"] / rig.span, pad, frame_time
    )
    pose = _snake_pose if rig.spec.plan == "snake" else _legged_pose
    local, root = pose(rig, tracks, phi, psi, speed, frame_time)
    local = continuous_branches(local[pad : pad + n], rig.parents, rig.offsets)
    return to_motion(rig, local, root[pad : pad + n], frame_time)


def continuous_branches(local: np.ndarray, parents: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Local rotations (F, J, 3, 3) without 180° twist flips, the same joint positions.

    A joint whose children all lie along one bone direction u can turn by π about u without
    moving any joint (its children's rotations compensating); the leg IK's frames do exactly
    that when the bend plane's pole passes the bone. Per such joint, parents first, each frame
    keeps the branch nearer the previous frame's, so rotations are as continuous as the
    positions they produce.
    """
    local = local.copy()
    n_j = local.shape[1]
    children = [[c for c in range(n_j) if parents[c] == j] for j in range(n_j)]
    depth = np.zeros(n_j, dtype=int)
    for j in range(n_j):
        p = parents[j]
        while p >= 0:
            depth[j], p = depth[j] + 1, parents[p]
    for j in np.argsort(depth, kind="stable"):  # a parent's flip reaches its children first
        kids = children[j]
        dirs = [
            offsets[c] / np.linalg.norm(offsets[c])
            for c in kids
            if np.linalg.norm(offsets[c]) > 1e-9
        ]
        if not dirs or len(dirs) < len(kids):
            continue
        u = dirs[0]
        if any(abs(float(d @ u)) < 1 - 1e-9 for d in dirs):
            continue  # children in different directions pin the rotation down
        flip = 2.0 * np.outer(u, u) - np.eye(3)  # rotation by π about u
        r = local[:, j]
        step = np.swapaxes(r[:-1], -1, -2) @ r[1:]  # frame-to-frame change
        stay = np.trace(step, axis1=-2, axis2=-1)
        turn = np.trace(step @ flip, axis1=-2, axis2=-1)
        parity = np.concatenate([[0], np.cumsum(turn > stay)]) % 2 == 1
        if not parity.any():
            continue
        local[parity, j] = local[parity, j] @ flip
        for c in kids:
            local[parity, c] = flip @ local[parity, c]  # flip is its own inverse
    return local


def rest_motion(rig: _Rig, n_frames: int = 3, frame_time: float = FRAME_TIME) -> Motion:
    """The rest ("T-pose") clip: identity rotations, root at its rest position."""
    local = np.broadcast_to(np.eye(3), (n_frames, len(rig.names), 3, 3))
    return to_motion(rig, local, np.repeat(rig.offsets[:1], n_frames, axis=0), frame_time)


def to_motion(rig: _Rig, local: np.ndarray, root: np.ndarray, frame_time: float) -> Motion:
    """Design-frame local rotations (F, J, 3, 3) and root path (F, 3) turned to the raw facing:
    every rotation is conjugated and every offset rotated, so the pose is the same, turned."""
    y0 = yaw_matrix(np.deg2rad(rig.spec.facing_deg))
    offsets = rig.offsets @ y0.T
    translations = np.repeat(offsets[None], len(root), axis=0)
    translations[:, 0] = root @ y0.T
    return Motion(
        list(rig.names),
        rig.parents,
        offsets,
        list(rig.channels),
        y0 @ local @ y0.T,
        translations,
        frame_time,
    )


def speeds(rig: _Rig, tr: Tracks) -> np.ndarray:
    """Forward speed (F,) in raw units per second: a stance sweeps ``stride`` leg lengths in
    ``duty`` of a cycle; a snake's wave does not slip at the walk's stride."""
    freq = tr["frequency"] * rig.spec.cadence
    if rig.spec.plan == "snake":
        return rig.length * freq * tr["stride"] / SNAKE_WALK_STRIDE
    return tr["stride"] * rig.length * freq / tr["duty"]


def integrate(rate: np.ndarray, start: int, dt: float) -> np.ndarray:
    """Running integral of a per-frame rate, zero at index ``start``, computed outwards from it
    so that a frame's value never depends on rates beyond it (blends reproduce their ref)."""
    out = np.zeros_like(rate)
    out[start + 1 :] = np.cumsum(rate[start:-1]) * dt
    out[:start] = -np.cumsum(rate[:start][::-1])[::-1] * dt
    return out


def _ypr(yaw, pitch, roll) -> np.ndarray:
    """Ry @ Rx @ Rz from degrees (arrays broadcast to one shape)."""
    yaw, pitch, roll = np.broadcast_arrays(yaw, pitch, roll)
    return euler_to_matrix(np.stack([yaw, pitch, roll], axis=-1), "YXZ")


def _strike_wave(phi: np.ndarray) -> np.ndarray:
    """0..1 pulse once per cycle, peaking at mid-cycle: the attack's timing."""
    return (0.5 - 0.5 * np.cos(2.0 * np.pi * phi)) ** 2


# --- legged creatures ---------------------------------------------------------------------------
def _legged_pose(rig: _Rig, tr: Tracks, phi, psi, speed, dt) -> tuple[np.ndarray, np.ndarray]:
    """Local rotations (F, J, 3, 3) and root path (F, 3): body first, then each leg's IK."""
    n_ext, length = len(phi), rig.length
    origin = np.asarray(tr.start.origin) * length
    base = np.zeros((n_ext, 3))
    base[:, 0] = origin[0] + integrate(speed * np.sin(psi), tr.pad, dt)
    base[:, 2] = origin[1] + integrate(speed * np.cos(psi), tr.pad, dt)

    theta = 2.0 * np.pi * phi
    style = _STYLE[rig.spec.plan]
    sway = tr["sway"] * rig.spec.sway_gain
    lunge = 0.15 * length * tr["strike"] * _strike_wave(phi)
    heading = yaw_matrix(psi)
    shove = np.stack(
        [style["shift"] * sway * length * np.sin(theta), np.zeros(n_ext), lunge], axis=-1
    )
    root = base + np.einsum("fab,fb->fa", heading, shove)
    drop = tr["crouch"] + tr["bob"] * (0.5 - 0.5 * np.cos(2.0 * theta))
    root[:, 1] = rig.offsets[0, 1] - length * drop - _reach_drop(rig, tr)

    local = np.empty((n_ext, len(rig.names), 3, 3))
    local[:] = np.eye(3)
    pelvis = _ypr(
        style["hip_yaw"] * sway * np.sin(theta),
        _body_pitch(rig, tr, phi),
        style["roll"] * sway * np.sin(theta),
    )
    if rig.pelvis == 0:
        local[:, 0] = heading @ pelvis
    else:
        local[:, 0] = heading
        local[:, rig.pelvis] = pelvis
    _secondary(rig, tr, phi, sway, local, dt)

    translations = np.repeat(rig.offsets[None], n_ext, axis=0)
    translations[:, 0] = root
    g_rot, g_pos = forward_kinematics(local, translations, rig.parents)
    for leg, offset in zip(rig.legs, tr.leg_offsets.T, strict=True):
        phi_leg = np.maximum.accumulate(phi + offset)
        _solve_leg(rig, leg, tr, phi_leg, base, psi, g_rot, g_pos, local)
    return local, root


def _body_pitch(rig: _Rig, tr: Tracks, phi) -> np.ndarray:
    """Forward pitch of the pelvis (deg): the gait's lean plus a dip into each strike."""
    gain = _STYLE[rig.spec.plan]["lean"]
    return gain * (tr["lean"] + 6.0 * tr["strike"] * _strike_wave(phi))


def _reach_drop(rig: _Rig, tr: Tracks) -> np.ndarray:
    """How far (F,) the body must sink, at most 40 % of a hip's height, so every foot's stance
    sweep (along the path, and sideways where a turn swings the body over a planted foot)
    stays within reach."""
    sweep = (0.5 * tr["stride"] + 0.15 * tr["strike"]) * rig.length
    half_turn = np.abs(np.sin(0.5 * sweep * tr["curvature"] / rig.span))
    need = np.zeros_like(sweep)
    for leg in rig.legs:
        reach = REACH * (
            np.linalg.norm(rig.offsets[leg.lower]) + np.linalg.norm(rig.offsets[leg.distal])
        )
        dx, dy, dz = np.abs(rig.rest[leg.upper] - rig.rest[leg.distal])
        swerve = half_turn * np.linalg.norm((rig.rest[leg.contact] - rig.rest[0])[[0, 2]])
        room = np.sqrt(np.maximum(reach**2 - (dx + swerve) ** 2 - (dz + sweep) ** 2, 0.0))
        need = np.maximum(need, np.minimum(dy - room, 0.4 * dy))
    return np.maximum(need, 0.0)


def _secondary(rig: _Rig, tr: Tracks, phi, sway, local: np.ndarray, dt: float) -> None:
    """Spine, neck, head, jaw, tail, arms, wings and feelers: oscillations on local rotations."""
    theta = 2.0 * np.pi * phi
    style = _STYLE[rig.spec.plan]
    strike, look = tr["strike"], tr["look"]
    roles = rig.roles

    spine = roles.get("spine", ())
    for k, j in enumerate(spine):
        yaw = (
            style["wave"] * sway * np.sin(theta - 0.8 * k)
            - style["counter"] * sway * np.sin(theta) / len(spine)
            + 12.0 * strike * np.sin(theta) / len(spine)
        )
        local[:, j] = _ypr(yaw, 0.15 * sway * np.sin(2.0 * theta) / len(spine), 0.0)

    neck = roles.get("neck", ()) or roles.get("head", ())
    pitch_body = _body_pitch(rig, tr, phi)
    for j in neck:
        yaw = look * np.sin(np.pi * phi + 1.3) + 0.3 * sway * np.sin(theta)
        pitch = (
            -0.8 * pitch_body
            + 0.25 * look * np.sin(0.7 * np.pi * phi)
            + 20.0 * strike * _strike_wave(phi)
        )
        local[:, j] = _ypr(yaw / len(neck), pitch / len(neck), 0.0)
    for j in roles.get("jaw", ())[:1]:
        local[:, j] = _ypr(0.0, 30.0 * strike * _strike_wave(phi) + 2.0 * (1 + np.sin(theta)), 0.0)

    tail = roles.get("tail", ())
    stinger = rig.spec.plan == "arthropod"
    for k, j in enumerate(tail):
        amp = sway * (0.4 + 1.2 * k / max(len(tail) - 1, 1)) * 3.0 / len(tail)
        yaw = amp * np.sin(theta - 0.7 * k) * (0.3 if stinger else 1.0)
        pitch = 0.3 * amp * np.sin(2.0 * theta - 0.7 * k)
        if stinger:
            pitch = pitch + 14.0 * strike * _strike_wave(phi)
        local[:, j] = _ypr(yaw, pitch, 0.0)

    _limbs(rig, tr, phi, local)
    _wings(rig, tr, local, dt)


def _limbs(rig: _Rig, tr: Tracks, phi, local: np.ndarray) -> None:
    """Arms swing against the legs and strike in turn; pincers snap; feelers wave."""
    theta = 2.0 * np.pi * phi
    strike = tr["strike"]
    if "arm_upper" in rig.roles:
        carry, share, raise_deg, axis, gain, mirrored = _ARMS[rig.spec.arms]
        swing = share * tr["arm_swing"]
        for upper, lower in zip(rig.roles["arm_upper"], rig.roles["arm_lower"], strict=True):
            s = rig.side[upper]
            hit = strike * _strike_wave(phi + (0.5 if s < 0 else 0.0))
            local[:, upper] = axis_rotation(
                "X", np.deg2rad(s * swing * np.cos(theta) - raise_deg * hit)
            ) @ axis_rotation("Z", np.deg2rad(-s * carry))
            bend = 20.0 + 0.3 * swing * (1.0 + np.sin(theta)) + 50.0 * hit
            local[:, lower] = axis_rotation(axis, np.deg2rad(bend * gain * (s if mirrored else 1)))
    for j in rig.roles.get("pincer", ()):
        snap = 8.0 + 25.0 * strike * (0.5 - 0.5 * np.cos(4.0 * theta))
        local[:, j] = axis_rotation("Y", np.deg2rad(rig.side[j] * snap))
    for k, j in enumerate(rig.roles.get("antenna", ())):
        local[:, j] = _ypr(12.0 * np.sin(2.0 * theta + k), 8.0 * np.sin(1.3 * theta + 0.5 * k), 0.0)
    for j in rig.roles.get("palp", ()):
        local[:, j] = _ypr(0.0, -40.0 * strike * _strike_wave(phi) - 6.0 * np.sin(theta), 0.0)
    for k, j in enumerate(rig.roles.get("abdomen", ())):
        local[:, j] = _ypr(0.3 * tr["sway"] * np.sin(theta - 1.0 - k), 3.0 * np.sin(theta), 0.0)


def _wings(rig: _Rig, tr: Tracks, local: np.ndarray, dt: float) -> None:
    """Wing beats scaled by ``flap``, above the horizontal so a grounded flier's tips clear the
    ground; wings fold as ``flap`` falls below one half."""
    flap = tr["flap"]
    fold = np.clip(1.0 - 2.0 * flap, 0.0, 1.0)  # spread out for any real beating
    beat_phase = 2.0 * np.pi * rig.spec.wingbeat * dt * (np.arange(len(flap)) - tr.pad)
    for tag, s in (("L", 1.0), ("R", -1.0)):
        for k, j in enumerate(rig.roles.get(f"wing_{tag}", ())):
            wave = np.sin(beat_phase - 0.7 * k)
            beat = flap * (40.0 + 35.0 * wave if k == 0 else 8.0 * wave)  # up-biased strokes
            yaw = s * fold * (_FOLD[k] if k < len(_FOLD) else 0.0)
            roll = s * beat - (20.0 * s * fold if k == 0 else 0.0)
            local[:, j] = _ypr(yaw, 0.0, roll)
    for j in rig.roles.get("finger", ()):
        local[:, j] = _ypr(-30.0 * rig.side[j] * fold, 0.0, 0.0)


def _solve_leg(
    rig: _Rig, leg: Leg, tr: Tracks, phi_leg, base, psi, g_rot, g_pos, local: np.ndarray
) -> None:
    """Plant the foot, then solve thigh and shin analytically; the foot stays rigid.

    A planted foot that the body has left behind out of reach lifts off early (its next landing
    is then predicted from that moment), as an animal steps when its leg is stretched; each pass
    only changes what follows the new lift-off, so a few passes settle it. A landing spot still
    out of reach ahead (the body slowing down) is reached for until the body arrives.
    """
    contact = (rig.rest[leg.contact] - rig.rest[0])[[0, 2]]
    lever = rig.rest[leg.distal] - rig.rest[leg.contact]
    clearance = min(rig.length, rig.rest[leg.upper, 1])  # sprawled legs lift less
    hip = g_pos[:, leg.upper]
    l1, l2 = (np.linalg.norm(rig.offsets[j]) for j in (leg.lower, leg.distal))
    forced = np.zeros(len(phi_leg), dtype=bool)
    for _ in range(MAX_REPLANS):
        foot, foot_yaw, swing, swinging = _foot_path(phi_leg, tr, base, psi, contact, rig, forced)
        foot[:, 1] = tr["lift"] * clearance * np.sin(np.pi * swing)
        curl = -20.0 * np.sin(np.pi * swing) * np.clip(tr["lift"] / 0.1, 0.0, 1.0)
        distal_rot = yaw_matrix(foot_yaw) @ axis_rotation("X", np.deg2rad(curl))
        target = foot + distal_rot @ lever
        reach = target - hip
        trailing = reach[:, 0] * np.sin(psi) + reach[:, 2] * np.cos(psi) < 0.0
        over = ~swinging & trailing & (np.linalg.norm(reach, axis=-1) > STRETCH * (l1 + l2))
        first = over & ~np.concatenate([[False], over[:-1]])
        if not first.any():
            break
        forced |= first
    parent_rot = g_rot[:, rig.parents[leg.upper]]
    pole = parent_rot @ leg.pole
    knee, ankle = _two_bone(hip, target, l1, l2, pole)
    upper = _aim(knee - hip, pole, rig.offsets[leg.lower], leg.pole)
    lower = _aim(ankle - knee, pole, rig.offsets[leg.distal], leg.pole)
    local[:, leg.upper] = np.swapaxes(parent_rot, -1, -2) @ upper
    local[:, leg.lower] = np.swapaxes(upper, -1, -2) @ lower
    local[:, leg.distal] = np.swapaxes(lower, -1, -2) @ distal_rot


def _foot_path(phi_leg, tr: Tracks, base, psi, contact_xz, rig: _Rig, forced):
    """Foot ground position (F, 3), heading (F,), swing progress (F,; 0 in stance) and the
    swing mask (F,).

    Each step (one unit of the leg's phase) starts with its stance; the foot lifts off at the
    frame nearest to where the phase passes the current duty, or where ``forced``, and stays up
    until the next step. At lift-off the next landing spot is predicted from the body's state
    then: where the foot's rest spot will be at the next mid-stance if nothing changes. That is
    exact for a steady gait and causal, so a blend reproduces its ref clip up to the first
    frame whose parameters differ.
    """
    step = np.floor(phi_leg)
    u = phi_leg - step
    per_frame = np.gradient(phi_leg)
    up = (u >= tr["duty"] - 0.5 * per_frame) | forced
    swinging = np.maximum.accumulate(step + 0.5 * up) > step  # latched until the next step
    index = np.arange(len(phi_leg))
    same_step = np.concatenate([[False], step[1:] == step[:-1]])
    lifts = swinging & ~(np.concatenate([[False], swinging[:-1]]) & same_step)
    last = np.maximum.accumulate(np.where(lifts, index, 0))  # latest lift-off frame
    prev = np.maximum.accumulate(np.where(lifts, np.concatenate([[0], last[:-1]]), 0))

    ahead = 1.0 - u + 0.5 * tr["duty"]  # phase from lift-off to the next mid-stance
    travel = ahead * tr["stride"] * rig.length / tr["duty"]
    turn = travel * tr["curvature"] / rig.span
    chord = travel * np.sinc(turn / (2.0 * np.pi))  # arc of constant curvature
    course, yaw = psi + 0.5 * turn, psi + turn
    c, s = np.cos(yaw), np.sin(yaw)
    land_x = base[:, 0] + chord * np.sin(course) + c * contact_xz[0] + s * contact_xz[1]
    land_z = base[:, 2] + chord * np.cos(course) - s * contact_xz[0] + c * contact_xz[1]

    start = np.where(swinging, prev, last)  # where the foot is planted / took off from
    swing = np.where(swinging, np.clip((u - u[last]) / (1.0 - u[last]), 0.0, 1.0), 0.0)
    e = smoothstep(swing)
    foot = np.zeros((len(phi_leg), 3))
    foot[:, 0] = land_x[start] + e * (land_x[last] - land_x[start])
    foot[:, 2] = land_z[start] + e * (land_z[last] - land_z[start])
    return foot, yaw[start] + e * (yaw[last] - yaw[start]), swing, swinging


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _two_bone(hip, target, l1: float, l2: float, pole):
    """Knee and (reachable) ankle positions (F, 3) for a target, bending towards ``pole``."""
    d = target - hip
    dist = np.linalg.norm(d, axis=-1, keepdims=True)
    reach = np.clip(dist, abs(l1 - l2) + 1e-6 * (l1 + l2), 0.9999 * (l1 + l2))
    dn = d / np.maximum(dist, 1e-12)
    cos_a = np.clip((l1**2 + reach**2 - l2**2) / (2.0 * l1 * reach), -1.0, 1.0)
    w = _unit(pole - np.sum(pole * dn, axis=-1, keepdims=True) * dn)
    knee = hip + l1 * (cos_a * dn + np.sqrt(1.0 - cos_a**2) * w)
    return knee, hip + reach * dn


def _aim(u, pole, u0, pole0) -> np.ndarray:
    """Rotation (F, 3, 3) taking rest bone ``u0`` (with its bend plane towards ``pole0``) onto
    bone ``u`` bending towards ``pole``."""

    def frame(a, p):
        a = _unit(a)
        w = _unit(p - np.sum(p * a, axis=-1, keepdims=True) * a)
        return np.stack([a, w, np.cross(a, w)], axis=-1)

    return frame(u, pole) @ np.swapaxes(frame(np.asarray(u0), np.asarray(pole0)), -1, -2)


# --- snakes -------------------------------------------------------------------------------------
def _snake_pose(rig: _Rig, tr: Tracks, phi, psi, speed, dt) -> tuple[np.ndarray, np.ndarray]:
    """Serpentine undulation: a travelling wave of heading along the body while the root moves
    along its own heading, so body points follow one path; the body stays on the ground."""
    n_ext, wavelength = len(phi), rig.length
    frames = np.arange(n_ext, dtype=np.float64)
    head = rig.roles["body"][-1]
    along = rig.rest[head, 2] - rig.rest[:, 2]  # body length from the head (J,)
    amp = np.deg2rad(SNAKE_UNDULATION * tr["sway"] * rig.spec.sway_gain)
    wave = amp[:, None] * np.sin(2.0 * np.pi * (along[None] / wavelength - phi[:, None]))
    delay = (along[None] - along[0]) / np.maximum(speed, 1e-3 * wavelength)[:, None] / dt
    yaw = np.interp(frames[:, None] - delay, frames, psi) + wave  # (F, J)

    strike = tr["strike"] * _strike_wave(phi)
    origin = np.asarray(tr.start.origin) * wavelength
    root = np.zeros((n_ext, 3))
    root[:, 0] = origin[0] + integrate(speed * np.sin(yaw[:, 0]), tr.pad, dt)
    root[:, 1] = rig.offsets[0, 1]
    root[:, 2] = origin[1] + integrate(speed * np.cos(yaw[:, 0]), tr.pad, dt)

    rel = yaw.copy()
    rel[:, 1:] -= yaw[:, rig.parents[1:]]
    pitch = np.zeros_like(yaw)
    lifted = rig.roles["body"][-4:]
    pitch[:, lifted] = -18.0 * strike[:, None]
    rel[:, head] += np.deg2rad(0.3 * tr["look"] * np.sin(np.pi * phi + 1.3))
    local = _ypr(np.rad2deg(rel), pitch, 0.0)
    return local, root
