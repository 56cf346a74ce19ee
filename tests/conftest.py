"""Shared fixtures: where the real data lives and small generated BVH texts."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest

from . import cli

# --- two test processes (pytest-xdist: ``-n 2`` in pyproject's addopts) ----------------------
# Each xdist worker runs its own tests and the command lines they start. At torch's default of
# one thread per core, the two workers' jobs would run four busy OpenMP threads on the 2-core
# CI machine, and spinning threads preempted by the other process cost far more than a second
# thread gains (measured 2026-12-25: two 60-step tiny trainings at once took 100 s with 2
# threads each, 38 s with 1; one alone, 26-30 s with 2 and 37-44 s with 1). So a worker and
# everything it starts use one thread (a command given OMP_NUM_THREADS of its own keeps it),
# set before torch is imported: the forkserver of tests/cli.py and real subprocesses inherit
# it. (A serial run's in-process tests after tests/model/ run on one thread too: the reference
# conformance test sets it.)
if os.environ.get("PYTEST_XDIST_WORKER"):
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if "torch" in sys.modules:  # imported already (by a plugin): it read the default
        sys.modules["torch"].set_num_threads(int(os.environ["OMP_NUM_THREADS"]))

# The longest tests (by function name) with the seconds each took on a worker of a two-worker
# run on the 2-core VM (reports/suite/2026-12-25-85d4d4b.txt), used only to order them: with
# ``--maxschedchunk=1`` the two workers take tests one at a time from one queue, in order, and
# starting with the longest (longest-processing-time first) keeps a long test from starting
# last on one worker while the other has nothing left to run. Workers only: a serial run keeps
# the file order. A test renamed or missing here only loses its place.
LONGEST = {
    "test_ablation_multirun_and_report": 57,
    "test_wheel_installs_trains_and_blends_from_an_empty_folder": 48,
    "test_overfits_one_clip": 48,
    "test_sigkilled_joblib_sweep_resumes_and_finishes_each_job_once": 40,
    "test_optuna_study_prunes_resumes_and_reports": 40,
    "test_ddp_inside_multirun_jobs": 29,
    "test_blend_operator_in_headless_blender": 27,
    "test_paper_experiment_on_truebones": 25,
    "test_the_study_scores_real_frames_beside_the_methods": 22,
    "test_blends_from_the_checkpoint_alone": 17,
    "test_training_on_a_full_disk_keeps_its_last_checkpoint_and_resumes": 13,
    "test_evaluate_cli_writes_the_tables": 13,
    "test_sigkilled_multirun_driver_resumes_its_job_and_finishes_each_once": 12,
    "test_two_first_blends_on_a_fresh_data_folder_share_one_zoo_cache": 12,
    "test_a_training_run_prints_no_library_tips_or_deprecation_notes": 12,
    "test_ddp_two_processes_match_one": 11,
    "test_ddp_on_two_cpu_processes": 11,
}


def pytest_collection_modifyitems(config, items):
    if os.environ.get("PYTEST_XDIST_WORKER"):  # a stable sort: the same order in every worker
        items.sort(key=lambda item: -LONGEST.get(getattr(item, "originalname", item.name), 0))


REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("NMB_SHARED_DATA", REPO.parent / "shared" / "data"))


def shared_bvh_files() -> list[Path]:
    return sorted(SHARED_DATA.glob("**/*.bvh")) if SHARED_DATA.is_dir() else []


requires_shared = pytest.mark.skipif(
    not SHARED_DATA.is_dir(),
    reason=f"real data folder {SHARED_DATA} is absent (set NMB_SHARED_DATA to its path)",
)


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.skip(f"real data folder {SHARED_DATA} is absent (set NMB_SHARED_DATA)")
    return SHARED_DATA


SMALL_BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0 1 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site #name: Head
    {
      OFFSET 0 0.5 0
    }
  }
  JOINT Leg
  {
    OFFSET 0.2 -1 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 -1 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 1 0 0 0 0 10 20 30 5 5 5
0 1.1 0 5 0 0 10 20 30 5 5 5
"""


@pytest.fixture
def small_bvh() -> str:
    return SMALL_BVH


# --- the generated zoo: data every checkout has ---------------------------------------------
def built_once(tmp_path_factory, name: str, build) -> Path:
    """``build(folder)`` run once per test run, not once per xdist worker: the workers share
    one folder beside their own temporary folders; the first to need it builds it under a file
    lock while the other waits, and a ``<name>.built`` marker beside it says it is complete (a
    build that failed is tried afresh). What is built here the tests only read, or write
    through the package's own inter-process locks (a data folder's ``.prepare.lock``), as
    parallel sweep jobs do."""
    from nmb_lightning.utils.fs import file_lock

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # the run's folder, above every worker's own
    folder, done = base / f"shared_{name}", base / f"shared_{name}.built"
    with file_lock(base / f"shared_{name}.lock"):
        if not done.exists():
            if folder.exists():
                shutil.rmtree(folder)
            folder.mkdir()
            build(folder)
            done.touch()
    return folder


@pytest.fixture(scope="session")
def zoo_cache(tmp_path_factory) -> Path:
    """The procedural zoo, preprocessed with zero name embeddings (mixed topologies, 14
    characters): what training and data tests run on where ../shared/data is absent too."""
    from nmb_lightning.data.preprocess import preprocess
    from nmb_lightning.zoo.folder import ensure_zoo

    def build(root: Path) -> None:
        preprocess(ensure_zoo(root), root / "cache", embedder="zeros", progress=False)

    return built_once(tmp_path_factory, "zoo", build) / "cache"


# --- a tiny trained checkpoint, shared by blending and evaluation tests -------------------
def _train_tiny(root: Path, run: Path, *extra: str) -> Path:
    env = {**os.environ, "WANDB_MODE": "offline", "WANDB_SILENT": "true"}
    cmd = [
        sys.executable,
        "-m",
        "nmb_lightning.train",
        f"hydra.run.dir={run}",
        f"data.data_dir={root / 'data'}",
        "data.embedder=zeros",
        "data.batch_size=4",
        "model.net.d=32",
        "model.net.layers=1",
        "model.net.ffn=64",
        "callbacks.blend_preview.steps=2",  # the preview's 10 steps are a third of a tiny run
        "trainer.max_steps=20",
        "trainer.val_check_interval=20",
        "trainer.limit_val_batches=1",
        "callbacks.model_checkpoint.every_n_train_steps=20",
        "validate_first=false",
        "logger=none",
        *extra,
    ]
    res = cli.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    ckpt = run / "checkpoints" / "last.ckpt"
    assert ckpt.exists()
    return ckpt


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory) -> dict:
    """Train d=32, 1 layer, 20 steps on the zoo (zero name embeddings): about 30 s."""
    root = built_once(tmp_path_factory, "blend_run", lambda r: _train_tiny(r, r / "run"))
    return {
        "ckpt": root / "run" / "checkpoints" / "last.ckpt",
        "data_dir": root / "data",
        "zoo": root / "data" / "zoo" / "seed_0",
        "root": root,
    }


@pytest.fixture(scope="session")
def tiny_anytop(tmp_path_factory, tiny_run) -> Path:
    """The AnyTop baseline, as tiny, on the same data."""
    run = built_once(
        tmp_path_factory, "anytop", lambda r: _train_tiny(tiny_run["root"], r, "model=anytop")
    )
    return run / "checkpoints" / "last.ckpt"


@pytest.fixture(scope="session")
def tiny_model(tiny_run):
    from nmb_lightning.blending import load_checkpoint

    return load_checkpoint(tiny_run["ckpt"])
