"""sim_bridge over real DDS on localhost: the node runs as its own process in a cell
namespace, the test plays grasp planner and perturber from a node of its own."""

from __future__ import annotations

import math
import time
from collections import defaultdict

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3Stamped, WrenchStamped
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_harness import launch, spin_until, stop
from ros_harness import test_node as ros_test_node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from mixadv_ros.cell import RobotCell
from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import (
    GROUND_TRUTH_LEVER_ARM,
    episode_key,
    format_stamp,
    stamp_from_key,
)
from mixadv_ros.nodes.sim_bridge import application_point
from mixadv_ros.seeding import EpisodeStreams

NS = "/cell7"
SEED = 3
GRASP_TIMEOUT = 1.5
SUBSCRIBED = {
    contract.CAMERA_IMAGE: (Image, contract.CAMERA_QOS),
    contract.CAMERA_INFO: (CameraInfo, contract.LATCHED_QOS),
    contract.CAMERA_POSE: (PoseStamped, contract.LATCHED_QOS),
    contract.EPISODE_STATE: (Image, contract.EPISODE_QOS),
    contract.EPISODE_GRASP: (PoseStamped, contract.EPISODE_QOS),
    contract.EPISODE_LIFTED: (Image, contract.EPISODE_QOS),
    contract.EPISODE_HELD: (PoseStamped, contract.EPISODE_QOS),
    GROUND_TRUTH_LEVER_ARM: (Vector3Stamped, contract.EPISODE_QOS),
    contract.EPISODE_WRENCH: (WrenchStamped, contract.EPISODE_QOS),
    contract.EPISODE_AFTER_FORCE: (Image, contract.EPISODE_QOS),
    contract.EPISODE_HELD_AFTER: (PoseStamped, contract.EPISODE_QOS),
    **{topic: (Header, contract.EPISODE_QOS) for topic in contract.TERMINAL_TOPICS},
}


class Driver:
    """Records everything the bridge publishes, keyed by topic, and sends commands."""

    def __init__(self, node, executor) -> None:
        self.node, self.executor = node, executor
        self.msgs: dict[str, list] = defaultdict(list)
        for topic, (msg_type, qos) in SUBSCRIBED.items():
            node.create_subscription(msg_type, f"{NS}/{topic}",
                                     lambda m, t=topic: self.msgs[t].append(m), qos)
        node.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: self.msgs["diagnostics"].append(m), 10)
        self.grasp_pub = node.create_publisher(PoseStamped, f"{NS}/{contract.GRASP_COMMAND}",
                                               contract.EPISODE_QOS)
        self.wrench_pub = node.create_publisher(WrenchStamped, f"{NS}/{contract.WRENCH_COMMAND}",
                                                contract.EPISODE_QOS)
        self.reset_client = node.create_client(Trigger, f"{NS}/{contract.RESET_SERVICE}")

    def spin_until(self, condition, timeout: float) -> bool:
        return spin_until(self.executor, condition, timeout)

    def stamped(self, topic: str, key: int) -> list:
        return [m for m in self.msgs[topic]
                if episode_key(m.header.stamp if hasattr(m, "header") else m.stamp) == key]

    def wait_for(self, topic: str, key: int, timeout: float = 5.0):
        assert self.spin_until(lambda: self.stamped(topic, key), timeout), \
            f"no {topic} for episode {format_stamp(stamp_from_key(key))}"
        return self.stamped(topic, key)[0]

    def terminals(self, key: int) -> list[str]:
        return [t for t in contract.TERMINAL_TOPICS if self.stamped(t, key)]

    def reset(self) -> int:
        """Call the reset service; returns the key of the episode it started."""
        assert self.reset_client.wait_for_service(timeout_sec=5.0)
        future = self.reset_client.call_async(Trigger.Request())
        assert self.spin_until(future.done, 5.0)
        response = future.result()
        assert response.success, response.message
        sec, nanosec = response.message.split()[1].split(".")
        key = int(sec) * 1_000_000_000 + int(nanosec)
        self.wait_for(contract.EPISODE_STATE, key)
        return key


