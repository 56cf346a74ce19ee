"""The Blender add-on in real headless Blender: build the zip, install it in a factory profile,
blend two Truebones actions on one armature with a tiny checkpoint, compare with blend.bvh."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from nmb_lightning.blender import blender_executable
from nmb_lightning.blender.addon import build
from nmb_lightning.commands.addon import main
from nmb_lightning.motion import load_bvh
from nmb_lightning.motion.reconstruct import positions_of

from .. import cli
from ..conftest import REPO, requires_shared

DRIVER = Path(__file__).with_name("addon_driver.py")


def test_the_zip_holds_the_addon(tmp_path, capsys):
    assert main(["build", "--out", str(tmp_path / "a.zip")]) == 0
    names = zipfile.ZipFile(tmp_path / "a.zip").namelist()
    assert names == ["nmb_blend/__init__.py"]
    src = zipfile.ZipFile(tmp_path / "a.zip").read("nmb_blend/__init__.py").decode()
    assert "bl_info" in src and "nmb_lightning" not in src.split("bl_info")[0].split('"""')[-1]
    assert build(tmp_path / "b.zip").read_bytes() == (tmp_path / "a.zip").read_bytes()
    assert "wrote" in capsys.readouterr().out


@requires_shared
@pytest.mark.skipif(blender_executable() is None, reason="blender is not installed")
def test_blend_operator_in_headless_blender(tiny_run, shared_data, tmp_path):
    zip_path = build(tmp_path / "nmb_blend_addon.zip")
    clips = shared_data / "truebones" / "Chicken"
    out = tmp_path / "result.json"
    foreign = tmp_path / "other_model.ckpt"  # a Lightning checkpoint of some other model
    torch.save({"state_dict": {"layer.weight": torch.zeros(2, 2)}, "epoch": 3}, foreign)
    env = {
        **os.environ,
        "BLENDER_USER_CONFIG": str(tmp_path / "profile" / "config"),
        "BLENDER_USER_SCRIPTS": str(tmp_path / "profile" / "scripts"),
        "NMB_DATA_DIR": str(tiny_run["data_dir"]),
        "NMB_LOG_DIR": str(tmp_path / "logs"),
        "NMB_WRONG_CKPT": str(foreign),
        "NMB_FOREIGN_CLIP": str(shared_data / "humanoid" / "01_01.bvh"),
    }
    cmd = [
        blender_executable(),
        "-b",
        "--factory-startup",
        "--python",
        str(DRIVER),
        "--",
        str(zip_path),
        sys.executable,
        str(tiny_run["ckpt"]),
        str(clips / "Chicken_Walk.bvh"),
        str(clips / "Chicken_IdlePecking.bvh"),
        str(out),
    ]
    t0 = time.perf_counter()
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900, cwd=tmp_path)
    wall = time.perf_counter() - t0
    assert out.exists(), res.stdout[-3000:] + res.stderr[-3000:]
    r = json.loads(out.read_text())
    assert r["enabled"]
    # bad checkpoints: one-line error reports, the scene as it was
    assert [b["ret"] for b in r["bad"]] == [["ERROR"]] * 3
    assert all(b["unchanged"] for b in r["bad"])
    assert "checkpoint not found" in r["errors"][0]
    assert "nmb_lightning.blend failed" in r["errors"][1] and "\n" not in r["errors"][1]
    assert "nmb_lightning.blend failed" in r["errors"][2] and "\n" not in r["errors"][2]
    assert "carries no model config" in r["errors"][2]
    # wrong choices in the panel: the armature without an action, another armature's action
    scenes = r["bad_scene"]
    assert all(v == {"ret": ["ERROR"], "unchanged": True} for v in scenes.values()), scenes
    assert r["errors"][3] == "Error: choose the reference and target actions"
    assert r["errors"][4].startswith("Error: action 'Chicken_Walk' animates bones armature 'Bare'")
    assert r["errors"][5].startswith("Error: action '01_01' animates bones armature 'Chicken")
    assert len(r["errors"]) == 6, r["errors"]
    assert r["ret"] == ["FINISHED"], r["errors"]
    assert len(r["new_actions"]) == 1 and r["nla_tracks"] == ["NMB blend"]
    assert r["crossfade_tracks"] == ["crossfade reference", "crossfade target"]
    # our own output for the same inputs and seed: the action reproduces it
    blend_dir = Path(r["output_dir"])
    ours = load_bvh(blend_dir / "blend.bvh")
    zones = json.loads((blend_dir / "blend.zones.json").read_text())
    n = zones["frames"]
    assert r["frame_range"] == [1.0, float(n)] and ours.n_frames == n
    # the armature's bones are ours (ours also has the BVH End Sites as joints) but for a
    # static dummy root, if the data pipeline dropped one
    common = [b for b in ours.names if b in r["bones"]]
    assert len(set(r["bones"]) - set(common)) <= 1, set(r["bones"]) - set(common)
    s, e = zones["overlap"]
    assert sorted(m[1] for m in r["markers"]) == [1 + s, e]
    heads = np.asarray(r["heads"])  # (T, bones, 3), Blender Z-up
    idx = [r["bones"].index(b) for b in common]
    in_bvh = np.stack([heads[:, idx, 0], heads[:, idx, 2], -heads[:, idx, 1]], -1)  # Z→Y up
    pos = positions_of(ours)[:, [ours.names.index(b) for b in common]]
    scale = np.ptp(pos[0], axis=0).max()
    err = np.abs(in_bvh - pos).max()
    assert err < 1e-3 * scale, (err, scale)
    # the same blend from the command line, on the files the add-on exported: same output
    work = blend_dir.parent
    ref, tgt = zones["ref_clip"], zones["tgt_clip"]
    again = cli.run(
        [
            sys.executable,
            "-m",
            "nmb_lightning.blend",
            f"ckpt_path={tiny_run['ckpt']}",
            f"ref={ref}",
            f"tgt={tgt}",
            f"out_dir={tmp_path / 'cli'}",
            "overlap=20",
            "steps=4",
            "seed=3",
            "space=original",
            "gif=false",
            f"hydra.run.dir={tmp_path / 'cli_hydra'}",
        ],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert again.returncode == 0, again.stderr[-2000:]
    from_cli = load_bvh(tmp_path / "cli" / "blend.bvh")
    np.testing.assert_allclose(positions_of(from_cli), positions_of(ours), atol=1e-4 * scale)
    assert Path(ref).parent.parent == work
    # the add-on's timings are parts of the Blender run the test timed around it
    sec = r["seconds"]
    assert min(sec.values()) > 0 and sum(sec.values()) < wall, (sec, wall)
    print("add-on seconds:", r["seconds"])
