"""The robot cell's episode API: reset -> grasp -> perturb, decided by MuJoCo physics.

An episode follows the paper's game (Sec. IV): the robot observes the state image s,
executes a top-down grasp a^R = (x, y, theta) and observes s+ (object lifted or not);
if it holds the object, the second agent applies a force a^A for a while and the robot
observes s++. Whether the grasp lifts and whether the object withstands the force
follow from contacts, friction and the force-limited fingers; the cell never decides
an outcome geometrically.
"""

from __future__ import annotations

import enum
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from mixadv_ros.cell.camera import GraspPose, TopCamera
from mixadv_ros.cell.forces import Direction  # defined without MuJoCo; re-exported
from mixadv_ros.cell.objects import ObjectSpec, resolve_object
from mixadv_ros.cell.scene import (
    GRIPPER_GEOM_GROUP,
    HAND_JOINTS,
    CellModel,
    SceneParameters,
    build_cell_model,
)

log = logging.getLogger(__name__)


def force_vector(force: Direction | str | int | Sequence[float],
                 magnitude: float | None = None) -> np.ndarray:
    """The world force (fx, fy, 0) in N of a direction and magnitude, or of a horizontal
    force vector given as (fx, fy) or (fx, fy, 0) with ``magnitude=None``.

    Raises
    ------
    ValueError
        For an unknown direction, a missing or extra magnitude, a vertical component,
        or a value that is not finite (or a negative magnitude).
    """
    if isinstance(force, (Direction, str, int, np.integer)) and not isinstance(force, bool):
        direction = Direction.parse(force)
        if not (isinstance(magnitude, (int, float, np.number)) and not isinstance(magnitude, bool)
                and np.isfinite(magnitude)):
            raise ValueError(f"force magnitude must be a finite number, got {magnitude!r}")
        if magnitude < 0:
            raise ValueError(f"force magnitude must be >= 0, got {magnitude}")
        return direction.vector * float(magnitude)
    if magnitude is not None:
        raise ValueError("a force vector carries its own magnitude: pass magnitude=None")
    try:
        vector = np.asarray(force, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"force must be a direction or a vector (fx, fy), got {force!r}") \
            from error
    if vector.shape == (2,):
        vector = np.array([vector[0], vector[1], 0.0])
    if vector.shape != (3,):
        raise ValueError(f"force vector must be (fx, fy) or (fx, fy, 0), got shape "
                         f"{vector.shape}")
    if not np.isfinite(vector).all():
        raise ValueError(f"force vector must be finite, got {vector.tolist()}")
    if abs(vector[2]) > 1e-9:
        raise ValueError(f"the force must be horizontal (fz = 0), got fz = {vector[2]}")
    return vector


class GraspFailure(enum.Enum):
    """Why a grasp did not lift the object (``None`` on success)."""

    MISSED = "missed"  # fingers closed on nothing
    SLIPPED = "slipped"  # closed on the object, but it stayed behind during the lift


class SimulationError(RuntimeError):
    """MuJoCo went unstable (NaN/Inf or huge accelerations): the episode is invalid.

    Callers reset and never learn from such an episode.
    """


@dataclass(frozen=True)
class ObjectPose:
    """Planar pose of the object's body frame on the table: metres and radians."""

    x: float
    y: float
    z: float
    yaw: float


@dataclass(frozen=True)
class GraspOutcome:
    """Result of ``RobotCell.grasp``: pre-success and the lifted image s+."""

    pre_success: bool
    failure: GraspFailure | None
    image: np.ndarray | None  # s+ (None when rendering is off)
    held_configuration: GraspPose | None  # a^{R+}: what the gripper holds, in s+
    lift: float  # how far the object was raised, metres


@dataclass(frozen=True)
class PerturbOutcome:
    """Result of ``RobotCell.perturb``: whether the grasp withstood the force, and s++."""

    withstood: bool  # post-success: the object is still held after the force
    image: np.ndarray | None  # s++ (None when rendering is off)
    held_configuration: GraspPose | None  # a^{R+} in s++ (None if snatched)
    force: np.ndarray  # the applied force vector in world coordinates, N


@dataclass(frozen=True)
class CellSnapshot:
    """The whole state of a cell at one instant (``RobotCell.snapshot``): the MuJoCo
    data and the episode's bookkeeping. Restoring it and stepping on gives bit for bit
    what stepping on from that instant would have given."""

    model: object  # the CellModel the data belongs to
    data: mujoco.MjData
    initial_pose: object
    holding: bool
    grasped: bool


