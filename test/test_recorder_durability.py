"""What a recorded bag keeps when the recorder is stopped: a SIGKILL loses at most about
the last second (flush_period), for both storages, and ``reindex`` makes the killed bag
readable; SIGINT and SIGTERM first write every message received before the signal."""

from __future__ import annotations

import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import pytest
from rclpy.duration import Duration
from ros_harness import ROOT, kill_peer, launch, node_env, spin_until, stop
from ros_harness import test_node as driver_node
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from synthetic_episodes import EpisodeDriver, SyntheticEpisode, make_episodes

from mixadv_ros.graph.transitions import cell_topic
from mixadv_ros.tools.reindex import reindex

# Each test in a domain of its own: a recorder killed by one test stays, with its
# matched readers, in the discovery of the next until its lease runs out.
pytestmark = pytest.mark.usefixtures("own_domain")

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
KILL_AFTER = 6.0  # s of publishing before the SIGKILL
EPISODE_PERIOD = 0.1  # s between two published episodes
TARGET_LOSS = 1.5  # s: the bound on what a kill may lose


def _key(msgtype: str, data: bytes) -> int:
    """The episode key (header stamp, ns) of one recorded message."""
    msg = TYPESTORE.deserialize_cdr(data, msgtype)
    header = msg if msgtype == "std_msgs/msg/Header" else msg.header
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _expected(episode: SyntheticEpisode) -> Counter:
    return Counter(cell_topic("/cell0", topic) for topic, _ in episode.messages())


def _seen(rows) -> dict[int, Counter]:
    """Messages per topic of each episode key decoded from ``rows`` of
    (topic, msgtype, data)."""
    seen: dict[int, Counter] = defaultdict(Counter)
    for topic, msgtype, data in rows:
        seen[_key(msgtype, data)][topic] += 1
    return seen


def _complete_episodes(rows, episodes: list[SyntheticEpisode]) -> set[int]:
    """Keys of the episodes whose every message was decoded from ``rows``."""
    seen = _seen(rows)
    return {e.key for e in episodes if seen.get(e.key) == _expected(e)}


def _losses(rows, episodes: list[SyntheticEpisode], sent: list[tuple[float, int]]) -> str:
    """What a failed kill test lost, to tell a stall of one topic (a reliable reader
    waits for a lost sample's repair) from a stall of the recorder (every topic): the
    first incomplete episode, what it lacks, and each topic's last episode on disk."""
    seen = _seen(rows)
    by_key = {e.key: e for e in episodes}
    when = dict((key, elapsed) for elapsed, key in sent)
    last = {topic: max(when.get(key, -1.0) for key, c in seen.items() if c[topic])
            for topic in {t for c in seen.values() for t in c}}
    lines = [f"{topic}: last episode on disk sent at {t:.2f} s" for topic, t in sorted(
        last.items())]
    for elapsed, key in sent:
        lacking = _expected(by_key[key]) - seen.get(key, Counter())
        if lacking:
            lines.insert(0, f"first incomplete episode sent at {elapsed:.2f} s lacks "
                            f"{dict(lacking)}")
            break
    return "\n".join(lines)


def _rosbags_rows(bag: Path):
    with Reader(bag) as reader:
        return [(c.topic, c.msgtype, bytes(data)) for c, _, data in reader.messages()]


def _sqlite_rows(db3: Path):
    connection = sqlite3.connect(db3)
    try:
        return connection.execute(
            "SELECT topics.name, topics.type, messages.data FROM messages "
            "JOIN topics ON messages.topic_id = topics.id ORDER BY messages.id").fetchall()
    finally:
        connection.close()


