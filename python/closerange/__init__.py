"""closerange: an occlusion-aware 3D obstacle octree of the space a robot can reach in the
next fraction of a second, and the minimum distance between the robot and that space.

The public names, stage by stage (SPEC §1); `closerange._core` is private.
"""

from closerange._core import Lattice
from closerange._core import RobotModel, RobotState
from closerange._core import DepthCamera, LaserScanner, Lidar
from closerange._core import depth_image_to_range, laser_scan_to_range, point_cloud_to_range
from closerange._core import RayCaster, render
from closerange._core import ReachabilityGrid, ReachableSet
from closerange._core import RayLabel, SelfFilter
from closerange._core import SensorSets, classify
from closerange._core import FusionInput, FusionResult, fuse
from closerange._core import ObstacleOctree, read_bt, write_bt, write_frame_octrees
from closerange._core import (
    DistanceResult, LinkDistance, ObstacleIndex, SeparationConfig, SeparationResult, min_distance, separation,
)
from closerange.setup import Setup, load_default_setup, load_setup, parse_setup

__all__ = [
    "Lattice",
    "RobotModel", "RobotState",
    "DepthCamera", "LaserScanner", "Lidar",
    "depth_image_to_range", "laser_scan_to_range", "point_cloud_to_range",
    "RayCaster", "render",
    "ReachabilityGrid", "ReachableSet",
    "RayLabel", "SelfFilter",
    "SensorSets", "classify",
    "FusionInput", "FusionResult", "fuse",
    "ObstacleOctree", "read_bt", "write_bt", "write_frame_octrees",
    "DistanceResult", "LinkDistance", "ObstacleIndex", "SeparationConfig", "SeparationResult", "min_distance",
    "separation",
    "Setup", "load_default_setup", "load_setup", "parse_setup",
]
__version__ = "0.1.0"