@pytest.fixture(scope="module")
def bridge(tmp_path_factory):
    log = tmp_path_factory.mktemp("sim_bridge") / "sim_bridge.log"
    process = launch("sim_bridge", namespace=NS, log_path=log,
                     params={"seed": SEED, "grasp_timeout": GRASP_TIMEOUT, "force_timeout": 1.5})
    try:
        yield process, log
    finally:
        stop(process)


@pytest.fixture(scope="module")
def driver(bridge):
    with ros_test_node("sim_bridge_driver") as (node, executor):
        d = Driver(node, executor)
        # Every bridge endpoint discovered, both ways, before any test relies on it.
        assert d.spin_until(lambda: all(node.count_publishers(f"{NS}/{t}") for t in SUBSCRIBED)
                            and d.grasp_pub.get_subscription_count()
                            and d.wrench_pub.get_subscription_count(), 15.0), \
            "the sim_bridge endpoints were not discovered"
        yield d
    assert bridge[0].poll() is None, "sim_bridge exited during the tests"


def log_text(bridge) -> str:
    return bridge[1].read_text()


def grasp_on_object(image: np.ndarray, camera) -> tuple[float, float, float, float]:
    """A grasp across the object: the centroid of the non-table pixels, closing axis
    perpendicular to their principal axis, as a grasp point in the world frame."""
    border = np.concatenate([image[0], image[-1], image[:, 0], image[:, -1]])
    table = np.median(border, axis=0)
    vs, us = np.nonzero(np.abs(image.astype(float) - table).sum(axis=2) > 60)
    u, v = us.mean(), vs.mean()
    _, vectors = np.linalg.eigh(np.cov(np.stack([us - u, vs - v])))
    eu, ev = vectors[:, -1]
    yaw = (math.atan2(-ev, eu) + math.pi / 2) % math.pi  # image v points down
    x, y = camera.pixel_to_world(u, v, 0.02)
    return x, y, 0.02, yaw


def test_application_point_of_a_push_off_the_centre_of_mass():
    com = np.array([0.1, -0.2, 0.3])
    force = np.array([6.0, 6.0, 0.0])
    assert application_point(com, force, 0.0) is None  # at the centre of mass
    offset = np.array([0.03, -0.01, 0.0])
    torque = float(np.cross(offset, force)[2])
    point = application_point(com, force, torque)
    # The point lies on the push's line of action and gives back the same torque.
    assert np.cross(point - com, force)[2] == pytest.approx(torque)
    assert np.cross(point - (com + offset), force) == pytest.approx(np.zeros(3), abs=1e-12)
    assert point[2] == com[2]


def test_latched_camera_and_state_image(driver):
    assert driver.spin_until(lambda: driver.msgs[contract.CAMERA_INFO]
                             and driver.msgs[contract.CAMERA_POSE]
                             and driver.msgs[contract.EPISODE_STATE], 10.0)
    info = driver.msgs[contract.CAMERA_INFO][0]
    pose = driver.msgs[contract.CAMERA_POSE][0]
    assert info.header.frame_id == contract.CAMERA_FRAME and pose.header.frame_id == "world"
    camera = contract.camera_from_msgs(info, pose)
    assert (camera.width, camera.height_px) == (285, 285)
    assert camera.height == pytest.approx(2.0)
    state = driver.msgs[contract.EPISODE_STATE][0]
    assert (state.height, state.width, state.encoding) == (285, 285, "rgb8")
    assert state.header.frame_id == contract.CAMERA_FRAME
    image = contract.image_from_msg(state, (285, 285))
    assert image.std() > 10  # an object on the table, not a blank frame
    # The first episode's object pose is the first draw of the cell's role stream, as in
    # the in-process runner.
    cell = RobotCell(render=True)
    try:
        assert np.array_equal(image, cell.reset("bar", seed=EpisodeStreams.from_seed(SEED).cell))
    finally:
        cell.close()
    # The live stream carries the same frame with the episode's stamp.
    key = episode_key(state.header.stamp)
    assert driver.spin_until(lambda: driver.stamped(contract.CAMERA_IMAGE, key), 3.0)


