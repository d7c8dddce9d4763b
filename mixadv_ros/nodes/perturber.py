"""ROS 2 node ``perturber``: the second agent, standing in for the person.

On every ``episode/held`` the node answers one ``wrench_command`` with the episode's
stamp. Scripted modes (``random``, ``adversarial``, ``collaborative``, ``mixed``) call
``learning.agents.make_agent(mode).act`` once per held episode on the agent's own random
stream, ``EpisodeStreams.from_seed(seed).agent``, exactly as
``experiment.episodes.run_episode`` does, so the graph replays the in-process runner. The
roles that play a part (all but ``random``) use the sim-only ground truth
``ground_truth/lever_arm`` of the same episode; the node waits up to
``lever_arm_timeout`` s for it and otherwise acts without it (with a warning). A real
cell sends no lever arm: there ``lever_arm_timeout:=0`` acts at once on ``episode/held``
(with a lever arm only if one already arrived), without a warning per lift.

Each force is published as contract C2's wrench: the agent's ``AgentForce.force``
(any horizontal direction) and, for a push off the centre of mass, ``torque.z`` =
offset x force about the centre of mass. With ``help_mode`` ``reseat`` a help is the
person's second hand instead: a ``wrench_command`` in frame ``helper_hand`` whose force
gives the help's direction (the sim bridge runs ``RobotCell.reseat``); with
``attack_mode`` ``pull`` an attack is that hand's pull, a ``wrench_command`` in frame
``pulling_hand`` whose force gives the direction it pulls the object in, through the
fingers (``RobotCell.pull_through``). The node loads neither MuJoCo nor torch.

``teleop`` mode maps an operator's input, received within ``teleop_window`` s after
``episode/held``, to the force: ``geometry_msgs/Twist`` on ``cmd_vel`` or
``TwistStamped`` on ``cmd_vel_stamped`` (teleop_twist_keyboard publishes either) as
``teleop_gain * (linear.x, linear.y)`` N in world x (image right) and y (image top), or a
``WrenchStamped`` on ``teleop/wrench`` as the push itself (its force in any horizontal
direction and its ``torque.z``, passed through unchanged). The first non-zero valid
input is published; non-finite values and forces above ``contract.MAX_WRENCH_FORCE`` are
logged and dropped.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped, WrenchStamped
from rclpy.node import Node
from rclpy.timer import Timer

from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.cell.settings import load_force_settings
from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import (
    CMD_VEL_STAMPED,
    DIAGNOSTICS,
    GROUND_TRUTH_LEVER_ARM,
    episode_key,
    format_stamp,
    stamp_from_key,
)
from mixadv_ros.graph.params import check_finite, declare_settings, setting
from mixadv_ros.graph.runtime import run_node
from mixadv_ros.learning.agents import (
    AGENT_KINDS,
    DEFAULT_HELP_BAND,
    DEFAULT_HELP_LEVER,
    AgentForce,
    make_agent,
)
from mixadv_ros.seeding import role_seeds

MODES = (*AGENT_KINDS, "teleop")
NEEDS_LEVER_ARM = tuple(kind for kind in AGENT_KINDS if kind != "random")
KEEP_EPISODES = 100  # lever arms and answered stamps remembered
_FORCES = load_force_settings()  # the defaults: the forces section of config/cell.yaml


@dataclass(frozen=True)
class PerturberConfig:
    """The perturber's parameters (``config/perturber.yaml``); all but ``seed`` may change
    while it runs."""

    mode: str = setting("random", f"second agent: one of {list(MODES)}", read_only=False)
    p_help: float = setting(0.5, "mixed: probability of helping", read_only=False)
    help_lever: float = setting(DEFAULT_HELP_LEVER, "person: lever arm (m) from which it "
                                "always helps; it helps with probability min(1, |lever arm| / "
                                "help_lever)", read_only=False)
    help_cap: float = setting(1.0, "person: its largest probability of helping; it helps "
                              "with probability min(help_cap, |lever arm| / help_lever)",
                              read_only=False)
    help_band: tuple[float, float] = setting(
        DEFAULT_HELP_BAND, "collaborative, mixed, person: a helping push is U(low, high) x "
        "force_base x scale", read_only=False)
    help_mode: str = setting("push", "collaborative, mixed, person: how they help: push (at "
                             "the centre of mass) or reseat (the second hand: a "
                             "wrench_command in frame helper_hand)", read_only=False)
    attack_mode: str = setting("twist", "adversarial, mixed, person: how they attack: twist "
                               "(a push beyond the centre of mass) or pull (the second hand "
                               "pulls the object through the fingers: a wrench_command in "
                               "frame pulling_hand)", read_only=False)
    seed: int = setting(0, "run seed; forces come from EpisodeStreams.from_seed(seed).agent")
    force_base: float = setting(_FORCES.base, "N; F ~ base * scale * U(low, high) (default: "
                                "the forces section of config/cell.yaml)", read_only=False)
    force_low: float = setting(_FORCES.low, "lower factor of the force range", read_only=False)
    force_high: float = setting(_FORCES.high, "upper factor of the force range",
                                read_only=False)
    force_scale: float = setting(0.0, "per-object force scale (0 = the object's force_scale)",
                                 read_only=False)
    object: str = setting("bar", "object name or MJCF path whose force_scale applies when "
                          "force_scale is 0", read_only=False)
    teleop_window: float = setting(5.0, "teleop: s after episode/held to wait for operator "
                                   "input", read_only=False)
    teleop_gain: float = setting(20.0, "teleop: N of force per m/s of cmd_vel",
                                 read_only=False)
    lever_arm_timeout: float = setting(1.0, "s to wait for ground_truth/lever_arm after "
                                       "episode/held; 0 = do not wait (a real cell, which "
                                       "sends none)", read_only=False)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {list(MODES)}, got {self.mode!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        check_finite("p_help", self.p_help, 0.0, 1.0)
        check_finite("help_lever", self.help_lever)
        check_finite("help_cap", self.help_cap, 0.0, 1.0)
        if len(self.help_band) != 2:
            raise ValueError(f"help_band must be [low, high], got {list(self.help_band)}")
        for name in ("force_base", "force_low", "force_high"):
            check_finite(name, getattr(self, name))
        ForceRange(self.force_base, self.force_low, self.force_high)  # low <= high, base > 0
        for kind in ("adversarial", "collaborative", "mixed", "person"):  # each checks its own
            make_agent(kind, self.forces, self.p_help, self.help_lever, self.help_band,
                       help_cap=self.help_cap, help_mode=self.help_mode,
                       attack_mode=self.attack_mode)
        check_finite("force_scale", self.force_scale, minimum=0.0)
        resolve_object(self.object)
        for name in ("teleop_window", "teleop_gain"):
            check_finite(name, getattr(self, name))
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        check_finite("lever_arm_timeout", self.lever_arm_timeout, minimum=0.0)

    @property
    def forces(self) -> ForceRange:
        return ForceRange(self.force_base, self.force_low, self.force_high)

    @property
    def scale(self) -> float:
        """The force scale in use: ``force_scale``, or the object's when it is 0."""
        return self.force_scale if self.force_scale > 0 else \
            resolve_object(self.object).force_scale


