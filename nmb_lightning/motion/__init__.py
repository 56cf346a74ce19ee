"""Motion core: BVH I/O, skeletons, kinematics and the 13-feature representation.

Pure numpy/torch. The names exported here are the stable public API.
"""

from .bvh import BVHError, format_bvh, load_bvh, parse_bvh, save_bvh
from .canonical import (
    HML_AVG_BONELEN,
    SkeletonMismatchError,
    canonicalize,
    choose_rest_file,
    split_ranges,
)
from .character import Character, read_clip
from .characters import (
    FaceJointsError,
    character_info,
    foot_joints_for,
    resolve_face_joints,
    truebones_characters,
)
from .features import (
    N_FEATURES,
    extract_features,
    facing_rotations,
    local_rotations_from_features,
    positions_from_features,
    positions_from_rotations,
    root_trajectory,
)
from .fixes import fix_redundant_root
from .kinematics import forward_kinematics, forward_kinematics_torch
from .motion import Motion
from .pipeline import bvh_to_features, motion_features
from .skeleton import Skeleton

__all__ = [
    "BVHError",
    "Character",
    "FaceJointsError",
    "HML_AVG_BONELEN",
    "Motion",
    "N_FEATURES",
    "Skeleton",
    "SkeletonMismatchError",
    "bvh_to_features",
    "canonicalize",
    "character_info",
    "choose_rest_file",
    "extract_features",
    "facing_rotations",
    "fix_redundant_root",
    "foot_joints_for",
    "format_bvh",
    "forward_kinematics",
    "forward_kinematics_torch",
    "load_bvh",
    "local_rotations_from_features",
    "motion_features",
    "parse_bvh",
    "positions_from_features",
    "positions_from_rotations",
    "read_clip",
    "resolve_face_joints",
    "root_trajectory",
    "save_bvh",
    "split_ranges",
    "truebones_characters",
]
