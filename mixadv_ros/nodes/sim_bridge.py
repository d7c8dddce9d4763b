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

Force directions: the cell pushes in one of the paper's four directions, so a wrench
command's horizontal force (fx, fy) is applied as its magnitude ``hypot(fx, fy)`` along
the nearest of left/right/inward/outward by angle (on an exact 45 deg tie the first in
``Direction`` order wins); a command that is not axis-aligned is logged with the
direction it was snapped to. ``episode/wrench`` reports the force as applied.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.timer import Timer
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from mixadv_ros.cell.cell import Direction, GraspConfiguration, RobotCell, SimulationError
from mixadv_ros.cell.objects import load_object_spec, resolve_object
from mixadv_ros.cell.settings import load_cell_settings
from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import (
    DIAGNOSTICS,
    GROUND_TRUTH_LEVER_ARM,
    episode_key,
    format_stamp,
    stamp_from_key,
)
from mixadv_ros.graph.runtime import run_node
from mixadv_ros.seeding import role_seeds

# contract.GROUND_TRUTH_LEVER_ARM is sim-only ground truth for the scripted perturber
# roles (msg_docs/topics.md): the object's centre of mass minus the grasp centre, world
# x/y in metres, stamped with the episode, published right before episode/held.
AXIS_TOLERANCE = 1e-6  # rad: a wrench this close to a direction counts as axis-aligned
RETRY_PERIOD = 0.1  # s between checks for an episode/state subscriber
FAILED_START_RETRY = 1.0  # s before retrying an episode whose reset failed
RESET_REASON = "reset requested"


class Phase(enum.Enum):
    """Where the episode in progress stands."""

    IDLE = "idle"  # no episode in progress
    WAIT_GRASP = "wait_grasp"  # s published, waiting for grasp_command
    WAIT_FORCE = "wait_force"  # s+ and held published, waiting for wrench_command


def direction_of_force(force: np.ndarray) -> tuple[Direction, float, float]:
    """The cell's reading of a horizontal force: the nearest of the four directions by
    angle, the magnitude, and how far (rad) the force was from that direction.

    Raises
    ------
    ValueError
        For a zero force, which has no direction.
    """
    fx, fy = float(force[0]), float(force[1])
    magnitude = math.hypot(fx, fy)
    if magnitude == 0.0:
        raise ValueError("wrench force is zero: it has no direction to push in")
    members = list(Direction)
    cosines = [(d.value[0] * fx + d.value[1] * fy) / magnitude for d in members]
    best = int(np.argmax(cosines))
    return members[best], magnitude, math.acos(min(1.0, max(-1.0, cosines[best])))


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_positive(value) -> str | None:
    if not (_is_number(value) and math.isfinite(value) and value > 0):
        return f"must be a positive finite number of seconds, got {value!r}"
    return None


def _check_object(value) -> str | None:
    if not isinstance(value, str):
        return f"must be a string, got {value!r}"
    try:
        load_object_spec(resolve_object(value))
    except ValueError as exc:
        return str(exc)
    return None


def _check_cell_config(value) -> str | None:
    if not isinstance(value, str):
        return f"must be a string path, got {value!r}"
    try:
        load_cell_settings(Path(value) if value else None)
    except (ValueError, OSError) as exc:
        return str(exc)
    return None


def _check_seed(value) -> str | None:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
        return f"must be an integer >= 0, got {value!r}"
    return None


def _check_bool(value) -> str | None:
    return None if isinstance(value, bool) else f"must be true or false, got {value!r}"


def _check_max_episodes(value) -> str | None:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
        return f"must be an integer >= 0 (0 = unlimited), got {value!r}"
    return None


def _check_min_subscribers(value) -> str | None:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
        return f"must be an integer >= 1, got {value!r}"
    return None


def _check_period(value) -> str | None:
    if not (_is_number(value) and math.isfinite(value) and value >= 0):
        return f"must be a finite number of seconds >= 0, got {value!r}"
    return None


