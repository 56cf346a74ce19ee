"""The ``Motion`` record: a skeleton plus per-frame local transforms, as read from a BVH."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .kinematics import forward_kinematics
from .skeleton import Skeleton

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")


def rotation_order(channels: tuple[str, ...]) -> str:
    """The Euler order of a channel layout, e.g. ``('Xposition', …, 'Zrotation', 'Xrotation',
    'Yrotation') -> 'ZXY'``; empty when the joint has no rotation channel."""
    return "".join(c[0].upper() for c in channels if c in ROTATION_CHANNELS)


@dataclass(eq=False)
class Motion:
    """One clip on one skeleton.

    Attributes:
        names: joint names (J,), unique.
        parents: parent index per joint (J,), root = -1 at index 0, parents before children.
        offsets: rest offsets (J, 3) from the file's OFFSET lines.
        channels: per-joint channel layout as written in the file (empty for End-Site joints).
        rotations: local rotation matrices (F, J, 3, 3); identity where a joint has no rotation.
        translations: local translations (F, J, 3): position channels where a joint has them,
            its offset elsewhere. Row 0 is the root's global position.
        frame_time: seconds per frame.
        source: where the clip came from (a path), for messages.
    """

    names: list[str]
    parents: np.ndarray
    offsets: np.ndarray
    channels: list[tuple[str, ...]]
    rotations: np.ndarray
    translations: np.ndarray
    frame_time: float
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        self.names = list(self.names)
        self.channels = [tuple(c) for c in self.channels]
        self.parents = np.asarray(self.parents, dtype=np.int64)
        self.offsets = np.asarray(self.offsets, dtype=np.float64)
        self.rotations = np.asarray(self.rotations, dtype=np.float64)
        self.translations = np.asarray(self.translations, dtype=np.float64)
        n = len(self.names)
        f = self.rotations.shape[0] if self.rotations.ndim == 4 else -1
        if (
            len(self.channels) != n
            or self.rotations.shape != (f, n, 3, 3)
            or (self.translations.shape != (f, n, 3))
        ):
            raise ValueError(
                f"motion arrays disagree: {n} joints, {len(self.channels)} channel layouts, "
                f"rotations {self.rotations.shape}, translations {self.translations.shape}"
            )
        if len(set(self.names)) != n:
            raise ValueError("joint names must be unique")
        Skeleton(tuple(self.names), self.parents, self.offsets)  # validates the tree

    # --- views --------------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return self.rotations.shape[0]

    @property
    def n_joints(self) -> int:
        return len(self.names)

    @property
    def root_translation(self) -> np.ndarray:
        """Root position per frame (F, 3)."""
        return self.translations[:, 0]

    @cached_property
    def skeleton(self) -> Skeleton:
        return Skeleton(tuple(self.names), self.parents, self.offsets)

    def global_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """Global rotations (F, J, 3, 3) and positions (F, J, 3) by forward kinematics."""
        return forward_kinematics(self.rotations, self.translations, self.parents)

    def global_positions(self) -> np.ndarray:
        """Global joint positions (F, J, 3)."""
        return self.global_transforms()[1]

    # --- edits (all return new records) ---------------------------------------------------------
    def replace(self, **changes) -> Motion:
        return dataclasses.replace(self, **changes)

    def slice(self, start: int, stop: int) -> Motion:
        """Frames [start, stop)."""
        return self.replace(
            rotations=self.rotations[start:stop].copy(),
            translations=self.translations[start:stop].copy(),
        )
