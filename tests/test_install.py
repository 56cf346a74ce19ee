"""The package installs: a wheel built from the repository, installed into a fresh environment,
trains and blends from an empty folder, with its configs, sweeps and Hydra plugins inside."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

from .conftest import REPO


def _run(args: list, cwd: Path, env: dict, timeout: int = 900) -> subprocess.CompletedProcess:
    res = subprocess.run(
        [str(a) for a in args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-3000:]
    return res


def test_wheel_installs_trains_and_blends_from_an_empty_folder(tmp_path):
    env = {
        **os.environ,
        "WANDB_MODE": "offline",
        "NMB_DATA_DIR": str(tmp_path / "data"),
        "NMB_LOG_DIR": str(tmp_path / "logs"),
    }
    env.pop("PYTHONPATH", None)
    src = tmp_path / "src"  # the tracked tree, without this checkout's build leftovers
    shutil.copytree(
        REPO,
        src,
        symlinks=True,
        ignore=shutil.ignore_patterns(
            ".venv", ".git", "build", "*.egg-info", "outputs", "reports", "__pycache__", ".*cache"
        ),
    )
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            tmp_path / "dist",
            src,
        ],
        tmp_path,
        env,
    )
    wheel = next((tmp_path / "dist").glob("nmb_lightning-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "nmb_lightning/conf/train.yaml" in names
    assert "nmb_lightning/sweep_configs/sweep/feature_ablation_zoo.yaml" in names
    assert "hydra_plugins/nmb_sweeps/search_path.py" in names
    assert not [n for n in names if n.startswith("nmb_lightning/_plugins")]

    # a fresh environment: the wheel installed, the dependencies seen from this one (their
    # folder on the path, its .pth files, this checkout's editable link among them, unread)
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], tmp_path, env)
    py = venv / "bin" / "python"
    site = Path(
        _run(
            [py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp_path, env
        ).stdout.strip()
    )
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run(
        [sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "-q", wheel],
        tmp_path,
        env,
    )

    empty = tmp_path / "empty"
    empty.mkdir()
    where = _run(
        [
            py,
            "-c",
            "import nmb_lightning, nmb_lightning.commands.common as c; "
            "print(nmb_lightning.__file__); print(c.CONFIG_DIR)",
        ],
        empty,
        env,
    ).stdout
    assert all(line.startswith(str(site)) for line in where.split()), where
    plugins = _run([py, "-m", "nmb_lightning.train", "--info", "plugins"], empty, env).stdout
    assert "NMBSweepsSearchPath" in plugins and "OptunaSweeper" in plugins
    sweep = _run(
        [py, "-m", "nmb_lightning.train", "sweep=feature_ablation_zoo", "--cfg", "job"], empty, env
    ).stdout
    assert "max_steps: 2000" in sweep

    _run(
        [py, "-m", "nmb_lightning.train", "debug=fdr", "data.embedder=zeros", "hydra.run.dir=run"],
        empty,
        env,
    )
    ckpt = empty / "run" / "checkpoints" / "last.ckpt"
    assert ckpt.is_file()
    zoo = tmp_path / "data" / "zoo" / "seed_0" / "Wolf"
    _run(
        [
            py,
            "-m",
            "nmb_lightning.blend",
            f"ckpt_path={ckpt}",
            f"ref={zoo / '__Walk.bvh'}",
            "tgt=Wolf/Wolf___Run_0",
            "steps=2",
            "gif=false",
            "hydra.run.dir=blend",
        ],
        empty,
        env,
    )
    assert (empty / "blend" / "blend.bvh").stat().st_size > 1000