def test_valid_grasp_and_wrench_complete_an_episode_bad_commands_are_dropped(driver, bridge):
    camera = contract.camera_from_msgs(driver.msgs[contract.CAMERA_INFO][0],
                                       driver.msgs[contract.CAMERA_POSE][0])
    key = driver.reset()
    stamp = stamp_from_key(key)
    stale = stamp_from_key(key - 1)
    image = contract.image_from_msg(driver.stamped(contract.EPISODE_STATE, key)[0])
    x, y, z, yaw = grasp_on_object(image, camera)

    driver.grasp_pub.publish(contract.pose_to_msg(x, y, z, yaw, stale))  # stale stamp
    driver.grasp_pub.publish(contract.pose_to_msg(math.nan, y, z, yaw, stamp))  # malformed
    driver.grasp_pub.publish(contract.pose_to_msg(5.0, y, z, yaw, stamp))  # off the image
    driver.spin_until(lambda: False, 0.3)
    assert not driver.stamped(contract.EPISODE_GRASP, key)
    driver.grasp_pub.publish(contract.pose_to_msg(x, y, z, yaw, stamp))

    grasp = driver.wait_for(contract.EPISODE_GRASP, key)
    assert grasp.header.frame_id == "world"
    gx, gy, gz, gyaw = contract.pose_from_msg(grasp)
    assert (gx, gy, gz) == pytest.approx((x, y, z), abs=1e-6)
    assert gyaw == pytest.approx(yaw, abs=1e-6)
    # A grasp across the bar's middle lifts it.
    held = driver.wait_for(contract.EPISODE_HELD, key)
    assert driver.wait_for(contract.EPISODE_LIFTED, key).encoding == "rgb8"
    lever = driver.wait_for(GROUND_TRUTH_LEVER_ARM, key)
    assert lever.header.frame_id == "world" and math.hypot(lever.vector.x, lever.vector.y) < 0.05
    hx, hy, hz, hyaw = contract.pose_from_msg(held)
    assert math.hypot(hx - x, hy - y) < 0.01 and hz > 0.3
    assert hyaw == pytest.approx(yaw, abs=0.05)
    assert not driver.terminals(key)

    # Bad contents WITH the live episode's stamp, so that each content check is reached.
    bad = [np.array([5.0, 0.0, 0.0]), np.array([math.nan, 0.0, 0.0]),
           np.array([math.inf, 0.0, 0.0]), np.array([0.0, -math.inf, 0.0]),
           np.array([0.0, 0.0, 3.0]), np.array([500.0, 0.0, 0.0]), np.array([1e9, 0.0, 0.0]),
           np.array([0.0, 0.0, 0.0])]
    driver.wrench_pub.publish(contract.wrench_to_msg(bad[0], stale))
    for force in bad[1:]:
        driver.wrench_pub.publish(contract.wrench_to_msg(force, stamp))
    driver.wrench_pub.publish(contract.wrench_to_msg(np.array([5.0, 0.0, 0.0]), stamp,
                                                     torque_z=1e9))  # 2e8 m off the object
    far = stamp_from_key(key + 100_000 * 1_000_000_000)  # 100,000 s ahead
    driver.wrench_pub.publish(contract.wrench_to_msg(np.array([5.0, 0.0, 0.0]), far))
    driver.spin_until(lambda: False, 0.3)
    assert not driver.stamped(contract.EPISODE_WRENCH, key) and not driver.terminals(key)
    driver.wrench_pub.publish(contract.wrench_to_msg(np.array([5.0, 1.0, 0.0]), stamp))

    applied = driver.wait_for(contract.EPISODE_WRENCH, key)
    force = applied.wrench.force
    assert (force.x, force.y, force.z) == pytest.approx((5.0, 1.0, 0.0))  # as given
    assert applied.wrench.torque.z == 0.0
    assert driver.wait_for(contract.EPISODE_AFTER_FORCE, key).encoding == "rgb8"
    assert driver.spin_until(lambda: driver.terminals(key), 3.0)
    assert driver.terminals(key) in ([contract.EPISODE_WITHSTOOD], [contract.EPISODE_SNATCHED])
    if driver.terminals(key) == [contract.EPISODE_WITHSTOOD]:
        driver.wait_for(contract.EPISODE_HELD_AFTER, key)

    expected = [
        f"dropped grasp_command with stamp {format_stamp(stale)}: not the episode in progress",
        f"dropped grasp_command with stamp {format_stamp(stamp)}: grasp pose has non-finite",
        f"dropped grasp_command with stamp {format_stamp(stamp)}: grasp centre",
        f"dropped wrench_command with stamp {format_stamp(stale)}: not the episode in progress",
        f"dropped wrench_command with stamp {format_stamp(stamp)}: wrench has non-finite "
        "values: (nan,",
        f"dropped wrench_command with stamp {format_stamp(stamp)}: wrench has non-finite "
        "values: (inf,",
        f"dropped wrench_command with stamp {format_stamp(stamp)}: wrench has non-finite "
        "values: (0.0, -inf,",
        f"dropped wrench_command with stamp {format_stamp(stamp)}: wrench must be a horizontal",
        f"dropped wrench_command with stamp {format_stamp(stamp)}: wrench force 500.0 N exceeds",
        f"dropped wrench_command with stamp {format_stamp(stamp)}: wrench force 1000000000.0 N "
        "exceeds",
        f"dropped wrench_command with stamp {format_stamp(stamp)}: wrench force is zero",
        f"dropped wrench_command with stamp {format_stamp(stamp)}: wrench torque.z 1e+09 N m",
        f"dropped wrench_command with stamp {format_stamp(far)}: stamp +99",
        "s from this node's clock (max_clock_skew 300 s)",
    ]
    assert driver.spin_until(lambda: all(line in log_text(bridge) for line in expected), 3.0), \
        [line for line in expected if line not in log_text(bridge)]


