"""BVH reading and writing.

The reader takes the file exactly as written (no fixes): every quirk of the Truebones Zoo and
other exporters that a valid file may have is accepted — CRLF, tabs, ``Frames:<TAB>N``,
``Frame Time: .0083``, 0–6 channels per joint in any order, per-joint Euler orders, position
channels on any joint, names with ``:``, several End Sites under one joint and End Sites listed
before sibling joints. End Sites with a non-zero offset become joints (named from a Truebones
``End Site #name: X`` comment, else ``<parent>_end``); zero-offset End Sites carry no
information and are dropped. Structural clean-ups (the redundant-root fix) live in
:mod:`nmb_lightning.motion.fixes`.

Anything malformed raises one :class:`BVHError` naming the file, the line and what was
expected; no partial ``Motion`` is ever returned.
"""

from __future__ import annotations

import os
import re
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..utils.fs import atomic_path
from .motion import POSITION_CHANNELS, ROTATION_CHANNELS, Motion, rotation_order
from .rotations import euler_to_matrix, matrix_to_euler

_CHANNEL_NAMES = {c.lower(): c for c in POSITION_CHANNELS + ROTATION_CHANNELS}
_END_NAME = re.compile(r"#\s*name\s*:\s*(.+?)\s*$", re.IGNORECASE)
_ZERO_OFFSET = 1e-12


class BVHError(ValueError):
    """A BVH file that cannot be read; the message names the file, the line and the problem."""

    def __init__(self, source: str | os.PathLike | None, message: str, line: int | None = None):
        self.source = str(source) if source is not None else "<bvh>"
        self.line = line
        self.reason = message
        where = f"{self.source}:{line}" if line is not None else self.source
        super().__init__(f"{where}: {message}")


@dataclass
class _Node:
    name: str | None
    parent: int
    line: int
    is_end_site: bool = False
    offset: tuple[float, float, float] | None = None
    channels: tuple[str, ...] | None = None
    index: int = -1  # joint index once accepted
    opened: bool = False
    children_lines: list[int] = field(default_factory=list)


# --------------------------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------------------------
def load_bvh(path: str | os.PathLike) -> Motion:
    """Read a BVH file as written. Raises :class:`BVHError` on any problem."""
    p = Path(path)
    if p.is_dir():
        raise BVHError(p, "is a directory, not a BVH file")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise BVHError(p, f"cannot be read ({exc.strerror or exc})") from None
    return parse_bvh(raw, source=str(p))


def parse_bvh(data: bytes | str, source: str = "<bvh>") -> Motion:
    """Parse BVH text (or its bytes). Raises :class:`BVHError` on any problem."""
    text = _decode(data, source)
    lines = text.splitlines()
    nodes, motion_line = _parse_hierarchy(lines, source)
    names, parents, offsets, channels = _joints_from_nodes(nodes, source)
    n_frames, frame_time, values = _parse_motion(lines, motion_line, channels, names, source)
    rotations, translations = _channels_to_transforms(values, channels, offsets)
    return Motion(names, parents, offsets, channels, rotations, translations, frame_time, source)


def _decode(data: bytes | str, source: str) -> str:
    if isinstance(data, str):
        return data
    if not data.strip():
        raise BVHError(source, "file is empty")
    if b"\x00" in data:
        raise BVHError(source, "contains NUL bytes: binary data, not a BVH text file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise BVHError(
            source, f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})", line
        ) from None