# name -> (default, description, read-only, check). Numbers in seconds take ints too.
PARAMETERS: dict[str, tuple[object, str, bool, Callable[[object], str | None]]] = {
    "object": ("bar", "built-in object name (bottle, t_shape, bar, half_nut, round_nut) or "
               "the path of an MJCF file; a change applies from the next episode",
               False, _check_object),
    "seed": (0, "run seed; object poses come from EpisodeStreams.from_seed(seed).cell",
             True, _check_seed),
    "cell_config": ("", "YAML with the cell's constants ('' = the installed "
                    "config/cell.yaml)", True, _check_cell_config),
    "grasp_timeout": (10.0, "s to wait for grasp_command before episode/aborted",
                      False, _check_positive),
    "force_timeout": (10.0, "s to wait for wrench_command before episode/aborted",
                      False, _check_positive),
    "autostart": (True, "run episodes back to back (false: only the reset service starts "
                  "one)", False, _check_bool),
    "max_episodes": (0, "episodes to start automatically (0 = unlimited); reset still "
                     "starts one", False, _check_max_episodes),
    "episode_period": (0.0, "s between the end of an episode and the next automatic start",
                       False, _check_period),
    "min_subscribers": (1, "an automatic start waits until episode/state has this many "
                        "subscribers (e.g. 2: the planner and the learner)", False,
                        _check_min_subscribers),
}
FLOAT_PARAMETERS = ("grasp_timeout", "force_timeout", "episode_period")


