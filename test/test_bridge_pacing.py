"""The sim bridge paces itself to the learner (contract C3, issue 8 item 5): with
``pace_to_learner`` it starts no episode while more than ``max_unlearned_episodes`` of its
complete episodes are unacknowledged on ``episode/learned``; an acknowledgement stamped
far from its clock changes nothing; after ``pace_timeout`` it warns once and goes on.
Here a small fake learner sends the acknowledgements."""

from __future__ import annotations

import time

from geometry_msgs.msg import PoseStamped
from ros_harness import launch, spin_until, stop
from ros_harness import test_node as ros_test_node
from sensor_msgs.msg import Image
from std_msgs.msg import Header

from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import EPISODE_LEARNED, LEARNED_QOS, episode_key, stamp_from_key

NS = "/cell13"
NS_PER_S = 1_000_000_000


def test_the_bridge_waits_for_the_learner_and_goes_on_after_pace_timeout(tmp_path):
    log = tmp_path / "bridge.log"
    bridge = launch("sim_bridge", NS, {"pace_to_learner": True, "max_unlearned_episodes": 1,
                                       "pace_timeout": 4.0}, log_path=log)
    states: list[int] = []
    failed: list[int] = []
    try:
        with ros_test_node("fake_learner") as (node, executor):
            qos = contract.EPISODE_QOS
            grasp_pub = node.create_publisher(PoseStamped, f"{NS}/{contract.GRASP_COMMAND}",
                                              qos)
            ack_pub = node.create_publisher(Header, f"{NS}/{EPISODE_LEARNED}", LEARNED_QOS)

            def on_state(msg: Image) -> None:
                key = episode_key(msg.header.stamp)
                states.append(key)
                # A grasp at the image corner closes on nothing: grasp_failed, a complete
                # (learnable) episode, at once.
                grasp_pub.publish(contract.pose_to_msg(0.2, 0.2, 0.02, 0.0,
                                                       stamp_from_key(key)))

            node.create_subscription(Image, f"{NS}/{contract.EPISODE_STATE}", on_state, qos)
            node.create_subscription(Header, f"{NS}/{contract.EPISODE_GRASP_FAILED}",
                                     lambda m: failed.append(episode_key(m.stamp)), qos)

            def ack(key: int, frame: str = "learned") -> None:
                ack_pub.publish(Header(stamp=stamp_from_key(key), frame_id=frame))

            assert spin_until(executor, lambda: ack_pub.get_subscription_count()
                              and grasp_pub.get_subscription_count(), 20.0)
            # Two complete episodes unacknowledged (> max_unlearned_episodes = 1): it waits.
            assert spin_until(executor, lambda: len(failed) >= 2, 20.0), log.read_text()
            spin_until(executor, lambda: False, 1.5)
            assert len(states) == 2 and len(failed) == 2, (states, failed)
            # An acknowledgement stamped 100,000 s ahead is refused and changes nothing.
            ack(failed[0] + 100_000 * NS_PER_S)
            spin_until(executor, lambda: False, 0.8)
            assert len(states) == 2
            ack(failed[0], "dropped: held outside the image")  # a drop acknowledges too
            assert spin_until(executor, lambda: len(states) == 3 and len(failed) == 3, 5.0)
            spin_until(executor, lambda: False, 1.0)
            assert len(states) == 3  # again two unacknowledged
            for key in failed[1:]:
                ack(key)
            assert spin_until(executor, lambda: len(failed) == 5, 8.0)
            spin_until(executor, lambda: False, 1.0)
            assert len(states) == 5
            # No acknowledgement at all: after pace_timeout one WARN, then on it goes.
            held_since = time.monotonic()
            assert spin_until(executor, lambda: len(states) >= 6, 10.0)
            assert time.monotonic() - held_since > 2.0
    finally:
        stop(bridge)
    text = log.read_text()
    assert "stamp +99" in text and "from this node's clock (max_clock_skew 300 s)" in text
    assert text.count("within pace_timeout = 4.0 s: going on without them") >= 1


def _run_cell_against_slow_learner(tmp_path, ns: str, pace: bool, episodes: int):
    """A cell (bridge + a planner that misses at once: grasp_failed, complete episodes)
    against the real learner node slowed down (many updates per iteration, a queue of
    two: the least that pacing with ``max_unlearned_episodes`` 1 needs, since the two
    complete episodes it lets wait may both reach the queue before the learner's thread
    takes the first — on a loaded machine they do). Returns (complete episode keys,
    acknowledgements key -> frame_id)."""
    bridge = launch("sim_bridge", ns, {"pace_to_learner": pace, "max_unlearned_episodes": 1,
                                       "pace_timeout": 120.0, "max_episodes": episodes,
                                       "min_subscribers": 2},
                    log_path=tmp_path / f"bridge_{pace}.log")
    learner = launch("learner", "", {"cells": [ns], "episodes_per_iteration": 2,
                                     "updates_per_iteration": 60, "batch_size": 8,
                                     "max_queued_transitions": 2,
                                     "checkpoint": str(tmp_path / f"learner_{pace}.safetensors")},
                     log_path=tmp_path / f"learner_{pace}.log")
    complete: list[int] = []
    acks: dict[int, str] = {}
    try:
        with ros_test_node(f"planner_{int(pace)}") as (node, executor):
            qos = contract.EPISODE_QOS
            # The acknowledgements are volatile: this node must have matched the learner's
            # publisher before the first episode, or a loaded machine loses the first
            # ack to discovery. The bridge starts once this node subscribes to its states
            # (min_subscribers 2, with the learner), so that subscription comes last.
            learned = node.create_subscription(
                Header, f"{ns}/{EPISODE_LEARNED}",
                lambda m: acks.__setitem__(episode_key(m.stamp), m.frame_id), LEARNED_QOS)
            assert spin_until(executor, lambda: learned.get_publisher_count() >= 1, 60.0)
            spin_until(executor, lambda: False, 1.0)  # the learner's side of the match
            for topic in (contract.EPISODE_GRASP_FAILED, contract.EPISODE_WITHSTOOD,
                          contract.EPISODE_SNATCHED):
                node.create_subscription(Header, f"{ns}/{topic}",
                                         lambda m: complete.append(episode_key(m.stamp)), qos)
            grasp_pub = node.create_publisher(PoseStamped, f"{ns}/{contract.GRASP_COMMAND}",
                                              qos)
            node.create_subscription(
                Image, f"{ns}/{contract.EPISODE_STATE}",
                lambda m: grasp_pub.publish(contract.pose_to_msg(
                    0.2, 0.2, 0.02, 0.0, m.header.stamp)), qos)
            assert spin_until(executor, lambda: len(complete) >= episodes
                              and all(k in acks for k in complete), 150.0), \
                (len(complete), len(acks), (tmp_path / f"learner_{pace}.log").read_text()[-2000:])
    finally:
        stop(bridge, learner)
    return complete, acks


def test_paced_to_the_real_learner_no_complete_episode_is_lost(tmp_path):
    episodes = 8
    # Unpaced, the cell outruns the learner: episodes are dropped (and acknowledged so).
    complete, acks = _run_cell_against_slow_learner(tmp_path, "/cell14", False, episodes)
    assert any(acks[k].startswith("dropped: ") for k in complete), acks
    # Paced, every complete episode is learned.
    complete, acks = _run_cell_against_slow_learner(tmp_path, "/cell15", True, episodes)
    assert len(complete) == episodes
    assert [acks[k] for k in complete] == ["learned"] * episodes, acks