def _parse_hierarchy(lines: list[str], source: str) -> tuple[list[_Node], int]:
    """Walk the HIERARCHY block; returns the nodes in file order and the MOTION line index."""
    i = 0
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i == len(lines):
        raise BVHError(source, "file is empty")
    if lines[i].strip().upper() != "HIERARCHY":
        raise BVHError(
            source, f"expected 'HIERARCHY' as the first line, found {_show(lines[i])}", i + 1
        )
    nodes: list[_Node] = []
    stack: list[int] = []  # indices into nodes of open blocks
    pending: int | None = None  # node waiting for its '{'
    root_closed = False
    for k in range(i + 1, len(lines)):
        lineno = k + 1
        s = lines[k].strip()
        if not s:
            continue
        head = s.split(None, 1)[0]
        kw = head.upper()
        if kw == "MOTION":
            if pending is not None or stack:
                open_name = nodes[(stack or [pending])[-1]].name or "End Site"
                raise BVHError(
                    source,
                    f"truncated hierarchy: block of {open_name!r} is not closed before MOTION",
                    lineno,
                )
            if not nodes:
                raise BVHError(source, "hierarchy has no ROOT", lineno)
            return nodes, k
        # braces, possibly several on one line ("}}") or trailing a header ("JOINT a {")
        if set(s) <= set("{} \t"):
            for ch in s:
                if ch == "{":
                    if pending is None:
                        raise BVHError(
                            source, "unexpected '{' (no ROOT, JOINT or End Site before it)", lineno
                        )
                    nodes[pending].opened = True
                    stack.append(pending)
                    pending = None
                elif ch == "}":
                    if pending is not None:
                        raise BVHError(source, "expected '{' before '}'", lineno)
                    if not stack:
                        raise BVHError(source, "unbalanced '}' (no block is open)", lineno)
                    node = nodes[stack.pop()]
                    if node.offset is None:
                        raise BVHError(source, f"{_label(node)} has no OFFSET", lineno)
                    if not stack:
                        root_closed = True
            continue
        if pending is not None:
            raise BVHError(
                source, f"expected '{{' after {_label(nodes[pending])}, found {_show(s)}", lineno
            )
        trailing_brace = s.endswith("{")
        body = s[:-1].rstrip() if trailing_brace else s
        if kw in ("ROOT", "JOINT"):
            name = body[len(head) :].strip()
            if not name:
                raise BVHError(source, f"{kw} without a name", lineno)
            if kw == "ROOT":
                if root_closed or stack or nodes:
                    raise BVHError(
                        source,
                        "several ROOT joints: only one skeleton per file is supported",
                        lineno,
                    )
                parent = -1
            else:
                if not stack:
                    raise BVHError(source, f"JOINT {name!r} outside the ROOT block", lineno)
                if nodes[stack[-1]].is_end_site:
                    raise BVHError(source, f"JOINT {name!r} inside an End Site block", lineno)
                parent = stack[-1]
            nodes.append(_Node(name=name, parent=parent, line=lineno))
            pending = len(nodes) - 1
        elif kw == "END":
            if body.lower().split()[:2] != ["end", "site"]:
                raise BVHError(source, f"expected 'End Site', found {_show(s)}", lineno)
            if not stack:
                raise BVHError(source, "End Site outside the ROOT block", lineno)
            if nodes[stack[-1]].is_end_site:
                raise BVHError(source, "End Site inside an End Site block", lineno)
            m = _END_NAME.search(body)
            nodes.append(
                _Node(
                    name=m.group(1) if m else None, parent=stack[-1], line=lineno, is_end_site=True
                )
            )
            pending = len(nodes) - 1
        elif kw == "OFFSET":
            node = _current(nodes, stack, "OFFSET", source, lineno)
            if node.offset is not None:
                raise BVHError(source, f"second OFFSET for {_label(node)}", lineno)
            vals = body.split()[1:]
            if len(vals) != 3:
                raise BVHError(source, f"OFFSET needs 3 numbers, found {len(vals)}", lineno)
            node.offset = tuple(_number(v, source, lineno) for v in vals)  # type: ignore[assignment]
        elif kw == "CHANNELS":
            node = _current(nodes, stack, "CHANNELS", source, lineno)
            if node.is_end_site:
                raise BVHError(source, "CHANNELS inside an End Site block", lineno)
            if node.channels is not None:
                raise BVHError(source, f"second CHANNELS line for {_label(node)}", lineno)
            toks = body.split()[1:]
            if not toks or not toks[0].isdigit():
                raise BVHError(source, "CHANNELS needs a count, then the channel names", lineno)
            count = int(toks[0])
            names = toks[1:]
            if count != len(names):
                raise BVHError(
                    source, f"CHANNELS declares {count} channels but names {len(names)}", lineno
                )
            chans = []
            for c in names:
                canon = _CHANNEL_NAMES.get(c.lower())
                if canon is None:
                    raise BVHError(
                        source,
                        f"unknown channel name {c!r} (expected X/Y/Z position or rotation)",
                        lineno,
                    )
                if canon in chans:
                    raise BVHError(source, f"channel {canon} listed twice", lineno)
                chans.append(canon)
            node.channels = tuple(chans)
        else:
            raise BVHError(
                source,
                f"unexpected {_show(s)} in HIERARCHY (expected JOINT, "
                "End Site, OFFSET, CHANNELS, '{' or '}')",
                lineno,
            )
        if trailing_brace:
            nodes[pending].opened = True  # type: ignore[index]
            stack.append(pending)  # type: ignore[arg-type]
            pending = None
    if pending is not None or stack:
        raise BVHError(
            source, "truncated hierarchy: the file ends inside a joint block", len(lines)
        )
    raise BVHError(source, "no MOTION section (the file ends after the hierarchy)", len(lines))


