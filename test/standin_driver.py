"""A stand-in arm driver written only against ``msg_docs/topics.md``.

It shows that the topic contract is enough to replace ``sim_bridge`` with a real cell:
this module imports nothing from ``mixadv_ros`` (no cell, no sim bridge, not even
``graph.contract``), only the standard message types, and spells every topic name, QoS
profile, frame, unit and conversion the way the document states them.

The "arm" is a toy: the state image is a table colour with one coloured disc (the
object) at a random place; a commanded grasp lifts the object when the grasp point is
within ``lift_radius`` of the disc's centre; a held object withstands the force when the
torque ``|F| * lever`` (lever = grasp point to centre) stays below ``snatch_torque``.

Faults that a buggy driver could send (``StandinArm.run_episode(fault=...)``):

* ``"bad_state"``: the state image is rgba8 (the contract allows rgb8/bgr8). The planner
  must drop it; the driver does not wait for it and reports a failed grasp of its own,
  a complete but malformed episode that the learner must not learn from.
* ``"nan_held"``: the object is lifted but ``episode/held`` carries a NaN position; the
  driver goes on with the episode (force, s++, held_after, terminal) if the second agent
  answers, else aborts it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

# --- msg_docs/topics.md, "QoS profiles" -------------------------------------------------
EPISODE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=50)
LATCHED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         history=HistoryPolicy.KEEP_LAST, depth=1)
CAMERA_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE,
                        history=HistoryPolicy.KEEP_LAST, depth=5)

# --- msg_docs/topics.md, "Topics of a cell": the sim bridge's rows ----------------------
IMAGE_TOPICS = ("episode/state", "episode/lifted", "episode/after_force")
POSE_TOPICS = ("episode/grasp", "episode/held", "episode/held_after")
TERMINALS = ("episode/grasp_failed", "episode/withstood", "episode/snatched",
             "episode/aborted")
WORLD = "world"
OPTICAL = "top_camera_optical"
GRASP_Z = 0.02  # the grasp point on the table: pad-tip height 0 + 0.02 m
LIFTED_Z = 0.34 + GRASP_Z  # where this arm holds a lifted object
MAX_FORCE = 100.0  # N
TABLE = (196, 180, 150)


@dataclass(frozen=True)
class Camera:
    """The camera this cell defines: a pinhole at (0, 0, height) looking straight down
    (msg_docs/conventions.md, "Frames and units")."""

    size: int = 285
    fovy_deg: float = 14.25
    height: float = 2.0

    @property
    def f(self) -> float:
        return (self.size / 2.0) / math.tan(math.radians(self.fovy_deg) / 2.0)

    @property
    def c(self) -> float:
        return (self.size - 1) / 2.0

    def pixel(self, x: float, y: float, z: float) -> tuple[float, float]:
        depth = self.height - z
        return self.c + self.f * x / depth, self.c - self.f * y / depth

    def world(self, u: float, v: float, z: float) -> tuple[float, float]:
        depth = self.height - z
        return (u - self.c) * depth / self.f, -(v - self.c) * depth / self.f

    def inside(self, u: float, v: float) -> bool:
        return -0.5 <= u <= self.size - 0.5 and -0.5 <= v <= self.size - 0.5

    def info(self, stamp: Time) -> CameraInfo:
        msg = CameraInfo()
        msg.header.stamp, msg.header.frame_id = stamp, OPTICAL
        msg.height = msg.width = self.size
        msg.distortion_model = "plumb_bob"
        msg.d = [0.0] * 5
        f, c = self.f, self.c
        msg.k = [f, 0.0, c, 0.0, f, c, 0.0, 0.0, 1.0]
        msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        msg.p = [f, 0.0, c, 0.0, 0.0, f, c, 0.0, 0.0, 0.0, 1.0, 0.0]
        return msg

    def pose(self, stamp: Time) -> PoseStamped:
        msg = PoseStamped()
        msg.header.stamp, msg.header.frame_id = stamp, WORLD
        msg.pose.position.z = self.height
        msg.pose.orientation.x, msg.pose.orientation.w = 1.0, 0.0  # 180 deg about x
        return msg


def key(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def stamp_of(key_ns: int) -> Time:
    return Time(sec=key_ns // 1_000_000_000, nanosec=key_ns % 1_000_000_000)


def image_msg(image: np.ndarray, stamp: Time, encoding: str = "rgb8") -> Image:
    msg = Image()
    msg.header.stamp, msg.header.frame_id = stamp, OPTICAL
    msg.height, msg.width = int(image.shape[0]), int(image.shape[1])
    msg.encoding = encoding
    msg.step = msg.width * int(image.shape[2])
    msg.data = np.ascontiguousarray(image).tobytes()
    return msg


def grasp_msg(x: float, y: float, z: float, yaw: float, stamp: Time) -> PoseStamped:
    """A grasp point with the finger axis's yaw about world +z (a pure yaw quaternion)."""
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = stamp, WORLD
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
    msg.pose.orientation.z, msg.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return msg


