"""Gait parameters of the procedural zoo and their per-frame tracks.

A :class:`GaitParams` is topology-free (lengths are fractions of the character's leg length, turn
radii of its span, rates are per second), so one parameter set can be rendered on any character:
that is what makes retargeting and blending ground truth possible. Rendering works on *tracks*:
every numeric parameter as a per-frame array, constant for a plain clip and eased from one set
to another for a blend.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .rigs import _Rig


@dataclass(frozen=True)
class GaitParams:
    """One motion's parameters. The fields before ``pattern`` become per-frame tracks (eased in
    a blend); ``pattern`` and the start (phase, heading, origin) are per clip."""

    frequency: float = 0.9  # cycles per second (strides, breaths or strikes)
    duty: float = 0.62  # stance fraction of a foot's cycle
    stride: float = 0.5  # stance sweep / leg length
    lift: float = 0.12  # swing height / leg length (at most the hip height)
    curvature: float = 0.0  # 1 / turn radius, the radius in units of the body's span
    bob: float = 0.02  # vertical bounce / leg length
    crouch: float = 0.0  # extra lowering of the body / leg length
    lean: float = 0.0  # forward body pitch (deg)
    sway: float = 6.0  # spine/tail/pelvis swing amplitude (deg)
    arm_swing: float = 15.0  # arm swing amplitude (deg)
    strike: float = 0.0  # attack strength (0..1): lunge, bite, swipe, sting
    flap: float = 0.0  # wing beat amount (0 = folded, 1 = full beats)
    look: float = 5.0  # head look-around amplitude (deg)
    pattern: str = "walk"  # "walk" or "run": which leg phasing of the character to use
    phase: float = 0.0  # cycle phase at frame 0
    heading: float = 0.0  # initial heading (deg) in the design frame
    origin: tuple[float, float] = (0.0, 0.0)  # start x, z / leg length

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


CONSTANT_FIELDS = ("pattern", "phase", "heading", "origin")
TRACK_FIELDS = tuple(
    f.name for f in dataclasses.fields(GaitParams) if f.name not in CONSTANT_FIELDS
)

DEFAULT_GAITS: dict[str, GaitParams] = {
    "Walk": GaitParams(),
    "Run": GaitParams(
        frequency=1.5,
        duty=0.38,
        stride=0.75,
        lift=0.2,
        bob=0.04,
        crouch=0.03,
        lean=8.0,
        sway=8.0,
        arm_swing=35.0,
        look=2.0,
        pattern="run",
    ),
    "Idle": GaitParams(
        frequency=0.3, stride=0.0, lift=0.0, bob=0.012, sway=3.0, arm_swing=4.0, look=25.0, flap=0.5
    ),
    "Attack": GaitParams(
        frequency=0.7,
        stride=0.0,
        lift=0.0,
        bob=0.01,
        crouch=0.04,
        sway=4.0,
        arm_swing=0.0,
        strike=1.0,
        flap=1.0,
    ),
    "Turn": GaitParams(
        frequency=0.85, duty=0.64, stride=0.4, curvature=0.5, arm_swing=12.0, look=8.0
    ),
}
MOTIONS = tuple(DEFAULT_GAITS)


def jitter(gait: GaitParams, rng: np.random.Generator) -> GaitParams:
    """A take of ``gait``: small random changes of rate, size and style; a random start phase,
    place and heading (within 45 degrees of the character's own facing); turns go either way."""
    u = rng.uniform
    return dataclasses.replace(
        gait,
        frequency=gait.frequency * u(0.92, 1.08),
        stride=gait.stride * u(0.9, 1.1),
        lift=gait.lift * u(0.85, 1.15),
        curvature=gait.curvature * u(0.8, 1.2) * float(rng.choice([-1.0, 1.0])),
        sway=gait.sway * u(0.8, 1.2),
        arm_swing=gait.arm_swing * u(0.8, 1.2),
        look=gait.look * u(0.7, 1.3),
        phase=float(u(0.0, 1.0)),
        heading=float(u(-45.0, 45.0)),
        origin=(float(u(-2.0, 2.0)), float(u(-2.0, 2.0))),
    )


# --- leg phasing --------------------------------------------------------------------------------
def leg_offsets(rig: _Rig, pattern: str) -> np.ndarray:
    """Cycle-phase offset of each leg (n_legs,) for a named phasing.

    ``alternate``: neighbours in antiphase (biped walk, trot, hexapod tripod, octopod tetrapod);
    ``wave``: a metachronal wave from back to front (quadruped walk); ``gallop``: hind pair, then
    fore pair half a cycle later, each pair slightly split.
    """
    n = rig.n_pairs
    out = []
    for leg in rig.legs:
        right = float(leg.side < 0)
        if pattern == "alternate":
            out.append(0.5 * ((leg.pair + right) % 2))
        elif pattern == "wave":
            out.append(0.5 * right + (n - 1 - leg.pair) / (2.0 * n))
        elif pattern == "gallop":
            out.append(0.1 * right + 0.5 * (n - 1 - leg.pair) / max(n - 1, 1))
        else:
            raise ValueError(f"unknown leg pattern {pattern!r} (alternate, wave or gallop)")
    return np.array(out)


def _pattern_offsets(rig: _Rig, gait: GaitParams) -> np.ndarray:
    spec = rig.spec
    return leg_offsets(rig, spec.run_pattern if gait.pattern == "run" else spec.walk_pattern)


# --- tracks -------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Tracks:
    """Per-frame parameters over an extended timeline: ``pad`` frames either side of the clip,
    so that footfalls just outside it are known."""

    values: dict[str, np.ndarray]  # TRACK_FIELDS -> (F_ext,)
    leg_offsets: np.ndarray  # (F_ext, n_legs)
    start: GaitParams  # supplies the constant fields
    pad: int
    n_frames: int

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]


def smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def make_tracks(
    rig: _Rig,
    ref: GaitParams,
    n_frames: int,
    fps: float,
    tgt: GaitParams | None = None,
    window: tuple[int, int] | None = None,
) -> Tracks:
    """Tracks of ``ref``, or eased from ``ref`` to ``tgt`` over frames ``window = [s, e)``."""
    tgt = tgt or ref
    f_min = min(ref.frequency, tgt.frequency) * rig.spec.cadence
    if not f_min > 0:
        raise ValueError("gait frequency must be positive")
    pad = int(np.ceil(1.25 * fps / f_min)) + 2
    frames = np.arange(-pad, n_frames + pad, dtype=np.float64)
    s, e = window or (n_frames + pad, n_frames + pad + 1)
    alpha = smoothstep((frames - s) / max(e - s, 1))
    values = {
        name: getattr(ref, name) + alpha * (getattr(tgt, name) - getattr(ref, name))
        for name in TRACK_FIELDS
    }
    o_ref, o_tgt = _pattern_offsets(rig, ref), _pattern_offsets(rig, tgt)
    delta = (o_tgt - o_ref + 0.5) % 1.0 - 0.5  # the short way round the cycle
    offsets = o_ref[None] + alpha[:, None] * delta[None]
    return Tracks(values, offsets, ref, pad, n_frames)