def _current(nodes: list[_Node], stack: list[int], what: str, source: str, lineno: int) -> _Node:
    if not stack:
        raise BVHError(source, f"{what} outside any joint block", lineno)
    return nodes[stack[-1]]


def _label(node: _Node) -> str:
    return (
        f"End Site under line {node.line}"
        if node.is_end_site and not node.name
        else (f"joint {node.name!r}")
    )


def _show(s: str, width: int = 40) -> str:
    s = s.strip()
    return repr(s if len(s) <= width else s[:width] + "…")


def _number(tok: str, source: str, lineno: int) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise BVHError(source, f"bad number {tok!r}", lineno) from None
    if not np.isfinite(v):
        raise BVHError(source, f"non-finite number {tok!r}", lineno)
    return v


def _joints_from_nodes(nodes: list[_Node], source: str):
    """Turn parsed nodes into joint arrays: drop zero End Sites, name the others."""
    names: list[str] = []
    parents: list[int] = []
    offsets: list[tuple[float, float, float]] = []
    channels: list[tuple[str, ...]] = []
    seen: dict[str, int] = {}
    for node in nodes:
        assert node.offset is not None  # checked when the block closed
        if node.is_end_site:
            if max(abs(v) for v in node.offset) <= _ZERO_OFFSET:
                continue
            parent_name = nodes[node.parent].name
            base = node.name or f"{parent_name}_end"
            name, k = base, 2
            while name in seen:  # generated names must not collide with real joints
                if node.name:
                    raise BVHError(
                        source,
                        f"duplicate joint name {name!r} (End Site comment; "
                        f"first defined on line {seen[name]})",
                        node.line,
                    )
                name, k = f"{base}{k}", k + 1
        else:
            name = node.name  # type: ignore[assignment]
            if name in seen:
                raise BVHError(
                    source,
                    f"duplicate joint name {name!r} (first defined on line {seen[name]})",
                    node.line,
                )
        seen[name] = node.line
        node.index = len(names)
        names.append(name)
        parents.append(-1 if node.parent < 0 else nodes[node.parent].index)
        offsets.append(node.offset)
        channels.append(node.channels or ())
    return names, np.array(parents, dtype=np.int64), np.array(offsets, dtype=np.float64), channels


