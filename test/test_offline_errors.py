"""``offline_learner`` on bad input: weights that do not load, a bag that cannot be read
or holds a message that does not deserialise — one line on stderr naming what is wrong,
exit code 1, no traceback (issue 9, defect 4). And a bag it can read trains."""

import subprocess
import sys

from rclpy.serialization import serialize_message
from ros_harness import ROOT, node_env
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore
from synthetic_episodes import camera_messages, make_episodes, now_key

from mixadv_ros.graph.transitions import ASSEMBLER_TOPICS, cell_topic
from mixadv_ros.learning.checkpoints import load_checkpoint
from mixadv_ros.nodes.recorder import type_name


def write_bag(path, messages, corrupt_topic: str | None = None) -> None:
    """A rosbag2 of (relative topic, message) of /cell0, received 10 ms apart; the
    messages of ``corrupt_topic`` replaced by bytes that are not CDR."""
    with Writer(path, version=9) as writer:
        typestore = get_typestore(Stores.ROS2_JAZZY)
        connections = {topic: writer.add_connection(cell_topic("/cell0", topic),
                                                    type_name(msg_type), typestore=typestore)
                       for topic, msg_type in ASSEMBLER_TOPICS.items()}
        received = now_key()  # the receive times stand for the clock stamps are checked on
        for i, (topic, msg) in enumerate(messages):
            raw = b"\x00\x01\xff" if topic == corrupt_topic else serialize_message(msg)
            writer.write(connections[topic], received + i * 10_000_000, raw)


def offline(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mixadv_ros.tools.offline", *map(str, args)],
                          env=node_env(), cwd=ROOT, capture_output=True, text=True, timeout=120)


def episodes_messages(count: int = 3):
    return camera_messages() + [m for e in make_episodes(count, seed=3) for m in e.messages()]


def assert_one_line(result: subprocess.CompletedProcess, *words: str) -> None:
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    for word in words:
        assert word in lines[0], lines[0]


def test_bad_weights_give_one_line_and_exit_1(tmp_path):
    bag = tmp_path / "bag"
    write_bag(bag, episodes_messages())
    out = tmp_path / "out.safetensors"
    junk = tmp_path / "weights.safetensors"
    junk.write_bytes(b"\x80\x04not a checkpoint at all" * 10)
    assert_one_line(offline(bag, "--out", out, "--initial-weights", junk),
                    "initial weights refused", str(junk))
    assert_one_line(offline(bag, "--out", out, "--initial-weights", tmp_path / "missing"),
                    "missing")
    assert not out.exists()


def test_a_corrupt_or_missing_bag_gives_one_line_and_exit_1(tmp_path):
    out = tmp_path / "out.safetensors"
    assert_one_line(offline(tmp_path / "nothing", "--out", out), "cannot read the bag",
                    "not a rosbag2 directory")
    bag = tmp_path / "bag"
    write_bag(bag, episodes_messages())
    (db,) = bag.glob("*.db3")
    db.write_bytes(b"this is not sqlite" * 100)
    assert_one_line(offline(bag, "--out", out), "cannot read the bag")
    broken = tmp_path / "broken"
    write_bag(broken, episodes_messages(), corrupt_topic="episode/grasp")
    assert_one_line(offline(broken, "--out", out), "cannot read the bag",
                    "/cell0/episode/grasp", "does not deserialise")
    assert not out.exists()


def test_a_good_bag_trains(tmp_path):
    bag, out = tmp_path / "bag", tmp_path / "out.safetensors"
    write_bag(bag, episodes_messages(4))
    result = offline(bag, "--out", out, "--episodes-per-iteration", "2",
                     "--unclassified-iterations", "5", "--updates-per-iteration", "1")
    assert result.returncode == 0, result.stderr
    assert "4 transitions" in result.stderr
    assert load_checkpoint(out).iteration == 2