def read_grasp(msg: PoseStamped) -> tuple[float, float, float, float]:
    """(x, y, z, yaw mod pi) of a grasp pose; ValueError for what the contract refuses."""
    if msg.header.frame_id != WORLD:
        raise ValueError(f"frame {msg.header.frame_id!r} is not {WORLD!r}")
    p, q = msg.pose.position, msg.pose.orientation
    values = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"non-finite grasp pose {values}")
    if abs(math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2) - 1) > 1e-3 or math.hypot(q.x, q.y) > 1e-3:
        raise ValueError("orientation is not a unit pure-yaw quaternion")
    return p.x, p.y, p.z, (2 * math.atan2(q.z, q.w)) % math.pi


def read_force(msg: WrenchStamped) -> tuple[float, float]:
    """(fx, fy) N of a wrench command; ValueError for what the contract refuses."""
    if msg.header.frame_id != WORLD:
        raise ValueError(f"frame {msg.header.frame_id!r} is not {WORLD!r}")
    f, t = msg.wrench.force, msg.wrench.torque
    values = (f.x, f.y, f.z, t.x, t.y, t.z)
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"non-finite wrench {values}")
    if abs(f.z) > 1e-6 or any(abs(v) > 1e-6 for v in (t.x, t.y, t.z)):
        raise ValueError("not a horizontal force")
    magnitude = math.hypot(f.x, f.y)
    if not 0.0 < magnitude <= MAX_FORCE:
        raise ValueError(f"force of {magnitude} N")
    return f.x, f.y


@dataclass
class EpisodeRecord:
    """What happened in one episode, for the test's assertions."""

    key: int
    fault: str | None
    outcome: str  # the terminal topic's last part
    centre: tuple[float, float]  # the object's centre, world m
    grasp: PoseStamped | None = None  # the accepted grasp_command
    wrench: WrenchStamped | None = None  # the accepted wrench_command
    lever: float | None = None