def _parse_motion(lines, motion_line, channels, names, source):
    n_chan = sum(len(c) for c in channels)
    i = motion_line + 1

    def next_line(what: str) -> tuple[int, str]:
        nonlocal i
        while i < len(lines) and not lines[i].strip():
            i += 1
        if i == len(lines):
            raise BVHError(source, f"truncated MOTION section: expected {what}", len(lines))
        i += 1
        return i, lines[i - 1].strip()

    lineno, s = next_line("'Frames: N'")
    m = re.fullmatch(r"frames\s*:\s*(\S+)", s, re.IGNORECASE)
    if not m:
        raise BVHError(source, f"expected 'Frames: N', found {_show(s)}", lineno)
    try:
        n_frames = int(m.group(1))
    except ValueError:
        raise BVHError(source, f"bad frame count {m.group(1)!r}", lineno) from None
    if n_frames <= 0:
        raise BVHError(source, f"clip has {n_frames} frames (needs at least 1)", lineno)
    lineno, s = next_line("'Frame Time: t'")
    m = re.fullmatch(r"frame\s*time\s*:\s*(\S+)", s, re.IGNORECASE)
    if not m:
        raise BVHError(source, f"expected 'Frame Time: t', found {_show(s)}", lineno)
    frame_time = _number(m.group(1), source, lineno)
    if frame_time <= 0:
        raise BVHError(source, f"frame time must be positive, found {m.group(1)}", lineno)
    if n_chan == 0:
        raise BVHError(source, "no joint declares CHANNELS, so there is no motion to read")

    data_lines = [(k + 1, ln) for k, ln in enumerate(lines[i:], start=i) if ln.strip()]
    if len(data_lines) != n_frames:
        where = data_lines[-1][0] if data_lines else lineno
        raise BVHError(
            source, f"'Frames: {n_frames}' but {len(data_lines)} motion lines follow", where
        )
    try:
        # numpy's C reader; it also rejects rows whose column count differs from the first
        values = np.loadtxt([ln for _, ln in data_lines], dtype=np.float64, comments=None, ndmin=2)
    except ValueError:
        values = None
    if values is None or values.shape != (n_frames, n_chan):
        _diagnose_motion_lines(data_lines, n_chan, source)
    bad = ~np.isfinite(values)
    if bad.any():
        f, c = np.argwhere(bad)[0]
        joint, chan = _channel_at(channels, names, int(c))
        raise BVHError(
            source, f"non-finite value {values[f, c]} for {joint} {chan}", data_lines[f][0]
        )
    return n_frames, frame_time, values


def _diagnose_motion_lines(data_lines, n_chan: int, source: str) -> None:
    """Slow path, only for broken files: find the first bad line and say what is wrong."""
    for ln_no, ln in data_lines:
        toks = ln.split()
        if len(toks) != n_chan:
            raise BVHError(
                source, f"expected {n_chan} values on a motion line, found {len(toks)}", ln_no
            )
        for tok in toks:
            try:
                float(tok)
            except ValueError:
                raise BVHError(source, f"bad number {tok!r} on a motion line", ln_no) from None
    raise BVHError(source, "motion values could not be parsed")


def _channel_at(channels, names, col: int) -> tuple[str, str]:
    for name, chans in zip(names, channels, strict=True):
        if col < len(chans):
            return name, chans[col]
        col -= len(chans)
    raise IndexError(col)


def _channels_to_transforms(values: np.ndarray, channels, offsets: np.ndarray):
    """Per-frame local rotations (F, J, 3, 3) and translations (F, J, 3) from channel columns."""
    n_frames, n_joints = values.shape[0], len(channels)
    translations = np.repeat(offsets[None], n_frames, axis=0)
    rotations = np.empty((n_frames, n_joints, 3, 3))
    rotations[:] = np.eye(3)
    by_order: dict[str, tuple[list[int], list[list[int]]]] = defaultdict(lambda: ([], []))
    col = 0
    for j, chans in enumerate(channels):
        rot_cols = []
        for c in chans:
            if c in POSITION_CHANNELS:
                translations[:, j, POSITION_CHANNELS.index(c)] = values[:, col]
            else:
                rot_cols.append(col)
            col += 1
        if rot_cols:
            joints, cols = by_order[rotation_order(chans)]
            joints.append(j)
            cols.append(rot_cols)
    for order, (joints, cols) in by_order.items():
        angles = values[:, np.array(cols)]  # (F, g, k)
        rotations[:, joints] = euler_to_matrix(angles, order)
    return rotations, translations


