"""Sweeps end to end: a 2x2 ablation multirun and a 3-trial Optuna study (one trial pruned) on
tiny CPU jobs, then their reports; every named sweep in sweeps/ composes with its command."""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from .. import cli
from ..conftest import REPO

ENV = {**os.environ, "WANDB_MODE": "offline", "WANDB_SILENT": "true"}


def tiny(data_dir: Path) -> list[str]:
    return [
        f"data.data_dir={data_dir}",
        "data.embedder=zeros",
        "data.batch_size=4",
        "model.net.d=32",
        "model.net.layers=1",
        "model.net.ffn=64",
        "callbacks.blend_preview.steps=2",
        "trainer.max_steps=6",
        "trainer.val_check_interval=3",
        "trainer.limit_val_batches=1",
        "trainer.log_every_n_steps=1",
        "validate_first=false",
        "callbacks.model_checkpoint.every_n_train_steps=6",
    ]


def run(*args: str, timeout: int = 900) -> subprocess.CompletedProcess:
    res = cli.run(
        [sys.executable, *args], cwd=REPO, env=ENV, capture_output=True, text=True, timeout=timeout
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return res


def test_ablation_multirun_and_report(tiny_run, tmp_path):
    sweep = tmp_path / "sweep"
    run(
        "-m",
        "nmb_lightning.train",
        "-m",
        f"hydra.sweep.dir={sweep}",
        *tiny(tiny_run["data_dir"]),
        "evaluate={steps:2,settings:[in_skel],methods:[ours_ddim,nla_euler,gt],probes:true,"
        f"groundtruth:false,pairs:{{n_per_skel:1,limit:2}},fid_ckpt:'{tiny_run['ckpt']}'}}",
        "+ablation=none,wo_rot",
        "seed=1,2",
    )
    jobs = sorted(p.name for p in sweep.iterdir() if p.is_dir())
    assert jobs == ["0", "1", "2", "3"]  # one directory per job
    for j in jobs:
        assert (sweep / j / "metrics.json").exists() and (sweep / j / ".hydra" / "overrides.yaml")
        assert "eval/in_skel/ours_ddim/fid" in json.loads((sweep / j / "done.json").read_text())
    # one FID encoder for every job: a reference method's FID is the same in all four, its
    # own-encoder FID (each job's model) is not
    fids = [
        json.loads((sweep / j / "done.json").read_text())["eval/in_skel/nla_euler/fid"]
        for j in jobs
    ]
    owns = [
        json.loads((sweep / j / "done.json").read_text())["eval/in_skel/nla_euler/fid_own"]
        for j in jobs
    ]
    assert len(set(fids)) == 1 and len(set(owns)) == 4

    out = tmp_path / "reports"
    res = run(
        "-m",
        "nmb_lightning.report",
        str(sweep),
        "--name",
        "abl",
        "--out",
        str(out),
    )
    assert "wrote" in res.stdout
    # the strip is drawn from the frames each evaluation kept (2 steps), not by a new blend
    assert (sweep / "0" / "blend_strip.npz").exists() and "(2 DDIM steps)" in (
        out / "abl.md"
    ).read_text()
    md = (out / "abl.md").read_text()
    table = md[md.index("## in_skel / ours_ddim") :].split("\n\n")[1].splitlines()
    assert table[0] == (
        "| setting | jobs | FID ↓ | FID own encoder ↓ | Proximity ↓ | "
        "Jerk ratio ~1 | Jerk ratio median ~1 | IntraDivDiff ↓ | val/loss ↓ |"
    )
    rows = {
        r.split("|")[1].strip(): [c.strip() for c in r.strip("|").split("|")] for r in table[2:]
    }
    # seeds are averaged, not rows; the reference methods are rows over all jobs, not tables
    assert list(rows) == ["Full", "w/o Rot", "*NLA crossfade (Euler)*", "*ground-truth windows*"]
    assert "## in_skel / nla_euler" not in md and "## in_skel / gt" not in md
    for name in ("Full", "w/o Rot"):
        cells = rows[name]
        assert cells[1] == "2" and all("±" in c for c in cells[2:8])  # mean ± std of 2 seeds
    for name in ("*NLA crossfade (Euler)*", "*ground-truth windows*"):
        cells = rows[name]
        # the first job's evaluation, its spread over pairs; never ranked against the models
        assert cells[1] == "1" and "±" in cells[2] and "**" not in "".join(cells)
        assert cells[3] != cells[2]  # the job's own encoder is not the common one
    assert "Reference rows (italics): the first job's evaluation" in md
    assert md.count("**") >= 2  # a best value is marked in each column that differs
    with (out / "abl.csv").open() as f:
        data = list(csv.DictReader(f))
    assert [d["ablation"] for d in data] == ["none", "wo_rot", "", ""]
    assert [int(d["fid_n"]) for d in data] == [2, 2, 1, 1]
    assert [d["method"] for d in data] == ["ours_ddim", "ours_ddim", "nla_euler", "gt"]
    for png in (
        "training_curves.png",
        "metrics_in_skel_ours_ddim.png",
        "probes.png",
        "tsne_0.png",
        "tsne_1.png",
        "blend_strip.png",
    ):
        assert (out / "abl" / png).stat().st_size > 1000, png
        assert f"abl/{png}" in md
    assert "command: `python -m nmb_lightning.train -m" in md and "+ablation=none,wo_rot" in md

    # the records kept beside the report rebuild the same tables, without the sweep folder or
    # the checkpoints
    runs = out / "abl" / "runs"
    assert not list(runs.rglob("*.ckpt")) and (runs / "source.json").exists()
    shutil.rmtree(sweep)
    again = tmp_path / "again"
    run("-m", "nmb_lightning.report", str(runs), "--out", str(again))
    assert (again / "abl.md").read_text() == md
    assert (again / "abl.csv").read_text() == (out / "abl.csv").read_text()
    assert (again / "abl" / "blend_strip.png").read_bytes() == (
        out / "abl" / "blend_strip.png"
    ).read_bytes()


OPTUNA_STUDY = """\
# @package _global_
defaults:
  - override /hydra/sweeper: optuna
hydra:
  sweeper:
    study_name: tiny
    n_trials: 3
    pruner:
      n_startup_trials: 2
      n_warmup_steps: 0
    params:
      model.optimizer.lr: choice(0.003, 0.002, 0.0)
    enqueue:
      - {model.optimizer.lr: 0.003}
      - {model.optimizer.lr: 0.002}
      - {model.optimizer.lr: 0.0}
"""


def test_optuna_study_prunes_resumes_and_reports(tiny_run, tmp_path):
    """Two trials learn; the third (lr = 0) reports a worse validation loss than both at its
    first check, so the median pruner stops it. Re-running tops the same study up."""
    conf = tmp_path / "conf" / "hparams_search"
    conf.mkdir(parents=True)
    (conf / "tiny.yaml").write_text(OPTUNA_STUDY)
    sweep = tmp_path / "study"
    args = [
        "-m",
        "nmb_lightning.train",
        "-m",
        "hparams_search=tiny",
        f"hydra.searchpath=[file://{tmp_path / 'conf'}]",
        f"hydra.sweep.dir={sweep}",
        *tiny(tiny_run["data_dir"]),
    ]
    res = run(*args)
    assert "[optuna] trial pruned at step 3" in res.stdout
    with (sweep / "history.csv").open() as f:
        hist = list(csv.DictReader(f))
    assert [h["state"] for h in hist] == ["complete", "complete", "pruned"]
    assert hist[2]["model.optimizer.lr"] == "0.0" and hist[2]["last_step"] == "3"
    assert [Path(h["job_dir"]).name for h in hist] == ["0", "1", "2"]
    best = OmegaConf.load(sweep / "optimization_results.yaml")
    assert best["best_params"]["model.optimizer.lr"] in (0.003, 0.002)
    assert best["states"]["pruned"] == 1
    assert json.loads((sweep / "2" / "done.json").read_text())["pruned"] is True

    run(*args, "hydra.sweeper.n_trials=4")  # same storage and name: the study continues
    with (sweep / "history.csv").open() as f:
        hist = list(csv.DictReader(f))
    assert len(hist) == 4 and Path(hist[3]["job_dir"]).name == "3"

    out = tmp_path / "reports"
    run("-m", "nmb_lightning.report", str(sweep), "--name", "study", "--out", str(out))
    md = (out / "study.md").read_text()
    assert "## Optuna study" in md and "| parameter | importance (fANOVA) |" in md
    assert re.search(r"\| 2 \| pruned \| [0-9.]+ \| 0 \| 3 \|", md)
    assert (out / "study" / "optuna_history.png").stat().st_size > 1000
    # its records include a copy of the study's storage: the same report without the sweep
    assert (out / "study" / "runs" / "study.db").exists()
    shutil.rmtree(sweep)
    run("-m", "nmb_lightning.report", str(out / "study" / "runs"), "--out", str(tmp_path / "b"))
    assert (tmp_path / "b" / "study.md").read_text() == md


def _sweep_files() -> list[Path]:
    return sorted((REPO / "sweeps").glob("*/*.yaml"))


@pytest.mark.parametrize("path", _sweep_files(), ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_named_sweeps_compose_with_their_documented_command(path):
    """Each file's header names its command; that command's config composes with the sweep and
    declares what it sweeps over."""
    from hydra import compose, initialize_config_dir

    import nmb_lightning.commands.common  # noqa: F401 - puts our Hydra plugins on the path

    text = re.sub(r"\\\n#\s*", " ", path.read_text())  # join the header's continued lines
    m = re.search(r"python -m nmb_lightning\.(train|evaluate) -m (\S+)(.*)", text)
    assert m, f"{path.name}: no 'python -m nmb_lightning.<task> -m ...' command in its header"
    task, group_choice = m.group(1), m.group(2)
    assert group_choice == f"{path.parent.name}={path.stem}"
    # the documented command as typed, its <placeholders> filled in
    rest = [
        re.sub(r"<[^>]*>", "x.ckpt", a)
        for a in re.sub(r"<[^>]*>", lambda g: g.group(0).replace(" ", "_"), m.group(3)).split()
    ]
    # a swept value (a,b) composes as its first choice
    overrides = [group_choice, *(re.sub(r"=([^,]*),.*", r"=\1", a) for a in rest)]
    if task == "evaluate" and not any(a.startswith("ckpt_path=") for a in rest):
        overrides.append("ckpt_path=x.ckpt")
    with initialize_config_dir(config_dir=str(REPO / "conf"), version_base="1.3"):
        cfg = compose(task, overrides=overrides, return_hydra_config=True)
    sweeper = cfg.hydra.sweeper
    if path.parent.name == "hparams_search":
        assert sweeper._target_.endswith("OptunaSweeper") and sweeper.params
        from nmb_lightning.sweeps.optuna import search_space

        assert search_space(sweeper.params)  # every declared parameter parses
    else:
        assert sweeper.params, f"{path.name}: declares no hydra.sweeper.params"


@pytest.mark.slow
def test_ddp_inside_multirun_jobs(tiny_run, tmp_path):
    """trainer=ddp_cpu in a sweep: rank 1 of each job runs that job (not the sweep again) in the
    job's own directory; one directory per job, not per rank."""
    sweep = tmp_path / "sweep"
    run(
        "-m",
        "nmb_lightning.train",
        "-m",
        f"hydra.sweep.dir={sweep}",
        *tiny(tiny_run["data_dir"]),
        "trainer=ddp_cpu",
        "logger=csv",
        "seed=1,2",
    )
    assert sorted(p.name for p in sweep.iterdir()) == ["0", "1", "multirun.yaml"]
    for j in ("0", "1"):
        assert (sweep / j / "done.json").exists() and (sweep / j / "checkpoints" / "last.ckpt")
        assert (sweep / j / "train_ddp_rank_1.log").exists()  # the second rank ran this job
        assert sorted(p.name for p in (sweep / j / "checkpoints").iterdir()) == [
            "last.ckpt",
            "step0000006.ckpt",
        ]


def test_schedule_sweep_over_evaluation_jobs_and_its_report(tiny_run, tmp_path):
    """The schedule ablation evaluates one checkpoint per schedule (no training); the report has
    the paper's row names and reads the checkpoint from each job's recorded config."""
    sweep = tmp_path / "sched"
    args = [
        "-m",
        "nmb_lightning.evaluate",
        "-m",
        f"hydra.sweep.dir={sweep}",
        f"ckpt_path={tiny_run['ckpt']}",
        "steps=2",
        "pairs.limit=2",
        "settings=[in_skel]",
        "methods=[ours_ddim]",
        "groundtruth=false",
        "probes=false",
        "+schedule=linear,ease",
    ]
    run(*args)
    for j in ("0", "1"):
        done = json.loads((sweep / j / "done.json").read_text())
        assert "eval/in_skel/ours_ddim/fid" in done
    again = run(*args)
    assert again.stdout.count("already done") == 2
    out = tmp_path / "reports"
    run(
        "-m",
        "nmb_lightning.report",
        str(sweep),
        "--name",
        "sched",
        "--out",
        str(out),
    )
    md = (out / "sched.md").read_text()
    assert "| Linear | 1 |" in md and "| Ease 1.0 | 1 |" in md
    assert "rows vary `schedule`" in md
    assert (out / "sched" / "blend_strip.png").exists()