@dataclass
class StandinArm:
    """The driver: publishers and subscriptions on ``node`` in ``namespace``."""

    node: Node
    namespace: str = "/cell0"
    seed: int = 0
    camera: Camera = field(default_factory=Camera)
    lift_radius: float = 0.02  # m from the object's centre
    snatch_torque: float = 0.1  # N m
    grasp_timeout: float = 20.0
    force_timeout: float = 10.0

    def __post_init__(self) -> None:
        ns, node = self.namespace.rstrip("/"), self.node
        self.rng = np.random.default_rng(self.seed)
        pub = node.create_publisher
        self.info_pub = pub(CameraInfo, f"{ns}/camera/camera_info", LATCHED_QOS)
        self.pose_pub = pub(PoseStamped, f"{ns}/camera/pose", LATCHED_QOS)
        self.raw_pub = pub(Image, f"{ns}/camera/image_raw", CAMERA_QOS)
        self.pubs = {t: pub(Image, f"{ns}/{t}", EPISODE_QOS) for t in IMAGE_TOPICS}
        self.pubs |= {t: pub(PoseStamped, f"{ns}/{t}", EPISODE_QOS) for t in POSE_TOPICS}
        self.pubs["episode/wrench"] = pub(WrenchStamped, f"{ns}/episode/wrench", EPISODE_QOS)
        self.pubs |= {t: pub(Header, f"{ns}/{t}", EPISODE_QOS) for t in TERMINALS}
        self.grasp_commands: list[PoseStamped] = []  # every one received
        self.wrench_commands: list[WrenchStamped] = []
        self.refused: list[str] = []  # commands dropped, with the reason
        self.command_subs = {
            "grasp_command": node.create_subscription(
                PoseStamped, f"{ns}/grasp_command", self.grasp_commands.append, EPISODE_QOS),
            "wrench_command": node.create_subscription(
                WrenchStamped, f"{ns}/wrench_command", self.wrench_commands.append,
                EPISODE_QOS)}
        self.records: list[EpisodeRecord] = []
        self._last_key = 0
        now = node.get_clock().now().to_msg()
        self.info_pub.publish(self.camera.info(now))
        self.pose_pub.publish(self.camera.pose(now))

    # ------------------------------------------------------------------ helpers
    def subscribers(self, topic: str) -> int:
        """Matched subscriptions of one of the driver's episode topics."""
        return self.pubs[topic].get_subscription_count()

    def commanders(self, topic: str) -> int:
        """Matched publishers of ``grasp_command`` or ``wrench_command``."""
        return self.command_subs[topic].get_publisher_count()

    def _new_key(self) -> int:
        self._last_key = max(self.node.get_clock().now().nanoseconds, self._last_key + 1)
        return self._last_key

    def _image(self, centre_px: tuple[float, float], radius: float,
               colour: np.ndarray) -> np.ndarray:
        size = self.camera.size
        image = np.empty((size, size, 3), np.uint8)
        image[:] = TABLE
        vv, uu = np.mgrid[0:size, 0:size]
        disc = (uu - centre_px[0]) ** 2 + (vv - centre_px[1]) ** 2 <= radius**2
        image[disc] = colour
        return image

    def _publish(self, topic: str, msg) -> None:
        self.pubs[topic].publish(msg)

    def _wait(self, executor: Executor, inbox: list, episode: int, read, timeout: float):
        """The first valid command of ``episode`` in ``inbox``; others are refused."""
        deadline = time.monotonic() + timeout
        seen = 0
        while time.monotonic() < deadline:
            while seen < len(inbox):
                msg = inbox[seen]
                seen += 1
                if key(msg.header.stamp) != episode:
                    self.refused.append(f"stamp {key(msg.header.stamp)} is not episode "
                                        f"{episode}")
                    continue
                try:
                    return msg, read(msg)
                except ValueError as error:
                    self.refused.append(str(error))
            executor.spin_once(timeout_sec=0.02)
        return None, None

    def _finish(self, record: EpisodeRecord, terminal: str) -> EpisodeRecord:
        self._publish(f"episode/{terminal}", Header(stamp=stamp_of(record.key)))
        record.outcome = terminal
        self.records.append(record)
        return record

    # ------------------------------------------------------------------ the episode
    def run_episode(self, executor: Executor, fault: str | None = None) -> EpisodeRecord:
        """One episode, step by step as in msg_docs/topics.md."""
        cam = self.camera
        episode = self._new_key()
        stamp = stamp_of(episode)
        centre_px = tuple(float(c) for c in self.rng.integers(70, cam.size - 70, size=2))
        colour = self.rng.integers(20, 120, size=3).astype(np.uint8)
        centre = cam.world(*centre_px, 0.0)
        record = EpisodeRecord(episode, fault, "", centre)
        state = self._image(centre_px, 11, colour)
        self.grasp_commands.clear()
        self.wrench_commands.clear()
        # 1. s
        self.raw_pub.publish(image_msg(state, stamp))
        if fault == "bad_state":
            rgba = np.concatenate([state, np.full(state.shape[:2] + (1,), 255, np.uint8)], 2)
            self._publish("episode/state", image_msg(rgba, stamp, "rgba8"))
        else:
            self._publish("episode/state", image_msg(state, stamp))
        # 2. a^R
        timeout = 1.5 if fault == "bad_state" else self.grasp_timeout
        command, grasp = self._wait(executor, self.grasp_commands, episode, read_grasp, timeout)
        if fault == "bad_state":
            record.grasp = command  # expected None: the planner dropped the state
            x, y, yaw = centre[0] + 0.1, centre[1], 0.0  # this buggy arm grasps anyway
            self._publish("episode/grasp", grasp_msg(x, y, GRASP_Z, yaw, stamp))
            return self._finish(record, "grasp_failed")
        if command is None:
            return self._finish(record, "aborted")
        x, y, z, yaw = grasp
        u, v = cam.pixel(x, y, z)
        if not cam.inside(u, v):
            self.refused.append(f"grasp at pixel ({u:.1f}, {v:.1f}) is outside the image")
            return self._finish(record, "aborted")
        record.grasp = command
        # 3. execute: the commanded point, as executed, on the grasp plane
        gx, gy = cam.world(u, v, GRASP_Z)
        self._publish("episode/grasp", grasp_msg(gx, gy, GRASP_Z, yaw, stamp))
        lever = math.hypot(gx - centre[0], gy - centre[1])
        record.lever = lever
        if lever > self.lift_radius and fault != "nan_held":
            return self._finish(record, "grasp_failed")
        lifted_px = cam.pixel(centre[0], centre[1], LIFTED_Z - GRASP_Z)
        self._publish("episode/lifted", image_msg(self._image(lifted_px, 13, colour), stamp))
        held = grasp_msg(gx, gy, LIFTED_Z, yaw, stamp)
        if fault == "nan_held":
            held.pose.position.x = math.nan
        self._publish("episode/held", held)
        # 4. a^A
        command, force = self._wait(executor, self.wrench_commands, episode, read_force,
                                    self.force_timeout)
        if command is None:
            return self._finish(record, "aborted")
        record.wrench = command
        # 5. apply it: snatched when the torque about the grasp point is too large
        magnitude = math.hypot(*force)
        snatched = magnitude * lever > self.snatch_torque
        applied = WrenchStamped()
        applied.header.stamp, applied.header.frame_id = stamp, WORLD
        applied.wrench.force.x, applied.wrench.force.y = force
        self._publish("episode/wrench", applied)
        if snatched:  # dropped, lying on the table where the force sent it
            shift = 0.01 * np.asarray(force) / magnitude
            after_px = cam.pixel(centre[0] + shift[0], centre[1] + shift[1], 0.0)
            self._publish("episode/after_force",
                          image_msg(self._image(after_px, 11, colour), stamp))
            return self._finish(record, "snatched")
        self._publish("episode/after_force", image_msg(self._image(lifted_px, 13, colour),
                                                       stamp))
        self._publish("episode/held_after", grasp_msg(gx, gy, LIFTED_Z, yaw, stamp))
        return self._finish(record, "withstood")
