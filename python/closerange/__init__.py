"""closerange: an occlusion-aware 3D obstacle octree of the space a robot can reach in the
next fraction of a second, and the minimum distance between the robot and that space."""

from closerange._core import Lattice, ReachabilityGrid, ReachableSet

__all__ = ["Lattice", "ReachabilityGrid", "ReachableSet"]
__version__ = "0.1.0"
