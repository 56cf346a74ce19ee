"""Property: random mutations of real BVH text never raise anything but BVHError."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nmb_lightning.motion import BVHError, Motion, parse_bvh

from ..conftest import SMALL_BVH, shared_bvh_files


def _sources() -> list[str]:
    files = [f for f in shared_bvh_files() if f.stat().st_size < 200_000][:3]
    return [SMALL_BVH] + [f.read_text(errors="surrogateescape") for f in files]


SOURCES = _sources()


@st.composite
def mutated(draw) -> bytes:
    text = draw(st.sampled_from(SOURCES))
    lines = text.splitlines(keepends=True)
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            break
        kind = draw(st.sampled_from(["drop", "dup", "swap", "truncate", "token", "bytes"]))
        i = draw(st.integers(0, len(lines) - 1))
        if kind == "drop":
            del lines[i]
        elif kind == "dup":
            lines.insert(i, lines[i])
        elif kind == "swap" and len(lines) > 1:
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif kind == "truncate":
            lines = lines[:i] + [lines[i][: draw(st.integers(0, len(lines[i])))]]
        elif kind == "token":
            toks = lines[i].split()
            if toks:
                k = draw(st.integers(0, len(toks) - 1))
                toks[k] = draw(
                    st.sampled_from(
                        [
                            "nan",
                            "inf",
                            "-1e309",
                            "{",
                            "}",
                            "JOINT",
                            "CHANNELS",
                            "End",
                            "x",
                            "",
                            "3.3.3",
                            "1e30",
                        ]
                    )
                )
                lines[i] = " ".join(toks) + "\n"
        elif kind == "bytes":
            raw = lines[i].encode("utf-8", "surrogateescape")
            pos = draw(st.integers(0, max(len(raw) - 1, 0)))
            lines[i] = (raw[:pos] + bytes([draw(st.integers(0, 255))]) + raw[pos + 1 :]).decode(
                "utf-8", "surrogateescape"
            )
    return "".join(lines).encode("utf-8", "surrogateescape")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutations_raise_only_bvh_errors(data):
    try:
        m = parse_bvh(data, source="mutant.bvh")
    except BVHError as exc:
        assert "mutant.bvh" in str(exc) and "\n" not in str(exc)
    else:
        assert isinstance(m, Motion) and m.n_frames >= 1