def _start(tmp_path: Path, storage: str):
    bag = tmp_path / "bag"
    recorder = launch("recorder", params={"cells": ["/cell0"], "output": str(bag),
                                          "storage": storage, "camera_stream": False},
                      log_path=tmp_path / "recorder.log")
    return bag, recorder


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_killed_recorder_keeps_all_but_about_the_last_second(tmp_path, storage):
    bag, recorder = _start(tmp_path, storage)
    episodes = make_episodes(int(KILL_AFTER / EPISODE_PERIOD) + 10, seed=5)
    sent: list[tuple[float, int]] = []  # (s since the first episode, key)
    try:
        with driver_node() as (node, executor):
            driver = EpisodeDriver(node, "/cell0")
            assert spin_until(executor, lambda: driver.matched(1), 30.0)
            spin_until(executor, lambda: False, 1.5)  # discovery settles on both sides
            driver.publish_camera()
            start = time.monotonic()
            for episode in episodes:
                elapsed = time.monotonic() - start
                if elapsed >= KILL_AFTER:
                    break
                driver.publish(episode)
                sent.append((elapsed, episode.key))
                spin_until(executor, lambda: False, EPISODE_PERIOD)
            kill_peer(recorder, executor)
    finally:
        stop(recorder)
    assert not (bag / "metadata.yaml").exists()  # killed: nothing was closed
    assert len(sent) >= KILL_AFTER / EPISODE_PERIOD * 0.5, "publisher too slow to test"

    def kept_seconds(complete: set[int]) -> float:
        # The time of the last episode before which every episode is complete.
        kept = 0.0
        for elapsed, key in sent:
            if key not in complete:
                break
            kept = elapsed
        return kept

    if storage == "sqlite3":
        # A second reader: plain sqlite3 on a copy of the killed bag, before any reindex.
        copy = tmp_path / "copy"
        shutil.copytree(bag, copy)
        (db3,) = copy.glob("*.db3")
        rows = _sqlite_rows(db3)
        complete = _complete_episodes(rows, episodes)
        assert kept_seconds(complete) >= KILL_AFTER - TARGET_LOSS, (
            len(complete), len(sent), _losses(rows, episodes, sent))

    result = reindex(bag)
    assert (bag / "metadata.yaml").is_file()
    # An mcap file always lacks its summary after a kill; a sqlite3 file has a hot
    # journal to roll back only if the kill fell inside a transaction (not between a
    # commit and the next write).
    assert result.repairs or storage == "sqlite3"
    rows = _rosbags_rows(bag)
    complete = _complete_episodes(rows, episodes)
    kept = kept_seconds(complete)
    print(f"{storage}: {len(complete)} of {len(sent)} episodes complete; the first "
          f"{kept:.2f} s of {KILL_AFTER:g} s kept")  # shown with pytest -s
    assert kept >= KILL_AFTER - TARGET_LOSS, (kept, len(complete), len(sent),
                                              _losses(rows, episodes, sent))
    with Reader(bag) as reader:  # the metadata agrees with the storage
        state = cell_topic("/cell0", "episode/state")
        (connection,) = [c for c in reader.connections if c.topic == state]
        assert connection.msgcount == sum(1 for c, _, _ in reader.messages([connection]))
        assert connection.msgcount >= len(complete)


@pytest.mark.parametrize(("signum", "storage"),
                         [(signal.SIGINT, "sqlite3"), (signal.SIGTERM, "mcap")])
def test_sigint_and_sigterm_write_every_message_received_before_the_signal(
        tmp_path, signum, storage):
    bag, recorder = _start(tmp_path, storage)
    # At most the contract's depth (50) per topic: every message stays in the
    # publisher's history until the recorder acknowledges it.
    episodes = make_episodes(45, seed=8)
    try:
        with driver_node() as (node, executor):
            driver = EpisodeDriver(node, "/cell0")
            assert spin_until(executor, lambda: driver.matched(1), 30.0)
            spin_until(executor, lambda: False, 1.5)
            for episode in episodes:  # a burst, with no pause
                driver.publish(episode)
            # Received: the recorder's reader has acknowledged every message.
            for publisher in driver.publishers.values():
                assert publisher.wait_for_all_acked(Duration(seconds=20))
            recorder.send_signal(signum)
            recorder.wait(30)
    finally:
        stop(recorder)
    assert recorder.returncode == 0
    log = (tmp_path / "recorder.log").read_text()
    assert "Traceback" not in log, log
    expected = sum((_expected(e) for e in episodes), Counter())
    with Reader(bag) as reader:  # closed cleanly: its own metadata.yaml
        counts = {c.topic: c.msgcount for c in reader.connections if c.msgcount}
    assert counts == dict(expected), log
    assert _complete_episodes(_rosbags_rows(bag), episodes) == {e.key for e in episodes}