class Perturber(Node):
    """The second agent as a node (see the module docstring and config/perturber.yaml)."""

    def __init__(self, **kwargs) -> None:
        super().__init__("perturber", **kwargs)
        self.settings: PerturberConfig = declare_settings(self, PerturberConfig,
                                                          on_change=self._on_settings)
        # The agent's role stream, exactly EpisodeStreams.from_seed(seed).agent.
        self._agent_rng = np.random.default_rng(role_seeds(self.settings.seed)[2])

        self._lever_arms: OrderedDict[int, np.ndarray] = OrderedDict()
        self._answered: OrderedDict[int, None] = OrderedDict()
        self._waiting: dict[int, Timer] = {}  # held episodes waiting for their lever arm
        self._teleop_episode: int | None = None
        self._teleop_deadline = 0  # ns, node clock
        self._teleop_timer: Timer | None = None
        self.counters = {"answered": 0, "dropped_inputs": 0, "lever_arm_timeouts": 0,
                         "acted_without_lever_arm": 0, "teleop_timeouts": 0}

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
        self.get_logger().info(f"second agent ready: mode {self.settings.mode!r}, seed "
                               f"{self.settings.seed}, lever_arm_timeout "
                               f"{self.settings.lever_arm_timeout} s")

    # ------------------------------------------------------------------ parameters
    def _on_settings(self, settings: PerturberConfig) -> None:
        self.settings = settings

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
        mode, timeout = self.settings.mode, self.settings.lever_arm_timeout
        if mode == "teleop":
            self._open_teleop_window(key)
        elif mode in NEEDS_LEVER_ARM and key not in self._lever_arms and timeout > 0:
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
            f"{self.settings.lever_arm_timeout} s: acting without it")
        self._act(key)

    def _act(self, key: int) -> None:
        """One draw of the second agent for a held episode (one act() per episode)."""
        settings = self.settings
        mode = settings.mode if settings.mode in AGENT_KINDS else "random"
        agent = make_agent(mode, settings.forces, settings.p_help, settings.help_lever,
                           settings.help_band, help_cap=settings.help_cap,
                           help_mode=settings.help_mode, attack_mode=settings.attack_mode)
        lever_arm = self._lever_arms.get(key) if mode in NEEDS_LEVER_ARM else None
        if mode in NEEDS_LEVER_ARM and lever_arm is None:
            self.counters["acted_without_lever_arm"] += 1
        force = agent.act(self._agent_rng, lever_arm, settings.scale)
        self._publish(key, force.force, describe(mode, force), torque_z=force.torque,
                      frame_id=(contract.HELPER_HAND_FRAME if force.reseat
                                else contract.PULLING_HAND_FRAME if force.pull
                                else contract.WORLD_FRAME))

    def _publish(self, key: int, force: np.ndarray, what: str, torque_z: float = 0.0,
                 frame_id: str = contract.WORLD_FRAME) -> None:
        stamp = stamp_from_key(key)
        self._wrench_pub.publish(contract.wrench_to_msg(force, stamp, frame_id=frame_id,
                                                        torque_z=torque_z))
        self._answered[key] = None
        while len(self._answered) > KEEP_EPISODES:
            self._answered.popitem(last=False)
        self.counters["answered"] += 1
        self.get_logger().debug(f"episode {format_stamp(stamp)}: {what}")

    # ------------------------------------------------------------------ teleop
    def _open_teleop_window(self, key: int) -> None:
        self._close_teleop_window()
        window = self.settings.teleop_window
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
        if self.settings.mode != "teleop":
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
        force = self.settings.teleop_gain * np.array([twist.linear.x, twist.linear.y,
                                                               0.0])
        self._teleop_force(force, source)

    def _on_teleop_wrench(self, msg: WrenchStamped) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        if (f.x, f.y, f.z, t.x, t.y, t.z) == (0.0,) * 6:
            return  # nothing pushed
        try:  # the person's push as given: any direction, torque.z for a push off the CoM
            force, torque_z = contract.push_from_msg(msg)
        except ValueError as exc:
            self._drop_input(contract.TELEOP_WRENCH, str(exc))
            return
        self._teleop_force(force, contract.TELEOP_WRENCH, torque_z)

    def _teleop_force(self, force: np.ndarray, source: str, torque_z: float = 0.0) -> None:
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
        self._publish(key, force, f"teleop ({source}): ({force[0]:.2f}, {force[1]:.2f}) N, "
                      f"torque.z {torque_z:.3f} N m", torque_z=torque_z)

    # ------------------------------------------------------------------ diagnostics
    def _publish_diagnostics(self) -> None:
        status = DiagnosticStatus(name=self.get_fully_qualified_name(), hardware_id="",
                                  level=DiagnosticStatus.OK, message=self.settings.mode)
        status.values = [KeyValue(key=k, value=str(v)) for k, v in self.counters.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)


def describe(mode: str, force: AgentForce) -> str:
    """A debug line's account of an agent's push."""
    fx, fy = float(force.force[0]), float(force.force[1])
    if force.reseat:
        return f"{mode} ({force.intent.value}): the second hand reseats towards ({fx:.3f}, " \
               f"{fy:.3f})"
    if force.pull:
        return f"{mode} ({force.intent.value}): the second hand pulls towards ({fx:.3f}, " \
               f"{fy:.3f})"
    where = "at the centre of mass" if force.offset is None else \
        f"at offset ({force.offset[0]:.3f}, {force.offset[1]:.3f}) m"
    return f"{mode} ({force.intent.value}): ({fx:.3f}, {fy:.3f}) N {where}"


def main(args: list[str] | None = None) -> int:
    """``ros2 run mixadv_ros perturber``."""
    return run_node("perturber", Perturber, args, settings=PerturberConfig,
                    summary=__doc__.split("\n\n")[0])


if __name__ == "__main__":
    raise SystemExit(main())
