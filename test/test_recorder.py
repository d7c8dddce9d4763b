"""The recorder node writes every contract topic of a cell and /weights to a rosbag2 with
their QoS; training offline from that bag gives the live learner's weights."""

import contextlib
import re
import sqlite3
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist, WrenchStamped
from ros_harness import ROOT, launch, node_env, spin_until, stop
from ros_harness import test_node as driver_node
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Image
from std_msgs.msg import UInt8MultiArray
from synthetic_episodes import (
    EpisodeDriver,
    camera_messages,
    make_episodes,
    reference_learner,
    same_weights,
)

from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import stamp_from_key
from mixadv_ros.graph.transitions import cell_topic
from mixadv_ros.learning.checkpoints import load_checkpoint, weights_from_bytes
from mixadv_ros.learning.run import LearningRun, weights_iteration
from mixadv_ros.nodes.learner import LearnerNodeConfig
from mixadv_ros.nodes.recorder import CELL_TOPICS, bag_qos
from mixadv_ros.tools.offline import train_from_bag

M = 3
EPISODES = 2 * M
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
MATCHED = re.compile(r"\]: (/\S+): (\d+) publisher\(s\) matched")


def test_recorded_bag_has_every_topic_and_trains_offline_to_the_live_weights(tmp_path):
    bag = tmp_path / "bag"
    config = LearnerNodeConfig(kind="mixed", episodes_per_iteration=M, unclassified_iterations=1,
                               updates_per_iteration=2, seed=4,
                               checkpoint=str(tmp_path / "learner.safetensors"))
    recorder = launch("recorder", params={"cells": ["/cell0"], "output": str(bag)},
                      log_path=tmp_path / "recorder.log")
    learner = launch("learner", params={
        "cells": ["/cell0"], "kind": config.kind, "seed": config.seed,
        "episodes_per_iteration": M, "unclassified_iterations": 1, "updates_per_iteration": 2,
        "checkpoint": config.checkpoint}, log_path=tmp_path / "learner.log")
    episodes = make_episodes(EPISODES, seed=11)
    live: dict[int, bytes] = {}
    try:
        with driver_node() as (node, executor):
            driver = EpisodeDriver(node, "/cell0")
            extra = {topic: node.create_publisher(t, cell_topic("/cell0", topic), qos)
                     for topic, t, qos in (
                         (contract.CAMERA_IMAGE, Image, contract.CAMERA_QOS),
                         (contract.GRASP_COMMAND, PoseStamped, contract.EPISODE_QOS),
                         (contract.WRENCH_COMMAND, WrenchStamped, contract.EPISODE_QOS),
                         (contract.TELEOP_WRENCH, WrenchStamped, contract.EPISODE_QOS),
                         (contract.CMD_VEL, Twist, contract.EPISODE_QOS))}
            node.create_subscription(
                UInt8MultiArray, contract.WEIGHTS, lambda m: live.setdefault(
                    weights_iteration(contract.weights_from_msg(m)), contract.weights_from_msg(m)),
                contract.LATCHED_QOS)
            assert spin_until(executor, lambda: driver.matched(2) and 0 in live and all(
                p.get_subscription_count() >= 1 for p in extra.values()), 30.0)
            # A writer that sees the reader does not mean the reader sees the writer: a
            # reliable volatile reader drops what it receives before it has matched the
            # writer. The recorder logs each topic's matched publishers; wait for all.
            published = {p.topic_name for p in [*driver.publishers.values(),
                                                *extra.values()]}
            assert spin_until(executor, lambda: published <= _matched(tmp_path / "recorder.log"),
                              30.0), published - _matched(tmp_path / "recorder.log")
            sent: Counter[str] = Counter()  # reliable messages sent, per absolute topic

            def send(publisher, msg) -> None:
                publisher.publish(msg)
                if publisher.topic_name != cell_topic("/cell0", contract.CAMERA_IMAGE):
                    sent[publisher.topic_name] += 1  # best effort: not every frame arrives

            for topic, msg in camera_messages():
                send(driver.publishers[topic], msg)
            for episode in episodes:
                stamp = stamp_from_key(episode.key)
                send(extra[contract.CAMERA_IMAGE], contract.image_to_msg(episode.state, stamp))
                messages = episode.messages()
                send(driver.publishers[messages[0][0]], messages[0][1])
                x, y = 0.01, -0.02
                send(extra[contract.GRASP_COMMAND], contract.pose_to_msg(x, y, 0.02, 0.5, stamp))
                if episode.outcome != "grasp_failed":
                    send(extra[contract.WRENCH_COMMAND],
                         contract.wrench_to_msg(np.array([*episode.force, 0.0]), stamp))
                for topic, msg in messages[1:]:
                    send(driver.publishers[topic], msg)
            send(extra[contract.CMD_VEL], Twist())
            send(extra[contract.TELEOP_WRENCH],
                 contract.wrench_to_msg(np.array([1.0, 0.0, 0.0]), stamp_from_key(1)))
            assert spin_until(executor, lambda: 2 in live, 20.0), sorted(live)
            # Reliable is not instant: a 4 MB weights message overflows the recorder's
            # UDP receive buffer, and what was dropped is sent again after the writer's
            # next heartbeat (seconds). The drain on SIGINT covers what had *arrived*
            # (test_recorder_durability.py); here the committed bag is read until every
            # reliable message sent (the latched camera model too, without which nothing
            # is learned offline) has arrived, and only then is the recorder stopped.
            # /weights is latched with a depth of 1: a reliable writer keeps only its
            # newest sample, so iteration 1 may be replaced before it reaches the
            # recorder. What the QoS promises is the newest: iteration 2.
            assert spin_until(executor, lambda: not _short(bag, sent) and _last_iteration(
                bag) == 2, 30.0), (_short(bag, sent), _last_iteration(bag))
            # Best effort may drop a whole burst of 240 kB frames (a loaded machine did);
            # what must hold is that the recorder records the camera at all: a frame
            # every 0.25 s until one is committed.
            image_topic = cell_topic("/cell0", contract.CAMERA_IMAGE)
            frame = contract.image_to_msg(episodes[-1].state, stamp_from_key(episodes[-1].key))
            last_sent = [0.0]

            def a_frame_recorded() -> bool:
                if _committed(bag).get(image_topic, 0) >= 1:
                    return True
                if time.monotonic() - last_sent[0] > 0.25:
                    extra[contract.CAMERA_IMAGE].publish(frame)
                    last_sent[0] = time.monotonic()
                return False

            assert spin_until(executor, a_frame_recorded, 20.0), "no camera frame recorded"
        stop(recorder)
        assert recorder.returncode == 0
    finally:
        stop(recorder, learner)

    expected_topics = {cell_topic("/cell0", t) for t in CELL_TOPICS} | {
        contract.WEIGHTS, cell_topic("/cell0", contract.CMD_VEL)}
    with Reader(bag) as reader:
        connections = {c.topic: c for c in reader.connections}
        assert set(connections) == expected_topics
        for topic, connection in connections.items():
            (qos,) = connection.ext.offered_qos_profiles
            latched = topic == contract.WEIGHTS or topic.endswith(("camera_info", "camera/pose"))
            assert qos.durability is (QosDurability.TRANSIENT_LOCAL if latched
                                      else QosDurability.VOLATILE), topic
            best_effort = topic.endswith(contract.CAMERA_IMAGE)
            assert qos.reliability is (QosReliability.BEST_EFFORT if best_effort
                                       else QosReliability.RELIABLE), topic
        assert connections["/cell0/episode/state"].ext.offered_qos_profiles[0] == bag_qos(
            contract.EPISODE_QOS)
        counts = {topic: c.msgcount for topic, c in connections.items()}
    assert counts["/cell0/episode/state"] == EPISODES, counts
    assert counts["/cell0/grasp_command"] == EPISODES, counts
    assert counts["/cell0/camera/image_raw"] >= 1  # best effort: most frames
    assert counts["/cell0/cmd_vel"] == 1 and counts["/cell0/teleop/wrench"] == 1
    assert counts["/weights"] >= 1  # the newest, iteration 2 (and most often 0 and 1)

    transitions = [e.transition(i) for i, e in enumerate(episodes)]
    reference = reference_learner(config, transitions)
    live_weights = weights_from_bytes(live[2])
    assert same_weights(live_weights, reference.net.state_dict())
    offline = train_from_bag(bag, config)
    assert isinstance(offline, LearningRun) and offline.iteration == 2
    assert same_weights(offline.learner.net.state_dict(), live_weights)
    assert len(offline.learner.data) == len(reference.data)

    out = tmp_path / "offline.safetensors"
    result = subprocess.run(
        [sys.executable, "-m", "mixadv_ros.nodes.recorder", "--offline", str(bag), "--out",
         str(out), "--kind", "mixed", "--episodes-per-iteration", str(M),
         "--unclassified-iterations", "1", "--updates-per-iteration", "2", "--seed", "4"],
        cwd=ROOT, env=node_env(), capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    checkpoint = load_checkpoint(out)
    assert checkpoint.iteration == 2
    assert same_weights(checkpoint.state_dict, live_weights)
    assert (tmp_path / "offline.data.safetensors").is_file()


def _query(bag: Path, sql: str, *args) -> list[tuple] | None:
    """The rows of ``sql`` on what the recording sqlite3 bag has committed so far; None
    while it cannot be read (not created yet, or locked by a commit)."""
    try:
        with contextlib.closing(sqlite3.connect(f"file:{bag / 'bag.db3'}?mode=ro",
                                                uri=True, timeout=1.0)) as db:
            return db.execute(sql, args).fetchall()
    except sqlite3.OperationalError:
        return None


def _committed(bag: Path) -> dict[str, int]:
    """Messages per topic that the recording sqlite3 bag has committed so far."""
    return dict(_query(bag, "SELECT t.name, COUNT(*) FROM messages m JOIN topics t "
                            "ON t.id = m.topic_id GROUP BY t.name") or [])


def _short(bag: Path, sent: Counter[str]) -> dict[str, tuple[int, int]]:
    """The topics of which the bag has committed fewer messages than were sent:
    topic -> (sent, committed)."""
    committed = _committed(bag)
    return {t: (n, committed.get(t, 0)) for t, n in sent.items() if committed.get(t, 0) < n}


def _last_iteration(bag: Path) -> int | None:
    """The iteration of the newest /weights message the bag has committed."""
    rows = _query(bag, "SELECT m.data FROM messages m JOIN topics t ON t.id = m.topic_id "
                       "WHERE t.name = ? ORDER BY m.timestamp DESC LIMIT 1", contract.WEIGHTS)
    if not rows:
        return None
    msg = TYPESTORE.deserialize_cdr(bytes(rows[0][0]), "std_msgs/msg/UInt8MultiArray")
    return weights_iteration(bytes(msg.data))


def _matched(log: Path) -> set[str]:
    """The topics on which the recorder's log says it has matched a publisher."""
    counts = {}
    for topic, count in MATCHED.findall(log.read_text() if log.exists() else ""):
        counts[topic] = int(count)
    return {topic for topic, count in counts.items() if count}


def test_offline_options():
    from mixadv_ros.tools.offline import _parser, config_from_args

    # The recorder's own settings: test_recorder_storage.py.
    args = _parser().parse_args(["bag", "--out", "x.safetensors", "--params-file",
                                 str(ROOT / "config" / "learner.yaml"), "--seed", "3",
                                 "--kind", "baseline"])
    config = config_from_args(args)
    assert config == LearnerNodeConfig(seed=3, kind="baseline")
