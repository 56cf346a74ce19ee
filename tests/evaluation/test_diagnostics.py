"""The jitter diagnostics: the figures on generated motions, and per checkpoint on the zoo."""

from __future__ import annotations

import numpy as np
import pytest

from nmb_lightning.commands.diagnostics import main
from nmb_lightning.evaluation.diagnostics import FIELDS, jitter, seam_ratio, transition_jerk_ratio


def test_jitter_is_zero_for_uniform_motion_and_grows_with_noise():
    t = np.arange(50, dtype=float)[:, None, None]
    offsets = np.random.default_rng(0).normal(size=(1, 6, 3))
    steady = offsets + t * np.array([0.1, 0.0, 0.05])  # every joint moves uniformly
    assert jitter(steady) < 1e-9
    shaky = steady + np.random.default_rng(1).normal(scale=0.01, size=steady.shape)
    shakier = steady + np.random.default_rng(1).normal(scale=0.02, size=steady.shape)
    assert 0 < jitter(shaky) < jitter(shakier)
    assert np.isclose(jitter(shakier) / jitter(shaky), 2.0, rtol=0.05)


def test_diagnostics_cli_per_checkpoint(tiny_run, tmp_path, capsys):
    out = tmp_path / "diag.json"
    assert main([str(tiny_run["ckpt"]), "--steps", "2", "--pairs", "2", "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert "inverted noise std" in table and str(tiny_run["ckpt"]) in table
    import json

    rec = json.loads(out.read_text())[str(tiny_run["ckpt"])]
    assert rec["pairs"] == 2 and len(rec["per_pair"]) == 2
    for f in FIELDS:  # each figure is the mean of its pairs' values
        assert rec[f] == pytest.approx(np.nanmean([r[f] for r in rec["per_pair"]]), rel=1e-12), f
    # the released inference regenerates the pure zones: they differ from the input a little
    assert all(r["pure_ref_error"] > 1e-3 for r in rec["per_pair"])
    # keep_input hands the input frames back: the pure zones' error is 0 and their jerk the
    # input's own, while the inversion (and so the noise) is the same
    kept = tmp_path / "kept.json"
    args = [str(tiny_run["ckpt"]), "--steps", "2", "--pairs", "2", "--keep-input", "--out"]
    assert main([*args, str(kept)]) == 0
    capsys.readouterr()
    again = json.loads(kept.read_text())[str(tiny_run["ckpt"])]
    assert again["pure_ref_error"] < 1e-6  # float32 features: the input to rounding
    assert again["pure_jerk_ratio"] == pytest.approx(1.0, abs=1e-6)
    assert again["noise_std"] == pytest.approx(rec["noise_std"], rel=1e-9)
    assert again["t0_error"] == pytest.approx(rec["t0_error"], rel=1e-9)
    assert main([str(tmp_path / "missing.ckpt")]) == 2
    assert "error:" in capsys.readouterr().err


def test_diagnostics_of_bvh_files_blend_them_and_name_each_pair(tiny_run, tmp_path):
    """``--files``: the clips a user brings (here two zoo BVHs and one clip split in two)."""
    import json

    wolf = tiny_run["zoo"] / "Wolf"
    walk, run = wolf / "__Walk.bvh", wolf / "__Run.bvh"
    out = tmp_path / "diag.json"
    code = main(
        [
            str(tiny_run["ckpt"]),
            "--steps",
            "3",
            "--keep-input",
            "--files",
            str(walk),
            str(run),
            f"{walk}@0:50",
            f"{walk}@40:90",
            "--blend-dir",
            str(tmp_path / "blends"),
            "--out",
            str(out),
        ]
    )
    assert code == 0
    rec = json.loads(out.read_text())
    rows = [v for k, v in rec.items() if not k.startswith("_")]
    assert [r["folder"] for r in rows] == ["0___Walk____Run", "1___Walk____Walk"]
    for r in rows:
        assert (tmp_path / "blends" / r["folder"] / "blend.gif").is_file()
        assert r["pure_ref_error"] == pytest.approx(0.0, abs=1e-4)  # keep_input: the input
        assert r["pure_jerk_ratio"] == pytest.approx(1.0, abs=1e-3)
        assert r["jitter_ratio"] > 0 and np.isfinite(r["jitter_ratio"])
    with pytest.raises(SystemExit):
        main([str(tiny_run["ckpt"]), "--files", str(walk)])  # an unpaired file


def test_seam_ratio_sees_a_pop_the_transition_window_leaves_out():
    """A clip moving one unit per frame: a copy has ratio 1; a jump of 5 units where the
    transition starts gives 6 (the step there over the typical step)."""
    t = np.arange(40, dtype=float)
    clip = np.zeros((40, 2, 3))
    clip[:, 1, 0] = t  # the child joint walks away from the root, 1 per frame
    assert seam_ratio(clip, [clip], 10, 30) == pytest.approx(1.0)
    popped = clip.copy()
    popped[10:30, 1, 0] += 5.0  # the transition [10, 30) displaced: a pop at 10 and at 30
    assert seam_ratio(popped, [clip], 10, 30) == pytest.approx(6.0)


def test_transition_jerk_ratio_is_one_for_the_inputs_own_motion_and_sees_a_shake():
    """A joint on a cubic path (third difference 6 every frame): a copy's transition has ratio
    1; a ±2 alternating shake on the transition's 21 frames adds ∓16 to each third
    difference, |6 ∓ 16| averaging 16 over its 18, so the ratio is 16 / 6."""
    t = np.arange(40, dtype=float)
    clip = np.zeros((40, 2, 3))
    clip[:, 1, 0] = t**3
    assert transition_jerk_ratio(clip, [clip, clip], 10, 31) == pytest.approx(1.0)
    shaken = clip.copy()
    shaken[10:31, 1, 0] += 2.0 * (-1.0) ** np.arange(21)
    assert transition_jerk_ratio(shaken, [clip], 10, 31) == pytest.approx(16.0 / 6.0)
    assert np.isnan(transition_jerk_ratio(clip, [clip], 10, 12))  # under 4 frames