def test_missing_grasp_command_aborts_after_grasp_timeout_then_next_episode(driver):
    key = driver.reset()
    started = time.monotonic()
    driver.wait_for(contract.EPISODE_ABORTED, key, timeout=GRASP_TIMEOUT + 3.0)
    waited = time.monotonic() - started
    assert GRASP_TIMEOUT - 0.3 < waited < GRASP_TIMEOUT + 1.5
    assert driver.terminals(key) == [contract.EPISODE_ABORTED]
    # autostart: the next episode follows on its own.
    assert driver.spin_until(lambda: any(episode_key(m.header.stamp) > key
                                         for m in driver.msgs[contract.EPISODE_STATE]), 3.0)


def test_reset_aborts_the_episode_in_progress_and_starts_a_new_one(driver):
    first = driver.reset()
    second = driver.reset()
    assert second > first
    driver.wait_for(contract.EPISODE_ABORTED, first)
    assert not driver.terminals(second)


def test_diagnostics_count_episodes_and_drops(driver):
    def status():
        for array in reversed(driver.msgs["diagnostics"]):
            for s in array.status:
                if s.name == f"{NS}/sim_bridge":
                    return {kv.key: kv.value for kv in s.values}
        return None

    driver.msgs["diagnostics"].clear()
    assert driver.spin_until(lambda: status() is not None, 3.0)
    values = status()
    assert int(values["episodes"]) >= 1
    for name in ("aborted", "dropped_commands", "grasp_failed", "withstood", "snatched"):
        assert int(values[name]) >= 0
    assert values["object"] == "bar"


def test_bad_parameters_are_refused_with_a_reason(driver):
    client = AsyncParameterClient(driver.node, f"{NS}/sim_bridge")
    assert client.wait_for_services(timeout_sec=5.0)

    def set_one(name, value):
        future = client.set_parameters([Parameter(name, value=value)])
        assert driver.spin_until(future.done, 5.0)
        return future.result().results[0]

    refused = set_one("grasp_timeout", -1.0)
    assert not refused.successful and "grasp_timeout" in refused.reason
    refused = set_one("object", "teapot")
    assert not refused.successful and "unknown object 'teapot'" in refused.reason
    assert not set_one("seed", 4).successful  # read-only: the stream is fixed at start
    assert set_one("episode_period", 0.0).successful
    assert set_one("grasp_timeout", 2).successful  # seconds may be given as an integer


def lift_the_bar(driver) -> int:
    """A new episode whose grasp across the bar's middle lifted it (a rare slip retried);
    returns its key, waiting for a wrench_command."""
    assert driver.spin_until(lambda: driver.msgs[contract.CAMERA_INFO]
                             and driver.msgs[contract.CAMERA_POSE], 5.0)
    camera = contract.camera_from_msgs(driver.msgs[contract.CAMERA_INFO][0],
                                       driver.msgs[contract.CAMERA_POSE][0])
    for _ in range(3):  # a grasp across the bar's middle lifts it; retry a rare slip
        key = driver.reset()
        image = contract.image_from_msg(driver.stamped(contract.EPISODE_STATE, key)[0])
        driver.grasp_pub.publish(contract.pose_to_msg(*grasp_on_object(image, camera),
                                                      stamp_from_key(key)))
        if driver.spin_until(lambda k=key: driver.stamped(contract.EPISODE_HELD, k)
                             or driver.terminals(k), 5.0) and not driver.terminals(key):
            break
    else:
        pytest.fail("no grasp lifted the bar")
    return key


