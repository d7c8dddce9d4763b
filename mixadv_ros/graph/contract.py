"""The topic contract of ``msg_docs/topics.md`` in code: names, QoS, and the checked
conversions between standard messages and the plain values of ``cell``/``learning``.

Every node imports its names and conversions from here, so the contract lives once.
Conversions raise ``ValueError`` naming what is wrong with a message; nodes log it and
drop the message.
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import MultiArrayDimension, UInt8MultiArray

from mixadv_ros.cell.camera import TopCamera

WORLD_FRAME = "world"
CAMERA_FRAME = "top_camera_optical"
# A wrench_command in this frame is the person's second hand (RobotCell.reseat), not a
# push: its force gives only the direction of the help (msg_docs: Wrenches).
HELPER_HAND_FRAME = "helper_hand"
# ... and in this frame the second hand's attack (RobotCell.pull_through): its force gives
# only the direction the hand pulls the object in, through the fingers.
PULLING_HAND_FRAME = "pulling_hand"

# --- topics, relative to a cell's namespace (e.g. /cell0) ------------------------------
CAMERA_IMAGE = "camera/image_raw"
CAMERA_INFO = "camera/camera_info"
CAMERA_POSE = "camera/pose"
EPISODE_STATE = "episode/state"  # s
EPISODE_GRASP = "episode/grasp"  # a^R executed
EPISODE_GRASP_FAILED = "episode/grasp_failed"  # terminal
EPISODE_LIFTED = "episode/lifted"  # s+
EPISODE_HELD = "episode/held"  # a^{R+} in s+
EPISODE_WRENCH = "episode/wrench"  # a^A applied
EPISODE_AFTER_FORCE = "episode/after_force"  # s++
EPISODE_HELD_AFTER = "episode/held_after"  # a^{R+} in s++
EPISODE_WITHSTOOD = "episode/withstood"  # terminal: post-success
EPISODE_SNATCHED = "episode/snatched"  # terminal: s++ terminal
EPISODE_ABORTED = "episode/aborted"  # terminal: invalid episode, never learned from
GRASP_COMMAND = "grasp_command"
WRENCH_COMMAND = "wrench_command"
CMD_VEL = "cmd_vel"
CMD_VEL_STAMPED = "cmd_vel_stamped"  # TwistStamped beside the Twist of CMD_VEL
GROUND_TRUTH_LEVER_ARM = "ground_truth/lever_arm"  # sim only: for the scripted roles
TELEOP_WRENCH = "teleop/wrench"
# Contract C3: the learner acknowledges each complete episode of a cell (stamp T,
# frame_id "learned" or "dropped: <reason>"); a pacing sim bridge waits for it.
EPISODE_LEARNED = "episode/learned"
RESET_SERVICE = "reset"
# --- global topics -----------------------------------------------------------------------
WEIGHTS = "/weights"
DIAGNOSTICS = "/diagnostics"

TERMINAL_TOPICS = (EPISODE_GRASP_FAILED, EPISODE_WITHSTOOD, EPISODE_SNATCHED, EPISODE_ABORTED)

# Reliable, and deep enough that a burst of episodes from several cells is not dropped.
EPISODE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, depth=50,
                         durability=DurabilityPolicy.VOLATILE)
# Latched: a late subscriber gets the last message (weights, camera info and pose).
LATCHED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, depth=1,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
# The live camera stream: newest frames only.
CAMERA_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                        history=HistoryPolicy.KEEP_LAST, depth=5,
                        durability=DurabilityPolicy.VOLATILE)
# The learner's acknowledgements (contract C3): reliable, a late joiner gets none.
LEARNED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=100)

MAX_WRENCH_FORCE = 100.0  # N: larger commands are refused, not clipped


def episode_key(stamp: Time) -> int:
    """The episode a message belongs to: its header stamp in nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def format_stamp(stamp: Time) -> str:
    """A header stamp as ``sec.nanosec`` (how logs name an episode)."""
    return f"{int(stamp.sec)}.{int(stamp.nanosec):09d}"