def test_reindex_command_repairs_a_killed_bag_and_refuses_a_non_bag(tmp_path):
    bag, recorder = _start(tmp_path, "mcap")
    episodes = make_episodes(5, seed=2)
    try:
        with driver_node() as (node, executor):
            driver = EpisodeDriver(node, "/cell0")
            assert spin_until(executor, lambda: driver.matched(1), 30.0)
            spin_until(executor, lambda: False, 1.5)
            for episode in episodes:
                driver.publish(episode)
            for publisher in driver.publishers.values():
                assert publisher.wait_for_all_acked(Duration(seconds=20))
            spin_until(executor, lambda: False, 1.5)  # > flush_period: on disk
            kill_peer(recorder, executor)
    finally:
        stop(recorder)
    command = [sys.executable, "-m", "mixadv_ros.tools.reindex"]
    done = subprocess.run([*command, str(bag)], cwd=ROOT, env=node_env(),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "rebuilt its summary" in done.stdout and "metadata.yaml" in done.stdout
    assert _complete_episodes(_rosbags_rows(bag), episodes) == {e.key for e in episodes}
    refused = subprocess.run([*command, str(tmp_path)], cwd=ROOT, env=node_env(),
                             capture_output=True, text=True, timeout=60)
    assert refused.returncode == 1
    assert refused.stderr.strip().count("\n") == 0 and "no .db3 or .mcap" in refused.stderr


@pytest.mark.parametrize(("setting", "reason"), [
    ("storage:=zip", "storage must be one of"),
    ("flush_period:=0.0", "flush_period must be >= 0.05"),
    (f"output:={ROOT}", "never overwritten"),
])
def test_a_bad_setting_is_refused_with_one_fatal_line(setting, reason):
    result = subprocess.run(
        [sys.executable, "-m", "mixadv_ros.nodes.recorder", "--ros-args", "-p", setting],
        env=node_env(), cwd=ROOT, capture_output=True, text=True, timeout=60)
    output = result.stdout + result.stderr
    assert result.returncode == 1, output
    assert "Traceback" not in output and reason in output, output
    assert [line for line in output.splitlines() if "FATAL" in line] != []


def test_a_topic_that_goes_on_publishing_does_not_hold_the_stop_up(tmp_path):
    from geometry_msgs.msg import WrenchStamped

    from mixadv_ros.graph import contract

    bag, recorder = _start(tmp_path, "sqlite3")
    topic = cell_topic("/cell0", contract.TELEOP_WRENCH)
    try:
        with driver_node() as (node, executor):
            publisher = node.create_publisher(WrenchStamped, topic, contract.EPISODE_QOS)
            assert spin_until(executor, lambda: publisher.get_subscription_count() >= 1, 30.0)
            spin_until(executor, lambda: False, 1.5)
            for _ in range(40):
                publisher.publish(WrenchStamped())
            assert publisher.wait_for_all_acked(Duration(seconds=20))
            recorder.send_signal(signal.SIGINT)
            signalled = time.monotonic()
            sent_after = 0
            while recorder.poll() is None and time.monotonic() - signalled < 15.0:
                publisher.publish(WrenchStamped())  # 100 Hz, on and on
                sent_after += 1
                spin_until(executor, lambda: False, 0.01)
            stopped_after = time.monotonic() - signalled
    finally:
        stop(recorder)
    assert recorder.returncode == 0
    assert stopped_after < 5.0, stopped_after  # not the drain's 10 s limit
    with Reader(bag) as reader:
        (connection,) = [c for c in reader.connections if c.topic == topic]
        assert 40 <= connection.msgcount <= 40 + sent_after
