"""The scene simulator (SPEC §3.3 `closerange simulate`): a scene file of static objects,
walking and reaching people and robot trajectories, rendered for every sensor of a setup
and written as a ROS 2 bag with exact ground truth. It stands in for the paper's Gazebo set-up."""

from closerange.sim.scene import Scene, default_scene_path, load_scene
from closerange.sim.simulator import (
    LABEL_FLOOR,
    LABEL_NONE,
    LABEL_PERSON,
    LABEL_ROBOT,
    LABEL_STATIC,
    SimulationSummary,
    Simulator,
    simulate,
)

__all__ = [
    "LABEL_FLOOR",
    "LABEL_NONE",
    "LABEL_PERSON",
    "LABEL_ROBOT",
    "LABEL_STATIC",
    "Scene",
    "SimulationSummary",
    "Simulator",
    "default_scene_path",
    "load_scene",
    "simulate",
]
