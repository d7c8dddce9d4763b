"""The main job end to end at a tiny size: the node graph as processes, then the tests."""

from pathlib import Path

from rosbags.rosbag2 import Reader

from mixadv_ros.learning.checkpoints import load_checkpoint
from mixadv_ros.tools.bringup import BringupConfig, run


def test_bringup_trains_through_the_graph_records_a_bag_and_evaluates(tmp_path: Path):
    config = BringupConfig(minutes=0.4, prior_episodes=30, prior_updates=10, tests=1,
                           test_episodes=4, episodes_per_iteration=4,
                           unclassified_iterations=1, out=tmp_path / "run")
    assert run(config) == 0
    out = config.out
    checkpoint = load_checkpoint(out / "learner.safetensors")
    assert checkpoint.learner_kind == "mixed" and checkpoint.iteration >= 2
    text = (out / "results.md").read_text()
    assert "| prior (R^R only) | 1 |" in text and "| trained (mixed) | 1 |" in text
    assert (out / "results.png").stat().st_size > 1000
    with Reader(out / "bag") as bag:
        topics = {c.topic for c in bag.connections}
        terminals = sum(1 for c, _, _ in bag.messages() if c.topic.endswith(
            ("grasp_failed", "withstood", "snatched")))
    assert {"/cell0/episode/state", "/cell0/grasp_command", "/weights"} <= topics
    assert terminals >= checkpoint.iteration * config.episodes_per_iteration