def stamp_from_key(key: int) -> Time:
    return Time(sec=key // 1_000_000_000, nanosec=key % 1_000_000_000)


# --- images -------------------------------------------------------------------------------
def image_to_msg(image: np.ndarray, stamp: Time, frame_id: str = CAMERA_FRAME) -> Image:
    """uint8 H x W x 3 RGB -> ``sensor_msgs/Image`` (rgb8)."""
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"image must be uint8 H x W x 3, got {image.dtype} {image.shape}")
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(image.shape[0]), int(image.shape[1])
    msg.encoding = "rgb8"
    msg.is_bigendian = 0
    msg.step = msg.width * 3
    msg.data = np.ascontiguousarray(image).tobytes()
    return msg


def image_from_msg(msg: Image, expected_size: tuple[int, int] | None = None) -> np.ndarray:
    """``sensor_msgs/Image`` (rgb8 or bgr8) -> uint8 H x W x 3 RGB.

    Raises
    ------
    ValueError
        For another encoding, a data length that does not match, or a size other than
        ``expected_size`` (height, width).
    """
    if msg.encoding not in ("rgb8", "bgr8"):
        raise ValueError(f"image encoding {msg.encoding!r} is not supported (use rgb8 or bgr8)")
    if expected_size is not None and (msg.height, msg.width) != tuple(expected_size):
        raise ValueError(f"image is {msg.height}x{msg.width}, expected "
                         f"{expected_size[0]}x{expected_size[1]}")
    if msg.step < msg.width * 3 or len(msg.data) != msg.step * msg.height:
        raise ValueError(f"image data is {len(msg.data)} bytes, expected step {msg.step} x "
                         f"height {msg.height} with step >= {msg.width * 3}")
    rows = np.frombuffer(bytes(msg.data), np.uint8).reshape(msg.height, msg.step)
    image = rows[:, : msg.width * 3].reshape(msg.height, msg.width, 3)
    return np.ascontiguousarray(image[:, :, ::-1] if msg.encoding == "bgr8" else image)


# --- grasp poses -------------------------------------------------------------------------
def pose_to_msg(x: float, y: float, z: float, yaw: float, stamp: Time,
                frame_id: str = WORLD_FRAME) -> PoseStamped:
    """A top-down grasp: the grasp point (between the pads, at the object's mid-height)
    and the finger-closing axis's yaw about world +z."""
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(x), float(y), float(z)
    msg.pose.orientation.z = math.sin(yaw / 2.0)
    msg.pose.orientation.w = math.cos(yaw / 2.0)
    return msg


def pose_from_msg(msg: PoseStamped) -> tuple[float, float, float, float]:
    """``PoseStamped`` -> (x, y, z, yaw) with yaw in [0, pi).

    Raises
    ------
    ValueError
        For a frame other than ``world``, non-finite values, a quaternion that is not
        unit length, or one that tilts the gripper (grasps are top-down).
    """
    if msg.header.frame_id != WORLD_FRAME:
        raise ValueError(f"grasp pose frame is {msg.header.frame_id!r}, expected {WORLD_FRAME!r}")
    p, q = msg.pose.position, msg.pose.orientation
    values = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"grasp pose has non-finite values: {values}")
    norm = math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2)
    if abs(norm - 1.0) > 1e-3:
        raise ValueError(f"grasp orientation quaternion has norm {norm:.4f}, expected 1")
    if math.hypot(q.x, q.y) > 1e-3:
        raise ValueError("grasp orientation tilts the gripper; grasps are top-down (yaw only)")
    yaw = 2.0 * math.atan2(q.z, q.w)
    return p.x, p.y, p.z, yaw % math.pi


# --- wrenches ------------------------------------------------------------------------------
def wrench_to_msg(force: np.ndarray, stamp: Time, frame_id: str = WORLD_FRAME,
                  torque_z: float = 0.0) -> WrenchStamped:
    """A push as ``WrenchStamped``: the force (fx, fy, 0) N and ``torque_z``, its torque
    about the object's centre of mass (offset x force, N m; 0 = at the centre of mass)."""
    msg = WrenchStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = (float(f) for f in force)
    msg.wrench.torque.z = float(torque_z)
    return msg


MAX_WRENCH_OFFSET = 0.5  # m: a push whose line of action passes farther from the centre
# of mass than this (|torque.z| / |force|) misses any object of the cell: refused


