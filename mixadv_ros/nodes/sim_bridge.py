"""ROS 2 node ``sim_bridge``: the simulated cell behind the topic contract.

The node owns a ``RobotCell`` and plays the paper's episode game with the rest of the
graph, publishing and accepting exactly the sim bridge's rows of ``msg_docs/topics.md``
(a real arm driver takes its place by doing the same). An episode is a small state
machine driven by callbacks and one-shot timers; no callback runs longer than one
physics phase (reset, grasp or force)::

    IDLE --start--> WAIT_GRASP --grasp_command--> grasp phase --lifted--> WAIT_FORCE
                     | timeout: aborted             | not lifted: grasp_failed
    WAIT_FORCE --wrench_command--> force phase --> withstood | snatched
                     | timeout: aborted
    (any phase) --reset service--> aborted, then the next episode starts at once

The object poses come from the cell's own random stream,
``EpisodeStreams.from_seed(seed).cell``, consumed by one ``RobotCell.reset`` per
episode exactly as ``experiment.episodes.run_episode`` does, so the graph replays the
in-process runner.

Forces: a ``wrench_command`` is applied as given (msg_docs, contract C2): its horizontal
force (fx, fy) N in any direction, and its ``torque.z`` (the torque about the object's
centre of mass of a push off the centre of mass) as the application point
com + (F x tau) / |F|^2, through ``RobotCell.perturb(F, None, None, point)``. The paper's
four directions are only how its random agent samples. ``episode/wrench`` records the
force and torque actually applied. A ``wrench_command`` in frame ``helper_hand`` is the
person's second hand instead (``RobotCell.reseat``), and one in frame ``pulling_hand``
its attack (``RobotCell.pull_through`` in the command's direction); ``episode/wrench``
then carries the hand's peak force in that frame.

Stamps: commands and learner acknowledgements stamped more than ``max_clock_skew`` s from
this node's clock are refused (``graph.stamps.EpisodeStampGate``); the rest must name the
episode in progress exactly, so no single message can stop the cell. Episode keys follow
the node's clock when it jumps back (a restarted simulation).

Pacing (contract C3): with ``pace_to_learner`` the bridge starts no new episode while
more than ``max_unlearned_episodes`` of its complete episodes (grasp_failed, withstood,
snatched) have no acknowledgement on ``episode/learned`` from the learner; after
``pace_timeout`` s of waiting it logs one WARN, forgets the unacknowledged episodes and
goes on.
"""

from __future__ import annotations

import enum
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.timer import Timer
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from mixadv_ros.cell.cell import GraspPose, RobotCell, SimulationError
from mixadv_ros.cell.objects import load_object_spec, resolve_object
from mixadv_ros.cell.settings import load_cell_settings
from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import (
    DIAGNOSTICS,
    EPISODE_LEARNED,
    GROUND_TRUTH_LEVER_ARM,
    LEARNED_QOS,
    episode_key,
    format_stamp,
    stamp_from_key,
)
from mixadv_ros.graph.params import check_finite, declare_settings, setting
from mixadv_ros.graph.runtime import run_node
from mixadv_ros.graph.stamps import NS, EpisodeStampGate, StampVerdict
from mixadv_ros.seeding import role_seeds

# contract.GROUND_TRUTH_LEVER_ARM is sim-only ground truth for the scripted perturber
# roles (msg_docs/topics.md): the object's centre of mass minus the grasp centre, world
# x/y in metres, stamped with the episode, published right before episode/held.
RETRY_PERIOD = 0.1  # s between checks for an episode/state subscriber (or a learner ack)
FAILED_START_RETRY = 1.0  # s before retrying an episode whose reset failed
RESET_REASON = "reset requested"
JUMP_THRESHOLD = 30.0  # s: the node's clock going back by more than this is a restart
LEARNABLE = ("grasp_failed", "withstood", "snatched")  # complete episodes (not aborted)


class Phase(enum.Enum):
    """Where the episode in progress stands."""

    IDLE = "idle"  # no episode in progress
    WAIT_GRASP = "wait_grasp"  # s published, waiting for grasp_command
    WAIT_FORCE = "wait_force"  # s+ and held published, waiting for wrench_command


