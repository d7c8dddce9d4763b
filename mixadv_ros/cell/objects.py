"""The paper's five objects and user objects given as MJCF files.

An object file is a standalone MJCF document whose worldbody holds one body named
``object`` (geoms, optional inertial); the cell adds its free joint. The body frame's
z = 0 should be the resting plane, but the cell measures the lowest point itself, so
any file whose body rests stably on the table works.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import mujoco

OBJECT_BODY = "object"


@dataclass(frozen=True)
class ObjectSpec:
    """An object the cell can load.

    Parameters
    ----------
    name:
        Key used by ``RobotCell.reset`` and on the command line.
    path:
        The MJCF file.
    force_scale:
        Multiplier on the second agent's base force for this object (the authors
        scaled the base force per object, since heavier or wider objects need more
        force to snatch).
    """

    name: str
    path: Path
    force_scale: float = 1.0

    def __post_init__(self) -> None:
        if not self.force_scale > 0.0:
            raise ValueError(
                f"force_scale of {self.name!r} must be positive, got {self.force_scale}"
            )


def _model_dir() -> Path:
    return Path(str(resources.files("mixadv_ros.cell") / "models"))


def scene_path() -> Path:
    """The MJCF of the cell without an object."""
    return _model_dir() / "scene.xml"


# Order and names as in the paper's tables.
PAPER_OBJECTS: tuple[str, ...] = ("bottle", "t_shape", "bar", "half_nut", "round_nut")

# Calibrated here (as the authors did per object) so that a random grasp that lifts the
# object withstands the random force about 60-75 % of the time: then the force
# separates robust from fragile grasps instead of snatching all or none of them.
_FORCE_SCALE = {
    "bottle": 2.0,
    "t_shape": 1.3,
    "bar": 1.6,
    "half_nut": 1.3,
    "round_nut": 2.0,
}


def builtin_objects() -> dict[str, ObjectSpec]:
    """The five objects of the paper, keyed by name."""
    objects_dir = _model_dir() / "objects"
    return {
        name: ObjectSpec(name, objects_dir / f"{name}.xml", _FORCE_SCALE[name])
        for name in PAPER_OBJECTS
    }


def resolve_object(name_or_path: str | Path, force_scale: float = 1.0) -> ObjectSpec:
    """Find a built-in object by name, or load a user MJCF file by path.

    Raises
    ------
    ValueError
        If the name is not a built-in object and is not an existing ``.xml`` file.
    """
    text = str(name_or_path)
    builtin = builtin_objects()
    if text in builtin:
        return builtin[text]
    path = Path(text)
    if path.suffix.lower() == ".xml" and path.is_file():
        return ObjectSpec(path.stem, path.resolve(), force_scale)
    raise ValueError(
        f"unknown object {text!r}: expected one of {sorted(builtin)} or the path of an "
        "existing MJCF (.xml) file"
    )


def load_object_spec(spec: ObjectSpec) -> mujoco.MjSpec:
    """Parse an object's MJCF and check it has exactly what the cell needs.

    Raises
    ------
    ValueError
        If the file is not valid MJCF, has no body named ``object``, the body has no
        geoms, or it already carries a joint.
    """
    try:
        mj_spec = mujoco.MjSpec.from_file(str(spec.path))
    except Exception as exc:  # MuJoCo raises ValueError or its own error types
        raise ValueError(f"object {spec.name!r}: malformed MJCF in {spec.path}: {exc}") from exc
    body = mj_spec.body(OBJECT_BODY)
    if body is None:
        raise ValueError(
            f"object {spec.name!r}: {spec.path} has no body named {OBJECT_BODY!r} in its worldbody"
        )
    if not body.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        raise ValueError(f"object {spec.name!r}: body {OBJECT_BODY!r} in {spec.path} has no geoms")
    if body.find_all(mujoco.mjtObj.mjOBJ_JOINT):
        raise ValueError(
            f"object {spec.name!r}: body {OBJECT_BODY!r} in {spec.path} must not have joints; "
            "the cell adds a free joint"
        )
    return mj_spec