class SimBridge(Node):
    """The simulated cell as a node: camera, episodes, grasp and force execution, reset.

    Parameters are those of ``PARAMETERS`` (see ``config/sim_bridge.yaml``).
    """

    def __init__(self, **kwargs) -> None:
        super().__init__("sim_bridge", **kwargs)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)
        for name, (default, description, read_only, _) in PARAMETERS.items():
            descriptor = ParameterDescriptor(description=description, read_only=read_only,
                                             dynamic_typing=name in FLOAT_PARAMETERS)
            self.declare_parameter(name, default, descriptor)

        path = self.get_parameter("cell_config").value
        config, _ = load_cell_settings(Path(path) if path else None)
        self.cell = RobotCell(config, render=True)
        self.cell.load(self.get_parameter("object").value)  # fail fast on a bad model
        # The cell's role stream, exactly EpisodeStreams.from_seed(seed).cell.
        self._cell_rng = np.random.default_rng(role_seeds(self.get_parameter("seed").value)[0])

        self._phase = Phase.IDLE
        self._episode: int | None = None  # key (stamp in ns) of the episode in progress
        self._last_key = 0
        self._grasp_site = -1
        self._deadline: Timer | None = None
        self._next_start: Timer | None = None
        self._last_terminal = ""
        self.counters = {"episodes": 0, "grasp_failed": 0, "withstood": 0, "snatched": 0,
                         "aborted": 0, "dropped_commands": 0}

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
        self.create_service(Trigger, contract.RESET_SERVICE, self._on_reset)
        self.create_timer(1.0, self._publish_diagnostics)

        self._ready = True
        if self.get_parameter("autostart").value:
            self._schedule_start(0.0)
        self.get_logger().info(
            f"cell ready: object {self.get_parameter('object').value!r}, seed "
            f"{self.get_parameter('seed').value}, autostart "
            f"{self.get_parameter('autostart').value}")

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name not in PARAMETERS:
                continue
            reason = PARAMETERS[parameter.name][3](parameter.value)
            if reason is None and parameter.name == "object" and getattr(self, "_ready", False):
                try:  # compile it now (cached), so that the next reset cannot fail on it
                    self.cell.load(parameter.value)
                except ValueError as exc:
                    reason = str(exc)
            if reason is not None:
                return SetParametersResult(successful=False,
                                           reason=f"{parameter.name}: {reason}")
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, parameters: list[Parameter]) -> None:
        # Switching autostart on while idle starts the next episode.
        if not getattr(self, "_ready", False):
            return  # still declaring
        if any(p.name == "autostart" and p.value for p in parameters):
            if self._phase is Phase.IDLE and self._next_start is None:
                self._schedule_start(0.0)

    def _seconds(self, name: str) -> float:
        return float(self.get_parameter(name).value)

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
        self._deadline = self._one_shot(self._seconds(name),
                                        lambda: self._on_timeout(key, phase, name))

    # ------------------------------------------------------------------ episodes
    def _auto_start(self) -> None:
        self._next_start = None
        if self._phase is not Phase.IDLE or not self.get_parameter("autostart").value:
            return
        limit = self.get_parameter("max_episodes").value
        if limit and self.counters["episodes"] >= limit:
            self.get_logger().info(f"max_episodes ({limit}) reached; the reset service starts "
                                   "more")
            return
        # Nobody to plan a grasp (or to learn) yet: wait rather than lose the episode.
        if self._state_pub.get_subscription_count() < self.get_parameter("min_subscribers").value:
            self._schedule_start(RETRY_PERIOD)
            return
        if self._start_episode() is None:
            self._schedule_start(FAILED_START_RETRY)

    def _start_episode(self) -> int | None:
        """Reset the cell (one draw from the cell stream) and publish s; returns the
        episode key, or ``None`` if the reset failed."""
        obj = self.get_parameter("object").value
        try:
            image = self.cell.reset(obj, seed=self._cell_rng)
            self._grasp_site = self.cell.load(obj).grasp_site
        except (ValueError, RuntimeError) as exc:
            self.get_logger().error(f"could not reset the cell with object {obj!r}: {exc}")
            return None
        key = max(self.get_clock().now().nanoseconds, self._last_key + 1)  # unique per episode
        self._last_key = key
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
        if topic == contract.EPISODE_ABORTED:
            if reason == RESET_REASON:
                self.get_logger().info(f"episode {format_stamp(stamp)} aborted: {reason}")
            else:
                self.get_logger().warning(f"episode {format_stamp(stamp)} aborted: {reason}")
        self._cancel(self._deadline)
        self._deadline = None
        self._episode, self._phase = None, Phase.IDLE
        if start_next and self.get_parameter("autostart").value:
            self._schedule_start(self._seconds("episode_period"))

    def _on_timeout(self, key: int | None, phase: Phase, name: str) -> None:
        self._deadline = None
        if key != self._episode or phase is not self._phase:
            return  # the episode moved on meanwhile
        waited = "grasp_command" if phase is Phase.WAIT_GRASP else "wrench_command"
        self._finish(contract.EPISODE_ABORTED,
                     f"no valid {waited} within {name} = {self._seconds(name)} s")

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response):
        if self._phase is not Phase.IDLE:
            self._finish(contract.EPISODE_ABORTED, RESET_REASON, start_next=False)
        self._cancel(self._next_start)
        self._next_start = None
        key = self._start_episode()
        if key is None:
            response.success, response.message = False, "the cell could not be reset"
            if self.get_parameter("autostart").value:
                self._schedule_start(FAILED_START_RETRY)
        else:
            response.success = True
            response.message = f"episode {format_stamp(stamp_from_key(key))} started"
        return response

    def _drop(self, command: str, stamp, reason: str) -> None:
        self.counters["dropped_commands"] += 1
        self.get_logger().warning(f"dropped {command} with stamp {format_stamp(stamp)}: {reason}")

    def _check_episode(self, command: str, stamp, phase: Phase) -> bool:
        key = episode_key(stamp)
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

    def _grasp_pose(self, config: GraspConfiguration, stamp) -> PoseStamped:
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
        self._held_pub.publish(self._grasp_pose(outcome.held, stamp))
        self._phase = Phase.WAIT_FORCE
        self._arm_deadline("force_timeout")

    def _on_wrench_command(self, msg: WrenchStamped) -> None:
        stamp = msg.header.stamp
        if not self._check_episode("wrench_command", stamp, Phase.WAIT_FORCE):
            return
        try:
            force = contract.force_from_msg(msg)
            direction, magnitude, off_axis = direction_of_force(force)
            outcome = self.cell.perturb(direction, magnitude)
        except ValueError as exc:
            self._drop("wrench_command", stamp, str(exc))
            return  # keep waiting for a valid command until force_timeout
        except SimulationError as exc:
            self._finish(contract.EPISODE_ABORTED, str(exc))
            return
        if off_axis > AXIS_TOLERANCE:
            self.get_logger().info(
                f"wrench ({force[0]:.3f}, {force[1]:.3f}) N of episode {format_stamp(stamp)} "
                f"is not axis-aligned: applied {magnitude:.3f} N {direction.name.lower()} "
                f"({math.degrees(off_axis):.1f} deg off)")
        self._wrench_pub.publish(contract.wrench_to_msg(outcome.force, stamp))
        self._image_pub.publish(contract.image_to_msg(outcome.image,
                                                      self.get_clock().now().to_msg()))
        self._after_pub.publish(contract.image_to_msg(outcome.image, stamp))
        if outcome.held:
            self._held_after_pub.publish(self._grasp_pose(outcome.held_after, stamp))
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
        values = {**self.counters, "phase": self._phase.value,
                  "object": self.get_parameter("object").value}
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
    return run_node("sim_bridge", SimBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())