# --------------------------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------------------------
def save_bvh(
    motion: Motion,
    path: str | os.PathLike,
    *,
    euler_order: str | dict[str, str] | None = None,
    frame_time: float | None = None,
    precision: int = 9,
) -> None:
    """Write ``motion`` as a standard BVH (atomically).

    Joints keep their channel layout; ``euler_order`` (``"ZXY"``, or a per-joint-name dict)
    replaces the rotation order of every joint that has rotation channels. Leaves without
    channels are written as ``End Site #name: <name>`` so the names survive a round trip;
    leaves with channels are written as joints closed by a zero End Site. Euler angles are
    unwrapped over time so curves stay continuous in Blender.
    """
    with atomic_path(path) as tmp:
        tmp.write_text(
            format_bvh(motion, euler_order=euler_order, frame_time=frame_time, precision=precision),
            encoding="utf-8",
        )


def format_bvh(
    motion: Motion,
    *,
    euler_order: str | dict[str, str] | None = None,
    frame_time: float | None = None,
    precision: int = 9,
) -> str:
    """The text of :func:`save_bvh`."""
    num = f"%.{precision}g"
    channels = [
        _reorder(name, ch, euler_order)
        for name, ch in zip(motion.names, motion.channels, strict=True)
    ]
    children = motion.skeleton.children
    _check_depth_first(children)
    out: list[str] = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        ind = "\t" * depth
        off = " ".join(num % v for v in motion.offsets[j])
        if not channels[j] and not children[j] and j != 0:
            out.extend(
                [
                    f"{ind}End Site #name: {motion.names[j]}",
                    f"{ind}{{",
                    f"{ind}\tOFFSET {off}",
                    f"{ind}}}",
                ]
            )
            return
        out.append(f"{ind}{'ROOT' if j == 0 else 'JOINT'} {motion.names[j]}")
        out.append(f"{ind}{{")
        out.append(f"{ind}\tOFFSET {off}")
        if channels[j] or j == 0:
            out.append(f"{ind}\tCHANNELS {len(channels[j])} {' '.join(channels[j])}".rstrip())
        for k in children[j]:
            emit(k, depth + 1)
        if not children[j]:
            out.extend([f"{ind}\tEnd Site", f"{ind}\t{{", f"{ind}\t\tOFFSET 0 0 0", f"{ind}\t}}"])
        out.append(f"{ind}}}")

    emit(0, 0)
    ft = motion.frame_time if frame_time is None else frame_time
    out += ["MOTION", f"Frames: {motion.n_frames}", f"Frame Time: {ft:.9g}"]
    values = _transforms_to_channels(motion, channels)
    fmt = " ".join([num] * values.shape[1])
    out.extend(fmt % tuple(row) for row in values)
    return "\n".join(out) + "\n"


def _check_depth_first(children) -> None:
    order, stack = [], [0]
    while stack:
        j = stack.pop()
        order.append(j)
        stack.extend(reversed(children[j]))
    if order != list(range(len(children))):
        raise ValueError(
            "joints must be in depth-first order to be written as BVH (the order load_bvh produces)"
        )


def _reorder(name: str, chans: tuple[str, ...], euler_order) -> tuple[str, ...]:
    """The channel layout to write: the joint's own, or its rotations in ``euler_order``.

    A joint with only one or two rotation channels gets the missing axes appended, since a
    general rotation needs all three.
    """
    order = euler_order.get(name) if isinstance(euler_order, dict) else euler_order
    current = rotation_order(chans)
    if not current:
        return chans
    if not order:
        if len(current) == 3:
            return chans
        order = current + "".join(a for a in "XYZ" if a not in current)
    order = order.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"Euler order must be a permutation of XYZ, got {order!r}")
    pos = tuple(c for c in chans if c in POSITION_CHANNELS)
    return pos + tuple(f"{a}rotation" for a in order)


def _transforms_to_channels(motion: Motion, channels) -> np.ndarray:
    cols: list[np.ndarray] = []
    for j, chans in enumerate(channels):
        order = rotation_order(chans)
        angles = None
        if order:
            angles = np.unwrap(matrix_to_euler(motion.rotations[:, j], order), period=360.0, axis=0)
        k = 0
        for c in chans:
            if c in POSITION_CHANNELS:
                cols.append(motion.translations[:, j, POSITION_CHANNELS.index(c)])
            else:
                cols.append(angles[:, k])  # type: ignore[index]
                k += 1
    return np.stack(cols, axis=1) if cols else np.zeros((motion.n_frames, 0))