@dataclass(frozen=True)
class SimBridgeConfig:
    """The sim bridge's parameters (``config/sim_bridge.yaml``); times in seconds."""

    object: str = setting("bar", "built-in object name (bottle, t_shape, bar, half_nut, "
                          "round_nut) or the path of an MJCF file; a change applies from the "
                          "next episode", read_only=False)
    seed: int = setting(0, "run seed; object poses come from "
                        "EpisodeStreams.from_seed(seed).cell")
    cell_config: str = setting("", "YAML with the cell's constants ('' = the installed "
                               "config/cell.yaml)")
    grasp_timeout: float = setting(10.0, "s to wait for grasp_command before episode/aborted",
                                   read_only=False)
    force_timeout: float = setting(10.0, "s to wait for wrench_command before "
                                   "episode/aborted", read_only=False)
    autostart: bool = setting(True, "run episodes back to back (false: only the reset "
                              "service starts one)", read_only=False)
    max_episodes: int = setting(0, "episodes to start automatically (0 = unlimited); reset "
                                "still starts one", read_only=False)
    episode_period: float = setting(0.0, "s between the end of an episode and the next "
                                    "automatic start", read_only=False)
    min_subscribers: int = setting(1, "an automatic start waits until episode/state has this "
                                   "many subscribers (e.g. 2: the planner and the learner)",
                                   read_only=False)
    max_clock_skew: float = setting(300.0, "s a command's or acknowledgement's stamp may be "
                                    "from this node's clock; farther ones are refused")
    pace_to_learner: bool = setting(False, "wait for the learner's episode/learned "
                                    "acknowledgements before starting new episodes",
                                    read_only=False)
    max_unlearned_episodes: int = setting(2, "pacing: no automatic start while more than this "
                                          "many complete episodes are unacknowledged",
                                          read_only=False)
    pace_timeout: float = setting(60.0, "pacing: s to wait for acknowledgements, then one WARN "
                                  "and go on", read_only=False)

    def __post_init__(self) -> None:
        try:
            load_object_spec(resolve_object(self.object))
        except ValueError as error:
            raise ValueError(f"object: {error}") from None
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        try:
            load_cell_settings(Path(self.cell_config) if self.cell_config else None)
        except (ValueError, OSError) as error:
            raise ValueError(f"cell_config: {error}") from None
        for name in ("grasp_timeout", "force_timeout", "pace_timeout", "max_clock_skew"):
            check_finite(name, getattr(self, name))
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0 s, got {getattr(self, name)!r}")
        check_finite("episode_period", self.episode_period, minimum=0.0)
        for name, minimum in (("max_episodes", 0), ("min_subscribers", 1),
                              ("max_unlearned_episodes", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
        for name in ("autostart", "pace_to_learner"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")


def next_episode_key(now_ns: int, last_key: int) -> int:
    """The key (stamp, ns) of a new episode: the clock ``now_ns``, unique per episode
    (``last_key + 1`` if the clock has not moved on), and following the clock when it
    jumps back by more than ``JUMP_THRESHOLD`` (a restarted simulation) instead of
    running ahead of it for good, where every receiver would refuse the stamps."""
    if now_ns > last_key or last_key - now_ns > JUMP_THRESHOLD * NS:
        return now_ns
    return last_key + 1


def application_point(com: np.ndarray, force: np.ndarray, torque_z: float) -> np.ndarray | None:
    """Where a push acts, from its force and torque about the centre of mass ``com``
    (contract C2): the point com + (F x tau) / |F|^2 of the line of action closest to
    the centre of mass, or ``None`` (the centre of mass itself) for ``torque_z = 0``."""
    if torque_z == 0.0:
        return None
    fx, fy = float(force[0]), float(force[1])
    squared = fx * fx + fy * fy
    return np.array([com[0] + fy * torque_z / squared, com[1] - fx * torque_z / squared,
                     com[2]])


class SimBridge(Node):
    """The simulated cell as a node: camera, episodes, grasp and force execution, reset.

    Parameters are the fields of :class:`SimBridgeConfig` (see ``config/sim_bridge.yaml``).
    """

    def __init__(self, **kwargs) -> None:
        super().__init__("sim_bridge", **kwargs)
        self.settings: SimBridgeConfig = declare_settings(self, SimBridgeConfig,
                                                          on_change=self._on_settings)
        # Runs before the scheme's check (rclpy calls the newest callback first): a new
        # object is compiled now (cached), so that the next reset cannot fail on it.
        self.add_on_set_parameters_callback(self._compile_new_object)
        settings = self.settings
        config, _ = load_cell_settings(Path(settings.cell_config) if settings.cell_config
                                       else None)
        self.cell = RobotCell(config, render=True)
        self.cell.load(settings.object)  # fail fast on a model that does not compile
        # The cell's role stream, exactly EpisodeStreams.from_seed(seed).cell.
        self._cell_rng = np.random.default_rng(role_seeds(settings.seed)[0])

        self._phase = Phase.IDLE
        self._episode: int | None = None  # key (stamp in ns) of the episode in progress
        self._last_key = 0
        self._grasp_site = -1
        self._object_body = -1
        self._deadline: Timer | None = None
        self._next_start: Timer | None = None
        self._last_terminal = ""
        # One gate per incoming stream: far-from-clock stamps are refused with a reason.
        self._gates = {name: EpisodeStampGate(settings.max_clock_skew, JUMP_THRESHOLD)
                       for name in ("grasp_command", "wrench_command", EPISODE_LEARNED)}
        self._unlearned: OrderedDict[int, None] = OrderedDict()  # complete, not acknowledged
        self._pace_since: int | None = None  # ns, node clock: when pacing began to hold
        self.counters = {"episodes": 0, "grasp_failed": 0, "withstood": 0, "snatched": 0,
                         "aborted": 0, "dropped_commands": 0, "learned_acks": 0,
                         "dropped_acks": 0, "pace_timeouts": 0}

        episode, latched = contract.EPISODE_QOS, contract.LATCHED_QOS
        self._image_pub = self.create_publisher(Image, contract.CAMERA_IMAGE, contract.CAMERA_QOS)
        self._info_pub = self.create_publisher(CameraInfo, contract.CAMERA_INFO, latched)
        self._camera_pose_pub = self.create_publisher(PoseStamped, contract.CAMERA_POSE, latched)
        self._state_pub = self.create_publisher(Image, contract.EPISODE_STATE, episode)
        self._grasp_pub = self.create_publisher(PoseStamped, contract.EPISODE_GRASP, episode)
        self._lifted_pub = self.create_publisher(Image, contract.EPISODE_LIFTED, episode)
        self._lever_pub = self.create_publisher(Vector3Stamped, GROUND_TRUTH_LEVER_ARM, episode)
        self._held_pub = self.create_publisher(PoseStamped, contract.EPISODE_HELD, episode)
        self._wrench_pub = self.create_publisher(WrenchStamped, contract.EPISODE_WRENCH, episode)
        self._after_pub = self.create_publisher(Image, contract.EPISODE_AFTER_FORCE, episode)
        self._held_after_pub = self.create_publisher(PoseStamped, contract.EPISODE_HELD_AFTER,
                                                     episode)
        self._terminal_pubs = {
            topic: self.create_publisher(Header, topic, episode)
            for topic in contract.TERMINAL_TOPICS
        }
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)

        now = self.get_clock().now().to_msg()
        self._info_pub.publish(contract.camera_info_msg(self.cell.camera, now))
        self._camera_pose_pub.publish(contract.camera_pose_msg(self.cell.camera, now))

        self.create_subscription(PoseStamped, contract.GRASP_COMMAND, self._on_grasp_command,
                                 episode)
        self.create_subscription(WrenchStamped, contract.WRENCH_COMMAND,
                                 self._on_wrench_command, episode)
        self.create_subscription(Header, EPISODE_LEARNED, self._on_learned, LEARNED_QOS)
        self.create_service(Trigger, contract.RESET_SERVICE, self._on_reset)
        self.create_timer(1.0, self._publish_diagnostics)

        if settings.autostart:
            self._schedule_start(0.0)
        self.get_logger().info(
            f"cell ready: object {settings.object!r}, seed {settings.seed}, autostart "
            f"{settings.autostart}, pace_to_learner {settings.pace_to_learner}")

    # ------------------------------------------------------------------ parameters
    def _compile_new_object(self, parameters: list[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == "object" and isinstance(parameter.value, str):
                try:
                    self.cell.load(parameter.value)
                except ValueError as exc:
                    return SetParametersResult(successful=False, reason=f"object: {exc}")
        return SetParametersResult(successful=True)

    def _on_settings(self, settings: SimBridgeConfig) -> None:
        started = settings.autostart and not self.settings.autostart
        self.settings = settings
        # Switching autostart on while idle starts the next episode.
        if started and self._phase is Phase.IDLE and self._next_start is None:
            self._schedule_start(0.0)

    # ------------------------------------------------------------------ timers
    def _one_shot(self, delay: float, callback: Callable[[], None]) -> Timer:
        timer: Timer | None = None

        def fire() -> None:
            self.destroy_timer(timer)
            callback()

        timer = self.create_timer(max(delay, 1e-4), fire)
        return timer

    def _cancel(self, timer: Timer | None) -> None:
        if timer is not None:
            self.destroy_timer(timer)

    def _schedule_start(self, delay: float) -> None:
        self._cancel(self._next_start)
        self._next_start = self._one_shot(delay, self._auto_start)

    def _arm_deadline(self, name: str) -> None:
        self._cancel(self._deadline)
        key, phase = self._episode, self._phase
        self._deadline = self._one_shot(getattr(self.settings, name),
                                        lambda: self._on_timeout(key, phase, name))

    # ------------------------------------------------------------------ pacing
    def _held_by_learner(self) -> bool:
        """Pacing (contract C3): whether the learner is too far behind to start now."""
        settings = self.settings
        if not settings.pace_to_learner or \
                len(self._unlearned) <= settings.max_unlearned_episodes:
            self._pace_since = None
            return False
        now = self.get_clock().now().nanoseconds
        if self._pace_since is None:
            self._pace_since = now
        if now - self._pace_since < settings.pace_timeout * NS:
            return True
        self.counters["pace_timeouts"] += 1
        self.get_logger().warning(
            f"no episode/learned for {len(self._unlearned)} complete episodes within "
            f"pace_timeout = {settings.pace_timeout} s: going on without them")
        self._unlearned.clear()
        self._pace_since = None
        return False

    def _on_learned(self, msg: Header) -> None:
        key = episode_key(msg.stamp)
        if not self._admit(EPISODE_LEARNED, key):
            self.counters["dropped_acks"] += 1
            return
        if key in self._unlearned:
            del self._unlearned[key]
            self.counters["learned_acks"] += 1
        # An acknowledgement of an episode that is not waiting (a duplicate, one before a
        # pace_timeout, or another cell's) changes nothing.

    # ------------------------------------------------------------------ episodes
    def _auto_start(self) -> None:
        self._next_start = None
        settings = self.settings
        if self._phase is not Phase.IDLE or not settings.autostart:
            return
        limit = settings.max_episodes
        if limit and self.counters["episodes"] >= limit:
            self.get_logger().info(f"max_episodes ({limit}) reached; the reset service starts "
                                   "more")
            return
        # Nobody to plan a grasp (or to learn) yet, or the learner is behind: wait rather
        # than lose the episode.
        if self._state_pub.get_subscription_count() < settings.min_subscribers \
                or self._held_by_learner():
            self._schedule_start(RETRY_PERIOD)
            return
        if self._start_episode() is None:
            self._schedule_start(FAILED_START_RETRY)

    def _new_key(self) -> int:
        self._last_key = next_episode_key(self.get_clock().now().nanoseconds, self._last_key)
        return self._last_key

    def _start_episode(self) -> int | None:
        """Reset the cell (one draw from the cell stream) and publish s; returns the
        episode key, or ``None`` if the reset failed."""
        obj = self.settings.object
        try:
            image = self.cell.reset(obj, seed=self._cell_rng)
            cell_model = self.cell.load(obj)
        except (ValueError, RuntimeError) as exc:
            self.get_logger().error(f"could not reset the cell with object {obj!r}: {exc}")
            return None
        self._grasp_site, self._object_body = cell_model.grasp_site, cell_model.object_body
        key = self._new_key()
        self._episode, self._phase = key, Phase.WAIT_GRASP
        self.counters["episodes"] += 1
        stamp = stamp_from_key(key)
        self._image_pub.publish(contract.image_to_msg(image, stamp))
        self._state_pub.publish(contract.image_to_msg(image, stamp))
        self._arm_deadline("grasp_timeout")
        self.get_logger().debug(f"episode {format_stamp(stamp)} started")
        return key

    def _finish(self, topic: str, reason: str = "", start_next: bool = True) -> None:
        """Publish the terminal message of the episode in progress and go idle."""
        stamp = stamp_from_key(self._episode)
        self._terminal_pubs[topic].publish(Header(stamp=stamp))
        outcome = topic.rsplit("/", 1)[-1]
        self.counters[outcome] += 1
        self._last_terminal = outcome
        if outcome in LEARNABLE and self.settings.pace_to_learner:
            self._unlearned[self._episode] = None
        if topic == contract.EPISODE_ABORTED:
            if reason == RESET_REASON:
                self.get_logger().info(f"episode {format_stamp(stamp)} aborted: {reason}")
            else:
                self.get_logger().warning(f"episode {format_stamp(stamp)} aborted: {reason}")
        self._cancel(self._deadline)
        self._deadline = None
        self._episode, self._phase = None, Phase.IDLE
        if start_next and self.settings.autostart:
            self._schedule_start(self.settings.episode_period)

    def _on_timeout(self, key: int | None, phase: Phase, name: str) -> None:
        self._deadline = None
        if key != self._episode or phase is not self._phase:
            return  # the episode moved on meanwhile
        waited = "grasp_command" if phase is Phase.WAIT_GRASP else "wrench_command"
        self._finish(contract.EPISODE_ABORTED,
                     f"no valid {waited} within {name} = {getattr(self.settings, name)} s")

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response):
        if self._phase is not Phase.IDLE:
            self._finish(contract.EPISODE_ABORTED, RESET_REASON, start_next=False)
        self._cancel(self._next_start)
        self._next_start = None
        key = self._start_episode()
        if key is None:
            response.success, response.message = False, "the cell could not be reset"
            if self.settings.autostart:
                self._schedule_start(FAILED_START_RETRY)
        else:
            response.success = True
            response.message = f"episode {format_stamp(stamp_from_key(key))} started"
        return response

    def _drop(self, command: str, stamp, reason: str) -> None:
        self.counters["dropped_commands"] += 1
        self.get_logger().warning(f"dropped {command} with stamp {format_stamp(stamp)}: {reason}")

    def _admit(self, stream: str, key: int) -> bool:
        """The stamp gate of ``stream``: refuses (with a log line) a stamp far from this
        node's clock. Stale and duplicate stamps are left to the exact episode match."""
        gate, now = self._gates[stream], self.get_clock().now().nanoseconds
        verdict = gate.check(key, now)
        if verdict is StampVerdict.FAR_FROM_CLOCK:
            self.get_logger().warning(f"dropped {stream} with stamp "
                                      f"{format_stamp(stamp_from_key(key))}: "
                                      f"{gate.describe(verdict, key, now)}")
            return False
        return True

    def _check_episode(self, command: str, stamp, phase: Phase) -> bool:
        key = episode_key(stamp)
        if not self._admit(command, key):
            self.counters["dropped_commands"] += 1
            return False
        if key == self._episode and self._phase is phase:
            return True
        if self._episode is None:
            why = "no episode is in progress"
        elif key != self._episode:
            why = (f"not the episode in progress "
                   f"({format_stamp(stamp_from_key(self._episode))})")
        else:
            why = f"the episode in progress is in phase {self._phase.value}"
        self._drop(command, stamp, why)
        return False

    def _grasp_pose(self, config: GraspPose, stamp) -> PoseStamped:
        """The grasp point held now: the grasp centre (between the pad tips) raised to
        the objects' mid-height, and the hand's yaw."""
        x, y, z = self.cell.data.site_xpos[self._grasp_site]
        return contract.pose_to_msg(x, y, z + self.cell.config.grasp_plane, config.theta, stamp)

    def _on_grasp_command(self, msg: PoseStamped) -> None:
        stamp = msg.header.stamp
        if not self._check_episode("grasp_command", stamp, Phase.WAIT_GRASP):
            return
        try:
            x, y, z, yaw = contract.pose_from_msg(msg)
            u, v = self.cell.camera.world_to_pixel(x, y, z)
            outcome = self.cell.grasp(u, v, yaw)
        except ValueError as exc:
            self._drop("grasp_command", stamp, str(exc))
            return  # keep waiting for a valid command until grasp_timeout
        except SimulationError as exc:
            self._finish(contract.EPISODE_ABORTED, str(exc))
            return
        plane = self.cell.config.grasp_plane
        gx, gy = self.cell.camera.pixel_to_world(u, v, plane)
        self._grasp_pub.publish(contract.pose_to_msg(gx, gy, plane, yaw, stamp))
        self._image_pub.publish(contract.image_to_msg(outcome.image,
                                                      self.get_clock().now().to_msg()))
        if not outcome.pre_success:
            self._finish(contract.EPISODE_GRASP_FAILED)
            return
        self._lifted_pub.publish(contract.image_to_msg(outcome.image, stamp))
        arm = self.cell.lever_arm()
        lever = Vector3Stamped()
        lever.header.stamp, lever.header.frame_id = stamp, contract.WORLD_FRAME
        lever.vector.x, lever.vector.y = float(arm[0]), float(arm[1])
        self._lever_pub.publish(lever)
        self._held_pub.publish(self._grasp_pose(outcome.held_configuration, stamp))
        self._phase = Phase.WAIT_FORCE
        self._arm_deadline("force_timeout")

    def _on_wrench_command(self, msg: WrenchStamped) -> None:
        stamp = msg.header.stamp
        if not self._check_episode("wrench_command", stamp, Phase.WAIT_FORCE):
            return
        reseat, pull = contract.is_reseat(msg), contract.is_pull(msg)
        try:
            if reseat:  # the person's second hand (frame helper_hand), not a push
                contract.reseat_from_msg(msg)
                outcome = self.cell.reseat()
            elif pull:  # the second hand's attack (frame pulling_hand)
                outcome = self.cell.pull_through(contract.pull_from_msg(msg)[:2])
            else:
                force, torque_z = contract.push_from_msg(msg)
                com = self.cell.data.xipos[self._object_body].copy()
                point = application_point(com, force, torque_z)
                outcome = self.cell.perturb(force, None, None, point)
        except ValueError as exc:
            self._drop("wrench_command", stamp, str(exc))
            return  # keep waiting for a valid command until force_timeout
        except SimulationError as exc:
            self._finish(contract.EPISODE_ABORTED, str(exc))
            return
        if reseat or pull:  # the hand's peak force, in its frame
            self._wrench_pub.publish(contract.wrench_to_msg(
                outcome.force, stamp, frame_id=msg.header.frame_id))
        else:
            # The torque of the push about the centre of mass at its start, from the point.
            applied_torque = 0.0 if point is None else float(
                np.cross(point - com, outcome.force)[2])
            self._wrench_pub.publish(contract.wrench_to_msg(outcome.force, stamp,
                                                            torque_z=applied_torque))
        self._image_pub.publish(contract.image_to_msg(outcome.image,
                                                      self.get_clock().now().to_msg()))
        self._after_pub.publish(contract.image_to_msg(outcome.image, stamp))
        if outcome.withstood:
            self._held_after_pub.publish(self._grasp_pose(outcome.held_configuration, stamp))
            self._finish(contract.EPISODE_WITHSTOOD)
        else:
            self._finish(contract.EPISODE_SNATCHED)

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus()
        status.name = self.get_fully_qualified_name()
        status.hardware_id = "mujoco"
        status.level = DiagnosticStatus.WARN if self._last_terminal == "aborted" \
            else DiagnosticStatus.OK
        status.message = self._phase.value
        values = {**self.counters, "phase": self._phase.value, "object": self.settings.object,
                  "unlearned": len(self._unlearned)}
        if self._episode is not None:
            values["episode"] = format_stamp(stamp_from_key(self._episode))
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [status]
        self._diag_pub.publish(array)

    def destroy_node(self) -> None:
        self.cell.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """``ros2 run mixadv_ros sim_bridge``."""
    return run_node("sim_bridge", SimBridge, args, settings=SimBridgeConfig,
                    summary=__doc__.split("\n\n")[0])


if __name__ == "__main__":
    raise SystemExit(main())
