"""Our network, loss and diffusion steps against the released NMB code's golden outputs.

The golden files live in ``../shared/data/reference`` (never in the repository); without them
every test here is skipped, saying why.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
import torch

from nmb_lightning.evaluation.conformance import VARIANTS, Golden, run_checks
from nmb_lightning.model import build_model
from nmb_lightning.model.reference import (
    ReferenceWeightsError,
    from_reference,
    reference_config,
    to_reference,
)
from tests.conftest import SHARED_DATA

from .. import cli

GOLDEN = SHARED_DATA / "reference"
pytestmark = pytest.mark.skipif(
    not all((GOLDEN / f).is_file() for f in VARIANTS.values()),
    reason=f"golden reference outputs are absent from {GOLDEN} (set NMB_SHARED_DATA)",
)


@pytest.fixture(scope="module", params=list(VARIANTS))
def golden(request) -> Golden:
    return Golden(GOLDEN / VARIANTS[request.param])


@pytest.fixture(scope="module")
def checks(golden) -> dict:
    torch.set_num_threads(1)  # the golden README: 2 threads move the reference by 3e-6
    return {c.name: c for c in run_checks(golden.path)}


@pytest.mark.parametrize(
    "name",
    [
        "parameters (count difference)",
        "temporal mask (entries differing)",
        "encoder codes, per sample",
        "decoder x̂0, per sample",
        "loss l_simple",
        "loss geodesic",
        "loss total (λ_geo = 1)",
        "schedule, 100 steps",
        "schedule, 20 steps",
        "20-step timestep map (entries differing)",
        "DDIM step (20 steps)",
        "DDIM step (20 steps): model time step (entries differing)",
        "DDIM inversion step (20 steps)",
        "DDIM inversion step (20 steps): model time step (entries differing)",
        "blend α (linear ramp)",
        "blend: mixed code from the reference's codes",
        "blend: decoder on the mixed code",
    ],
)
def test_matches_reference(checks, name):
    c = checks[name]
    assert c.tol is not None and c.error <= c.tol, f"{name}: {c.error:.3g} > {c.tol}"


def test_reference_batch_quirks_are_measured_not_copied(checks):
    # The reference couples the spatial mask across a mixed-skeleton batch and gives every
    # sample the first one's crop offset; we don't copy that, so its batched outputs differ
    # by far more than rounding while the per-sample ones agree to 1e-6 (checked above).
    for name in (
        "encoder codes vs the reference's batched call",
        "decoder x̂0 vs the reference's batched call",
        "blend: control codes vs the reference's batched call",
    ):
        assert checks[name].tol is None and checks[name].error > 1e-3


def test_batch_composition_does_not_change_a_sample(golden):
    """The property the reference's batching lacks: a sample's codes and x̂0 are the same
    alone and next to another skeleton."""
    net = golden.net()
    samples = golden.samples(motion=golden.z["input/x0"])
    both = golden.batch(samples)
    t = torch.from_numpy(golden.z["input/timesteps"])
    x_t = golden.motion("input/x_t") * both.frame_mask[:, :, None, None]
    with torch.no_grad():
        codes = net.encode(both.motion, both.condition())
        x0 = net(x_t, t, both.condition(), codes)
        for b, s in enumerate(samples):
            one = golden.batch([s])
            n_t, n_j = one.motion.shape[1:3]
            c1 = net.encode(one.motion, one.condition())
            torch.testing.assert_close(c1[0], codes[b, : n_t + 1], atol=2e-6, rtol=0)
            x1 = net(x_t[b : b + 1, :n_t, :n_j], t[b : b + 1], one.condition(), c1)
            torch.testing.assert_close(x1[0], x0[b, :n_t, :n_j], atol=5e-6, rtol=0)


def test_encoder_positions_option(checks):
    """``crop`` (default, as the reference) reads the crop offset; ``local`` ignores it."""
    assert checks["encoder codes with encoder_positions=local"].error > 1e-2


def test_converter_round_trip_and_shape(golden):
    cfg = reference_config(golden.state)
    assert cfg["pool"] == ("virtual" if "v_joint_emb" in str(list(golden.state)) else "mean")
    assert (cfg["d"], cfg["layers"], cfg["name_dim"], cfg["head_depth"]) == (64, 2, 768, 2)
    ours = from_reference(golden.state, cfg)
    net = build_model(**cfg)
    assert set(ours) == set(net.state_dict())
    back = to_reference(ours, cfg)
    assert set(back) == set(golden.state)
    for k, v in golden.state.items():
        assert torch.equal(back[k], v), k


def test_converter_refuses_what_it_cannot_map(golden):
    state = dict(golden.state)
    state["semantic_encoder.kl_layer.weight"] = torch.zeros(3)
    with pytest.raises(ReferenceWeightsError, match=r"^semantic_encoder\.kl_layer\.weight: no "):
        from_reference(state)
    state = dict(golden.state)
    del state["stochastic_decoder.backbone.layers.1.spatial_attn.model.linear_k.bias"]
    with pytest.raises(ReferenceWeightsError, match="linear_k.bias: missing"):
        from_reference(state)
    with pytest.raises(ReferenceWeightsError, match="not a state dict of the released"):
        reference_config({"decoder.weight": torch.zeros(2)})


def test_convert_cli_writes_a_checkpoint_we_load(golden, tmp_path):
    from nmb_lightning.blending.checkpoint import CheckpointError, load_checkpoint

    src = tmp_path / "model000000100.pt"
    torch.save(dict(golden.state), src)
    out = tmp_path / "converted.ckpt"
    r = cli.run(
        [
            sys.executable,
            "-m",
            "nmb_lightning.commands.convert_reference",
            str(src),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    loaded = load_checkpoint(out)
    want = golden.net()
    for k, v in want.state_dict().items():
        assert torch.equal(loaded.net.state_dict()[k], v), k
    assert loaded.config.net["name_dim"] == 768 and loaded.config.source
    with pytest.raises(CheckpointError, match="records no dataset cache; pass cache_dir="):
        loaded.open_cache()
    # a file that is not a state dict: one line, exit code 2, nothing written
    bad = tmp_path / "notes.pt"
    bad.write_text("not a checkpoint")
    r = cli.run(
        [
            sys.executable,
            "-m",
            "nmb_lightning.commands.convert_reference",
            str(bad),
            "--out",
            str(tmp_path / "x.ckpt"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "notes.pt" in r.stderr
    assert not (tmp_path / "x.ckpt").exists()


def test_conformance_cli_prints_the_table():
    r = cli.run(
        [sys.executable, "-m", "nmb_lightning.commands.conformance"],
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "NMB_SHARED_DATA": str(SHARED_DATA)},
    )
    assert r.returncode == 0, r.stderr
    assert "| decoder x̂0, per sample |" in r.stdout and "globpool" in r.stdout


def test_golden_inputs_use_our_conventions(golden):
    """The joint mask the reference's network uses is ours (real joints, no dummy)."""
    jm = golden.z["derived/j_mask_after_gather_vars"][:, 0, 0]
    batch = golden.batch(golden.samples())
    for b, n in enumerate(golden.n_joints):
        np.testing.assert_array_equal(
            np.diag(jm[b])[: batch.joint_mask.shape[1]] > 0, batch.joint_mask[b].numpy()
        )
        assert np.diag(jm[b])[n:].sum() == 0
