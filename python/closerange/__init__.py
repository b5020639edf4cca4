"""closerange: an occlusion-aware 3D obstacle octree of the space a robot can reach in the
next fraction of a second, and the minimum distance between the robot and that space."""

from closerange._core import Lattice
from closerange._core import (
    DepthCamera,
    LaserScanner,
    Lidar,
    RayCaster,
    RayLabel,
    SelfFilter,
    depth_image_to_range,
    laser_scan_to_range,
    point_cloud_to_range,
    render,
)

__all__ = [
    "Lattice",
    "DepthCamera",
    "LaserScanner",
    "Lidar",
    "RayCaster",
    "RayLabel",
    "SelfFilter",
    "depth_image_to_range",
    "laser_scan_to_range",
    "point_cloud_to_range",
    "render",
]
__version__ = "0.1.0"
