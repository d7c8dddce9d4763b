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
from mixadv_ros.graph.contract import episode_key, stamp_from_key
from mixadv_ros.nodes.sim_bridge import EPISODE_LEARNED, LEARNED_QOS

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
