"""perturber over real DDS on localhost: the node runs as its own process in a cell
namespace, the test plays the sim bridge (episode/held, ground truth) and the operator.

The tests share one perturber process and run in file order: the first one checks that
the agent stream is consumed exactly as ``run_episode`` consumes it (its first draw
answered the fixture's handshake).
"""

from __future__ import annotations

import math
import subprocess
import sys
import time

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped, WrenchStamped
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_harness import ROOT, launch, node_env, spin_until, stop
from ros_harness import test_node as ros_test_node

from mixadv_ros.cell import Direction
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import (
    CMD_VEL_STAMPED,
    GROUND_TRUTH_LEVER_ARM,
    episode_key,
    format_stamp,
    stamp_from_key,
)
from mixadv_ros.learning.agents import DEFAULT_HELP_BAND, make_agent
from mixadv_ros.seeding import EpisodeStreams

NS = "/cell8"
SEED = 5
FORCES = ForceRange(base=2.0, low=1.0, high=3.0)
SCALE = 1.5  # F in [3, 9] N
PARAMS = {"seed": SEED, "force_base": FORCES.base, "force_low": FORCES.low,
          "force_high": FORCES.high, "force_scale": SCALE, "teleop_window": 1.0,
          "teleop_gain": 20.0, "lever_arm_timeout": 0.5}


class Driver:
    def __init__(self, node, executor) -> None:
        self.node, self.executor = node, executor
        self.wrenches: list[WrenchStamped] = []
        self.first_answer: np.ndarray | None = None  # the handshake's (see ``handshake``)
        qos = contract.EPISODE_QOS
        self.wrench_sub = node.create_subscription(
            WrenchStamped, f"{NS}/{contract.WRENCH_COMMAND}", self.wrenches.append, qos)
        self.held_pub = node.create_publisher(PoseStamped, f"{NS}/{contract.EPISODE_HELD}", qos)
        self.lever_pub = node.create_publisher(Vector3Stamped, f"{NS}/{GROUND_TRUTH_LEVER_ARM}",
                                               qos)
        self.twist_pub = node.create_publisher(Twist, f"{NS}/{contract.CMD_VEL}", qos)
        self.twist_stamped_pub = node.create_publisher(TwistStamped, f"{NS}/{CMD_VEL_STAMPED}",
                                                       qos)
        self.teleop_wrench_pub = node.create_publisher(WrenchStamped,
                                                       f"{NS}/{contract.TELEOP_WRENCH}", qos)
        self.params = AsyncParameterClient(node, f"{NS}/perturber")
        self._next = 1_000_000_000

    def spin_until(self, condition, timeout: float) -> bool:
        return spin_until(self.executor, condition, timeout)

    def new_episode(self) -> int:
        self._next += 1_000_000
        return self._next

    def held(self, key: int) -> None:
        self.held_pub.publish(contract.pose_to_msg(0.0, 0.0, 0.32, 0.5, stamp_from_key(key)))

    def lever_arm(self, key: int, x: float, y: float) -> None:
        msg = Vector3Stamped()
        msg.header.stamp, msg.header.frame_id = stamp_from_key(key), "world"
        msg.vector.x, msg.vector.y = x, y
        self.lever_pub.publish(msg)

    def answers(self, key: int) -> list[WrenchStamped]:
        return [w for w in self.wrenches if episode_key(w.header.stamp) == key]

    def answer(self, key: int, timeout: float = 3.0) -> np.ndarray:
        assert self.spin_until(lambda: self.answers(key), timeout), \
            f"no wrench_command for episode {format_stamp(stamp_from_key(key))}"
        (msg,) = self.answers(key)
        assert msg.header.frame_id == "world"
        return contract.push_from_msg(msg)[0]  # the attack carries a torque (C2)

    def no_new_answer(self, key: int, wait: float) -> None:
        """Nothing (more) is answered for ``key`` within ``wait`` s."""
        before = len(self.answers(key))
        self.spin_until(lambda: False, wait)
        assert len(self.answers(key)) == before

    def handshake(self, tries: int = 15, wait: float = 1.0) -> np.ndarray:
        """Publish one episode's held until its answer comes back, and return the answer.

        A reliable volatile reader drops what reaches it before it has matched the writer,
        and each side matches on its own schedule, so the publishers' subscription counts
        do not prove that the perturber hears a held (nor that this node hears the
        answer). A repeated held is answered once, so the handshake draws exactly one
        force from the agent stream."""
        key = self.new_episode()
        for _ in range(tries):
            self.held(key)
            if self.spin_until(lambda: self.answers(key), wait):
                return self.answer(key)
        raise AssertionError(f"the perturber answered no held episode in {tries * wait:.0f} s")

    def set(self, name: str, value):
        future = self.params.set_parameters([Parameter(name, value=value)])
        assert self.spin_until(future.done, 5.0)
        return future.result().results[0]


