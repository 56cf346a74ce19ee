"""Skeletons of the procedural zoo: creature specs and the rigs built from them.

A rig is built in a *design frame* (forward +Z, up +Y, the creature's left side at +X) with every
rest rotation the identity, so the rest pose is the offsets themselves and the lowest rest joint
touches the ground (y = 0). The written files rotate this frame to the character's own facing.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from ..motion.motion import POSITION_CHANNELS

ROOT_CHANNELS = (*POSITION_CHANNELS, "Zrotation", "Xrotation", "Yrotation")
JOINT_CHANNELS = ("Zrotation", "Xrotation", "Yrotation")
_SIDES = (("L", 1.0), ("R", -1.0))


@dataclass(frozen=True)
class CharacterSpec:
    """A creature of the zoo: body plan, proportions and motion style.

    Lengths are in raw file units: ``size`` is the hip height of legged creatures (the body height
    of arthropods) and the body length of snakes; other lengths are fractions of it.
    """

    name: str
    group: str  # characters.tsv group: bipeds, quadrupeds, millipeds, snakes or flying
    plan: str  # biped | quadruped | arthropod | snake
    size: float
    facing_deg: float = 0.0  # yaw of the forward axis in the raw files (0 = +Z)
    feet: str = "plantigrade"  # plantigrade | digitigrade | tiny | ungulate | sprawled (legs)
    legs: int = 2
    spine: int = 2
    neck: int = 1
    neck_deg: float = 15.0  # neck direction from vertical
    torso_deg: float = 0.0  # spine direction from vertical (90 = horizontal)
    body_length: float = 1.0  # trunk length / size
    tail: int = 0
    tail_length: float = 1.0  # / size
    tail_deg: float = -5.0  # tail elevation (negative droops)
    toes: int = 1  # toes per foot (tarsal segments for arthropods)
    reach: float = 1.0  # arthropod leg span factor
    arms: str = "none"  # none | human | small | claws | palps
    wings: int = 0  # joints per wing chain (0 = wingless)
    wing_span: float = 1.0  # one wing's length / size
    wing_fingers: int = 0
    jaw: bool = False
    antennae: int = 0  # joints per antenna
    abdomen: int = 0
    root: str = "Bip01_Pelvis"
    redundant_root: bool = False  # Truebones' zero-offset Bip01_Pelvis under a Hips root
    position_channels: bool = False  # raw-Truebones style: 6 channels on every joint
    cadence: float = 1.0  # step-rate multiplier (small creatures step faster)
    wingbeat: float = 2.0  # wing beats per second
    sway_gain: float = 1.0  # amplitude multiplier of spine/tail swing
    walk_pattern: str = "alternate"  # leg phasing of walks (see gaits.leg_offsets)
    run_pattern: str = "alternate"


@dataclass(frozen=True, eq=False)
class Leg:
    """One IK leg: ``upper`` rotates the thigh, ``lower`` the shin, ``distal`` the rigid foot."""

    side: float  # +1 left, -1 right
    pair: int  # 0 = frontmost pair
    upper: int
    lower: int
    distal: int
    contact: int  # the foot joint that touches the ground in the rest pose
    pole: np.ndarray  # knee direction in the body frame (3,)


@dataclass(frozen=True, eq=False)
class _Rig:
    """What the generator animates: ``spec`` built into its BVH's skeleton (names, parents,
    offsets) plus the joint roles the animation needs. Private to the zoo;
    outside it a character is its :class:`CharacterSpec`, its BVH's
    :class:`~nmb_lightning.motion.Skeleton`, or the processed
    :class:`~nmb_lightning.motion.Character`."""

    spec: CharacterSpec
    names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray  # design frame (J, 3); row 0 = rest root position
    channels: tuple[tuple[str, ...], ...]
    rest: np.ndarray  # rest global positions (J, 3), design frame
    roles: dict[str, tuple[int, ...]]
    side: np.ndarray  # (J,) +1 left, -1 right, 0 centre
    legs: tuple[Leg, ...]
    face_joints: tuple[str, str, str, str]
    pelvis: int  # joint that carries the body's sway (below a redundant root)
    length: float  # stride unit: IK leg length (capped by fore-aft reach), or a snake's wavelength
    span: float  # turn-radius unit: the body's length over its feet plus two leg lengths

    @property
    def n_pairs(self) -> int:
        return max((leg.pair for leg in self.legs), default=-1) + 1


@dataclass
class _Tree:
    """Joints added in any order; :func:`_finish` sorts them depth-first as BVH needs."""

    parent: dict[str, str | None] = field(default_factory=dict)
    offset: dict[str, np.ndarray] = field(default_factory=dict)
    roles: dict[str, list[str]] = field(default_factory=lambda: defaultdict(list))
    side: dict[str, float] = field(default_factory=dict)
    legs: list[dict] = field(default_factory=list)

    def add(
        self, name: str, parent: str | None, offset, role: str | None = None, side: float = 0.0
    ) -> str:
        if name in self.parent:
            raise ValueError(f"duplicate joint {name!r}")
        self.parent[name] = parent
        self.offset[name] = np.asarray(offset, dtype=np.float64)
        self.side[name] = side
        if role:
            self.roles[role].append(name)
        return name

    def chain(
        self, parent: str, names: list[str], offsets, role: str | None = None, side: float = 0.0
    ) -> str:
        for name, off in zip(names, offsets, strict=True):
            parent = self.add(name, parent, off, role, side)
        return parent


def _mirror(v, s: float) -> np.ndarray:
    return np.asarray(v, dtype=np.float64) * np.array([s, 1.0, 1.0])


def _direction(elevation_deg: float, from_vertical: bool = False) -> np.ndarray:
    """Unit vector in the sagittal plane: forward tilted up by ``elevation_deg`` (or tilted
    forward from vertical when ``from_vertical``)."""
    a = np.deg2rad(elevation_deg)
    return (
        np.array([0.0, np.cos(a), np.sin(a)])
        if from_vertical
        else (np.array([0.0, np.sin(a), np.cos(a)]))
    )


def _yaw_vec(v, deg: float) -> np.ndarray:
    a = np.deg2rad(deg)
    x, y, z = v
    return np.array([x * np.cos(a) + z * np.sin(a), y, -x * np.sin(a) + z * np.cos(a)])


# --- body parts ---------------------------------------------------------------------------------
def _spine(t: _Tree, parent: str, spec: CharacterSpec, direction: np.ndarray, length: float) -> str:
    names = [f"Bip01_Spine{k or ''}" for k in range(spec.spine)]
    return t.chain(parent, names, [direction * length / spec.spine] * spec.spine, "spine")


def _neck_head(t: _Tree, chest: str, spec: CharacterSpec, h: float, base: np.ndarray) -> str:
    """Neck chain, head, head nub and an optional jaw; returns the head joint."""
    d = _direction(spec.neck_deg, from_vertical=True)
    seg = 0.22 * h / max(spec.neck, 1)
    names = [f"Bip01_Neck{k or ''}" for k in range(spec.neck)]
    top = t.chain(chest, names, ([base] + [d * seg] * spec.neck)[: spec.neck], "neck")
    head = t.add("Bip01_Head", top, d * seg if spec.neck else base, "head")
    snout = 0.13 * h * (1.4 if spec.jaw else 1.0)
    t.add("Bip01_HeadNub", head, snout * np.array([0.0, 0.25, 1.0]))
    if spec.jaw:
        t.chain(
            head,
            ["BN_Jaw", "BN_JawNub"],
            [snout * np.array([0.0, -0.2, 0.25]), snout * np.array([0.0, -0.05, 0.8])],
            "jaw",
        )
    return head


def _tail(t: _Tree, parent: str, spec: CharacterSpec, h: float) -> str:
    d = _direction(spec.tail_deg) * np.array([1.0, 1.0, -1.0])
    seg = spec.tail_length * h / spec.tail
    names = [f"BN_Tail_{k:02d}" for k in range(1, spec.tail + 1)]
    return t.chain(parent, names, [d * seg] * spec.tail, "tail")


def _arms(t: _Tree, chest: str, spec: CharacterSpec, h: float) -> None:
    human = [
        (0.04, 0.02, 0.01),
        (0.14, 0, 0),
        (0.30, 0, 0),
        (0.27, 0, 0),
        (0.08, 0, 0),
        (0.07, 0, 0),
    ]
    small = [
        (0.07, -0.06, 0.03),
        (0.03, -0.03, 0.02),
        (0.02, -0.10, 0.08),
        (0, -0.05, 0.10),
        (0, -0.02, 0.05),
        (0, -0.01, 0.04),
    ]
    table = human if spec.arms == "human" else small
    for tag, s in _SIDES:
        names = [
            f"Bip01_{tag}_{n}"
            for n in ("Clavicle", "UpperArm", "Forearm", "Hand", "Finger0", "Finger0Nub")
        ]
        offs = [_mirror(v, s) * h for v in table]
        t.chain(chest, names, offs, side=s)
        t.roles["arm_upper"].append(names[1])
        t.roles["arm_lower"].append(names[2])


def _wings(t: _Tree, chest: str, spec: CharacterSpec, h: float) -> None:
    n = spec.wings
    fractions = np.linspace(1.2, 0.8, n - 1 if spec.wing_fingers else n)
    seg = spec.wing_span * h * fractions / fractions.sum()
    for tag, s in _SIDES:
        names = [f"BN_Wing_{tag}_{k:02d}" for k in range(1, n + 1)]
        offs = [_mirror((0.06 * h, 0.03 * h, 0.0), s)]
        offs += [_mirror((1.0, 0.0, -0.12), s) * seg[k] for k in range(n - 1)]
        tip = t.chain(chest, names, offs, f"wing_{tag}", s)
        if not spec.wing_fingers:
            t.add(f"{tip}Nub", tip, _mirror((1.0, 0.0, -0.15), s) * seg[-1], side=s)
        for f in range(1, spec.wing_fingers + 1):
            d = _mirror(_yaw_vec((1.0, 0.0, 0.0), -25.0 - 35.0 * f), s)
            finger = t.add(f"BN_WingFinger_{tag}_{f}", tip, d * 0.12 * h, "finger", s)
            t.add(f"{finger}Nub", finger, d * 0.45 * h * spec.wing_span, side=s)


def _toes(t: _Tree, foot: str, prefix: str, n: int, s: float, toe, nub) -> None:
    for k, spread in enumerate(np.linspace(-20.0, 20.0, n) if n > 1 else [0.0]):
        name = t.add(f"{prefix}Toe{k}", foot, _mirror(_yaw_vec(toe, spread), s), side=s)
        t.add(f"{name}Nub", name, _mirror(_yaw_vec(nub, spread), s), side=s)


def _leg(
    t: _Tree,
    parent: str,
    joints: list[tuple[str, tuple]],
    s: float,
    h: float,
    pole,
    pair: int,
    pre: int = 0,
) -> str:
    """A leg chain (left-side offsets in units of ``h``, mirrored for ``s`` < 0); the joints
    ``pre``, ``pre+1`` and ``pre+2`` are the IK thigh, shin and rigid foot. Returns the tip."""
    names = [n for n, _ in joints]
    tip = t.chain(parent, names, [_mirror(v, s) * h for _, v in joints], side=s)
    t.legs.append(
        {
            "side": s,
            "pair": pair,
            "upper": names[pre],
            "lower": names[pre + 1],
            "distal": names[pre + 2],
            "pole": _mirror(pole, s),
        }
    )
    return tip


# --- body plans ---------------------------------------------------------------------------------
_BIPED_LEGS = {
    "plantigrade": [
        ("Thigh", (0.10, -0.04, 0)),
        ("Calf", (0, -0.46, 0.01)),
        ("Foot", (0, -0.44, -0.01)),
    ],
    "digitigrade": [
        ("Thigh", (0.12, -0.02, 0)),
        ("Calf", (0, -0.36, 0.16)),
        ("HorseLink", (0, -0.40, -0.14)),
        ("Foot", (0, -0.22, 0.02)),
    ],
    "tiny": [("Thigh", (0.15, -0.05, 0)), ("Calf", (0, -0.45, 0.08)), ("Foot", (0, -0.5, -0.08))],
}
_BIPED_TOES = {
    "plantigrade": ((0, -0.06, 0.12), (0, 0, 0.07)),
    "digitigrade": ((0, 0, 0.12), (0, 0, 0.08)),
}
_HIND_LEGS = {
    "digitigrade": [
        ("Thigh", (0.12, -0.05, 0)),
        ("Calf", (0, -0.33, 0.12)),
        ("HorseLink", (0, -0.34, -0.14)),
        ("Foot", (0, -0.24, 0.01)),
    ],
    "ungulate": [
        ("Thigh", (0.13, -0.06, 0)),
        ("Calf", (0, -0.30, 0.14)),
        ("HorseLink", (0, -0.32, -0.16)),
        ("Hoof", (0, -0.28, 0.02)),
        ("HoofNub", (0, -0.04, 0.06)),
    ],
    "sprawled": [
        ("Thigh", (0.20, 0, -0.02)),
        ("Calf", (0.6, 0.15, 0)),
        ("Foot", (0.15, -1.0, 0.05)),
    ],
}
_FRONT_LEGS = {
    "digitigrade": [
        ("Clavicle", (0.10, -0.10, 0.05)),
        ("UpperArm", (0, -0.12, -0.04)),
        ("Forearm", (0, -0.30, -0.06)),
        ("Hand", (0, -0.36, 0.06)),
    ],
    "ungulate": [
        ("Clavicle", (0.10, -0.12, 0.05)),
        ("UpperArm", (0, -0.14, -0.05)),
        ("Forearm", (0, -0.30, -0.04)),
        ("Hand", (0, -0.30, 0.03)),
        ("FrontHoof", (0, -0.14, 0.03)),
        ("FrontHoofNub", (0, 0, 0.07)),
    ],
    "sprawled": [
        ("UpperArm", (0.2, 0, 0.02)),
        ("Forearm", (0.5, 0.15, 0)),
        ("Hand", (0.12, -1.0, -0.05)),
    ],
}
_QUAD_TOES = {
    "digitigrade": (((0, -0.04, 0.08), (0, 0, 0.05)), ((0, -0.12, 0.06), (0, 0, 0.05))),
    "sprawled": (((0.05, -0.15, 0.2), (0, 0, 0.15)), ((0.05, -0.15, 0.2), (0, 0, 0.15))),
}


def _start(spec: CharacterSpec, height: float) -> tuple[_Tree, str]:
    t = _Tree()
    if spec.redundant_root:
        t.add("Hips", None, (0.0, height, 0.0))
        return t, t.add(spec.root, "Hips", (0.0, 0.0, 0.0))
    return t, t.add(spec.root, None, (0.0, height, 0.0))


def _biped(spec: CharacterSpec) -> tuple[_Tree, tuple[str, str, str, str]]:
    h = spec.size
    t, pelvis = _start(spec, h)
    if spec.tail:
        _tail(t, pelvis, spec, h)
    torso = _direction(spec.torso_deg, from_vertical=True)
    chest = _spine(t, pelvis, spec, torso, 0.5 * h * spec.body_length)
    _neck_head(t, chest, spec, h, torso * 0.1 * h)
    if spec.arms != "none":
        _arms(t, chest, spec, h)
    if spec.wings:
        _wings(t, chest, spec, h)
    joints = _BIPED_LEGS[spec.feet]
    for tag, s in _SIDES:
        tip = _leg(t, pelvis, [(f"Bip01_{tag}_{n}", v) for n, v in joints], s, h, (0, 0, 1), 0)
        if spec.feet in _BIPED_TOES:
            toe, nub = (np.array(v) * h for v in _BIPED_TOES[spec.feet])
            _toes(t, tip, f"Bip01_{tag}_", spec.toes, s, toe, nub)
    shoulders = (
        ("Bip01_R_UpperArm", "Bip01_L_UpperArm")
        if spec.arms != "none"
        else (
            ("BN_Wing_R_01", "BN_Wing_L_01") if spec.wings else ("Bip01_R_Thigh", "Bip01_L_Thigh")
        )
    )
    return t, ("Bip01_R_Thigh", "Bip01_L_Thigh", *shoulders)


def _quadruped(spec: CharacterSpec) -> tuple[_Tree, tuple[str, str, str, str]]:
    h = spec.size
    t, pelvis = _start(spec, h)
    if spec.tail:
        _tail(t, pelvis, spec, h)
    chest = _spine(t, pelvis, spec, np.array([0.0, 0.0, 1.0]), h * spec.body_length)
    _neck_head(t, chest, spec, h, np.array([0.0, 0.05, 0.1]) * h)
    hind, front = _HIND_LEGS[spec.feet], _FRONT_LEGS[spec.feet]
    sprawled = spec.feet == "sprawled"
    for tag, s in _SIDES:
        pole = (0.6, 0.8, 0) if sprawled else (0, 0, 1)
        tip = _leg(t, pelvis, [(f"Bip01_{tag}_{n}", v) for n, v in hind], s, h, pole, 1)
        pre = 0 if sprawled else 1
        ftip = _leg(
            t,
            chest,
            [(f"Bip01_{tag}_{n}", v) for n, v in front],
            s,
            h,
            (0.6, 0.8, 0) if sprawled else (0, 0, -1),
            0,
            pre,
        )
        if spec.feet in _QUAD_TOES:
            (toe, nub), (ftoe, fnub) = (
                (np.array(a) * h, np.array(b) * h) for a, b in _QUAD_TOES[spec.feet]
            )
            _toes(t, tip, f"Bip01_{tag}_", spec.toes, s, toe, nub)
            _toes(t, ftip, f"Bip01_{tag}_Front", spec.toes, s, ftoe, fnub)
    return t, ("Bip01_R_Thigh", "Bip01_L_Thigh", "Bip01_R_UpperArm", "Bip01_L_UpperArm")


def _arthropod(spec: CharacterSpec) -> tuple[_Tree, tuple[str, str, str, str]]:
    h, b = spec.size, spec.size * spec.body_length
    t, root = _start(spec, h)
    head = t.add("Bip01_Head", root, (0.0, 0.1 * h, 0.35 * b), "head")
    t.add("Bip01_HeadNub", head, (0.0, 0.0, 0.15 * b))
    n = spec.legs // 2
    z = np.linspace(0.25 * b, -0.25 * b, n)
    splay = np.linspace(45.0, -45.0, n) if n > 1 else [0.0]
    reach = spec.reach * (1.0 + 0.2 * np.abs(np.linspace(-1.0, 1.0, n)))
    for tag, s in _SIDES:
        for i in range(n):
            d = _yaw_vec((1.0, 0.0, 0.0), -splay[i])
            p = f"Bip01_{tag}_Leg{i + 1}_"
            joints = [
                (f"{p}Thigh", (0.15 * b / h, 0.0, z[i] / h)),
                (f"{p}Calf", d * 0.8 * reach[i] + (0, 0.9, 0)),
                (f"{p}Foot", d * 0.7 * reach[i] + (0, -1.7, 0)),
            ]
            tarsus = [(f"{p}Toe", d * 0.2 + (0, -0.12, 0)), (f"{p}ToeNub", d * 0.2 + (0, -0.08, 0))]
            joints += tarsus if spec.toes > 1 else [(f"{p}FootNub", d * 0.35 + (0, -0.2, 0))]
            _leg(t, root, joints, s, h, d * 0.3 + (0, 1, 0), i)
        _arthropod_limbs(t, root, head, spec, tag, s, h, b)
    if spec.abdomen:
        names = [f"BN_Abdomen_{k:02d}" for k in range(1, spec.abdomen + 1)]
        offs = [(0.0, 0.05 * h, -0.3 * b)] + [(0.0, 0.0, -0.3 * b)] * (spec.abdomen - 1)
        tip = t.chain(root, names, offs, "abdomen")
        if spec.tail:
            _stinger(t, tip, spec, b)
        else:
            t.add(f"{tip}Nub", tip, (0.0, 0.0, -0.2 * b))
    front = (
        ("Bip01_R_UpperArm", "Bip01_L_UpperArm")
        if spec.arms == "claws"
        else ("Bip01_R_Leg1_Thigh", "Bip01_L_Leg1_Thigh")
    )
    return t, (f"Bip01_R_Leg{n}_Thigh", f"Bip01_L_Leg{n}_Thigh", *front)


def _arthropod_limbs(
    t: _Tree, root: str, head: str, spec: CharacterSpec, tag: str, s: float, h: float, b: float
) -> None:
    """Antennae, palps or claws of one side."""
    if spec.antennae:
        names = [f"BN_Antenna_{tag}_{k:02d}" for k in range(1, spec.antennae + 1)]
        seg = _mirror((0.25, 0.35, 1.0), s) * 0.5 * b / spec.antennae
        tip = t.chain(
            head,
            names,
            [_mirror((0.05 * b, 0.05 * b, 0.05 * b), s)] + [seg] * (spec.antennae - 1),
            "antenna",
            s,
        )
        t.add(f"{tip}Nub", tip, seg, side=s)
    if spec.arms == "palps":
        offs = [_mirror((0.1 * b, 0.0, 0.08 * b), s), _mirror((0.05 * b, -0.4 * h, 0.15 * b), s)]
        tip = t.chain(head, [f"BN_Palp_{tag}_01", f"BN_Palp_{tag}_02"], offs, "palp", s)
        t.add(f"{tip}Nub", tip, (0.0, -0.15 * h, 0.15 * b), side=s)
    if spec.arms == "claws":
        hand = t.chain(
            root,
            [f"Bip01_{tag}_{n}" for n in ("UpperArm", "Forearm", "Hand")],
            [
                _mirror(v, s)
                for v in (
                    (0.15 * b, 0.0, 0.3 * b),
                    (0.3 * b, 0.1 * h, 0.25 * b),
                    (0.1 * b, 0.0, 0.35 * b),
                )
            ],
            side=s,
        )
        t.roles["arm_upper"].append(f"Bip01_{tag}_UpperArm")
        t.roles["arm_lower"].append(f"Bip01_{tag}_Forearm")
        fixed = t.add(f"BN_Pincer_{tag}_01", hand, _mirror((0.02 * b, 0.0, 0.3 * b), s), side=s)
        t.add(f"{fixed}Nub", fixed, (0.0, 0.0, 0.15 * b), side=s)
        moving = t.add(
            f"BN_Pincer_{tag}_02", hand, _mirror((-0.06 * b, 0.0, 0.1 * b), s), "pincer", s
        )
        t.add(f"{moving}Nub", moving, (0.0, 0.0, 0.3 * b), side=s)


def _stinger(t: _Tree, parent: str, spec: CharacterSpec, b: float) -> None:
    seg = spec.tail_length * b / spec.tail
    names = [f"BN_Tail_{k:02d}" for k in range(1, spec.tail + 1)]
    elevations = np.linspace(20.0, 150.0, spec.tail)
    offs = [_direction(e) * np.array([1.0, 1.0, -1.0]) * seg for e in elevations]
    tip = t.chain(parent, names, offs, "tail")
    sting = t.add("BN_Stinger", tip, _direction(200.0) * np.array([1.0, 1.0, -1.0]) * seg * 0.6)
    t.add("BN_StingerNub", sting, (0.0, -0.5 * seg, 0.2 * seg))


def _snake(spec: CharacterSpec) -> tuple[_Tree, tuple[str, str, str, str]]:
    length = spec.size
    t, root = _start(spec, 0.012 * length)
    front = 0.33 * length / (spec.spine + 2)
    names = [f"Bip01_Spine{k or ''}" for k in range(spec.spine)] + ["Bip01_Neck", "Bip01_Head"]
    head = t.chain(root, names, [(0.0, 0.0, front)] * len(names), "body")
    for tag, s in _SIDES:
        t.add(f"BN_Jaw_{tag}", head, _mirror((0.01, -0.004, 0.012), s) * length, side=s)
    t.add("Bip01_HeadNub", head, (0.0, 0.0, 0.03 * length))
    back = 0.64 * length / (spec.tail + 1)
    tip = t.chain(
        root,
        [f"BN_Tail_{k:02d}" for k in range(1, spec.tail + 1)],
        [(0.0, 0.0, -back)] * spec.tail,
        "tail",
    )
    t.add("BN_TailNub", tip, (0.0, 0.0, -back))
    return t, ("BN_Jaw_R", "BN_Jaw_L", "BN_Jaw_R", "BN_Jaw_L")


_PLANS = {"biped": _biped, "quadruped": _quadruped, "arthropod": _arthropod, "snake": _snake}


def build_rig(spec: CharacterSpec) -> _Rig:
    """The skeleton of ``spec`` in depth-first joint order, with its roles and IK legs."""
    if spec.plan not in _PLANS:
        raise ValueError(f"unknown body plan {spec.plan!r} (choose {', '.join(_PLANS)})")
    tree, face = _PLANS[spec.plan](spec)
    return _finish(tree, spec, face)


def _finish(t: _Tree, spec: CharacterSpec, face: tuple[str, str, str, str]) -> _Rig:
    kids: dict[str | None, list[str]] = defaultdict(list)
    for name, parent in t.parent.items():
        kids[parent].append(name)
    order, stack = [], list(reversed(kids[None]))
    while stack:
        name = stack.pop()
        order.append(name)
        stack.extend(reversed(kids[name]))
    index = {n: i for i, n in enumerate(order)}
    parents = np.array([index[t.parent[n]] if t.parent[n] else -1 for n in order])
    offsets = np.stack([t.offset[n] for n in order])
    rest = offsets.copy()
    for j in range(1, len(order)):
        rest[j] += rest[parents[j]]
    joint = (*POSITION_CHANNELS, *JOINT_CHANNELS) if spec.position_channels else JOINT_CHANNELS
    channels = tuple(
        ROOT_CHANNELS if j == 0 else () if n.endswith("Nub") and not kids[n] else joint
        for j, n in enumerate(order)
    )
    legs = tuple(_make_leg(d, index, rest, order, kids) for d in t.legs)
    if legs:
        length = _stride_unit(legs, offsets, rest)
        feet_z = rest[[g.contact for g in legs], 2]
        span = float(np.ptp(feet_z)) + 2.0 * length
    else:
        length, span = 0.5 * spec.size, spec.size
    return _Rig(
        spec=spec,
        names=tuple(order),
        parents=parents,
        offsets=offsets,
        channels=channels,
        rest=rest,
        roles={k: tuple(index[n] for n in v) for k, v in t.roles.items()},
        side=np.array([t.side[n] for n in order]),
        legs=legs,
        face_joints=face,
        pelvis=index[spec.root],
        length=length,
        span=span,
    )


def _stride_unit(legs: tuple[Leg, ...], offsets: np.ndarray, rest: np.ndarray) -> float:
    """Mean IK leg length, capped where legs reach mostly sideways (arthropods): twice the
    smallest fore-aft sweep a foot has with the body lowered by at most 40 %."""
    sweeps, lengths = [], []
    for g in legs:
        full = np.linalg.norm(offsets[g.lower]) + np.linalg.norm(offsets[g.distal])
        dx, dy, dz = np.abs(rest[g.upper] - rest[g.distal])
        sweeps.append(np.sqrt(max((0.95 * full) ** 2 - dx**2 - (0.6 * dy) ** 2, 0.0)) - dz)
        lengths.append(full)
    return float(min(np.mean(lengths), 2.0 * max(min(sweeps), 0.0)))


def _make_leg(d: dict, index: dict[str, int], rest: np.ndarray, order: list[str], kids) -> Leg:
    below, stack = [], [d["distal"]]
    while stack:
        name = stack.pop()
        below.append(index[name])
        stack.extend(kids[name])
    contact = min(sorted(below), key=lambda j: rest[j, 1])
    pole = np.asarray(d["pole"], dtype=np.float64)
    return Leg(
        side=d["side"],
        pair=d["pair"],
        upper=index[d["upper"]],
        lower=index[d["lower"]],
        distal=index[d["distal"]],
        contact=contact,
        pole=pole / np.linalg.norm(pole),
    )
