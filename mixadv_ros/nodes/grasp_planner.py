"""ROS 2 node ``grasp_planner``: serves the grasp CNN W of one cell.

For every ``episode/state`` (s, stamp T) it answers ``grasp_command`` (stamp T) with
``GraspPolicy.act(s, rng, previous_failed)``: the chosen pixel is mapped onto the plane
z = 0.02 m with the camera of ``camera/camera_info`` + ``camera/pose`` and sent as the
grasp point with the finger axis's yaw. ``rng`` is the policy's own random stream
``role_seeds(seed)[1]`` (``mixadv_ros.seeding.EpisodeStreams``), so a planner seeded
like the in-process runner draws the same candidates.

``previous_failed`` (the exploration rule) is whether the previous episode of the cell
ended in ``episode/grasp_failed``; ``episode/withstood``/``episode/snatched`` reset it and
``episode/aborted`` leaves it as it was, as in ``experiment.protocol.train_iteration``.
States are answered in order, one at a time: a state waits until the terminal message of
the episode planned before it has arrived (at most ``terminal_wait`` s, then it is
planned with what is known and a warning is logged).

With ``sync_weights`` the planner plans the e-th learnable episode (counted from its
start) only with the learner's weights of iteration >= floor(e / episodes_per_iteration),
queueing the state until they arrive: the graph then replays the in-process runner.
A state whose episode ends (e.g. aborted by the bridge's timeout) while it waits is
dropped from the queue.

Stamps: a state stamped more than ``max_clock_skew`` s from this node's clock is refused,
so no single message can make every later state look stale; a stream of states that
jumps back in time (a restarted simulation) is followed (``graph.stamps.EpisodeStampGate``).

Candidates: ``candidates:=sampled_dense`` (the default, as in ``experiment``) draws the
paper's Ng sampled centres, moves each to the net's 8 px grid and scores them in one
dense pass (the same choice as patch mode among those centres, several times faster);
``sampled`` scores the Ng sampled patches one by one (the paper's policy, and that of the
runs published before the default changed); ``dense`` scores the whole grid on the object.

``/weights`` (latched) hot-swaps W; a blob that is truncated, foreign (another format,
or another architecture than this planner's net) or non-finite is refused with the
reason logged, and the planner keeps planning with the weights it has.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict, deque
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header, UInt8MultiArray, UInt32

from mixadv_ros.cell.camera import TopCamera
from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import episode_key
from mixadv_ros.graph.params import check_finite, declare_settings, setting
from mixadv_ros.graph.runtime import REFUSED, run_node
from mixadv_ros.graph.stamps import EpisodeStampGate, StampVerdict
from mixadv_ros.learning.checkpoints import CheckpointError, weights_from_bytes
from mixadv_ros.learning.grasp_net import configure_cpu
from mixadv_ros.learning.policy import Grasp, GraspPolicy, GraspPolicyConfig
from mixadv_ros.learning.run import initial_net, weights_iteration
from mixadv_ros.seeding import role_seeds

GRASP_PLANE = 0.02  # m: the objects' mid-height, where grasp pixels are mapped to
DEBUG_IMAGE = "~/debug_image"
# Latched UInt32: the iteration of the weights just swapped in (the graph benchmark times
# /weights -> swap by it).
WEIGHTS_ITERATION = "~/weights_iteration"
DIAGNOSTICS = "/diagnostics"
DRAIN_PERIOD = 0.02  # s between checks of the queue while a state waits
JUMP_THRESHOLD = 30.0  # s: states this much older than the newest are a clock jump
_REMEMBERED = 256  # planned episodes kept to match late terminals


@dataclass(frozen=True)
class PlannerConfig:
    """The grasp planner's parameters (``config/grasp_planner.yaml``); times in seconds."""

    seed: int = setting(0, "run seed; the policy's stream is role_seeds(seed)[1]")
    num_patches: int = setting(128, "Ng: candidate grasps scored per state", read_only=False)
    candidates: str = setting("sampled_dense", "sampled_dense (the paper's Ng sampled centres "
                              "moved to the net's 8 px grid, one dense pass) | sampled (the "
                              "paper: Ng patches one by one) | dense (the whole grid on the "
                              "object)", read_only=False)
    exploration: str = setting("after_failure", "after_failure (paper) | off (greedy) | "
                               "epsilon", read_only=False)
    epsilon: float = setting(0.1, "probability of a random grasp under exploration=epsilon",
                             read_only=False)
    initial_weights: str = setting("", "checkpoint to serve until /weights arrive; '' = a "
                                   "fresh net from seed")
    patch_size: int = setting(0, "px: side of the CNN's grasp patch; 0 = the "
                              "initial_weights' (a fresh net: 64); else a fresh net of this "
                              "size, or a check that initial_weights has it")
    sync_weights: bool = setting(False, "plan episode e only with weights of iteration >= "
                                 "floor(e / episodes_per_iteration) from /weights")
    episodes_per_iteration: int = setting(10, "M of the learner (for sync_weights)")
    terminal_wait: float = setting(1.0, "s a state waits for the previous episode's terminal "
                                   "message", read_only=False)
    sync_timeout: float = setting(5.0, "sync_weights: s a state waits for its iteration's "
                                  "weights before it is planned with the weights at hand (an "
                                  "episode the learner lost must not stop the cell)",
                                  read_only=False)
    debug_image: bool = setting(False, "publish ~/debug_image: the state with the chosen "
                                "grasp", read_only=False)
    max_clock_skew: float = setting(300.0, "s a state's stamp may be from this node's clock; "
                                    "farther ones are refused")

    def __post_init__(self) -> None:
        for name in ("seed", "episodes_per_iteration", "patch_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {value!r}")
        for name in ("terminal_wait", "sync_timeout"):
            check_finite(name, getattr(self, name), minimum=0.0)
        if isinstance(self.max_clock_skew, bool) or not isinstance(
                self.max_clock_skew, (int, float)) or not self.max_clock_skew > 0:
            raise ValueError(f"max_clock_skew must be > 0 s, got {self.max_clock_skew!r}")
        for name in ("sync_weights", "debug_image"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if not isinstance(self.initial_weights, str):
            raise ValueError(f"initial_weights must be a path, got {self.initial_weights!r}")
        self.policy_config()  # raises ValueError naming num_patches, candidates, ...

    def policy_config(self) -> GraspPolicyConfig:
        """The policy's settings."""
        return GraspPolicyConfig(num_patches=self.num_patches, candidates=self.candidates,
                                 exploration=self.exploration, epsilon=self.epsilon)


def draw_grasp(image: np.ndarray, grasp: Grasp) -> np.ndarray:
    """The state image with the grasp drawn: the finger-closing axis (red) and the
    centre (green)."""
    import cv2

    out = np.ascontiguousarray(image.copy())
    half = 18.0
    du, dv = half * math.cos(grasp.theta), -half * math.sin(grasp.theta)  # CCW, v down
    a = (int(round(grasp.u - du)), int(round(grasp.v - dv)))
    b = (int(round(grasp.u + du)), int(round(grasp.v + dv)))
    cv2.line(out, a, b, (255, 0, 0), 2, cv2.LINE_AA)
    for end in (a, b):
        cv2.circle(out, end, 3, (255, 0, 0), -1, cv2.LINE_AA)
    cv2.circle(out, (int(round(grasp.u)), int(round(grasp.v))), 3, (0, 255, 0), -1, cv2.LINE_AA)
    return out


class GraspPlannerNode(Node):
    """The ``grasp_planner`` node; see the module docstring."""

    def __init__(self) -> None:
        super().__init__("grasp_planner")
        settings: PlannerConfig = declare_settings(self, PlannerConfig,
                                                   on_change=self._on_settings)
        self.settings = settings
        self.net = initial_net(settings.initial_weights, settings.seed, settings.patch_size)
        self.net.eval()
        self.policy = GraspPolicy(self.net, settings.policy_config())
        self.rng = np.random.default_rng(role_seeds(settings.seed)[1])
        self.sync = settings.sync_weights and settings.episodes_per_iteration > 0
        self.episodes_per_iteration = settings.episodes_per_iteration
        self.gate = EpisodeStampGate(settings.max_clock_skew, JUMP_THRESHOLD)
        self.weights_iteration: int | None = None  # of the last /weights taken
        self._queue: deque[tuple[int, Image, float]] = deque()  # key, state, arrival
        self._planned: OrderedDict[int, bool] = OrderedDict()  # key -> terminal arrived
        self._waiting_for: int | None = None  # the last planned episode, until it ends
        self._previous_failed = False
        self._learnable_done = 0  # e: learnable terminals of planned episodes
        self._last_key = -1
        self._camera: TopCamera | None = None
        self._info: CameraInfo | None = None
        self._pose: PoseStamped | None = None
        self.counters = {"planned": 0, "states_dropped": 0, "weights_taken": 0,
                         "weights_refused": 0, "clock_jumps": 0}
        self.last_refusal = ""
        self._grasp_pub = self.create_publisher(PoseStamped, contract.GRASP_COMMAND,
                                                contract.EPISODE_QOS)
        self._debug_pub = self.create_publisher(Image, DEBUG_IMAGE, contract.CAMERA_QOS)
        self._iteration_pub = self.create_publisher(UInt32, WEIGHTS_ITERATION,
                                                    contract.LATCHED_QOS)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_subscription(CameraInfo, contract.CAMERA_INFO, self._on_camera_info,
                                 contract.LATCHED_QOS)
        self.create_subscription(PoseStamped, contract.CAMERA_POSE, self._on_camera_pose,
                                 contract.LATCHED_QOS)
        self.create_subscription(Image, contract.EPISODE_STATE, self._on_state,
                                 contract.EPISODE_QOS)
        for topic in contract.TERMINAL_TOPICS:
            self.create_subscription(Header, topic, lambda msg, t=topic: self._on_terminal(t, msg),
                                     contract.EPISODE_QOS)
        self.create_subscription(UInt8MultiArray, contract.WEIGHTS, self._on_weights,
                                 contract.LATCHED_QOS)
        self.create_timer(DRAIN_PERIOD, self._drain)
        self.create_timer(1.0, self._publish_diagnostics)
        source = settings.initial_weights or f"a fresh net (seed {settings.seed})"
        config = self.policy.config
        self.get_logger().info(
            f"serving {source}; exploration {config.exploration.value}, "
            f"{config.num_patches} {config.candidates.value} candidates"
            + (f", sync with the learner every {self.episodes_per_iteration} episodes"
               if self.sync else ""))

    # ------------------------------------------------------------------ parameters
    def _on_settings(self, settings: PlannerConfig) -> None:
        """A change of a dynamic parameter, already validated by PlannerConfig."""
        self.settings = settings
        self.policy.config = settings.policy_config()

    # ------------------------------------------------------------------ inputs
    def _on_camera_info(self, msg: CameraInfo) -> None:
        self._info = msg
        self._update_camera()

    def _on_camera_pose(self, msg: PoseStamped) -> None:
        self._pose = msg
        self._update_camera()

    def _update_camera(self) -> None:
        if self._info is None or self._pose is None:
            return
        try:
            self._camera = contract.camera_from_msgs(self._info, self._pose)
        except ValueError as error:
            self.get_logger().error(f"camera refused: {error}")

    def _on_state(self, msg: Image) -> None:
        key = episode_key(msg.header.stamp)
        name = _name(key)
        if any(k == key for k, _, _ in self._queue):
            self._drop_state(f"state {name}: duplicate stamp")
            return
        now = self.get_clock().now().nanoseconds
        verdict = self.gate.check(key, now)
        if not verdict.admitted:
            self._drop_state(f"state {name}: {self.gate.describe(verdict, key, now)}")
            return
        if verdict is StampVerdict.CLOCK_JUMP:
            # The cell restarted: the episodes before the jump will not end any more.
            self.counters["clock_jumps"] += 1
            self.get_logger().warning(f"state {name}: {self.gate.describe(verdict, key, now)}")
            self._waiting_for = None
            self._last_key = -1
        size = None if self._info is None else (self._info.height, self._info.width)
        try:
            contract.image_from_msg(msg, size)
        except ValueError as error:
            self._drop_state(f"state {name}: {error}")
            return
        self._queue.append((key, msg, time.monotonic()))
        self._drain()

    def _on_terminal(self, topic: str, msg: Header) -> None:
        key = episode_key(msg.stamp)
        queued = [entry for entry in self._queue if entry[0] == key]
        if queued:
            self._queue.remove(queued[0])
            self._drop_state(f"state {_name(key)}: its episode ended ({topic}) before it "
                             "was planned")
        elif self._planned.get(key) is False:
            self._planned[key] = True
            if topic != contract.EPISODE_ABORTED:
                self._learnable_done += 1
                if key == self._last_key:  # a late terminal of an older one changes nothing
                    self._previous_failed = topic == contract.EPISODE_GRASP_FAILED
            if key == self._waiting_for:
                self._waiting_for = None
        self._drain()

    def _on_weights(self, msg: UInt8MultiArray) -> None:
        try:
            blob = contract.weights_from_msg(msg)
            state = weights_from_bytes(blob, expected_config=self.net.config)
        except (ValueError, CheckpointError) as error:
            self.counters["weights_refused"] += 1
            self.last_refusal = str(error)
            self.get_logger().warning(f"refused weights: {error}; keeping the current weights")
        else:
            self.net.load_state_dict(state)
            self.net.eval()
            self.weights_iteration = weights_iteration(blob)
            if self.weights_iteration is not None:
                self._iteration_pub.publish(UInt32(data=self.weights_iteration))
            self.counters["weights_taken"] += 1
            self.last_refusal = ""
            self.get_logger().info(f"took the weights of iteration {self.weights_iteration} "
                                   f"({len(blob)} bytes)")
        self._publish_diagnostics()
        self._drain()

    # ------------------------------------------------------------------ planning
    def _drain(self) -> None:
        while self._queue:
            key, msg, arrived = self._queue[0]
            if self._camera is None:
                return
            if self._waiting_for is not None:
                if time.monotonic() - arrived < self.settings.terminal_wait:
                    return
                self.get_logger().warning(
                    f"no terminal message for episode {_name(self._waiting_for)} after "
                    f"{self.settings.terminal_wait:g} s: planning {_name(key)} with "
                    f"previous_failed={self._previous_failed}")
                self._waiting_for = None
            if self.sync:
                needed = self._learnable_done // self.episodes_per_iteration
                if self.weights_iteration is None or self.weights_iteration < needed:
                    if time.monotonic() - arrived < self.settings.sync_timeout:
                        return
                    self.get_logger().warning(
                        f"no weights of iteration {needed} after "
                        f"{self.settings.sync_timeout:g} s: "
                        f"planning {_name(key)} with those of iteration "
                        f"{self.weights_iteration} (did the learner lose an episode?)")
            self._queue.popleft()
            self._plan(key, msg)

    def _plan(self, key: int, msg: Image) -> None:
        camera = self._camera
        try:
            image = contract.image_from_msg(msg, (camera.height_px, camera.width))
        except ValueError as error:
            self._drop_state(f"state {_name(key)}: {error}")
            return
        grasp = self.policy.act(image, self.rng, previous_failed=self._previous_failed)
        x, y = camera.pixel_to_world(grasp.u, grasp.v, GRASP_PLANE)
        self._grasp_pub.publish(contract.pose_to_msg(x, y, GRASP_PLANE, grasp.theta,
                                                     msg.header.stamp))
        self._last_key = key
        self._waiting_for = key
        self._planned[key] = False
        while len(self._planned) > _REMEMBERED:
            self._planned.popitem(last=False)
        self.counters["planned"] += 1
        self.get_logger().info(
            f"episode {_name(key)}: grasp (u {grasp.u:.0f}, v {grasp.v:.0f}, "
            f"theta {math.degrees(grasp.theta):.0f} deg) p={grasp.probability:.3f}"
            + (" explored" if grasp.explored else ""))
        if self.settings.debug_image:
            self._debug_pub.publish(contract.image_to_msg(draw_grasp(image, grasp),
                                                          msg.header.stamp))

    def _drop_state(self, reason: str) -> None:
        self.counters["states_dropped"] += 1
        self.get_logger().warning(f"dropped {reason}")

    def _publish_diagnostics(self) -> None:
        level = DiagnosticStatus.WARN if self.last_refusal else DiagnosticStatus.OK
        status = DiagnosticStatus(
            level=level, name=self.get_fully_qualified_name(),
            message=(f"refused weights: {self.last_refusal}" if self.last_refusal
                     else f"{self.counters['planned']} grasps planned"))
        values = {**self.counters, "weights_iteration": self.weights_iteration,
                  "queued": len(self._queue), "previous_failed": self._previous_failed,
                  "learnable_episodes": self._learnable_done}
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(array)


def _name(key: int) -> str:
    return f"{key // 1_000_000_000}.{key % 1_000_000_000:09d}"


def main(args: list[str] | None = None) -> int:
    """``ros2 run mixadv_ros grasp_planner``."""
    configure_cpu(1)  # several nodes share a few cores
    return run_node("grasp_planner", GraspPlannerNode, args, (*REFUSED, CheckpointError),
                    settings=PlannerConfig, summary=__doc__.split("\n\n")[0])


if __name__ == "__main__":
    raise SystemExit(main())