def _horizontal_force(msg: WrenchStamped, frame: str, what: str, torque_z: bool,
                      max_force: float | None, allow_zero: bool) -> tuple[float, float, float]:
    """The checks every wrench of contract C2 shares: its frame, finite values, a
    horizontal force (force.z, torque.x and torque.y 0; torque.z too unless
    ``torque_z``), at most ``max_force`` (None: no limit) and, unless ``allow_zero``,
    not zero. Returns (fx, fy, torque.z); raises ``ValueError`` naming ``what``."""
    if msg.header.frame_id != frame:
        raise ValueError(f"{what} frame is {msg.header.frame_id!r}, expected {frame!r}")
    f, t = msg.wrench.force, msg.wrench.torque
    values = (f.x, f.y, f.z, t.x, t.y, t.z)
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} has non-finite values: {values}")
    if torque_z:
        if abs(f.z) > 1e-6 or abs(t.x) > 1e-6 or abs(t.y) > 1e-6:
            raise ValueError(f"{what} must be a horizontal force (force.z, torque.x and "
                             "torque.y must be 0)")
    elif abs(f.z) > 1e-6 or any(abs(v) > 1e-6 for v in (t.x, t.y, t.z)):
        raise ValueError(f"{what} must be a horizontal force without torque (force.z "
                         "and torque must be 0)")
    magnitude = math.hypot(f.x, f.y)
    if max_force is not None and magnitude > max_force:
        raise ValueError(f"{what} force {magnitude:.1f} N exceeds the limit of {max_force} N")
    if magnitude == 0.0 and not allow_zero:
        raise ValueError(f"{what} force is zero: there is nothing to apply")
    return f.x, f.y, t.z


def push_from_msg(msg: WrenchStamped, max_force: float = MAX_WRENCH_FORCE,
                  max_offset: float = MAX_WRENCH_OFFSET) -> tuple[np.ndarray, float]:
    """``WrenchStamped`` -> (horizontal force (fx, fy, 0) N, torque.z N m about the centre
    of mass), the push of ``wrench_command`` (msg_docs: any horizontal direction).

    Raises
    ------
    ValueError
        For a frame other than ``world``, non-finite values, a vertical force, a torque
        about x or y, a zero force, a force above ``max_force``, or a torque whose lever
        |torque.z| / |force| exceeds ``max_offset``.
    """
    fx, fy, torque_z = _horizontal_force(msg, WORLD_FRAME, "wrench", True, max_force, False)
    magnitude = math.hypot(fx, fy)
    if abs(torque_z) > max_offset * magnitude:
        raise ValueError(f"wrench torque.z {torque_z:.3g} N m puts the push "
                         f"{abs(torque_z) / magnitude:.3g} m from the centre of mass (limit "
                         f"{max_offset} m)")
    return np.array([fx, fy, 0.0]), float(torque_z)


def is_reseat(msg: WrenchStamped) -> bool:
    """Whether a ``wrench_command`` or ``episode/wrench`` is the second hand's help (frame
    ``helper_hand``) rather than a push (frame ``world``)."""
    return msg.header.frame_id == HELPER_HAND_FRAME


def reseat_from_msg(msg: WrenchStamped, max_force: float | None = MAX_WRENCH_FORCE
                    ) -> np.ndarray:
    """``WrenchStamped`` in ``helper_hand`` -> the direction (fx, fy, 0) of the second
    hand's help as sent (a ``wrench_command``: non-zero, at most ``max_force``) or the
    peak force it applied (``episode/wrench``: ``max_force=None``, zero allowed).

    Raises
    ------
    ValueError
        For another frame, non-finite values, a vertical force or any torque, or (with
        ``max_force``) a zero force or one above it.
    """
    return _second_hand_from_msg(msg, HELPER_HAND_FRAME, "reseat", max_force)


def is_pull(msg: WrenchStamped) -> bool:
    """Whether a ``wrench_command`` or ``episode/wrench`` is the second hand's pull (frame
    ``pulling_hand``) rather than a push (frame ``world``)."""
    return msg.header.frame_id == PULLING_HAND_FRAME


def pull_from_msg(msg: WrenchStamped, max_force: float | None = MAX_WRENCH_FORCE
                  ) -> np.ndarray:
    """``WrenchStamped`` in ``pulling_hand`` -> the direction (fx, fy, 0) in which the
    second hand pulls the object through the fingers, as sent (a ``wrench_command``:
    non-zero, at most ``max_force``), or the peak force it applied (``episode/wrench``:
    ``max_force=None``, zero allowed).

    Raises
    ------
    ValueError
        For another frame, non-finite values, a vertical force or any torque, or (with
        ``max_force``) a zero force or one above it.
    """
    return _second_hand_from_msg(msg, PULLING_HAND_FRAME, "pull", max_force)


