"""The planner node with candidates=sampled_dense over DDS: it answers what the in-process
policy in that mode chooses, and its camera-to-grasp latency beside patch mode's
(candidates=sampled), measured in the same run with states taking turns."""

from __future__ import annotations

import signal
import statistics
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from ros_harness import launch, spin_until, stop
from ros_harness import test_node as driver_node
from sensor_msgs.msg import Image
from std_msgs.msg import Header
from synthetic_episodes import CAMERA, camera_messages, make_episodes

from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import episode_key, stamp_from_key
from mixadv_ros.learning.policy import GraspPolicy, GraspPolicyConfig
from mixadv_ros.learning.run import initial_net
from mixadv_ros.seeding import role_seeds

SEED = 5
EPISODES = 12
MODES = ("sampled", "sampled_dense")


def test_sampled_dense_planner_matches_the_policy_and_is_faster(tmp_path) -> None:
    planners = [launch("grasp_planner", f"/{mode}", {
        "seed": SEED, "num_patches": 128, "candidates": mode,
        "exploration": "'off'"},  # quoted: YAML reads a bare off as false
        tmp_path / f"{mode}.log") for mode in MODES]
    latency: dict[str, list[float]] = {mode: [] for mode in MODES}
    try:
        with driver_node() as (node, executor):
            pubs, grasps, received = {}, {}, {}
            for mode in MODES:
                pubs[mode] = {topic: node.create_publisher(kind, f"/{mode}/{topic}", qos)
                              for topic, kind, qos in (
                                  (contract.CAMERA_INFO, contract.CameraInfo,
                                   contract.LATCHED_QOS),
                                  (contract.CAMERA_POSE, PoseStamped, contract.LATCHED_QOS),
                                  (contract.EPISODE_STATE, Image, contract.EPISODE_QOS),
                                  (contract.EPISODE_WITHSTOOD, Header,
                                   contract.EPISODE_QOS))}
                grasps[mode], received[mode] = {}, {}

                def on_grasp(msg: PoseStamped, mode: str = mode) -> None:
                    key = episode_key(msg.header.stamp)
                    received[mode][key] = time.perf_counter()
                    grasps[mode][key] = msg

                node.create_subscription(PoseStamped, f"/{mode}/grasp_command", on_grasp,
                                         contract.EPISODE_QOS)
            assert spin_until(executor, lambda: all(
                p[contract.EPISODE_STATE].get_subscription_count() >= 1
                and node.count_publishers(f"/{m}/grasp_command") >= 1
                for m, p in pubs.items()), 60.0)
            for topic, msg in camera_messages():
                for mode in MODES:
                    pubs[mode][topic].publish(msg)
            time.sleep(1.0)  # the latched camera reaches both planners
            episodes = make_episodes(EPISODES, seed=21)
            for episode in episodes:
                for mode in MODES:
                    state = contract.image_to_msg(episode.state, stamp_from_key(episode.key))
                    sent = time.perf_counter()
                    pubs[mode][contract.EPISODE_STATE].publish(state)
                    assert spin_until(executor, lambda m=mode, k=episode.key: k in grasps[m], 20.0)
                    latency[mode].append(1000 * (received[mode][episode.key] - sent))
                    pubs[mode][contract.EPISODE_WITHSTOOD].publish(
                        Header(stamp=stamp_from_key(episode.key)))
            reference = initial_net("", SEED)
            policy = GraspPolicy(reference, GraspPolicyConfig(
                candidates="sampled_dense", exploration="off"))
            rng = np.random.default_rng(role_seeds(SEED)[1])
            for episode in episodes:
                x, y, z, yaw = contract.pose_from_msg(grasps["sampled_dense"][episode.key])
                u, v = CAMERA.world_to_pixel(x, y, z)
                expected = policy.act(episode.state, rng)
                np.testing.assert_allclose([u, v, yaw], [expected.u, expected.v,
                                                         expected.theta], atol=1e-6)
            # SIGTERM while the patch-mode planner is planning (its pass takes > 30 ms):
            # the node ends with exit 0 and no traceback (issue 9: RCLError in _plan).
            last, = make_episodes(1, seed=22)
            pubs["sampled"][contract.EPISODE_STATE].publish(
                contract.image_to_msg(last.state, stamp_from_key(last.key)))
            time.sleep(0.03)
            planners[0].send_signal(signal.SIGTERM)
            assert planners[0].wait(20) == 0
    finally:
        stop(*planners)
    for mode in MODES:
        assert "Traceback" not in (tmp_path / f"{mode}.log").read_text(), mode
    # The first answers include the planners' warm-up (oneDNN kernel choice).
    medians = {mode: statistics.median(values[2:]) for mode, values in latency.items()}
    print(f"camera-to-grasp over DDS, median of {EPISODES - 2}: "
          + ", ".join(f"{mode} {value:.1f} ms" for mode, value in medians.items()))
    assert medians["sampled_dense"] < medians["sampled"], medians
