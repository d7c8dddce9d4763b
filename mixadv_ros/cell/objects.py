"""The paper's five objects and user objects given as MJCF files.

An object file is a standalone MJCF document whose worldbody holds exactly one
top-level body, the object, whatever its name (geoms, optional inertial, child bodies
welded to it). It may carry its own ``<freejoint/>``, as mujoco_menagerie's objects do;
the cell then uses that free joint, and otherwise adds one. The object must be one rigid
body: any other joint is refused. The body frame's z = 0 should be the resting plane,
but the cell measures the lowest point itself, so any file whose body rests stably on
the table works.

MuJoCo is imported only where a file is parsed, so that a node which only needs an
object's force scale (the perturber) does not load it.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import mujoco

OBJECT_BODY = "object"  # the name the object's top-level body has once loaded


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

    The single top-level body of the worldbody is renamed ``OBJECT_BODY``; a free joint
    it carries is kept (the cell uses it instead of adding a second one).

    Raises
    ------
    ValueError
        If the file is not valid MJCF, its worldbody does not hold exactly one
        top-level body, that body has no geoms, or it carries a joint other than one
        free joint of the top-level body.
    """
    import mujoco  # here, not at the top: see the module docstring

    try:
        mj_spec = mujoco.MjSpec.from_file(str(spec.path))
    except Exception as exc:  # MuJoCo raises ValueError or its own error types
        raise ValueError(f"object {spec.name!r}: malformed MJCF in {spec.path}: {exc}") from exc
    bodies = list(mj_spec.worldbody.bodies)
    if not bodies:
        raise ValueError(f"object {spec.name!r}: {spec.path} has no body in its worldbody")
    if len(bodies) > 1:
        names = ", ".join(repr(b.name) if b.name else "(unnamed)" for b in bodies)
        raise ValueError(
            f"object {spec.name!r}: {spec.path} has {len(bodies)} top-level bodies ({names}); "
            "an object file holds exactly one top-level body, the object"
        )
    body = bodies[0]
    shown = repr(body.name) if body.name else "(unnamed)"
    if not body.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        raise ValueError(f"object {spec.name!r}: body {shown} in {spec.path} has no geoms")
    own = list(body.joints)
    keeps_free = len(own) == 1 and own[0].type == mujoco.mjtJoint.mjJNT_FREE
    joints = body.find_all(mujoco.mjtObj.mjOBJ_JOINT)
    if len(joints) > int(keeps_free):
        names = ", ".join(f"{j.name or '(unnamed)'} ({j.type.name[6:].lower()})"
                          for j in joints)
        raise ValueError(
            f"object {spec.name!r}: {spec.path} has joints the cell cannot use: {names}; "
            "the object is one rigid body with at most one free joint, on its top-level body"
        )
    body.name = OBJECT_BODY
    return mj_spec