@pytest.fixture(scope="module")
def perturber(tmp_path_factory):
    log = tmp_path_factory.mktemp("perturber") / "perturber.log"
    process = launch("perturber", namespace=NS, params=PARAMS, log_path=log)
    try:
        yield process, log
    finally:
        stop(process)


@pytest.fixture(scope="module")
def driver(perturber):
    with ros_test_node("perturber_driver") as (node, executor):
        d = Driver(node, executor)
        pubs = (d.held_pub, d.lever_pub, d.twist_pub, d.twist_stamped_pub, d.teleop_wrench_pub)
        assert d.spin_until(lambda: all(p.get_subscription_count() for p in pubs)
                            and d.wrench_sub.get_publisher_count(), 15.0)
        assert d.params.wait_for_services(timeout_sec=5.0)
        d.first_answer = d.handshake()
        yield d
    assert perturber[0].poll() is None, "perturber exited during the tests"


def direction_of(force: np.ndarray) -> Direction:
    (direction,) = [d for d in Direction if np.allclose(force / np.linalg.norm(force), d.vector)]
    return direction


def test_random_mode_answers_each_held_episode_from_the_agent_stream(driver):
    rng = EpisodeStreams.from_seed(SEED).agent
    expected = [make_agent("random", FORCES).act(rng, None, SCALE) for _ in range(5)]
    first, expected = expected[0], expected[1:]  # the fixture's handshake drew the first
    assert direction_of(driver.first_answer) is first.direction
    assert np.linalg.norm(driver.first_answer) == pytest.approx(first.magnitude, rel=1e-12)
    keys = [driver.new_episode() for _ in expected]
    for key in keys:
        driver.held(key)
    for key, want in zip(keys, expected, strict=True):
        force = driver.answer(key)
        assert force[2] == 0.0 and 3.0 <= np.linalg.norm(force) <= 9.0
        assert direction_of(force) is want.direction  # exactly one of the four
        assert np.linalg.norm(force) == pytest.approx(want.magnitude, rel=1e-12)
    driver.held(keys[0])  # a repeated held is not answered twice
    driver.no_new_answer(keys[0], 0.3)


def test_scripted_roles_use_the_lever_arm_of_the_same_episode(driver):
    arm = np.array([0.08, 0.01])
    unit = arm / np.linalg.norm(arm)
    assert driver.set("mode", "adversarial").successful
    key = driver.new_episode()
    driver.held(key)  # before its lever arm: the node waits for it
    driver.lever_arm(driver.new_episode(), 0.0, 0.08)  # another episode's: not used
    driver.spin_until(lambda: False, 0.1)
    driver.lever_arm(key, *arm)
    force = driver.answer(key)
    # Perpendicular to this episode's lever arm (largest torque), upper half of [3, 9] N.
    assert abs(force[:2] @ unit) < 1e-9 and 6.0 <= np.linalg.norm(force) <= 9.0

    assert driver.set("mode", "collaborative").successful
    key = driver.new_episode()
    driver.lever_arm(key, *arm)
    driver.held(key)
    force = driver.answer(key)
    # Straight from the centre of mass towards the grasp, in the help band x base x scale.
    low, high = DEFAULT_HELP_BAND
    assert force[:2] / np.linalg.norm(force) == pytest.approx(-unit)
    assert low * FORCES.base * SCALE <= np.linalg.norm(force) <= high * FORCES.base * SCALE

    key = driver.new_episode()
    started = time.monotonic()
    driver.held(key)  # no lever arm at all: acts without it after lever_arm_timeout
    force = driver.answer(key)
    assert time.monotonic() - started >= 0.4
    assert np.linalg.norm(force) == pytest.approx(FORCES.base * FORCES.low * SCALE)