def test_a_diagonal_push_off_the_centre_of_mass_is_applied_as_given(driver):
    """Contract C2: any horizontal force and its torque about the centre of mass."""
    key = lift_the_bar(driver)
    driver.wrench_pub.publish(contract.wrench_to_msg(np.array([2.0, -2.0, 0.0]),
                                                     stamp_from_key(key), torque_z=0.05))
    applied = driver.wait_for(contract.EPISODE_WRENCH, key)
    assert (applied.wrench.force.x, applied.wrench.force.y) == pytest.approx((2.0, -2.0))
    assert applied.wrench.torque.z == pytest.approx(0.05, abs=1e-9)
    assert driver.spin_until(lambda: driver.terminals(key), 3.0)


def test_a_wrench_command_in_pulling_hand_is_the_second_hands_pull(driver, bridge):
    """Contract C2's second hand, attacking: a wrench_command in frame pulling_hand runs
    RobotCell.pull_through in its direction; episode/wrench comes back in pulling_hand
    with the hand's peak force; a pull with a torque is dropped with the reason, and the
    episode waits for a valid one."""
    key = lift_the_bar(driver)
    bad = contract.wrench_to_msg(np.array([1.0, 1.0, 0.0]), stamp_from_key(key),
                                 frame_id=contract.PULLING_HAND_FRAME, torque_z=0.1)
    driver.wrench_pub.publish(bad)
    assert driver.spin_until(lambda: "pull must be a horizontal force without torque"
                             in log_text(bridge), 3.0)
    assert not driver.stamped(contract.EPISODE_WRENCH, key)
    driver.wrench_pub.publish(contract.wrench_to_msg(
        np.array([1.0, 1.0, 0.0]), stamp_from_key(key), frame_id=contract.PULLING_HAND_FRAME))
    applied = driver.wait_for(contract.EPISODE_WRENCH, key)
    assert contract.is_pull(applied) and not contract.is_reseat(applied)
    peak = contract.pull_from_msg(applied, max_force=None)
    assert np.linalg.norm(peak) > 0 and applied.wrench.torque.z == 0.0
    assert driver.spin_until(lambda: driver.terminals(key), 5.0)
    assert driver.stamped(contract.EPISODE_AFTER_FORCE, key)


def test_a_wrench_command_in_helper_hand_is_the_second_hand_not_a_push(driver, bridge):
    """Contract C2's second hand: a wrench_command in frame helper_hand runs
    RobotCell.reseat; episode/wrench comes back in helper_hand with the hand's peak
    force; a reseat command with a torque is dropped with the reason, and the episode
    waits for a valid one."""
    key = lift_the_bar(driver)
    bad = contract.wrench_to_msg(np.array([0.0, 1.0, 0.0]), stamp_from_key(key),
                                 frame_id=contract.HELPER_HAND_FRAME, torque_z=0.1)
    driver.wrench_pub.publish(bad)
    assert driver.spin_until(lambda: "without torque" in log_text(bridge), 3.0)
    assert not driver.stamped(contract.EPISODE_WRENCH, key)
    driver.wrench_pub.publish(contract.wrench_to_msg(
        np.array([0.0, 1.0, 0.0]), stamp_from_key(key), frame_id=contract.HELPER_HAND_FRAME))
    applied = driver.wait_for(contract.EPISODE_WRENCH, key)
    assert contract.is_reseat(applied)
    peak = contract.reseat_from_msg(applied, max_force=None)
    assert np.isfinite(peak).all() and applied.wrench.torque.z == 0.0
    assert driver.spin_until(lambda: driver.terminals(key), 5.0)
    assert driver.terminals(key) == [contract.EPISODE_WITHSTOOD]
    assert driver.stamped(contract.EPISODE_AFTER_FORCE, key)
