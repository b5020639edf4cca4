"""closerange: an occlusion-aware 3D obstacle octree of the space a robot can reach in the
next fraction of a second, and the minimum distance between the robot and that space."""

from closerange._core import (
    DepthCamera,
    Lattice,
    LaserScanner,
    Lidar,
    RayCaster,
    RayLabel,
    ReachabilityGrid,
    ReachableSet,
    RobotModel,
    RobotState,
    SelfFilter,
    depth_image_to_range,
    laser_scan_to_range,
    point_cloud_to_range,
    render,
)
from closerange.setup import Setup, load_default_setup, load_setup, parse_setup

__all__ = [
    "DepthCamera",
    "Lattice",
    "LaserScanner",
    "Lidar",
    "RayCaster",
    "RayLabel",
    "ReachabilityGrid",
    "ReachableSet",
    "RobotModel",
    "RobotState",
    "SelfFilter",
    "Setup",
    "depth_image_to_range",
    "laser_scan_to_range",
    "load_default_setup",
    "load_setup",
    "parse_setup",
    "point_cloud_to_range",
    "render",
]
__version__ = "0.1.0"