@dataclass(frozen=True)
class CellConfig:
    """Everything that shapes an episode. Defaults follow the paper and the authors' code.

    Times are seconds, lengths metres, forces newtons.
    """

    scene: SceneParameters = field(default_factory=SceneParameters)
    image_size: int = 285  # square state image, as the paper's 285x285 maps
    camera_height: float = 2.0  # a high camera keeps the lifted object's scale change small
    field_of_view: float = 0.5  # table width seen by the camera
    position_range: float = 0.03  # object centre uniform in +-range (x and y)
    yaw_range: float = math.pi / 4  # object yaw uniform in +-range (authors: +-45 deg)
    grasp_plane: float = 0.02  # a grasp pixel is mapped onto this plane (objects' mid-height)
    approach_height: float = 0.10  # pad tips start this high above the table
    grasp_height: float = 0.004  # pad tips stop this high above the table
    lift_target: float = 0.36  # hand raise of the lift
    lift_height: float = 0.30  # a lift counts when the object is raised more than this
    descend_time: float = 0.2
    close_time: float = 0.2
    squeeze_time: float = 0.1
    lift_time: float = 0.6
    # s+ is rendered settle_time after the lift and s++ post_force_time after the push:
    # the object swings and pitches in the fingers after either, and the CNN's reward of
    # an unchanged grasp (zero push) varies with that motion: sd of R(s+') - R(s+) per
    # vote sample on the bar prior 0.060 at 0.15 s, 0.032 at 0.4 s, 0.021 at 0.8 s,
    # 0.0066 at 1.5 s (90 episodes each). At 1.0 s the noise is a third of 0.15 s's, below
    # the change a held attack makes; both images are taken at the same rest (symmetric).
    settle_time: float = 1.0
    force_duration: float = 0.4  # authors: force applied for ~0.4 s
    post_force_time: float = 1.0
    control_substeps: int = 5  # physics steps between set-point updates
    render_gripper: bool = False  # draw the gripper in state images (it occludes the object)

    def __post_init__(self) -> None:
        positive = (
            "image_size camera_height field_of_view approach_height grasp_height lift_target "
            "lift_height descend_time close_time squeeze_time lift_time settle_time "
            "force_duration post_force_time control_substeps"
        ).split()
        for name in positive:
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"CellConfig.{name} must be positive and finite, got {value}")
        for name in ("position_range", "yaw_range", "post_force_time"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"CellConfig.{name} must be >= 0, got {getattr(self, name)}")
        if self.lift_height >= self.lift_target:
            raise ValueError(
                f"lift_height ({self.lift_height}) must be below lift_target ({self.lift_target})"
            )
        if self.grasp_height >= self.approach_height:
            raise ValueError("grasp_height must be below approach_height")
        if self.lift_target + 0.2 >= self.camera_height:
            raise ValueError("camera_height must clear the lifted object by 0.2 m")

    @classmethod
    def from_dict(cls, values: dict) -> CellConfig:
        """Build from a mapping (e.g. the ``cell:`` section of ``config/cell.yaml``).

        Raises
        ------
        ValueError
            On an unknown key or a bad value.
        """
        values = dict(values)
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown CellConfig keys {unknown}; known: {sorted(known)}")
        scene = values.pop("scene", None)
        if isinstance(scene, dict):
            scene_known = set(SceneParameters.__dataclass_fields__)
            if set(scene) - scene_known:
                raise ValueError(f"unknown scene keys {sorted(set(scene) - scene_known)}")
            values["scene"] = SceneParameters(**scene)
        return cls(**values)

    @property
    def fovy_deg(self) -> float:
        return math.degrees(2.0 * math.atan(0.5 * self.field_of_view / self.camera_height))


def lifted_magnification(config: CellConfig) -> float:
    """How much larger a lifted object looks than on the table: the top camera's
    distance to the grasp plane on the table over that after the lift,
    (H - grasp_plane) / (H - grasp_plane - lift_target). The robot knows it from its own
    hand height."""
    table = config.camera_height - config.grasp_plane
    return table / (table - config.lift_target)


#: ``RobotCell.slide(level=True)``: the levelling hand's natural frequency (rad/s), the
#: lever (m) that caps its torque at the object's weight x LEVEL_ARM, and how long (s) it
#: keeps holding the object upright after the slide stops.
LEVEL_RATE, LEVEL_ARM, LEVEL_HOLD = 20.0, 0.10, 0.3
#: ``RobotCell.reseat``: the share of the lever arm left when the hand is done, the speed
#: (m/s) at which it slides the object through the fingers, and how long (s) it holds the
#: object still before it lets go. Fixed before any protocol run with the reseat help.
RESEAT_KEEP, RESEAT_SPEED, RESEAT_HOLD = 0.25, 0.03, 0.2
#: ``RobotCell.pull_through``: how far (m) the attacking hand pulls the object through the
#: fingers. Chosen on the agents' physics alone, before any learner ran against it: of
#: 2, 3 and 4 cm, the pull that left held grasps least robust (true robustness of lifted
#: random grasps, docs/results/pull_screen/).
PULL_SHIFT = 0.04


def _check_hand_settings(what: str, **values: float) -> None:
    """The second hand's settings: ``speed`` a finite number > 0, every other one a finite
    number >= 0; raises ``ValueError`` naming ``what`` and the setting."""
    for name, value in values.items():
        positive = name == "speed"
        if not (isinstance(value, (int, float, np.number)) and np.isfinite(value)
                and (value > 0 if positive else value >= 0)):
            raise ValueError(f"{what} {name} must be a finite number "
                             f"{'> 0' if positive else '>= 0'}, got {value!r}")


def _upright(quat: np.ndarray) -> np.ndarray:
    """The orientation nearest ``quat`` (w, x, y, z) with the body's up axis vertical: the
    shortest turn that sets it upright, so the yaw is kept (objects rest with their body z
    axis up)."""
    frame = np.zeros(9)
    mujoco.mju_quat2Mat(frame, quat)
    up = frame.reshape(3, 3)[:, 2]
    axis = np.cross(up, (0.0, 0.0, 1.0))
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12:  # upright already (or upside down: no shortest turn; left as is)
        return np.array(quat, float)
    turn = np.zeros(4)
    mujoco.mju_axisAngle2Quat(turn, axis / norm, math.atan2(norm, float(up[2])))
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, turn, np.asarray(quat, float))
    return out


def _slerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation between unit quaternions a (s = 0) and b (s = 1)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    dot = float(a @ b)
    if dot < 0.0:
        b, dot = -b, -dot
    angle = math.acos(min(1.0, dot))
    if angle < 1e-9:
        return a.copy()
    out = (math.sin((1.0 - s) * angle) * a + math.sin(s * angle) * b) / math.sin(angle)
    return out / np.linalg.norm(out)


def _ease(s: float) -> float:
    """Smooth 0 -> 1 profile (zero velocity at both ends): stiff position actuators
    driven by step set-points would shake the object out of the fingers."""
    s = min(max(s, 0.0), 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * s)


@dataclass(frozen=True)
class _HandSweep:
    """The hand's geoms at the grasp height, in the hand's frame at yaw 0."""

    path: np.ndarray  # (n, steps, 2) horizontal centres along the closing stroke
    radius: np.ndarray  # (n,) horizontal radius of each geom's box, plus contact margin
    bottom: np.ndarray  # (n,) lowest z of each geom, less contact margin
    step: float  # largest distance between two consecutive points of a path, m


