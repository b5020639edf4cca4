"""closerange: an occlusion-aware 3D obstacle octree of the space a robot can reach in the
next fraction of a second, and the minimum distance between the robot and that space."""

from closerange._core import Lattice
from closerange._core import FusionInput, FusionResult, fuse
from closerange._core import ObstacleOctree, read_bt, write_bt, write_frame_octrees
from closerange._core import (
    DistanceResult, LinkDistance, ObstacleIndex, SeparationConfig, SeparationResult, min_distance, separation,
)

__all__ = [
    "Lattice",
    "FusionInput", "FusionResult", "fuse",
    "ObstacleOctree", "read_bt", "write_bt", "write_frame_octrees",
    "DistanceResult", "LinkDistance", "ObstacleIndex", "SeparationConfig", "SeparationResult", "min_distance",
    "separation",
]
__version__ = "0.1.0"
