"""Blends with a tiny trained checkpoint: in-skeleton, cross-skeleton, retargeting, real files,
determinism, the CLI and its one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nmb_lightning.blending import Schedule, blend_clips
from nmb_lightning.motion import load_bvh

from ..conftest import requires_shared
from .conftest import cli

FAST = dict(steps=4, gif=False)


def test_in_skeleton_blend_writes_a_reloadable_bvh(tiny_model, tmp_path):
    out = blend_clips(
        tiny_model, "Wolf/Wolf___Walk_0", "Wolf/Wolf___Run_0", tmp_path, overlap=20, steps=4
    )
    tl = out.result.timeline
    assert tl.mode == "in_skel"
    assert tl.n_out == out.ref.n_frames + out.tgt.n_frames - 20
    m = load_bvh(tmp_path / "blend.bvh")
    assert m.n_frames == tl.n_out
    assert tuple(m.names) == out.ref.character.names
    zones = json.loads((tmp_path / "blend.zones.json").read_text())
    assert zones["overlap"] == [out.ref.n_frames - 20, out.ref.n_frames]
    assert zones["same_skeleton"] is True
    assert np.load(tmp_path / "blend.npy").shape == (tl.n_out, m.n_joints, 13)
    assert (tmp_path / "blend.gif").stat().st_size > 1000
    err = out.pure_ref_errors
    assert err is not None and np.isfinite(err["rr"]) and np.isfinite(err["world"])
    assert out.timings["export"] < 5.0 and set(out.timings) >= {"inversion", "sampling"}


def test_same_seed_same_output_and_repetitions_differ(tiny_model, tmp_path):
    kw = dict(mode="cross", repetitions=2, seed=7, **FAST)
    a = blend_clips(tiny_model, "Wolf/Wolf___Walk_0", "Pony/Pony___Run_0", tmp_path / "a", **kw)
    b = blend_clips(tiny_model, "Wolf/Wolf___Walk_0", "Pony/Pony___Run_0", tmp_path / "b", **kw)
    assert np.array_equal(a.result.features, b.result.features)
    assert not np.allclose(a.result.features[0], a.result.features[1])
    assert a.result.timeline.mode == "cross"
    for k in range(2):
        m = load_bvh(tmp_path / "a" / f"blend_r{k}.bvh")
        assert m.n_joints == a.ref.character.n_joints  # on the reference skeleton
        assert m.n_frames == a.result.timeline.n_out


def test_retarget_onto_a_rest_pose_keeps_the_target_length(tiny_model, tmp_path):
    out = blend_clips(
        tiny_model,
        "Raven",
        "Wolf/Wolf___Run_0",
        tmp_path,
        mode="retarget",
        space="original",
        **FAST,
    )
    assert out.result.sampler == "ddpm"
    m = load_bvh(tmp_path / "blend.bvh")
    assert m.n_frames == out.tgt.n_frames and m.n_joints == out.ref.character.n_joints


def test_schedules_change_the_transition_only(tiny_model, tmp_path):
    lin = blend_clips(
        tiny_model,
        "Wolf/Wolf___Walk_0",
        "Wolf/Wolf___Run_0",
        tmp_path / "l",
        schedule=Schedule("linear"),
        **FAST,
    )
    ease = blend_clips(
        tiny_model,
        "Wolf/Wolf___Walk_0",
        "Wolf/Wolf___Run_0",
        tmp_path / "e",
        schedule=Schedule("ease", 2.0),
        **FAST,
    )
    s, e = lin.result.timeline.transition
    assert not np.allclose(lin.result.alpha[s:e], ease.result.alpha[s:e])
    assert np.array_equal(lin.result.alpha[:s], ease.result.alpha[:s])
    assert np.array_equal(lin.result.alpha[e:], ease.result.alpha[e:])
    # the motion changes where the schedules differ; frames beyond the attention's reach of
    # the transition (its temporal window, once per layer and step) are untouched
    diff = np.abs(lin.result.features[0] - ease.result.features[0]).mean(axis=(1, 2))
    reach = 31 * FAST["steps"]  # the tiny model has one layer
    assert diff[s:e].mean() > 1e-3
    far = np.r_[0 : max(s - reach, 0), min(e + reach, len(diff)) : len(diff)]
    assert len(far) >= 10 and diff[far].max() < 1e-4


@requires_shared
def test_real_truebones_and_unseen_human_files(tiny_model, shared_data, tmp_path):
    tb = sorted((shared_data / "truebones").glob("*/*.bvh"))
    clip = next(p for p in tb if "tpos" not in p.name.lower() and load_bvh(p).n_frames > 60)
    out = blend_clips(
        tiny_model,
        str(clip),
        "Wolf/Wolf___Run_0",
        tmp_path / "tb",
        names_dir=tmp_path / "side",
        overlap=20,
        **FAST,
    )
    assert out.result.timeline.mode == "cross"
    assert load_bvh(tmp_path / "tb" / "blend.bvh").n_frames == out.result.timeline.n_out
    human = sorted((shared_data / "humanoid").glob("**/*.bvh"))[0]
    rt = blend_clips(
        tiny_model,
        str(human),
        "Wolf/Wolf___Run_0",
        tmp_path / "h",
        names_dir=tmp_path / "side",
        mode="retarget",
        **FAST,
    )
    m = load_bvh(tmp_path / "h" / "blend.bvh")
    assert m.n_frames == rt.tgt.n_frames and m.n_joints == rt.ref.character.n_joints


def test_cli_blend_and_user_errors(tiny_run, tmp_path):
    ok = cli(
        f"ckpt_path={tiny_run['ckpt']}",
        "ref=Wolf/Wolf___Walk_0",
        "tgt=Wolf/Wolf___Run_0",
        "steps=3",
        f"hydra.run.dir={tmp_path / 'out'}",
        "+schedule=linear",
    )
    assert ok.returncode == 0, ok.stderr[-2000:]
    assert "timings (s):" in ok.stdout and (tmp_path / "out" / "blend.bvh").exists()
    assert "linear" in (tmp_path / "out" / "blend.zones.json").read_text()
    cases = {
        "no such checkpoint": [f"ckpt_path={tmp_path / 'nope.ckpt'}", "ref=a", "tgt=b"],
        "shorter than the overlap (500)": [
            f"ckpt_path={tiny_run['ckpt']}",
            "ref=Wolf/Wolf___Walk_0",
            "tgt=Wolf/Wolf___Run_0",
            "overlap=500",
        ],
        "not a BVH file": [f"ckpt_path={tiny_run['ckpt']}", "ref=Nobody/clip", "tgt=Wolf"],
        "unknown schedule": [
            f"ckpt_path={tiny_run['ckpt']}",
            "ref=Wolf/Wolf___Walk_0",
            "tgt=Wolf/Wolf___Run_0",
            "schedule.kind=cubic",
        ],
    }
    for needle, args in cases.items():
        res = cli(*args, f"hydra.run.dir={tmp_path / 'err'}")
        assert res.returncode == 2, (needle, res.stderr[-1500:])
        lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and needle in lines[0], (needle, res.stderr)
    # a second blend into a folder another blend is writing: refused at once, nothing written
    from nmb_lightning.utils.fs import folder_lock

    busy = tmp_path / "busy"
    with folder_lock(busy):
        res = cli(*cases["unknown schedule"][:3], "steps=3", f"hydra.run.dir={busy}")
    assert res.returncode == 2, res.stderr[-1500:]
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "another process is writing this folder" in lines[0], res.stderr
    assert not (busy / "blend.bvh").exists()


def test_too_many_joints_and_ranges(tiny_model, tmp_path):
    from nmb_lightning.blending import BlendEngine, BlendError, SubjectError

    small = BlendEngine(tiny_model.net, max_joints=10)
    with pytest.raises((BlendError, SubjectError), match="more than the model.s limit of 10"):
        blend_clips(
            tiny_model, "Wolf/Wolf___Walk_0", "Wolf/Wolf___Run_0", tmp_path, engine=small, **FAST
        )
    out = blend_clips(
        tiny_model,
        "Wolf/Wolf___Walk_0",
        "Wolf/Wolf___Run_0",
        tmp_path,
        ref_range=[10, 60],
        tgt_range=[0, 40],
        overlap=10,
        **FAST,
    )
    assert out.result.timeline.n_out == 50 + 40 - 10
    with pytest.raises(SubjectError, match="outside its"):
        blend_clips(
            tiny_model,
            "Wolf/Wolf___Walk_0",
            "Wolf/Wolf___Run_0",
            tmp_path,
            ref_range=[0, 10_000],
            **FAST,
        )


def test_step_count_without_a_ddim_stride_names_the_way_out(tiny_model, tmp_path):
    from nmb_lightning.blending import BlendError

    with pytest.raises(BlendError, match="steps=30: no stride.*spacing=even"):
        blend_clips(
            tiny_model, "Wolf/Wolf___Walk_0", "Wolf/Wolf___Run_0", tmp_path, steps=30, gif=False
        )


def test_name_embedding_width_mismatch_is_one_message(tiny_model, tmp_path):
    """A model trained with other name embeddings (e.g. a converted reference checkpoint's
    768-d t5-base) is refused by name, not by a matrix-shape traceback."""
    from nmb_lightning.blending import BlendEngine, BlendError
    from nmb_lightning.model import build_model

    other = BlendEngine(build_model(768, d=16, layers=1, heads=2, ffn=32))
    with pytest.raises(BlendError, match="embeddings of width 384, but the model reads 768"):
        blend_clips(
            tiny_model, "Wolf/Wolf___Walk_0", "Wolf/Wolf___Run_0", tmp_path, engine=other, **FAST
        )


@requires_shared
def test_a_file_from_a_mixed_folder_and_bad_face_joints(tiny_run, shared_data, tmp_path):
    # the humanoid folder mixes skeletons: a file unlike the folder's rest clip stands alone
    walk = shared_data / "humanoid" / "dataset-1_walk_normal_002.bvh"
    ok = cli(
        f"ckpt_path={tiny_run['ckpt']}",
        f"ref={walk}",
        "tgt=Wolf/Wolf___Run_0",
        "mode=retarget",
        "steps=2",
        "gif=false",
        f"hydra.run.dir={tmp_path / 'ok'}",
    )
    assert ok.returncode == 0, ok.stderr[-2000:]
    assert load_bvh(tmp_path / "ok" / "blend.bvh").n_joints == 27
    bad = cli(
        f"ckpt_path={tiny_run['ckpt']}",
        f"ref={walk}",
        "tgt=Wolf/Wolf___Run_0",
        "mode=retarget",
        "face_joints=[A,B,C,D]",
        f"hydra.run.dir={tmp_path / 'bad'}",
    )
    assert bad.returncode == 2
    line = bad.stderr.strip()
    assert "\n" not in line and str(walk) in line and "'A'" in line