def _box_corners(model: mujoco.MjModel, data: mujoco.MjData, geoms: np.ndarray) -> np.ndarray:
    """World corners (n, 8, 3) of each geom's bounding box (``geom_aabb``, geom frame)."""
    aabb = model.geom_aabb[geoms]  # (n, 6): centre, half sizes
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    local = aabb[:, None, :3] + signs[None] * aabb[:, None, 3:]
    rotation = data.geom_xmat[geoms].reshape(-1, 3, 3)
    return np.einsum("nij,nkj->nki", rotation, local) + data.geom_xpos[geoms][:, None, :]


def _world_boxes(model: mujoco.MjModel, data: mujoco.MjData, geoms: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned boxes (low, high), (n, 3) each, around each geom's bounding box."""
    corners = _box_corners(model, data, geoms)
    return corners.min(axis=1), corners.max(axis=1)


class RobotCell:
    """A MuJoCo robot cell with one object, a floating parallel-jaw gripper and a top camera.

    Parameters
    ----------
    config:
        Episode constants; see ``CellConfig``.
    render:
        Whether ``reset``/``grasp``/``perturb`` return images. Off for ground-truth
        maps and benchmarks, where only outcomes matter.
    """

    def __init__(self, config: CellConfig | None = None, render: bool = True) -> None:
        self.config = config or CellConfig()
        self.render_enabled = render
        self.camera = TopCamera(
            self.config.image_size, self.config.image_size, self.config.fovy_deg,
            self.config.camera_height,
        )
        self._models: dict[str, CellModel] = {}
        self._sweeps: dict[int, _HandSweep] = {}
        self._cell: CellModel | None = None
        self._data: mujoco.MjData | None = None
        self._renderer: mujoco.Renderer | None = None
        self._scene_option = mujoco.MjvOption()
        self._scene_option.geomgroup[GRIPPER_GEOM_GROUP] = int(self.config.render_gripper)
        self._initial_pose: ObjectPose | None = None
        self._holding = False
        self._grasped = False

    # ----------------------------------------------------------------- set-up
    def load(self, obj: str | ObjectSpec) -> CellModel:
        """Compile (once, then cached) the cell with ``obj``: a built-in name, an MJCF path
        or an ``ObjectSpec``."""
        spec = obj if isinstance(obj, ObjectSpec) else resolve_object(obj)
        key = str(spec.path)
        if key not in self._models:
            cell = build_cell_model(spec, self.config.scene)
            model = cell.model
            model.cam_pos[cell.camera] = (0.0, 0.0, self.config.camera_height)
            model.cam_fovy[cell.camera] = self.config.fovy_deg
            model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.config.image_size)
            model.vis.global_.offheight = max(model.vis.global_.offheight, self.config.image_size)
            self._models[key] = cell
        return self._models[key]

    @property
    def model(self) -> mujoco.MjModel:
        return self._require_reset().model

    @property
    def data(self) -> mujoco.MjData:
        self._require_reset()
        return self._data

    def reset(self, obj: str | ObjectSpec, seed: int | np.random.Generator | None = None,
              pose: ObjectPose | None = None) -> np.ndarray | None:
        """Start an episode: place ``obj`` at a random pose (or ``pose``) and return s.

        Parameters
        ----------
        obj:
            Built-in object name (see ``PAPER_OBJECTS``), MJCF path, or ``ObjectSpec``.
        seed:
            Seed or generator for the object's pose (position in +-position_range,
            yaw in +-yaw_range).
        pose:
            Explicit pose instead of a random one (z is ignored: the object rests on
            the table).

        Returns
        -------
        The state image s (H x W x 3 uint8), or ``None`` when rendering is off.
        """
        cell = self.load(obj)
        if self._cell is not cell:
            self._cell = cell
            self._data = mujoco.MjData(cell.model)
            if self._renderer is not None:
                self._renderer.close()
                self._renderer = None
        if pose is None:
            rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
            c = self.config
            x, y = rng.uniform(-c.position_range, c.position_range, size=2)
            yaw = rng.uniform(-c.yaw_range, c.yaw_range)
        else:
            values = (pose.x, pose.y, pose.yaw)
            if not all(np.isfinite(values)):
                raise ValueError(f"object pose must be finite, got {pose}")
            x, y, yaw = values
        data = self._data
        mujoco.mj_resetData(cell.model, data)
        q = cell.object_qpos
        data.qpos[q : q + 3] = (x, y, cell.resting_height + 1e-4)
        data.qpos[q + 3 : q + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        self._park_gripper()
        mujoco.mj_forward(cell.model, data)
        self._run(0.05)  # let the contacts settle
        self._initial_pose = self.object_pose()
        self._holding = False
        self._grasped = False
        return self._render()

    # --------------------------------------------------------------- episode
    def grasp(self, u: float, v: float, theta: float) -> GraspOutcome:
        """Execute a top-down grasp centred at pixel (u, v), closing axis at ``theta``.

        The hand descends over the point, closes its force-limited fingers, and lifts.
        Pre-success means the object was raised more than ``lift_height`` and is
        between both fingers.

        Raises
        ------
        ValueError
            If (u, v, theta) is not finite or the centre lies outside the image.
        RuntimeError
            If called twice in an episode or before ``reset``.
        SimulationError
            If the physics went unstable (the episode is invalid).
        """
        cell = self._require_reset()
        if self._grasped:
            raise RuntimeError("grasp() was already called in this episode; reset() first")
        values = (u, v, theta)
        if not all(isinstance(x, (int, float, np.number)) and np.isfinite(x) for x in values):
            raise ValueError(f"grasp (u, v, theta) must be finite numbers, got {values}")
        if not self.camera.contains(u, v):
            raise ValueError(
                f"grasp centre ({u:.1f}, {v:.1f}) px is outside the workspace image "
                f"[0, {self.camera.width - 1}] x [0, {self.camera.height_px - 1}]"
            )
        self._grasped = True
        c = self.config
        theta = float(theta) % math.pi
        x, y = self.camera.pixel_to_world(u, v, c.grasp_plane)
        data = self._data

        hand = np.array([x, y, c.approach_height, theta])
        data.qpos[cell.hand_qpos] = hand
        data.qvel[:] = 0.0
        data.ctrl[cell.hand_actuators] = hand
        data.ctrl[cell.finger_actuators] = 0.0
        mujoco.mj_forward(cell.model, data)

        z_down = c.grasp_height
        self._run(c.descend_time, hand_z=(c.approach_height, z_down))
        closed = cell.finger_closed
        self._run(c.close_time, fingers=(0.0, closed))
        self._run(c.squeeze_time)
        if np.all(data.qpos[cell.finger_qpos] > closed - 1.5e-3):
            self._check_stable("closing")
            return GraspOutcome(False, GraspFailure.MISSED, self._render(), None, self._lift())
        self._run(c.lift_time, hand_z=(z_down, c.lift_target), abort_if_dropped=True)
        self._run(c.settle_time, abort_if_dropped=True)
        self._check_stable("lift")
        self._holding = self._is_held()
        if not self._holding:
            return GraspOutcome(False, GraspFailure.SLIPPED, self._render(), None, self._lift())
        return GraspOutcome(True, None, self._render(), self.held_configuration(), self._lift())

    def perturb(self, force: Direction | str | int | Sequence[float],
                magnitude: float | None = None, duration: float | None = None,
                point: Sequence[float] | None = None) -> PerturbOutcome:
        """The second agent's action a^A: push the held object with a constant force.

        ``force`` is either one of the paper's four directions (with ``magnitude`` in N)
        or any horizontal force vector (fx, fy) or (fx, fy, 0) in world N, as a person
        or a teleop device gives it (``magnitude`` must then be None). The force acts on
        the object's centre of mass (``xfrc_applied``) or, with ``point`` (world x, y, z
        in metres, a point of the object at the start of the push), at that material
        point of the object: the point moves with the object and the force's torque about
        the centre of mass is recomputed at every control step. It acts for ``duration``
        seconds (default ``force_duration``); then the cell waits ``post_force_time``
        and checks whether the object is still held.

        Raises
        ------
        ValueError
            For an unknown direction, a force that is not horizontal, or a magnitude,
            force, duration or point that is negative (magnitude, duration) or not finite.
        RuntimeError
            If no object is held.
        SimulationError
            If the physics went unstable (the episode is invalid).
        """
        cell = self._require_reset()
        vector = force_vector(force, magnitude)
        duration = self.config.force_duration if duration is None else duration
        if not (isinstance(duration, (int, float, np.number)) and np.isfinite(duration)
                and duration >= 0):
            raise ValueError(f"force duration must be a finite number >= 0, got {duration!r}")
        local_point = None
        if point is not None:
            p = np.asarray(point, dtype=float)
            if p.shape != (3,) or not np.isfinite(p).all():
                raise ValueError(f"force point must be three finite world coordinates, got "
                                 f"{point!r}")
        if not self._holding:
            raise RuntimeError("perturb() needs a held object: the last grasp did not lift it")
        data = self._data
        body = cell.object_body
        if point is not None:
            rot = data.xmat[body].reshape(3, 3)
            local_point = rot.T @ (p - data.xpos[body])

        def apply() -> None:
            data.xfrc_applied[body, :3] = vector
            if local_point is not None:
                world = data.xpos[body] + data.xmat[body].reshape(3, 3) @ local_point
                data.xfrc_applied[body, 3:] = np.cross(world - data.xipos[body], vector)

        return self._push(duration, apply, lambda: vector)

    def _push(self, duration: float, apply: Callable[[], None],
              applied: Callable[[], np.ndarray]) -> PerturbOutcome:
        """Step ``duration`` s with ``apply`` setting the object's external force before
        every control step, release it, wait ``post_force_time`` and check the grasp;
        ``applied()`` is the force the outcome reports."""
        self._run(duration, abort_if_dropped=True, before_step=apply)
        self._data.xfrc_applied[self._cell.object_body, :] = 0.0
        self._run(self.config.post_force_time, abort_if_dropped=True)
        self._check_stable("force")
        self._holding = self._is_held()
        held_after = self.held_configuration() if self._holding else None
        return PerturbOutcome(self._holding, self._render(), held_after, applied())

    def slide(self, direction: Sequence[float], max_force: float, shift: float,
              ramp: float | None = None, slide_speed: tuple[float, float] = (0.02, 0.05),
              max_duration: float = 1.5, support: float = 0.0,
              level: bool = False) -> PerturbOutcome:
        """A guarded push, as a person slides a held object in the fingers: a horizontal
        force at the centre of mass along ``direction`` (world x, y; normalised) that
        rises at ``ramp`` N/s (default ``max_force`` per second) while the object does
        not slide (its centre of mass moves slower than ``slide_speed[0]`` m/s relative to
        the grasp centre), holds while it slides, eases off at twice that rate above
        ``slide_speed[1]``, never exceeds ``max_force`` N, and stops once the centre of
        mass has moved ``shift`` m relative to the grasp centre along ``direction`` (or
        after ``max_duration`` s). Then, as after ``perturb``, the cell waits
        ``post_force_time`` and checks whether the object is still held. Contact
        physics, not the controller, decides how far the object moves.

        ``support`` (a fraction of the object's weight, 0 to 1) is a hand under the
        object while it slides: that share of its weight is carried by an upward force
        at the centre of mass until the slide stops. Without it a sliding object pitches
        in the fingers (their friction holds no torsion while they slip).

        ``level`` is a hand that also holds the object upright while it slides: a torque
        about the centre of mass that turns its up axis back to the vertical (stiffness
        I w^2 and damping 2 I w with w = ``LEVEL_RATE`` rad/s and I the object's largest
        principal inertia, capped at its weight x ``LEVEL_ARM`` m, yaw left free), from
        the start of the slide until ``LEVEL_HOLD`` s after it stops.

        The outcome's ``force`` is the peak force applied.

        Raises
        ------
        ValueError
            For a direction that is not a finite non-zero (x, y), or a max_force, shift,
            ramp, speed or duration that is negative or not finite.
        RuntimeError
            If no object is held.
        SimulationError
            If the physics went unstable (the episode is invalid).
        """
        cell = self._require_reset()
        d = np.asarray(direction, dtype=float)
        if d.shape != (2,) or not np.isfinite(d).all() or not np.hypot(*d) > 0:
            raise ValueError(f"slide direction must be a finite non-zero (x, y), got "
                             f"{direction!r}")
        d = d / np.hypot(*d)
        ramp = max_force if ramp is None else ramp
        low, high = slide_speed
        for name, value in (("max_force", max_force), ("shift", shift), ("ramp", ramp),
                            ("slide speed", low), ("slide speed", high),
                            ("max_duration", max_duration), ("support", support)):
            if not (isinstance(value, (int, float, np.number)) and np.isfinite(value)
                    and value >= 0):
                raise ValueError(f"slide {name} must be a finite number >= 0, got {value!r}")
        if support > 1.0:
            raise ValueError(f"slide support must be a share of the weight in [0, 1], got "
                             f"{support!r}")
        if not isinstance(level, bool):
            raise ValueError(f"slide level must be true or false, got {level!r}")
        if not self._holding:
            raise RuntimeError("slide() needs a held object: the last grasp did not lift it")
        data, body, site = self._data, cell.object_body, cell.grasp_site
        weight = float(cell.model.body_subtreemass[body]) * float(-cell.model.opt.gravity[2])
        lift = support * weight
        dt = cell.model.opt.timestep * self.config.control_substeps
        inertia = float(np.max(cell.model.body_inertia[body]))
        stiffness, damping = inertia * LEVEL_RATE**2, 2.0 * inertia * LEVEL_RATE
        velocity = np.zeros(6)

        def levelling_torque() -> np.ndarray:
            up = data.xmat[body].reshape(3, 3)[:, 2]
            axis = np.cross(up, (0.0, 0.0, 1.0))
            norm = float(np.linalg.norm(axis))
            error = axis / norm * math.atan2(norm, up[2]) if norm > 1e-9 else np.zeros(3)
            mujoco.mj_objectVelocity(cell.model, data, mujoco.mjtObj.mjOBJ_BODY, body,
                                     velocity, 0)
            spin = velocity[:3].copy()
            spin[2] = 0.0  # yaw is left free
            torque = stiffness * error - damping * spin
            largest = weight * LEVEL_ARM
            size = float(np.linalg.norm(torque))
            return torque * (largest / size) if size > largest else torque

        def along() -> float:  # centre of mass relative to the grasp centre, along d
            return float((data.xipos[body][:2] - data.site_xpos[site][:2]) @ d)

        start = along()
        state = {"force": 0.0, "last": start, "done": False, "peak": 0.0, "after": 0.0,
                 "time": 0.0}

        def apply() -> None:
            now = along()
            speed, state["last"] = (now - state["last"]) / dt, now
            state["time"] += dt  # a levelled push runs LEVEL_HOLD s past max_duration
            if (state["done"] or now - start >= shift
                    or (level and state["time"] > max_duration)):
                state["done"], state["force"] = True, 0.0
            elif speed > high:
                state["force"] = max(0.0, state["force"] - 2 * ramp * dt)
            elif speed < low:
                state["force"] = min(max_force, state["force"] + ramp * dt)
            state["peak"] = max(state["peak"], state["force"])
            data.xfrc_applied[body, :3] = (*(state["force"] * d),
                                           0.0 if state["done"] else lift)
            if level:
                if state["done"]:
                    state["after"] += dt
                holding = not state["done"] or state["after"] < LEVEL_HOLD
                data.xfrc_applied[body, 3:] = levelling_torque() if holding else 0.0

        # The force reported is the peak the hand applied, along the direction.
        return self._push(max_duration + (LEVEL_HOLD if level else 0.0), apply,
                          lambda: np.array([*(state["peak"] * d), 0.0]))

    def reseat(self, keep: float = RESEAT_KEEP, speed: float = RESEAT_SPEED,
               hold: float = RESEAT_HOLD) -> PerturbOutcome:
        """A person's help with a second hand: the hand takes the held object, slides it
        through the fingers towards its centre of mass and sets it upright, holds it still
        for ``hold`` s and lets go; then, as after ``perturb``, the cell waits
        ``post_force_time`` and checks whether the object is still held.

        The slide runs in the object's own frame: the grasp centre's point on the object
        moves along the object's horizontal plane (its resting plane) towards the centre
        of mass until ``keep`` of that lever arm is left, while the object turns, about
        that point, back to its resting orientation (its up axis vertical, yaw kept), at
        ``speed`` m/s along the object (eased, at least 0.2 s). The gripper does not move
        and keeps squeezing with its force limit: the object slides against the pads'
        friction. The hand is a kinematic body welded to the object (MuJoCo's soft
        equality constraint at its default stiffness), so it pulls as hard as the pads'
        friction asks; the contacts decide whether the fingers keep the object. The
        outcome's ``force`` is the peak horizontal force the hand applied.

        Raises
        ------
        ValueError
            For a ``keep`` outside [0, 1], or a speed or hold that is not a finite
            positive (speed) or non-negative (hold) number.
        RuntimeError
            If no object is held.
        SimulationError
            If the physics went unstable (the episode is invalid).
        """
        cell = self._require_reset()
        _check_hand_settings("reseat", keep=keep, speed=speed, hold=hold)
        if keep > 1.0:
            raise ValueError(f"reseat keep must be a share of the lever arm in [0, 1], got "
                             f"{keep!r}")
        if not self._holding:
            raise RuntimeError("reseat() needs a held object: the last grasp did not lift it")
        grip, start_quat, rot, grip_local = self._held_frame()
        arm_local = rot.T @ (self._data.xipos[cell.object_body] - grip)
        arm_local[2] = 0.0  # along the object's resting plane
        end_local = grip_local + (1.0 - keep) * arm_local
        return self._second_hand(grip, grip_local, end_local, start_quat,
                                 _upright(start_quat), speed, hold)

    def pull_through(self, direction: Sequence[float], shift: float = PULL_SHIFT,
                     speed: float = RESEAT_SPEED, hold: float = RESEAT_HOLD) -> PerturbOutcome:
        """A person's attack with a second hand, the mirror of ``reseat``: the hand takes
        the held object and pulls it ``shift`` m through the fingers, along the pads (the
        horizontal axis across the closing axis) in the sense nearest ``direction`` (world
        x, y), so that the grasp centre's point on the object moves ``shift`` along the
        object's resting plane the other way; then it holds the object still for ``hold``
        s and lets go, and the cell waits ``post_force_time`` and checks whether the
        object is still held. Pulled away from the centre of mass (``direction`` along
        the lever arm) the grasp ends further from it, the less robust configuration.

        The object keeps its orientation while it slides (``reseat`` also sets it
        upright), at ``speed`` m/s (eased, at least 0.2 s). As in ``reseat`` the gripper
        keeps squeezing with its force limit, the hand is welded to the object and pulls
        as hard as the pads' friction asks, and the contacts decide whether the fingers
        keep the object: a pull past the object's end takes it out of the fingers. The
        outcome's ``force`` is the peak horizontal force the hand applied.

        Raises
        ------
        ValueError
            For a direction that is not a finite (x, y) with a component along the pads,
            or a shift, speed or hold that is not a finite non-negative (shift, hold) or
            positive (speed) number.
        RuntimeError
            If no object is held.
        SimulationError
            If the physics went unstable (the episode is invalid).
        """
        cell = self._require_reset()
        d = np.asarray(direction, dtype=float)
        if d.shape != (2,) or not np.isfinite(d).all():
            raise ValueError(f"pull_through direction must be a finite (x, y), got {direction!r}")
        _check_hand_settings("pull_through", shift=shift, speed=speed, hold=hold)
        if not self._holding:
            raise RuntimeError("pull_through() needs a held object: the last grasp did not lift it")
        yaw = float(self._data.qpos[cell.hand_qpos[3]])
        along_pads = np.array([-math.sin(yaw), math.cos(yaw)])  # the hand's y axis
        sense = float(along_pads @ d)
        if not abs(sense) > 1e-9 * max(1.0, float(np.hypot(*d))):
            raise ValueError(f"pull_through direction {direction!r} has no component along the "
                             f"pads ({along_pads[0]:.3f}, {along_pads[1]:.3f})")
        pull = math.copysign(1.0, sense) * along_pads
        grip, start_quat, rot, grip_local = self._held_frame()
        pull_local = rot.T @ np.array([pull[0], pull[1], 0.0])
        pull_local[2] = 0.0  # along the object's resting plane
        norm = float(np.linalg.norm(pull_local))
        if norm < 1e-6:  # the object stands on end: its resting plane is vertical
            raise ValueError("pull_through needs an object whose resting plane is not vertical")
        end_local = grip_local - shift * pull_local / norm
        return self._second_hand(grip, grip_local, end_local, start_quat, start_quat,
                                 speed, hold)

    def _held_frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Where the second hand takes the held object: the grasp centre (world; the
        gripper stays there), the object's orientation quaternion and rotation matrix,
        and the grasp centre's point on the object (object frame)."""
        cell, data = self._cell, self._data
        body = cell.object_body
        grip = data.site_xpos[cell.grasp_site].copy()
        rot = data.xmat[body].reshape(3, 3).copy()
        return grip, data.xquat[body].copy(), rot, rot.T @ (grip - data.xpos[body])

    def _second_hand(self, grip: np.ndarray, grip_local: np.ndarray, end_local: np.ndarray,
                     start_quat: np.ndarray, end_quat: np.ndarray, speed: float,
                     hold: float) -> PerturbOutcome:
        """The person's second hand (``reseat``, ``pull_through``): welded to the object, it
        moves it so that the fixed grasp centre ``grip`` (world) runs from the object's
        point ``grip_local`` to ``end_local`` (object frame) while the object turns from
        ``start_quat`` to ``end_quat``, at ``speed`` m/s along the object (eased, at least
        0.2 s); it holds for ``hold`` s and lets go. The outcome's ``force`` is the peak
        horizontal force of the weld."""
        cell = self._cell
        model, data = cell.model, self._data
        weld, mocap = cell.helper_weld, cell.helper_mocap
        duration = max(float(np.linalg.norm(end_local - grip_local)) / speed, 0.2)
        dt = model.opt.timestep * self.config.control_substeps
        # The weld aligns the object's body frame with the hand's (identity relative pose).
        model.eq_data[weld, :] = 0.0
        model.eq_data[weld, 6] = 1.0  # relative orientation quaternion (1, 0, 0, 0)
        model.eq_data[weld, 10] = 1.0  # torque scale
        data.mocap_pos[mocap] = data.xpos[cell.object_body].copy()
        data.mocap_quat[mocap] = start_quat
        data.eq_active[weld] = 1
        state = {"time": 0.0, "peak": np.zeros(3)}
        frame = np.zeros(9)

        def apply() -> None:
            rows = np.flatnonzero((data.efc_type[: data.nefc]
                                   == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
                                  & (data.efc_id[: data.nefc] == weld))
            if len(rows) >= 3:
                pull = np.array([*data.efc_force[rows[:2]], 0.0])
                if np.hypot(*pull[:2]) > np.hypot(*state["peak"][:2]):
                    state["peak"] = pull
            state["time"] += dt
            if state["time"] > duration + hold:
                data.eq_active[weld] = 0
                return
            s = _ease(state["time"] / duration)
            quat = _slerp(start_quat, end_quat, s)
            mujoco.mju_quat2Mat(frame, quat)
            data.mocap_quat[mocap] = quat
            # the grasp centre stays on the point grip_local -> end_local of the object
            data.mocap_pos[mocap] = grip - frame.reshape(3, 3) @ (
                grip_local + (end_local - grip_local) * s)

        try:
            return self._push(duration + hold + dt, apply, lambda: state["peak"])
        finally:
            data.eq_active[weld] = 0

    def snapshot(self) -> CellSnapshot:
        """The cell's state now, to ``restore`` later (e.g. to try several forces on one
        grasp without simulating the grasp again)."""
        cell = self._require_reset()
        data = mujoco.MjData(cell.model)
        mujoco.mj_copyData(data, cell.model, self._data)
        return CellSnapshot(cell, data, self._initial_pose, self._holding, self._grasped)

    def restore(self, snapshot: CellSnapshot) -> None:
        """Return to a ``snapshot`` of this cell, with the same object loaded.

        Raises
        ------
        ValueError
            If the snapshot is of another object (another model) or of another cell.
        """
        if not isinstance(snapshot, CellSnapshot) or snapshot.model is not self._cell:
            raise ValueError("restore() needs a snapshot of this cell with the same object "
                             "loaded (reset to that object first)")
        mujoco.mj_copyData(self._data, self._cell.model, snapshot.data)
        self._initial_pose = snapshot.initial_pose
        self._holding = snapshot.holding
        self._grasped = snapshot.grasped

    def grasp_can_touch_object(self, u: float, v: float, theta: float,
                               clearance: float = 0.005) -> bool:
        """Whether the grasp (u, v, theta) could touch the object as it rests now.

        ``False`` is a guarantee, not an estimate. Each object geom is bounded by the
        world box around its own bounding box; each hand geom by a vertical cylinder
        around its bounding box, swept along the fingers' closing stroke at theta and
        over the height from the approach to the grasp. When every hand geom stays more
        than ``clearance`` plus both contact margins from every object geom, either in
        height or in the horizontal plane, nothing touches the object: the fingers close
        on nothing and ``grasp`` would return MISSED with the object unmoved. ``True``
        means only "not ruled out": simulate it. Ground-truth maps use this to skip
        grasps far from the object (``robustness.MapConfig.skip_out_of_reach``); it
        decides no outcome that ``grasp`` simulates.
        """
        cell = self._require_reset()
        if not all(np.isfinite((u, v, theta))):
            raise ValueError(f"grasp (u, v, theta) must be finite, got {(u, v, theta)}")
        sweep = self._hand_sweep(cell)
        c, s = math.cos(theta), math.sin(theta)
        rotation = np.array([[c, -s], [s, c]])
        centre = np.array(self.camera.pixel_to_world(u, v, self.config.grasp_plane))
        path = sweep.path @ rotation.T + centre  # (n_hand, n_steps, 2)
        low, high = _world_boxes(cell.model, self._data, cell.object_geoms)
        margin = cell.model.geom_margin[cell.object_geoms]
        # Horizontal: distance from each swept point to each object box (n_hand, n_obj).
        gap = np.maximum(np.maximum(low[None, None, :, :2] - path[:, :, None, :],
                                    path[:, :, None, :] - high[None, None, :, :2]), 0.0)
        horizontal = np.linalg.norm(gap, axis=-1).min(axis=1) - sweep.step / 2
        reach = sweep.radius[:, None] + margin[None, :] + clearance
        # Vertical: the hand geom's lowest point (at the grasp) above the object geom's top.
        above = sweep.bottom[:, None] - high[None, :, 2] > margin[None, :] + clearance
        return bool(np.any((horizontal <= reach) & ~above))

    def _hand_sweep(self, cell: CellModel) -> _HandSweep:
        """The hand's geoms in the hand's frame at yaw 0 (computed once per model)."""
        cached = self._sweeps.get(id(cell))
        if cached is not None:
            return cached
        model, c = cell.model, self.config
        data = mujoco.MjData(model)
        hand_root = model.body_rootid[model.jnt_bodyid[
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, HAND_JOINTS[0])]]
        geoms = np.flatnonzero(model.body_rootid[model.geom_bodyid] == hand_root)
        stroke_step = 0.002  # m between the sampled points of the closing stroke
        n = max(2, math.ceil(cell.finger_closed / stroke_step) + 1)
        path = np.empty((len(geoms), n, 2))
        for k, fingers in enumerate(np.linspace(0.0, cell.finger_closed, n)):
            data.qpos[:] = model.qpos0
            data.qpos[cell.hand_qpos] = (0.0, 0.0, c.grasp_height, 0.0)
            data.qpos[cell.finger_qpos] = fingers
            mujoco.mj_kinematics(model, data)
            path[:, k] = data.geom_xpos[geoms, :2]
        corners = _box_corners(model, data, geoms)  # the fingers closed, at the grasp height
        # Horizontal radius of each geom's box about its centre (any yaw of the hand), and
        # its lowest point (the fingers slide sideways: the same all along the stroke).
        offsets = corners - data.geom_xpos[geoms][:, None, :]
        radius = np.linalg.norm(offsets[..., :2], axis=-1).max(axis=1) + model.geom_margin[geoms]
        bottom = corners[..., 2].min(axis=1) - model.geom_margin[geoms]
        spacing = float(np.abs(np.diff(path, axis=1)).max(initial=0.0)) * math.sqrt(2)
        sweep = _HandSweep(path, radius, bottom, spacing)
        self._sweeps[id(cell)] = sweep
        return sweep

    # ---------------------------------------------------------- observations
    def held_configuration(self) -> GraspPose | None:
        """a^{R+}_s: the grasp the gripper now holds, in image coordinates (the
        projection of the grasp centre at its current height, and the hand's yaw), or
        ``None`` if nothing is held."""
        if not self._holding:
            return None
        cell, data = self._cell, self._data
        x, y, z = data.site_xpos[cell.grasp_site]
        u, v = self.camera.world_to_pixel(x, y, z + self.config.grasp_plane)
        return GraspPose(u, v, float(data.qpos[cell.hand_qpos[3]]) % math.pi)

    def held_grasp_on_table(self) -> GraspPose | None:
        """The held grasp, expressed as the grasp on the object at its reset pose that
        has the same gripper-to-object relation (ground truth for evaluation)."""
        if not self._holding:
            return None
        cell, data = self._cell, self._data
        obj_pos = data.xpos[cell.object_body]
        obj_rot = data.xmat[cell.object_body].reshape(3, 3)
        local = obj_rot.T @ (data.site_xpos[cell.grasp_site] - obj_pos)
        hand_yaw = float(data.qpos[cell.hand_qpos[3]])
        object_yaw = math.atan2(obj_rot[1, 0], obj_rot[0, 0])
        p0 = self._initial_pose
        c0, s0 = math.cos(p0.yaw), math.sin(p0.yaw)
        x = p0.x + c0 * local[0] - s0 * local[1]
        y = p0.y + s0 * local[0] + c0 * local[1]
        u, v = self.camera.world_to_pixel(x, y, self.config.grasp_plane)
        return GraspPose(u, v, (hand_yaw - object_yaw + p0.yaw) % math.pi)

    def lever_arm(self) -> np.ndarray | None:
        """Ground truth: the object's centre of mass minus the grasp centre, world x and
        y in metres (the arm through which a force at the centre of mass twists the
        object in the fingers), or ``None`` if nothing is held."""
        if not self._holding:
            return None
        cell, data = self._cell, self._data
        return np.array(data.xipos[cell.object_body][:2] - data.site_xpos[cell.grasp_site][:2])

    def centre_of_mass(self) -> np.ndarray:
        """Ground truth: the object's centre of mass now, world (x, y, z) in metres."""
        cell = self._require_reset()
        return np.array(self._data.xipos[cell.object_body])

    def object_tilt(self) -> float:
        """Ground truth: how far the object is tipped out of its resting orientation, in
        degrees (the angle between its body frame's up axis and the world's up axis; 0 on
        the table, since reset poses turn objects about the vertical only)."""
        cell = self._require_reset()
        up = float(self._data.xmat[cell.object_body].reshape(3, 3)[2, 2])
        return math.degrees(math.acos(min(1.0, max(-1.0, up))))

    def object_pose(self) -> ObjectPose:
        """Ground truth: the object's body-frame pose now."""
        cell = self._require_reset()
        q = self._data.qpos[cell.object_qpos : cell.object_qpos + 7]
        w, x, y, z = q[3:]
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        return ObjectPose(float(q[0]), float(q[1]), float(q[2]), yaw)

    @property
    def initial_pose(self) -> ObjectPose:
        """The object's pose at reset (the pose of the state image s)."""
        self._require_reset()
        return self._initial_pose

    def contacts(self) -> list[tuple[str, str, float]]:
        """Ground truth: (geom, geom, normal force N) for every active contact."""
        cell = self._require_reset()
        model, data = cell.model, self._data
        out = []
        wrench = np.zeros(6)
        for i in range(data.ncon):
            con = data.contact[i]
            mujoco.mj_contactForce(model, data, i, wrench)
            names = [
                mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
                for g in (con.geom1, con.geom2)
            ]
            out.append((names[0], names[1], float(wrench[0])))
        return out

    def render(self) -> np.ndarray:
        """Render the top camera now (H x W x 3 uint8), whatever ``render`` was set to."""
        self._require_reset()
        return self._render(force=True)

    def close(self) -> None:
        """Free the renderer's GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -------------------------------------------------------------- internals
    def _require_reset(self) -> CellModel:
        if self._cell is None:
            raise RuntimeError("call reset(object, seed) first")
        return self._cell

    def _park_gripper(self) -> None:
        cell, data = self._cell, self._data
        parked = np.array([0.0, 0.0, self.config.lift_target + 0.1, 0.0])
        data.qpos[cell.hand_qpos] = parked
        data.ctrl[cell.hand_actuators] = parked
        data.qpos[cell.finger_qpos] = 0.0
        data.ctrl[cell.finger_actuators] = 0.0

    def _run(self, duration: float, hand_z: tuple[float, float] | None = None,
             fingers: tuple[float, float] | None = None, abort_if_dropped: bool = False,
             before_step: Callable[[], None] | None = None) -> None:
        """Step the physics for ``duration`` s, easing set-points along the way
        (``before_step`` runs before every control step, e.g. to update a force)."""
        cell, model, data = self._cell, self._cell.model, self._data
        n = self.config.control_substeps
        chunks = max(1, round(duration / (model.opt.timestep * n)))
        z_act = cell.hand_actuators[2]
        for k in range(1, chunks + 1):
            s = _ease(k / chunks)
            if hand_z is not None:
                data.ctrl[z_act] = hand_z[0] + (hand_z[1] - hand_z[0]) * s
            if fingers is not None:
                data.ctrl[cell.finger_actuators] = fingers[0] + (fingers[1] - fingers[0]) * s
            if before_step is not None:
                before_step()
            mujoco.mj_step(model, data, n)
            if abort_if_dropped and k % 10 == 0 and self._dropped():
                return

    def _lift(self) -> float:
        return float(self._data.qpos[self._cell.object_qpos + 2] - self._initial_pose.z)

    def _dropped(self) -> bool:
        """The object is well below the fingers: it has slipped out."""
        cell, data = self._cell, self._data
        gap = data.site_xpos[cell.grasp_site][2] - data.xipos[cell.object_body][2]
        return gap > 0.08

    def _is_held(self) -> bool:
        """Raised above ``lift_height`` and touched by both pads."""
        if self._lift() <= self.config.lift_height:
            return False
        cell, data = self._cell, self._data
        g1, g2 = data.contact.geom1[: data.ncon], data.contact.geom2[: data.ncon]
        on_object = np.isin(g1, cell.object_geoms) | np.isin(g2, cell.object_geoms)
        return all(np.any(on_object & ((g1 == pad) | (g2 == pad))) for pad in cell.pad_geoms)

    def _check_stable(self, phase: str) -> None:
        data = self._data
        bad = data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
        if bad > 0 or not np.all(np.isfinite(data.qpos)):
            raise SimulationError(
                f"MuJoCo went unstable during the {phase} phase "
                f"(object {self._cell.object_name!r}); the episode is invalid"
            )

    def _render(self, force: bool = False) -> np.ndarray | None:
        if not (self.render_enabled or force):
            return None
        if self._renderer is None:
            size = self.config.image_size
            self._renderer = mujoco.Renderer(self._cell.model, size, size)
        self._renderer.update_scene(self._data, camera=self._cell.camera,
                                    scene_option=self._scene_option)
        return self._renderer.render().copy()
