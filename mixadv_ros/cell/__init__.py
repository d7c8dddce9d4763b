"""The MuJoCo robot cell, without ROS: scene, objects, gripper, top camera, episodes and
ground-truth robustness maps."""

import importlib
from typing import Any

# Exported names and the module that defines each. They are imported on first use (PEP
# 562), so that ``import mixadv_ros.cell.forces`` does not load MuJoCo through this file.
_HOMES = {
    "TopCamera": "camera",
    "CellConfig": "cell",
    "Direction": "forces",
    "GraspPose": "camera",
    "GraspFailure": "cell",
    "GraspOutcome": "cell",
    "ObjectPose": "cell",
    "PerturbOutcome": "cell",
    "RobotCell": "cell",
    "SimulationError": "cell",
    "PAPER_OBJECTS": "objects",
    "ObjectSpec": "objects",
    "builtin_objects": "objects",
    "resolve_object": "objects",
    "SceneParameters": "scene",
}


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


__all__ = [
    "PAPER_OBJECTS",
    "CellConfig",
    "Direction",
    "GraspPose",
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
