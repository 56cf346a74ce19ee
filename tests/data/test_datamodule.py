"""DataModule: mixed-topology batches, masks, per-batch padding, normalisation, sampling."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
import torch

from nmb_lightning.data.augment import add_joint, remove_joints
from nmb_lightning.data.collate import temporal_window_mask
from nmb_lightning.data.datamodule import MotionDataModule, split_clips
from nmb_lightning.data.dataset import ClipRef
from nmb_lightning.data.names import MiniLMEmbedder, clean_joint_name
from nmb_lightning.data.sampler import BalancedSampler, BucketBatchSampler
from nmb_lightning.data.stats import denormalize, normalize, pooled_stats
from nmb_lightning.motion import Skeleton


@pytest.fixture(scope="module")
def datamodule(zoo_cache):
    dm = MotionDataModule(
        raw_dir=None, cache_dir=str(zoo_cache), embedder="zeros", batch_size=6, seed=3
    )
    dm.setup()
    return dm


def test_batches_mix_joint_counts_and_pad_per_batch(datamodule):
    torch.manual_seed(0)
    seen = set()
    for batch in datamodule.train_dataloader():
        n_j = batch.n_joints
        seen.update(batch.characters)
        assert batch.motion.shape[2] == int(n_j.max())  # padded to the batch's largest, not 143
        assert batch.motion.shape[1] == int(batch.lengths.max()) == 40
        for i, j in enumerate(n_j.tolist()):
            assert batch.joint_mask[i].sum() == j and batch.joint_mask[i, :j].all()
            assert (batch.motion[i, :, j:] == 0).all() and (batch.std[i, j:] == 1).all()
            sm = batch.spatial_mask[i]
            assert sm[:j, :j].all() and not sm[j:].any() and not sm[:, j:].any()
        assert batch.names.shape[-1] == datamodule.embedding_dim
        assert (batch.crop_start >= 0).all()
    assert len(seen) >= 3


def test_normalisation_round_trips(datamodule):
    ds = datamodule.train_set
    ref = ds.clips[0]
    raw = ds.cache.load_clip(ref.character, ref.stem)
    ds.random_crop = False
    item = ds[0]
    back = denormalize(item.motion, item.mean, item.std)
    np.testing.assert_allclose(back, raw[:40], atol=1e-4)
    x = np.random.default_rng(0).normal(size=(5, 3, 13))
    m, s = np.ones((3, 13)), np.full((3, 13), 2.0)
    np.testing.assert_allclose(denormalize(normalize(x, m, s), m, s), x, atol=1e-12)


def test_temporal_mask_window_and_tpose_row():
    mask = temporal_window_mask(torch.tensor([40, 20]), 40, window=31, tpose_row="self")
    assert mask.shape == (2, 41, 41)
    m0 = mask[0]
    assert m0[:, 0].all()  # every frame sees the T-pose token
    assert m0[0].sum() == 1  # NMB: the T-pose token sees only itself
    assert m0[20, 5] and not m0[20, 4] and m0[20, 36] and not m0[20, 37]  # 15 back, 16 ahead
    assert not mask[1, 21:].any() and not mask[1, :, 21:].any()  # padded frames
    anytop = temporal_window_mask(torch.tensor([40]), 40, tpose_row="window")
    assert anytop[0, 0, 16] and not anytop[0, 0, 18]


def test_pooled_stats():
    rng = np.random.default_rng(0)
    clips = [rng.normal(size=(30, 4, 13)) * np.arange(1, 14) for _ in range(3)]
    for c in clips:
        c[..., 12] = 0
    clips[0][:5, 2, 12] = 1
    mean, std = pooled_stats(clips)
    frames = np.concatenate(clips)
    np.testing.assert_allclose(mean, frames.mean(0))
    assert np.allclose(std[1:, 0:3], frames[:, 1:, 0:3].std(0).mean())
    assert np.allclose(std[0, 3:9], frames[:, 0, 3:9].std(0).mean())
    assert std[2, 12] == pytest.approx(frames[:, 2, 12].std()) and std[0, 12] == 1.0


def _sample(parents, t=6):
    skel = Skeleton(
        [str(i) for i in range(len(parents))], np.array(parents), np.ones((len(parents), 3))
    )
    n = len(parents)
    rng = np.random.default_rng(1)
    motion = rng.normal(size=(t, n, 13))
    motion[..., 12] = 0
    return {
        "motion": motion,
        "rest": rng.normal(size=(n, 13)),
        "names": rng.normal(size=(n, 8)),
        "mean": rng.normal(size=(n, 13)),
        "std": rng.uniform(1, 2, size=(n, 13)),
        "parents": skel.parents,
        "relations": skel.relations(),
        "distances": skel.distances(),
        "chains": skel.kinematic_chains(),
    }


def test_remove_joints_keeps_a_valid_tree():
    parents = [-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19]
    s = _sample(parents)
    s["motion"][:, 4, 12] = 1  # a foot in contact is never removed
    out = s
    for seed in range(20):
        out = remove_joints(s, np.random.default_rng(seed))
        if len(out["parents"]) < len(parents):
            break
    n = len(out["parents"])
    assert n < len(parents) and out["motion"].shape[1] == n == out["names"].shape[0]
    Skeleton([str(i) for i in range(n)], out["parents"], np.zeros((n, 3)))  # valid
    kept = [j for j in range(len(parents)) if np.isin(s["rest"][j], out["rest"]).all()]
    assert 4 in kept
    assert out["relations"].shape == (n, n)


def test_add_joint_splits_a_bone():
    s = _sample([-1, 0, 1, 2, 3])
    out = add_joint(s, np.random.default_rng(0))
    assert out["parents"].tolist() in ([-1, 0, 1, 2, 3, 4],)
    j = int(
        np.flatnonzero([not np.allclose(out["rest"][k], s["rest"][min(k, 4)]) for k in range(6)])[0]
    )
    np.testing.assert_allclose(out["motion"][:, j, 3:9], s["motion"][:, j, 3:9])
    np.testing.assert_allclose(
        out["motion"][:, j + 1, 3:9], np.broadcast_to([1, 0, 0, 0, 1, 0], (6, 6))
    )
    np.testing.assert_allclose(
        out["motion"][:, j, :3], 0.5 * (s["motion"][:, j, :3] + s["motion"][:, j - 1, :3])
    )
    np.testing.assert_allclose(out["std"][j], s["std"][j])


def test_balanced_sampler_weights_characters_equally():
    chars = ["A"] * 90 + ["B"] * 9 + ["C"]
    draws = Counter(chars[i] for i, _ in BalancedSampler(chars, seed=0))
    assert set(draws) == {"A", "B", "C"} and min(draws.values()) > 20  # C's one clip drawn too
    s0, s1 = BalancedSampler(chars, 0, 0, 2), BalancedSampler(chars, 0, 1, 2)
    assert len(s0) == 50 and list(s0) != list(s1)  # each rank draws its own share
    nj = [5 + (i % 7) * 10 for i in range(100)]
    batches = list(BucketBatchSampler(BalancedSampler(chars), nj, 10, pool=10))
    spread = np.mean([max(nj[i] for i, _ in b) - min(nj[i] for i, _ in b) for b in batches])
    assert len(batches) == 10 and spread < 30


def test_split_is_by_clip_and_keeps_every_character():
    clips = [ClipRef(c, f"{c}_{k}", 50) for c in "ABC" for k in range({"A": 10, "B": 3, "C": 1}[c])]
    train, val = split_clips(clips, 0.2, seed=0)
    assert {c.character for c in train} == {"A", "B", "C"}
    assert len(val) == 3 and not set(train) & set(val)
    assert split_clips(clips, 0.2, seed=0) == (train, val)


def test_clean_names_and_embeddings():
    assert clean_joint_name("Bip01_R_Thigh") == "Right Thigh"
    assert clean_joint_name("BN_leg_R_01") == "leg Right"
    assert clean_joint_name("jt_kubi_C") == "Neck"
    assert clean_joint_name("BN_Tai_02") == "Tail"
    assert clean_joint_name("mixamorig:LeftUpLeg") == "Left Up Leg"
    vec = MiniLMEmbedder().embed(["Right Thigh", "Left Thigh", "", "Tail"])
    assert vec.shape == (4, 384) and not vec[2].any()
    assert vec[0] @ vec[1] > vec[0] @ vec[3] + 0.3  # a real model: thighs are close
