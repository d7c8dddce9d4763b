"""sim_bridge and perturber as processes: a diagonal teleop push end to end (issue 9,
defect 7), a clean stop on SIGINT and SIGTERM (defect 6), one clear FATAL line for a bad
object (minor), and the modules each node loads (issue 8, item 6)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections import defaultdict

import pytest
from geometry_msgs.msg import PoseStamped, Twist, WrenchStamped
from ros_harness import ROOT, launch, node_env, spin_until, stop
from ros_harness import test_node as ros_test_node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header
from test_node_sim_bridge import grasp_on_object

from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import episode_key, format_stamp, stamp_from_key


def test_a_diagonal_teleop_push_reaches_episode_wrench_unchanged(tmp_path):
    """perturber (teleop) -> wrench_command -> sim_bridge -> episode/wrench: (6, 6) N."""
    ns = "/cell11"
    bridge = launch("sim_bridge", ns, {"seed": 1, "force_timeout": 8.0},
                    log_path=tmp_path / "bridge.log")
    perturber_log = tmp_path / "perturber.log"
    perturber = launch("perturber", ns, {"mode": "teleop", "teleop_window": 6.0,
                                         "teleop_gain": 20.0}, log_path=perturber_log)
    msgs: dict[str, list] = defaultdict(list)
    try:
        with ros_test_node("teleop_e2e") as (node, executor):
            qos = contract.EPISODE_QOS
            for topic, kind, q in ((contract.EPISODE_STATE, Image, qos),
                                   (contract.EPISODE_HELD, PoseStamped, qos),
                                   (contract.EPISODE_WRENCH, WrenchStamped, qos),
                                   (contract.CAMERA_INFO, CameraInfo, contract.LATCHED_QOS),
                                   (contract.CAMERA_POSE, PoseStamped, contract.LATCHED_QOS),
                                   *((t, Header, qos) for t in contract.TERMINAL_TOPICS)):
                node.create_subscription(kind, f"{ns}/{topic}",
                                         lambda m, t=topic: msgs[t].append(m), q)
            grasp_pub = node.create_publisher(PoseStamped, f"{ns}/{contract.GRASP_COMMAND}", qos)
            twist_pub = node.create_publisher(Twist, f"{ns}/{contract.CMD_VEL}", qos)

            def stamped(topic, key):
                return [m for m in msgs[topic]
                        if episode_key(getattr(m, "header", m).stamp) == key]

            # The perturber hears episode/held and the bridge hears the perturber.
            assert spin_until(executor, lambda: grasp_pub.get_subscription_count()
                              and twist_pub.get_subscription_count()
                              and node.count_subscribers(f"{ns}/{contract.EPISODE_HELD}") >= 2
                              and node.count_publishers(f"{ns}/{contract.WRENCH_COMMAND}")
                              and node.count_subscribers(f"{ns}/{contract.WRENCH_COMMAND}")
                              and msgs[contract.CAMERA_INFO] and msgs[contract.CAMERA_POSE],
                              20.0)
            camera = contract.camera_from_msgs(msgs[contract.CAMERA_INFO][0],
                                               msgs[contract.CAMERA_POSE][0])
            held_key = None
            for _ in range(4):  # a grasp across the bar lifts it; a rare slip tries again
                done = {episode_key(m.stamp) for t in contract.TERMINAL_TOPICS for m in msgs[t]}
                assert spin_until(executor, lambda d=done: any(
                    episode_key(m.header.stamp) not in d for m in msgs[contract.EPISODE_STATE]),
                    15.0)
                state = [m for m in msgs[contract.EPISODE_STATE]
                         if episode_key(m.header.stamp) not in done][-1]
                key = episode_key(state.header.stamp)
                image = contract.image_from_msg(state)
                grasp_pub.publish(contract.pose_to_msg(*grasp_on_object(image, camera),
                                                       stamp_from_key(key)))
                assert spin_until(executor, lambda k=key: stamped(contract.EPISODE_HELD, k)
                                  or any(stamped(t, k) for t in contract.TERMINAL_TOPICS), 30.0)
                # The perturber's window opens when it hears episode/held; on a loaded
                # machine its match to the bridge can lag the test node's, so an episode
                # whose window never opened is left to the bridge's force_timeout (the
                # episode aborts) and the next one is tried.
                window = f"episode {format_stamp(stamp_from_key(key))} held: push within"
                if stamped(contract.EPISODE_HELD, key) and spin_until(
                        executor, lambda w=window: w in perturber_log.read_text(), 10.0):
                    held_key = key
                    break
                spin_until(executor, lambda k=key: any(  # the episode ends before the next try
                    stamped(t, k) for t in contract.TERMINAL_TOPICS), 15.0)
            assert held_key is not None, "no lifted bar episode opened the teleop window"
            push = Twist()
            push.linear.x = push.linear.y = 0.3  # x 20 N per m/s: (6, 6) N, diagonal
            twist_pub.publish(push)
            assert spin_until(executor, lambda: stamped(contract.EPISODE_WRENCH, held_key), 30.0)
            (applied,) = stamped(contract.EPISODE_WRENCH, held_key)
            force = applied.wrench.force
            assert (force.x, force.y, force.z) == pytest.approx((6.0, 6.0, 0.0))
            assert spin_until(executor, lambda: stamped(contract.EPISODE_WITHSTOOD, held_key)
                              or stamped(contract.EPISODE_SNATCHED, held_key), 5.0)
    finally:
        stop(bridge, perturber)
    assert "not axis-aligned" not in (tmp_path / "bridge.log").read_text()


@pytest.mark.parametrize("node", ["sim_bridge", "perturber"])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_sigint_and_sigterm_stop_the_node_cleanly(node, signum, tmp_path):
    log = tmp_path / f"{node}.log"
    ready = "cell ready" if node == "sim_bridge" else "second agent ready"
    # A busy node: the bridge runs episodes (its own test node listens), the perturber
    # answers a stream of held episodes.
    process = launch(node, "/cell12", {"grasp_timeout": 0.2} if node == "sim_bridge" else
                     {"mode": "random"}, log_path=log)
    try:
        with ros_test_node("signal_driver") as (test, executor):
            held_pub = test.create_publisher(PoseStamped, f"/cell12/{contract.EPISODE_HELD}",
                                             contract.EPISODE_QOS)
            test.create_subscription(Image, f"/cell12/{contract.EPISODE_STATE}",
                                     lambda m: None, contract.EPISODE_QOS)
            assert spin_until(executor, lambda: ready in log.read_text(), 20.0), log.read_text()
            for i in range(20):
                held_pub.publish(contract.pose_to_msg(0.0, 0.0, 0.3, 0.0,
                                                      stamp_from_key(10**9 * (i + 1))))
                spin_until(executor, lambda: False, 0.05)
            process.send_signal(signum)
            rc = process.wait(15.0)
    finally:
        stop(process)
    text = log.read_text()
    assert rc == 0, text
    assert "Traceback" not in text and "Error" not in text, text


def test_a_bad_object_gives_one_clear_fatal_line(tmp_path):
    broken = tmp_path / "two.xml"
    broken.write_text("<mujoco><worldbody><body name='a'><geom size='.01'/></body>"
                      "<body name='b'><geom size='.01'/></body></worldbody></mujoco>")
    for value, reason in (("teapot", "object: unknown object 'teapot'"),
                          (str(broken), "object: object 'two': ")):
        done = subprocess.run([sys.executable, "-m", "mixadv_ros.nodes.sim_bridge", "--ros-args",
                               "-p", f"object:={value}"], capture_output=True, text=True,
                              timeout=60, cwd=ROOT, env=node_env())
        lines = (done.stdout + done.stderr).strip().splitlines()
        assert done.returncode == 1
        assert len(lines) == 1 and "[FATAL]" in lines[0], lines
        assert f"cannot run: {reason}" in lines[0], lines
        assert "Invalid parameter value" not in lines[0] and "for parameter" not in lines[0]
    assert "2 top-level bodies ('a', 'b')" in lines[0]


def test_the_bridge_does_not_load_torch():
    code = "import sys, mixadv_ros.nodes.sim_bridge; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT, env=node_env()).stdout
    assert out.strip() == "False"


def test_help_prints_the_parameters_and_exits():
    for node, name in (("sim_bridge", "pace_to_learner"), ("perturber", "help_lever")):
        started = time.monotonic()
        done = subprocess.run([sys.executable, "-m", f"mixadv_ros.nodes.{node}", "--help"],
                              capture_output=True, text=True, timeout=60, cwd=ROOT,
                              env=node_env())
        assert done.returncode == 0 and f"  {name} (" in done.stdout
        assert time.monotonic() - started < 30