def _second_hand_from_msg(msg: WrenchStamped, frame: str, what: str,
                          max_force: float | None) -> np.ndarray:
    """The second hand's wrench in ``frame`` -> (fx, fy, 0): no torque; a command
    (``max_force``) non-zero and at most that, the applied peak (None) anything."""
    fx, fy, _ = _horizontal_force(msg, frame, what, False, max_force, max_force is None)
    return np.array([fx, fy, 0.0])


def applied_from_msg(msg: WrenchStamped) -> tuple[np.ndarray, float]:
    """``episode/wrench`` -> (force, torque.z): a push as ``push_from_msg`` checks it, or
    the second hand's peak force (frame ``helper_hand`` or ``pulling_hand``, torque 0).

    Raises
    ------
    ValueError
        As ``push_from_msg``, ``reseat_from_msg`` or ``pull_from_msg``.
    """
    if is_reseat(msg):
        return reseat_from_msg(msg, max_force=None), 0.0
    if is_pull(msg):
        return pull_from_msg(msg, max_force=None), 0.0
    return push_from_msg(msg)


# --- camera model ----------------------------------------------------------------------------
def camera_info_msg(camera: TopCamera, stamp: Time) -> CameraInfo:
    """``CameraInfo`` of the top camera (plumb-bob model without distortion)."""
    msg = CameraInfo()
    msg.header.stamp = stamp
    msg.header.frame_id = CAMERA_FRAME
    msg.height, msg.width = camera.height_px, camera.width
    msg.distortion_model = "plumb_bob"
    msg.d = [0.0] * 5
    k = camera.intrinsics()
    msg.k = k.flatten().tolist()
    msg.r = np.eye(3).flatten().tolist()
    msg.p = np.hstack([k, np.zeros((3, 1))]).flatten().tolist()
    return msg


def camera_pose_msg(camera: TopCamera, stamp: Time) -> PoseStamped:
    """Pose of the optical frame in ``world``: at (0, 0, height), looking down (optical
    z = world -z, optical x = world +x, optical y = world -y)."""
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = WORLD_FRAME
    msg.pose.position.z = float(camera.height)
    msg.pose.orientation.x = 1.0  # 180 deg about x
    msg.pose.orientation.w = 0.0
    return msg


def camera_from_msgs(info: CameraInfo, pose: PoseStamped) -> TopCamera:
    """Rebuild the pixel <-> table mapping from ``CameraInfo`` and the camera pose.

    Raises
    ------
    ValueError
        For a camera that is not the looking-down pinhole of the contract.
    """
    k = np.array(info.k, dtype=float).reshape(3, 3)
    if not (k[0, 0] > 0 and abs(k[0, 0] - k[1, 1]) < 1e-6 * k[0, 0]):
        raise ValueError(f"camera_info K must have fx = fy > 0, got {k[0, 0]}, {k[1, 1]}")
    if abs(k[0, 2] - (info.width - 1) / 2) > 1e-6 or abs(k[1, 2] - (info.height - 1) / 2) > 1e-6:
        raise ValueError("camera_info principal point must be the image centre")
    q = pose.pose.orientation
    if abs(abs(q.x) - 1.0) > 1e-6 or pose.pose.position.x or pose.pose.position.y:
        raise ValueError("camera pose must be above the world origin, looking straight down")
    fovy = math.degrees(2.0 * math.atan((info.height / 2.0) / k[1, 1]))
    return TopCamera(int(info.width), int(info.height), fovy, float(pose.pose.position.z))


# --- weights -----------------------------------------------------------------------------------
def weights_to_msg(blob: bytes) -> UInt8MultiArray:
    """A safetensors blob (``learning.checkpoints.weights_to_bytes``) as a byte array."""
    msg = UInt8MultiArray()
    msg.layout.dim = [MultiArrayDimension(label="safetensors", size=len(blob), stride=len(blob))]
    msg.data = blob
    return msg


def weights_from_msg(msg: UInt8MultiArray) -> bytes:
    """The blob of a weights message (validated by ``weights_from_bytes`` afterwards)."""
    if msg.layout.dim and msg.layout.dim[0].label != "safetensors":
        raise ValueError(f"weights message carries {msg.layout.dim[0].label!r}, "
                         "expected 'safetensors'")
    return bytes(msg.data)
