"""ROS 2 node ``perturber``: the second agent, standing in for the person.

On every ``episode/held`` the node answers one ``wrench_command`` with the episode's
stamp. Scripted modes (``random``, ``adversarial``, ``collaborative``, ``mixed``) call
``learning.agents.make_agent(mode).act`` once per held episode on the agent's own random
stream, ``EpisodeStreams.from_seed(seed).agent``, exactly as
``experiment.episodes.run_episode`` does, so the graph replays the in-process runner. The
roles that play a part (all but ``random``) need the sim-only ground truth
``ground_truth/lever_arm`` of the same episode; the node waits up to
``lever_arm_timeout`` s for it and otherwise acts without it (with a warning).

``teleop`` mode maps an operator's input, received within ``teleop_window`` s after
``episode/held``, to the force: ``geometry_msgs/Twist`` on ``cmd_vel`` or
``TwistStamped`` on ``cmd_vel_stamped`` (teleop_twist_keyboard publishes either) as
``teleop_gain * (linear.x, linear.y)`` N in world x (image right) and y (image top), or a
``WrenchStamped`` on ``teleop/wrench`` as the force itself. The first non-zero valid
input is published; non-finite values and forces above ``contract.MAX_WRENCH_FORCE`` are
logged and dropped.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.timer import Timer

from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.cell.settings import load_cell_settings
from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import (
    CMD_VEL_STAMPED,
    DIAGNOSTICS,
    GROUND_TRUTH_LEVER_ARM,
    episode_key,
    format_stamp,
    stamp_from_key,
)
from mixadv_ros.graph.runtime import run_node
from mixadv_ros.learning.agents import AGENT_KINDS, make_agent
from mixadv_ros.seeding import role_seeds

MODES = (*AGENT_KINDS, "teleop")
NEEDS_LEVER_ARM = ("adversarial", "collaborative", "mixed")
KEEP_EPISODES = 100  # lever arms and answered stamps remembered


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _positive(value) -> str | None:
    if not (_is_number(value) and math.isfinite(value) and value > 0):
        return f"must be a positive finite number, got {value!r}"
    return None


def _non_negative(value) -> str | None:
    if not (_is_number(value) and math.isfinite(value) and value >= 0):
        return f"must be a finite number >= 0, got {value!r}"
    return None


def _check_mode(value) -> str | None:
    return None if value in MODES else f"must be one of {list(MODES)}, got {value!r}"


def _check_p_help(value) -> str | None:
    if not (_is_number(value) and 0.0 <= value <= 1.0):
        return f"must be a probability in [0, 1], got {value!r}"
    return None


def _check_seed(value) -> str | None:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
        return f"must be an integer >= 0, got {value!r}"
    return None


def _check_object(value) -> str | None:
    if not isinstance(value, str):
        return f"must be a string, got {value!r}"
    try:
        resolve_object(value)
    except ValueError as exc:
        return str(exc)
    return None


def _parameters() -> dict[str, tuple[object, str, bool, Callable[[object], str | None]]]:
    """name -> (default, description, read-only, check); the force defaults come from
    the ``forces`` section of the installed config/cell.yaml."""
    _, forces = load_cell_settings()
    return {
        "mode": ("random", f"second agent: one of {list(MODES)}", False, _check_mode),
        "p_help": (0.5, "mixed mode: probability of helping", False, _check_p_help),
        "seed": (0, "run seed; forces come from EpisodeStreams.from_seed(seed).agent",
                 True, _check_seed),
        "force_base": (forces.base, "N; F ~ base * scale * U(low, high)", False, _positive),
        "force_low": (forces.low, "lower factor of the force range", False, _non_negative),
        "force_high": (forces.high, "upper factor of the force range", False, _non_negative),
        "force_scale": (0.0, "per-object force scale (0 = the object's force_scale)",
                        False, _non_negative),
        "object": ("bar", "object name or MJCF path whose force_scale applies when "
                   "force_scale is 0", False, _check_object),
        "teleop_window": (5.0, "teleop: s after episode/held to wait for operator input",
                          False, _positive),
        "teleop_gain": (20.0, "teleop: N of force per m/s of cmd_vel", False, _positive),
        "lever_arm_timeout": (1.0, "s to wait for ground_truth/lever_arm after episode/held",
                              False, _positive),
    }


FLOAT_PARAMETERS = ("p_help", "force_base", "force_low", "force_high", "force_scale",
                    "teleop_window", "teleop_gain", "lever_arm_timeout")
FORCE_PARAMETERS = ("force_base", "force_low", "force_high")


class Perturber(Node):
    """The second agent as a node (see the module docstring and config/perturber.yaml)."""

    def __init__(self, **kwargs) -> None:
        super().__init__("perturber", **kwargs)
        self._specs = _parameters()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        for name, (default, description, read_only, _) in self._specs.items():
            descriptor = ParameterDescriptor(description=description, read_only=read_only,
                                             dynamic_typing=name in FLOAT_PARAMETERS)
            self.declare_parameter(name, default, descriptor)
        # The agent's role stream, exactly EpisodeStreams.from_seed(seed).agent.
        self._agent_rng = np.random.default_rng(role_seeds(self.get_parameter("seed").value)[2])

        self._lever_arms: OrderedDict[int, np.ndarray] = OrderedDict()
        self._answered: OrderedDict[int, None] = OrderedDict()
        self._waiting: dict[int, Timer] = {}  # held episodes waiting for their lever arm
        self._teleop_episode: int | None = None
        self._teleop_deadline = 0  # ns, node clock
        self._teleop_timer: Timer | None = None
        self.counters = {"answered": 0, "dropped_inputs": 0, "lever_arm_timeouts": 0,
                         "teleop_timeouts": 0}

        episode = contract.EPISODE_QOS
        self._wrench_pub = self.create_publisher(WrenchStamped, contract.WRENCH_COMMAND, episode)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_subscription(PoseStamped, contract.EPISODE_HELD, self._on_held, episode)
        self.create_subscription(Vector3Stamped, GROUND_TRUTH_LEVER_ARM, self._on_lever_arm,
                                 episode)
        self.create_subscription(Twist, contract.CMD_VEL, self._on_twist, episode)
        self.create_subscription(TwistStamped, CMD_VEL_STAMPED,
                                 lambda msg: self._on_twist(msg.twist, CMD_VEL_STAMPED), episode)
        self.create_subscription(WrenchStamped, contract.TELEOP_WRENCH, self._on_teleop_wrench,
                                 episode)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"second agent ready: mode {self.get_parameter('mode').value!r}, "
                               f"seed {self.get_parameter('seed').value}")

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        values = {name: self.get_parameter(name).value for name in self._specs
                  if self.has_parameter(name)}
        for parameter in parameters:
            if parameter.name not in self._specs:
                continue
            reason = self._specs[parameter.name][3](parameter.value)
            if reason is not None:
                return SetParametersResult(successful=False,
                                           reason=f"{parameter.name}: {reason}")
            values[parameter.name] = parameter.value
        if all(name in values for name in FORCE_PARAMETERS):
            try:
                ForceRange(*(float(values[name]) for name in FORCE_PARAMETERS))
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _value(self, name: str):
        return self.get_parameter(name).value

    def _forces(self) -> ForceRange:
        return ForceRange(*(float(self._value(name)) for name in FORCE_PARAMETERS))

    def _scale(self) -> float:
        scale = float(self._value("force_scale"))
        return scale if scale > 0 else resolve_object(self._value("object")).force_scale

    # ------------------------------------------------------------------ scripted modes
    def _on_held(self, msg: PoseStamped) -> None:
        key = episode_key(msg.header.stamp)
        if key in self._answered or key in self._waiting or key == self._teleop_episode:
            self.get_logger().warning(
                f"episode/held {format_stamp(msg.header.stamp)} seen twice; answered once")
            return
        try:
            contract.pose_from_msg(msg)
        except ValueError as error:
            self.get_logger().warning(
                f"dropped episode/held {format_stamp(msg.header.stamp)}: {error}")
            return
        mode = self._value("mode")
        if mode == "teleop":
            self._open_teleop_window(key)
        elif mode in NEEDS_LEVER_ARM and key not in self._lever_arms:
            timeout = float(self._value("lever_arm_timeout"))
            self._waiting[key] = self.create_timer(timeout, lambda: self._lever_arm_missing(key))
        else:
            self._act(key)

    def _on_lever_arm(self, msg: Vector3Stamped) -> None:
        if msg.header.frame_id != contract.WORLD_FRAME or not all(
                math.isfinite(v) for v in (msg.vector.x, msg.vector.y)):
            self.get_logger().warning(
                f"dropped ground_truth/lever_arm {format_stamp(msg.header.stamp)}: frame "
                f"{msg.header.frame_id!r} (expected 'world') or non-finite values")
            return
        key = episode_key(msg.header.stamp)
        self._lever_arms[key] = np.array([msg.vector.x, msg.vector.y])
        while len(self._lever_arms) > KEEP_EPISODES:
            self._lever_arms.popitem(last=False)
        if key in self._waiting:
            self.destroy_timer(self._waiting.pop(key))
            self._act(key)

    def _lever_arm_missing(self, key: int) -> None:
        timer = self._waiting.pop(key, None)
        if timer is None:
            return
        self.destroy_timer(timer)
        self.counters["lever_arm_timeouts"] += 1
        self.get_logger().warning(
            f"no ground_truth/lever_arm for episode {format_stamp(stamp_from_key(key))} within "
            f"{self._value('lever_arm_timeout')} s: acting without it")
        self._act(key)

    def _act(self, key: int) -> None:
        """One draw of the second agent for a held episode (one act() per episode)."""
        mode = self._value("mode")
        mode = mode if mode in AGENT_KINDS else "random"
        agent = make_agent(mode, self._forces(), float(self._value("p_help")))
        lever_arm = self._lever_arms.get(key) if mode in NEEDS_LEVER_ARM else None
        force = agent.act(self._agent_rng, lever_arm, self._scale())
        self._publish(key, force.direction.vector * force.magnitude,
                      f"{mode}: {force.magnitude:.3f} N {force.direction.name.lower()}")

    def _publish(self, key: int, force: np.ndarray, what: str) -> None:
        stamp = stamp_from_key(key)
        self._wrench_pub.publish(contract.wrench_to_msg(force, stamp))
        self._answered[key] = None
        while len(self._answered) > KEEP_EPISODES:
            self._answered.popitem(last=False)
        self.counters["answered"] += 1
        self.get_logger().debug(f"episode {format_stamp(stamp)}: {what}")

    # ------------------------------------------------------------------ teleop
    def _open_teleop_window(self, key: int) -> None:
        self._close_teleop_window()
        window = float(self._value("teleop_window"))
        self._teleop_episode = key
        self._teleop_deadline = self.get_clock().now().nanoseconds + int(window * 1e9)
        self._teleop_timer = self.create_timer(window, self._teleop_expired)
        self.get_logger().info(f"episode {format_stamp(stamp_from_key(key))} held: push within "
                               f"{window} s (cmd_vel, {CMD_VEL_STAMPED} or teleop/wrench)")

    def _close_teleop_window(self) -> None:
        if self._teleop_timer is not None:
            self.destroy_timer(self._teleop_timer)
        self._teleop_timer = None
        self._teleop_episode = None

    def _teleop_expired(self) -> None:
        if self._teleop_episode is not None:
            self.counters["teleop_timeouts"] += 1
            self.get_logger().warning(
                f"no teleop force for episode "
                f"{format_stamp(stamp_from_key(self._teleop_episode))} within the window")
        self._close_teleop_window()

    def _teleop_open(self) -> bool:
        if self._value("mode") != "teleop":
            return False
        if self._teleop_episode is not None and \
                self.get_clock().now().nanoseconds > self._teleop_deadline:
            self._teleop_expired()
        return self._teleop_episode is not None

    def _drop_input(self, source: str, reason: str) -> None:
        self.counters["dropped_inputs"] += 1
        self.get_logger().warning(f"dropped {source} input: {reason}")

    def _on_twist(self, twist: Twist, source: str = contract.CMD_VEL) -> None:
        values = (twist.linear.x, twist.linear.y, twist.linear.z,
                  twist.angular.x, twist.angular.y, twist.angular.z)
        if not all(math.isfinite(v) for v in values):
            self._drop_input(source, f"non-finite values {values}")
            return
        force = float(self._value("teleop_gain")) * np.array([twist.linear.x, twist.linear.y,
                                                               0.0])
        self._teleop_force(force, source)

    def _on_teleop_wrench(self, msg: WrenchStamped) -> None:
        try:
            force = contract.force_from_msg(msg)
        except ValueError as exc:
            self._drop_input(contract.TELEOP_WRENCH, str(exc))
            return
        self._teleop_force(force, contract.TELEOP_WRENCH)

    def _teleop_force(self, force: np.ndarray, source: str) -> None:
        magnitude = math.hypot(force[0], force[1])
        if magnitude > contract.MAX_WRENCH_FORCE:
            self._drop_input(source, f"force {magnitude:.1f} N exceeds the limit of "
                             f"{contract.MAX_WRENCH_FORCE} N")
            return
        if magnitude == 0.0:
            return  # nothing pushed (e.g. a turn key or the stop key)
        if not self._teleop_open():
            self.get_logger().debug(f"{source} input ignored: no held episode is waiting for "
                                    "a teleop push")
            return
        key = self._teleop_episode
        self._close_teleop_window()
        self._publish(key, force, f"teleop ({source}): ({force[0]:.2f}, {force[1]:.2f}) N")

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=self.get_fully_qualified_name(), hardware_id="",
                                  level=DiagnosticStatus.OK, message=self._value("mode"))
        status.values = [KeyValue(key=k, value=str(v)) for k, v in self.counters.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)


def main(args: list[str] | None = None) -> int:
    """``ros2 run mixadv_ros perturber``."""
    return run_node("perturber", Perturber, args)


if __name__ == "__main__":
    raise SystemExit(main())
