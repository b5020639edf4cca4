"""closerange: an occlusion-aware 3D obstacle octree of the space a robot can reach in the
next fraction of a second, and the minimum distance between the robot and that space.

The public names, stage by stage (SPEC §1); `closerange._core` is private.
"""

from closerange._core import Box, Lattice
from closerange._core import RobotModel, RobotState
from closerange._core import DepthCamera, InvalidPolicy, LaserScanner, Lidar, NoiseModel, Sensor
from closerange._core import depth_image_to_range, laser_scan_to_range, point_cloud_to_range
from closerange._core import RayCaster, render
from closerange._core import ReachabilityGrid, ReachableSet
from closerange._core import RayLabel, SelfFilter
from closerange._core import FreeSpace, Method, SensorSets, classify
from closerange._core import FusionInput, FusionResult, fuse
from closerange._core import ObstacleOctree, read_bt, write_bt, write_frame_octrees
from closerange._core import (
    DistanceKind, DistanceResult, LinkDistance, ObstacleIndex, SeparationConfig, SeparationResult, min_distance, separation,
)
from closerange.setup import Setup, load_default_setup, load_setup, parse_setup
from closerange.errors import CloserangeError, MessageRejected
from closerange.monitor import Monitor

__all__ = [
    "Box", "Lattice",
    "RobotModel", "RobotState",
    "DepthCamera", "InvalidPolicy", "LaserScanner", "Lidar", "NoiseModel", "Sensor",
    "depth_image_to_range", "laser_scan_to_range", "point_cloud_to_range",
    "RayCaster", "render",
    "ReachabilityGrid", "ReachableSet",
    "RayLabel", "SelfFilter",
    "FreeSpace", "Method", "SensorSets", "classify",
    "FusionInput", "FusionResult", "fuse",
    "ObstacleOctree", "read_bt", "write_bt", "write_frame_octrees",
    "DistanceKind", "DistanceResult", "LinkDistance", "ObstacleIndex", "SeparationConfig", "SeparationResult", "min_distance",
    "separation",
    "Setup", "load_default_setup", "load_setup", "parse_setup",
    "CloserangeError", "MessageRejected",
    "Monitor",
]
__version__ = "0.1.0"
