"""Compile the cell (``models/scene.xml``) with one object attached on a free joint."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mixadv_ros.cell.objects import OBJECT_BODY, ObjectSpec, load_object_spec, scene_path

HAND_JOINTS = ("hand_x", "hand_y", "hand_z", "hand_yaw")
FINGER_JOINTS = ("finger_left", "finger_right")
PAD_GEOMS = ("pad_left", "pad_right")
GRIPPER_GEOM_GROUP = 3
OBJECT_PREFIX = "object/"  # names of the attached object's elements start with this
#: A person's second hand (``RobotCell.reseat``): a kinematic (mocap) body without geoms,
#: and a weld between it and the object that is off except while the hand holds it.
HELPER_HAND = "helper_hand"
HELPER_WELD = "helper_weld"


@dataclass(frozen=True)
class SceneParameters:
    """Physical constants that the scene file leaves open.

    Parameters
    ----------
    timestep:
        Physics step in seconds.
    grip_force:
        Force limit of each finger actuator, N: the squeeze once the fingers close.
    object_friction:
        Sliding friction coefficient of the object's geoms (pads have 1.0; MuJoCo
        takes the larger of the two).
    pad_friction:
        Sliding friction coefficient of the finger pads.
    """

    timestep: float = 0.002
    grip_force: float = 15.0
    object_friction: float = 1.0
    pad_friction: float = 1.0

    def __post_init__(self) -> None:
        for name in ("timestep", "grip_force", "object_friction", "pad_friction"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be a positive finite number, got {value}")


@dataclass(frozen=True)
class CellModel:
    """A compiled cell and the indices the episode code needs."""

    model: mujoco.MjModel
    object_name: str
    object_body: int
    object_qpos: int  # address of the free joint's 7 qpos (x y z qw qx qy qz)
    object_qvel: int
    object_geoms: np.ndarray
    hand_qpos: np.ndarray  # qpos addresses of hand_x, hand_y, hand_z, hand_yaw
    finger_qpos: np.ndarray
    finger_closed: float  # finger joint position when fully closed (nothing between)
    hand_actuators: np.ndarray
    finger_actuators: np.ndarray
    pad_geoms: np.ndarray
    grasp_site: int
    camera: int
    helper_mocap: int  # mocap index of HELPER_HAND
    helper_weld: int  # equality index of HELPER_WELD (inactive at reset)
    resting_height: float  # free-joint z that puts the object's lowest point on the table


def build_cell_model(obj: ObjectSpec, params: SceneParameters | None = None) -> CellModel:
    """Attach ``obj`` to the scene and compile.

    Raises
    ------
    ValueError
        If the object MJCF is malformed or does not compile together with the scene.
    """
    params = params or SceneParameters()
    spec = mujoco.MjSpec.from_file(str(scene_path()))
    spec.option.timestep = params.timestep
    for actuator in spec.actuators:
        if actuator.name in FINGER_JOINTS:
            actuator.forcerange = np.array([-params.grip_force, params.grip_force])
    for geom in spec.geoms:
        if geom.name in PAD_GEOMS:
            geom.friction = np.array([params.pad_friction, *geom.friction[1:]])

    object_spec = load_object_spec(obj)
    frame = spec.worldbody.add_frame()
    body = frame.attach_body(object_spec.body(OBJECT_BODY), OBJECT_PREFIX, "")
    # The file's own <freejoint/> (load_object_spec allows only that one) or a new one.
    free_joint = body.joints[0] if body.joints else body.add_freejoint()
    free_joint.name = "object_free"
    for geom in body.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        geom.friction = np.array([params.object_friction, *geom.friction[1:]])
    # Off while inactive: no geom to collide, no constraint row (the physics of every
    # other action is unchanged; test_cell_reseat.py checks it).
    spec.worldbody.add_body(name=HELPER_HAND, mocap=True, pos=[0.0, 0.0, -1.0])
    spec.add_equality(name=HELPER_WELD, type=mujoco.mjtEq.mjEQ_WELD, name1=HELPER_HAND,
                      name2=OBJECT_PREFIX + OBJECT_BODY, objtype=mujoco.mjtObj.mjOBJ_BODY,
                      active=False)
    try:
        model = spec.compile()
    except Exception as exc:
        raise ValueError(f"object {obj.name!r} does not compile with the cell: {exc}") from exc

    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)

    def aid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)

    object_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, OBJECT_PREFIX + OBJECT_BODY)
    free = jid("object_free")
    object_geoms = np.flatnonzero(model.geom_bodyid == object_body)
    if model.body_mass[object_body] <= 0.0:
        raise ValueError(f"object {obj.name!r} has no mass")
    cell = CellModel(
        model=model,
        object_name=obj.name,
        object_body=object_body,
        object_qpos=int(model.jnt_qposadr[free]),
        object_qvel=int(model.jnt_dofadr[free]),
        object_geoms=object_geoms,
        hand_qpos=np.array([model.jnt_qposadr[jid(n)] for n in HAND_JOINTS]),
        finger_qpos=np.array([model.jnt_qposadr[jid(n)] for n in FINGER_JOINTS]),
        finger_closed=float(model.jnt_range[jid(FINGER_JOINTS[0]), 1]),
        hand_actuators=np.array([aid(n) for n in HAND_JOINTS]),
        finger_actuators=np.array([aid(n) for n in FINGER_JOINTS]),
        pad_geoms=np.array(
            [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in PAD_GEOMS]
        ),
        grasp_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "grasp_centre"),
        camera=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "top"),
        helper_mocap=int(model.body_mocapid[
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, HELPER_HAND)]),
        helper_weld=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, HELPER_WELD),
        resting_height=0.0,
    )
    return _with_resting_height(cell)


def _with_resting_height(cell: CellModel) -> CellModel:
    """Measure how far the object's lowest point lies below its body frame."""
    model = cell.model
    data = mujoco.MjData(model)
    data.qpos[cell.object_qpos : cell.object_qpos + 3] = (0.0, 0.0, 1.0)
    data.qpos[cell.object_qpos + 3 : cell.object_qpos + 7] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_kinematics(model, data)
    lowest = np.inf
    corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    for g in cell.object_geoms:
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        local = centre + corners * half
        world = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
        lowest = min(lowest, float(world[:, 2].min()))
    return CellModel(**{**cell.__dict__, "resting_height": 1.0 - lowest})
