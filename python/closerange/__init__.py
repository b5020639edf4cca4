"""closerange: an occlusion-aware 3D obstacle octree of the space a robot can reach in the
next fraction of a second, and the minimum distance between the robot and that space."""

from closerange._core import Lattice, RobotModel, RobotState
from closerange.setup import Setup, load_default_setup, load_setup, parse_setup

__all__ = [
    "Lattice",
    "RobotModel",
    "RobotState",
    "Setup",
    "load_default_setup",
    "load_setup",
    "parse_setup",
]
__version__ = "0.1.0"