def test_bad_parameters_are_refused_with_a_reason(driver):
    refused = driver.set("mode", "friendly")
    assert not refused.successful and "mode" in refused.reason
    assert not driver.set("p_help", 1.5).successful
    refused = driver.set("force_low", 4.0)  # above force_high = 3
    assert not refused.successful and "low <= high" in refused.reason
    assert not driver.set("teleop_gain", math.nan).successful
    assert not driver.set("object", "teapot").successful
    assert not driver.set("seed", 1).successful  # read-only
    assert driver.set("p_help", 1).successful  # an integer is a number too


def test_teleop_maps_cmd_vel_and_wrench_refuses_nan_and_huge(driver, perturber):
    assert driver.set("mode", "teleop").successful
    key = driver.new_episode()
    driver.twist_pub.publish(Twist())  # before held and zero: ignored
    driver.held(key)
    driver.spin_until(lambda: False, 0.1)
    nan = Twist()
    nan.linear.x = math.nan
    driver.twist_pub.publish(nan)
    huge = Twist()
    huge.linear.x = 100.0  # 2000 N
    driver.twist_pub.publish(huge)
    driver.twist_pub.publish(Twist())  # zero: not a push
    driver.no_new_answer(key, 0.3)
    push = Twist()
    push.linear.x = -0.25
    driver.twist_pub.publish(push)
    assert driver.answer(key) == pytest.approx([-5.0, 0.0, 0.0])  # 20 N per m/s, left
    driver.twist_pub.publish(push)  # the window closed with the first push
    driver.no_new_answer(key, 0.2)

    key = driver.new_episode()
    driver.held(key)
    driver.spin_until(lambda: False, 0.1)
    stamped = TwistStamped()
    stamped.twist.linear.y = 0.3
    driver.twist_stamped_pub.publish(stamped)
    assert driver.answer(key) == pytest.approx([0.0, 6.0, 0.0])  # inward

    key = driver.new_episode()
    driver.held(key)
    driver.spin_until(lambda: False, 0.1)
    wrench = contract.wrench_to_msg(np.array([3.0, -4.0, 0.0]), stamp_from_key(0),
                                    torque_z=0.1)
    driver.teleop_wrench_pub.publish(wrench)
    assert driver.spin_until(lambda: driver.answers(key), 3.0)
    (msg,) = driver.answers(key)  # re-stamped, the diagonal push and its torque unchanged
    assert contract.push_from_msg(msg)[0] == pytest.approx([3.0, -4.0, 0.0])
    assert msg.wrench.torque.z == pytest.approx(0.1)

    key = driver.new_episode()
    driver.held(key)
    driver.spin_until(lambda: False, 1.2)  # teleop_window = 1 s passes
    driver.twist_pub.publish(push)
    driver.no_new_answer(key, 0.3)

    log = perturber[1]
    expected = ["dropped cmd_vel input: non-finite values",
                "dropped cmd_vel input: force 2000.0 N exceeds the limit",
                f"no teleop force for episode {format_stamp(stamp_from_key(key))}"]
    assert driver.spin_until(lambda: all(line in log.read_text() for line in expected), 3.0), \
        log.read_text()


def test_lever_arm_timeout_0_acts_at_once_without_a_warning_per_lift(driver, perturber):
    """A real cell sends no lever arm: with lever_arm_timeout 0 a role answers at once."""
    assert driver.set("mode", "mixed").successful
    assert driver.set("lever_arm_timeout", 0.0).successful
    keys = [driver.new_episode() for _ in range(3)]
    started = time.monotonic()
    for key in keys:
        driver.held(key)
    for key in keys:
        driver.answer(key)
    assert time.monotonic() - started < 0.45  # the old node waited lever_arm_timeout each
    log = perturber[1].read_text()
    assert not any(f"no ground_truth/lever_arm for episode {format_stamp(stamp_from_key(k))}"
                   in log for k in keys)
    assert driver.set("lever_arm_timeout", 0.5).successful


