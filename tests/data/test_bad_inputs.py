"""The bad-input corpus (tests/data/bad, made by make_corpus.py) against every entry point:
the Python API, preprocess, blend, evaluate. One line naming the input, exit 2, no traceback."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from nmb_lightning.motion import BVHError, bvh_to_features, load_bvh

from .. import cli
from ..conftest import REPO

BAD = Path(__file__).resolve().parent / "bad"
_spec = importlib.util.spec_from_file_location("make_corpus", BAD / "make_corpus.py")
corpus = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(corpus)
CASES = corpus.cases()
MALFORMED = [(n, d) for n, d, e in CASES if e == "bvh"]
LATER = [n for n, _, e in CASES if e == "later"]


def test_the_committed_corpus_is_the_scripts_output():
    for name, data, _ in CASES:
        assert (BAD / name).read_bytes() == data, f"{name} differs: re-run make_corpus.py"
    assert (BAD / "directory.bvh").is_dir()
    assert len(CASES) >= 25


@pytest.mark.parametrize("name", [n for n, _ in MALFORMED] + ["directory.bvh"])
def test_reader_refuses_with_one_line_naming_the_file(name):
    with pytest.raises(BVHError) as info:
        load_bvh(BAD / name)
    msg = str(info.value)
    assert "\n" not in msg and name in msg


# what each valid-but-unusable file gives once its face joints are named (without them none
# of these skeletons says which joints are its hips and shoulders)
LATER_OUTCOME = {
    "one_frame.bvh": "features need at least 2 frames, got 1",
    "absurd_offsets.bvh": (40, 5),
    "one_joint.bvh": (40, 2),
    "joints_200.bvh": (40, 201),
    "shorter_than_overlap.bvh": (8, 5),
}


@pytest.mark.parametrize("name", LATER)
def test_api_answers_valid_but_unusable_files_clearly(name, tmp_path):
    """Without face joints: the one-line FaceJointsError naming the character. With them
    named: finite features of the clip's shape (one row fewer than its frames: velocities
    need the next frame), or a one-line ValueError naming the file."""
    import numpy as np

    from nmb_lightning.motion import FaceJointsError

    folder = tmp_path / "Thing"
    folder.mkdir()
    shutil.copy(BAD / name, folder / name)
    with pytest.raises(FaceJointsError, match="face joints of character 'Thing'") as info:
        bvh_to_features(folder / name, face_joints=None)
    assert "\n" not in str(info.value).strip()
    joints = load_bvh(folder / name).names
    face = [joints[min(i, len(joints) - 1)] for i in (1, 2, 3, 4)]
    want = LATER_OUTCOME[name]
    if isinstance(want, str):
        with pytest.raises(ValueError) as info:
            bvh_to_features(folder / name, face_joints=face)
        assert str(info.value) == f"{folder / name}: {want}"
    else:
        x = bvh_to_features(folder / name, face_joints=face)
        frames, n_joints = want
        assert x.shape == (frames - 1, n_joints, 13) and np.isfinite(x).all()


def _run(module: str, *args: str) -> subprocess.CompletedProcess:
    return cli.run(
        [sys.executable, "-m", module, *args], cwd=REPO, capture_output=True, text=True, timeout=600
    )


def _one_line_error(res: subprocess.CompletedProcess, needle: str) -> None:
    assert res.returncode == 2, res.stdout[-800:] + res.stderr[-1500:]
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0], res.stderr[-1500:]
    assert "Traceback" not in res.stderr


def test_preprocess_cli_on_folders_of_bad_files(tmp_path):
    raw = tmp_path / "raw"
    for name, _ in MALFORMED[:8]:
        d = raw / Path(name).stem
        d.mkdir(parents=True)
        shutil.copy(BAD / name, d / name)
    # every character has only a broken file: nothing to build, said in one line
    res = _run(
        "nmb_lightning.preprocess", f"raw_dir={raw}", f"out_dir={tmp_path / 'c'}", "embedder=zeros"
    )
    _one_line_error(res, "no usable")
    strict = _run(
        "nmb_lightning.preprocess",
        f"raw_dir={raw}",
        f"out_dir={tmp_path / 'c2'}",
        "embedder=zeros",
        "strict=true",
    )
    _one_line_error(strict, ".bvh")
    assert not (tmp_path / "c2" / "manifest.json").exists()  # nothing half-written


@pytest.mark.parametrize(
    "name",
    [
        "garbage.bvh",
        "truncated_in_root.bvh",
        "nan_values.bvh",
        "directory.bvh",
        "one_frame.bvh",
        "joints_200.bvh",
        "shorter_than_overlap.bvh",
        "one_joint.bvh",
    ],
)
def test_blend_cli_refuses_bad_inputs(tiny_run, tmp_path, name):
    src = BAD / name
    target = tmp_path / "in" / name
    target.parent.mkdir()
    if src.is_dir():
        shutil.copytree(src, target)
    else:
        shutil.copy(src, target)
    res = _run(
        "nmb_lightning.blend",
        f"ckpt_path={tiny_run['ckpt']}",
        f"ref={target}",
        "tgt=Wolf/Wolf___Run_0",
        "steps=2",
        "gif=false",
        f"hydra.run.dir={tmp_path / 'o'}",
    )
    _one_line_error(res, name)


def test_evaluate_cli_bad_configs(tiny_run, tmp_path):
    _one_line_error(
        _run(
            "nmb_lightning.evaluate",
            f"ckpt_path={tmp_path / 'none.ckpt'}",
            f"hydra.run.dir={tmp_path / 'a'}",
        ),
        "no such checkpoint",
    )
    _one_line_error(
        _run(
            "nmb_lightning.evaluate",
            f"ckpt_path={tiny_run['ckpt']}",
            "overlap=500",
            "settings=[in_skel]",
            "pairs.limit=1",
            "probes=false",
            "groundtruth=false",
            f"hydra.run.dir={tmp_path / 'b'}",
        ),
        "shorter than the overlap (500)",  # the clip named, from the blend's own checks
    )
    _one_line_error(
        _run(
            "nmb_lightning.evaluate",
            f"ckpt_path={tiny_run['ckpt']}",
            "pairs.category=swim_all",
            f"hydra.run.dir={tmp_path / 'c'}",
        ),
        "unknown category 'swim'",
    )
