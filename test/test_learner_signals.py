"""SIGINT or SIGTERM while the learner is working (in an update of W) ends it cleanly —
exit code 0, no traceback (issue 9, defect 6: ``RCLError: publisher's context is
invalid``) — and its files resume with nothing lost: the update in progress is
finished and written, and the run continues as if it had not stopped."""

import signal
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from ros_harness import launch, spin_until, stop
from ros_harness import test_node as driver_node
from std_msgs.msg import Header
from synthetic_episodes import EpisodeDriver, make_episodes, reference_learner, same_weights

from mixadv_ros.graph.contract import episode_key
from mixadv_ros.graph.transitions import cell_topic
from mixadv_ros.learning.checkpoints import load_checkpoint
from mixadv_ros.learning.run import LearnerStore, LearningRun
from mixadv_ros.nodes.learner import EPISODE_LEARNED, LEARNED_QOS, LearnerNodeConfig

M = 2
UPDATES = 250  # an update of some seconds: the signal arrives in it


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_an_update_ends_cleanly_and_the_files_resume(tmp_path, signum):
    config = LearnerNodeConfig(episodes_per_iteration=M, unclassified_iterations=100,
                               updates_per_iteration=UPDATES, seed=2,
                               checkpoint=str(tmp_path / "learner.safetensors"))
    params = {"episodes_per_iteration": M, "unclassified_iterations": 100,
              "updates_per_iteration": UPDATES, "seed": 2, "checkpoint": config.checkpoint}
    episodes = make_episodes(M + 1, seed=20)
    log = tmp_path / "learner.log"
    learner = launch("learner", params=params, log_path=log)
    acks: list[tuple[int, str]] = []
    diagnostics: dict[str, str] = {}

    def on_diagnostics(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == "/learner":
                diagnostics.update({kv.key: kv.value for kv in status.values})
    try:
        with driver_node() as (node, executor):
            driver = EpisodeDriver(node, "/cell0")
            node.create_subscription(Header, cell_topic("/cell0", EPISODE_LEARNED),
                                     lambda m: acks.append((episode_key(m.stamp), m.frame_id)),
                                     LEARNED_QOS)
            node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
            assert spin_until(executor, lambda: driver.matched(1) and node.count_publishers(
                "/cell0/" + EPISODE_LEARNED) == 1, 60.0), log.read_text()
            spin_until(executor, lambda: False, 1.0)
            driver.publish_camera()
            for episode in episodes[:M - 1]:
                driver.publish(episode)
            assert spin_until(executor, lambda: len(acks) == M - 1, 30.0), log.read_text()
            driver.publish(episodes[M - 1])  # the M-th transition: its update begins
            driver.publish(episodes[M])  # received while the update runs: queued
            # The M-th transition is observed and the update runs (the timer's diagnostics
            # show it: observed M, one queued), and it has not ended yet.
            assert spin_until(executor, lambda: diagnostics.get("observed") == str(M)
                              and diagnostics.get("queued") == "1", 30.0), diagnostics
            assert "iteration 1: updated W" not in log.read_text()
            learner.send_signal(signum)
            start = time.monotonic()
            assert learner.wait(60.0) == 0, log.read_text()
            stopped_in = time.monotonic() - start
            spin_until(executor, lambda: False, 0.5)
    finally:
        stop(learner)
    text = log.read_text()
    assert "Traceback" not in text and "RCLError" not in text, text
    assert "context is invalid" not in text, text  # nor a line of rcl's about /rosout
    assert "iteration 1: updated W" in text  # the update in progress was finished
    assert stopped_in < 30.0
    # The files: iteration 1 complete, exactly what an uninterrupted run has after M.
    resumed = LearningRun(config.run_config(), LearnerStore(config.checkpoint))
    assert resumed.iteration == 1 and resumed.pending == 0
    transitions = [e.transition(i) for i, e in enumerate(episodes)]
    reference = reference_learner(config, transitions[:M])
    assert same_weights(resumed.learner.net.state_dict(), reference.net.state_dict())
    assert resumed.learner.stats == reference.stats
    assert load_checkpoint(config.checkpoint).iteration == 1
    # What was acknowledged is what the files hold; the queued episode was not.
    learned = [key for key, text in acks if text == "learned"]
    assert set(learned) <= {e.key for e in episodes[:M]}
    assert episodes[M].key not in {key for key, _ in acks}