def test_person_agent_helps_a_fragile_grasp_and_challenges_a_robust_one(driver):
    assert driver.set("mode", "person").successful
    assert driver.set("help_lever", 0.04).successful
    key = driver.new_episode()
    driver.lever_arm(key, 0.0, 0.08)  # far from the centre of mass: fragile, always helped
    driver.held(key)
    force = driver.answer(key)
    assert force[:2] / np.linalg.norm(force) == pytest.approx([0.0, -1.0])
    (msg,) = driver.answers(key)
    assert msg.wrench.torque.z == 0.0  # the helper pushes at the centre of mass

    key = driver.new_episode()
    driver.lever_arm(key, 0.0, 0.0)  # at the centre of mass: robust, always challenged
    driver.held(key)
    assert 6.0 <= np.linalg.norm(driver.answer(key)) <= 9.0  # adversarial: upper half
    refused = driver.set("help_lever", 0.0)
    assert not refused.successful and "help_lever" in refused.reason
    refused = driver.set("help_band", [2.0, 1.0])
    assert not refused.successful and "help_band" in refused.reason
    refused = driver.set("help_cap", 1.5)
    assert not refused.successful and "help_cap" in refused.reason
    # A person who never helps: the fragile grasp is challenged too.
    assert driver.set("help_cap", 0.0).successful
    key = driver.new_episode()
    driver.lever_arm(key, 0.0, 0.08)
    driver.held(key)
    assert 6.0 <= np.linalg.norm(driver.answer(key)) <= 9.0  # adversarial: upper half
    assert driver.set("help_cap", 1.0).successful


def test_a_reseating_person_sends_the_second_hand_for_a_fragile_grasp(driver):
    """help_mode reseat: the help is a wrench_command in frame helper_hand towards the
    grasp (contract C2), the attack still a push in world; a bad mode is refused."""
    assert driver.set("mode", "person").successful
    assert driver.set("help_mode", "reseat").successful
    key = driver.new_episode()
    driver.lever_arm(key, 0.0, 0.08)  # fragile: always helped
    driver.held(key)
    assert driver.spin_until(lambda: driver.answers(key), 3.0)
    (msg,) = driver.answers(key)
    assert contract.is_reseat(msg)
    direction = contract.reseat_from_msg(msg)
    assert direction[:2] / np.linalg.norm(direction) == pytest.approx([0.0, -1.0])
    key = driver.new_episode()
    driver.lever_arm(key, 0.0, 0.0)  # robust: challenged with a push
    driver.held(key)
    assert 6.0 <= np.linalg.norm(driver.answer(key)) <= 9.0
    refused = driver.set("help_mode", "shove")
    assert not refused.successful and "help_mode" in refused.reason
    assert driver.set("help_mode", "push").successful


def test_a_pulling_person_sends_the_second_hand_to_attack_a_robust_grasp(driver):
    """attack_mode pull: the attack is a wrench_command in frame pulling_hand along the
    lever arm, away from the grasp (contract C2); a bad mode is refused."""
    assert driver.set("mode", "person").successful
    assert driver.set("attack_mode", "pull").successful
    key = driver.new_episode()
    driver.lever_arm(key, 0.001, 0.0)  # robust: challenged, with the pull
    driver.held(key)
    assert driver.spin_until(lambda: driver.answers(key), 3.0)
    (msg,) = driver.answers(key)
    assert contract.is_pull(msg)
    direction = contract.pull_from_msg(msg)
    assert direction[:2] / np.linalg.norm(direction) == pytest.approx([1.0, 0.0])
    assert 6.0 <= np.linalg.norm(direction) <= 9.0  # the twist's draw: upper half
    refused = driver.set("attack_mode", "shove")
    assert not refused.successful and "attack_mode" in refused.reason
    assert driver.set("attack_mode", "twist").successful


def test_the_perturber_loads_neither_torch_nor_mujoco():
    code = ("import sys, mixadv_ros.nodes.perturber; "
            "print(sorted(m for m in ('torch', 'mujoco') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT, env=node_env()).stdout
    assert out.strip() == "[]"
