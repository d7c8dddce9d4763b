"""The MuJoCo robot cell, without ROS: scene, objects, gripper, top camera, episodes and
ground-truth robustness maps."""

from mixadv_ros.cell.camera import TopCamera
from mixadv_ros.cell.cell import (
    CellConfig,
    Direction,
    GraspConfiguration,
    GraspFailure,
    GraspOutcome,
    ObjectPose,
    PerturbOutcome,
    RobotCell,
    SimulationError,
)
from mixadv_ros.cell.objects import PAPER_OBJECTS, ObjectSpec, builtin_objects, resolve_object
from mixadv_ros.cell.scene import SceneParameters

__all__ = [
    "PAPER_OBJECTS",
    "CellConfig",
    "Direction",
    "GraspConfiguration",
    "GraspFailure",
    "GraspOutcome",
    "ObjectPose",
    "ObjectSpec",
    "PerturbOutcome",
    "RobotCell",
    "SceneParameters",
    "SimulationError",
    "TopCamera",
    "builtin_objects",
    "resolve_object",
]
