"""Batching mixed skeletons: pad joints to the largest skeleton *in the batch* and frames to the
longest crop, with the masks of spec A.8 (joint validity, frame validity, windowed temporal
attention with the T-pose token at index 0)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import torch


@dataclass(eq=False)
class Sample:
    """One clip crop as :func:`collate_motion` batches it (before padding): motion (T, J, 13)
    and rest (J, 13) z-scored with the character's mean, std (J, 13); names (J, D);
    relations, distances (J, J) int64; where the crop starts in its clip; names for messages
    (``source``: the file or cache entry, when known). Made by
    :func:`~nmb_lightning.data.dataset.model_sample` for training and inference alike."""

    motion: np.ndarray
    rest: np.ndarray
    names: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    relations: np.ndarray
    distances: np.ndarray
    crop_start: int = 0
    character: str = ""
    clip: str = ""
    source: str | None = None


@dataclass(eq=False)
class Conditions:
    """The skeleton conditions the networks read (``cond`` of the model's forward), shapes as
    in :class:`MotionBatch`; ``shared`` holds the masks and codes that every layer and every
    sampling step of one batch reuses (``model.attention.shared``)."""

    rest: torch.Tensor
    names: torch.Tensor
    relations: torch.Tensor
    distances: torch.Tensor
    joint_mask: torch.Tensor
    temporal_mask: torch.Tensor
    crop_start: torch.Tensor
    shared: dict = field(default_factory=dict, repr=False)

    def replace(self, **changes: torch.Tensor) -> Conditions:
        """Other conditions (a new batch shape, another crop): nothing shared is kept."""
        return dataclasses.replace(self, **changes, shared={})


@dataclass
class MotionBatch:
    """A padded batch. Shapes: B samples, T frames, J joints, D name-embedding size.

    motion (B, T, J, 13) normalised features; rest (B, J, 13) normalised rest pose;
    names (B, J, D); relations, distances (B, J, J) int64; mean, std (B, J, 13) for
    de-normalising (padding: mean 0, std 1); joint_mask (B, J) and frame_mask (B, T) bool;
    lengths, n_joints, crop_start (B,); temporal_mask (B, T+1, T+1) bool (True = may attend),
    index 0 is the T-pose token; characters, clips: names for messages.
    """

    motion: torch.Tensor
    rest: torch.Tensor
    names: torch.Tensor
    relations: torch.Tensor
    distances: torch.Tensor
    mean: torch.Tensor
    std: torch.Tensor
    joint_mask: torch.Tensor
    frame_mask: torch.Tensor
    lengths: torch.Tensor
    n_joints: torch.Tensor
    crop_start: torch.Tensor
    temporal_mask: torch.Tensor
    characters: list[str] = field(default_factory=list)
    clips: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return self.motion.shape[0]

    def condition(self) -> Conditions:
        """The skeleton conditions the networks read (``cond`` of the model's forward)."""
        return Conditions(
            self.rest,
            self.names,
            self.relations,
            self.distances,
            self.joint_mask,
            self.temporal_mask,
            self.crop_start,
        )

    @property
    def spatial_mask(self) -> torch.Tensor:
        """(B, J, J) bool: both joints real."""
        return self.joint_mask[:, :, None] & self.joint_mask[:, None, :]


def temporal_window_mask(
    lengths: torch.Tensor, n_frames: int, window: int = 31, tpose_row: str = "self"
) -> torch.Tensor:
    """(B, T+1, T+1) bool; row i attends columns [i-m, i+m+1] (m = window // 2, so 15 back and
    16 forward as in the reference), every row sees the T-pose column 0, padded frames see
    nothing real. ``tpose_row``: "self" (NMB: the T-pose token attends only itself) or
    "window" (AnyTop: the T-pose row uses the window too)."""
    if tpose_row not in ("self", "window"):
        raise ValueError(f"tpose_row must be 'self' or 'window', got {tpose_row!r}")
    m = window // 2
    idx = torch.arange(n_frames + 1)
    rel = idx[None, :] - idx[:, None]
    allowed = (rel >= -m) & (rel <= m + 1)
    allowed[:, 0] = True
    if tpose_row == "self":
        allowed[0] = False
        allowed[0, 0] = True
    valid = idx[None, :] <= lengths[:, None]  # (B, T+1): T-pose + real frames
    return allowed[None] & valid[:, :, None] & valid[:, None, :]


def collate_motion(samples: list[Sample], window: int = 31, tpose_row: str = "self") -> MotionBatch:
    """Stack samples (of :class:`~nmb_lightning.data.dataset.MotionDataset`, or of blending's
    subjects) into a batch."""
    b = len(samples)
    n_j = max(s.motion.shape[1] for s in samples)
    n_t = max(s.motion.shape[0] for s in samples)
    dim = samples[0].names.shape[-1]
    motion = torch.zeros(b, n_t, n_j, 13)
    rest = torch.zeros(b, n_j, 13)
    names = torch.zeros(b, n_j, dim)
    relations = torch.zeros(b, n_j, n_j, dtype=torch.long)
    distances = torch.zeros(b, n_j, n_j, dtype=torch.long)
    mean = torch.zeros(b, n_j, 13)
    std = torch.ones(b, n_j, 13)
    joint_mask = torch.zeros(b, n_j, dtype=torch.bool)
    frame_mask = torch.zeros(b, n_t, dtype=torch.bool)
    lengths = torch.zeros(b, dtype=torch.long)
    n_joints = torch.zeros(b, dtype=torch.long)
    crop_start = torch.zeros(b, dtype=torch.long)
    for i, s in enumerate(samples):
        t, j = s.motion.shape[:2]
        motion[i, :t, :j] = torch.as_tensor(s.motion)
        rest[i, :j] = torch.as_tensor(s.rest)
        names[i, :j] = torch.as_tensor(s.names)
        relations[i, :j, :j] = torch.as_tensor(s.relations)
        distances[i, :j, :j] = torch.as_tensor(s.distances)
        mean[i, :j] = torch.as_tensor(s.mean)
        std[i, :j] = torch.as_tensor(s.std)
        joint_mask[i, :j] = True
        frame_mask[i, :t] = True
        lengths[i], n_joints[i], crop_start[i] = t, j, s.crop_start
    return MotionBatch(
        motion,
        rest,
        names,
        relations,
        distances,
        mean,
        std,
        joint_mask,
        frame_mask,
        lengths,
        n_joints,
        crop_start,
        temporal_window_mask(lengths, n_t, window, tpose_row),
        [s.character for s in samples],
        [s.clip for s in samples],
    )
