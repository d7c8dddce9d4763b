"""The learner: its schedule and files (no DDS), and the node as a process fed synthetic
episodes by a stand-in driver — new latched weights after every M episodes, equal to
an in-test Learner's, and an exact resume after SIGKILL."""

import dataclasses
import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from ros_harness import launch, spin_until, stop
from ros_harness import test_node as driver_node
from std_msgs.msg import Header, UInt8MultiArray
from synthetic_episodes import EpisodeDriver, make_episodes, reference_learner, same_weights

import mixadv_ros.learning.run as run_module
from mixadv_ros.graph import contract
from mixadv_ros.graph.transitions import cell_topic
from mixadv_ros.learning.checkpoints import CheckpointError, load_checkpoint, weights_from_bytes
from mixadv_ros.learning.run import LearnerStore, LearningRun, weights_iteration
from mixadv_ros.nodes.learner import LearnerNodeConfig

M = 3


def config_for(tmp_path, **changes) -> LearnerNodeConfig:
    return LearnerNodeConfig(kind="mixed", episodes_per_iteration=M, unclassified_iterations=1,
                             updates_per_iteration=2, seed=4,
                             checkpoint=str(tmp_path / "learner.safetensors"), **changes)


def test_a_resumed_run_continues_exactly_and_a_half_written_update_is_redone(tmp_path,
                                                                               monkeypatch):
    config = config_for(tmp_path)
    transitions = [e.transition(i) for i, e in enumerate(make_episodes(8, seed=1))]
    reference = reference_learner(config, transitions)

    run = LearningRun(config.run_config(), LearnerStore(config.checkpoint))
    for t in transitions[:5]:
        run.observe(t)
    resumed = LearningRun(config.run_config(), LearnerStore(config.checkpoint))
    assert resumed.resumed and resumed.iteration == 1 and resumed.pending == 2
    assert len(resumed.learner.data) == len(run.learner.data)
    # Stopped after the data file of the next update was written, before its checkpoint.
    real = run_module.save_checkpoint
    monkeypatch.setattr(run_module, "save_checkpoint",
                        lambda *a, **k: (_ for _ in ()).throw(OSError("disk gone")))
    with pytest.raises(OSError):
        resumed.observe(transitions[5])
    monkeypatch.setattr(run_module, "save_checkpoint", real)
    assert load_checkpoint(config.checkpoint).iteration == 1
    final = LearningRun(config.run_config(), LearnerStore(config.checkpoint))
    assert final.iteration == 2 and final.pending == 0  # the update was redone at start
    for t in transitions[6:]:
        final.observe(t)
    assert same_weights(final.learner.net.state_dict(), reference.net.state_dict())
    assert final.learner.stats == reference.stats
    assert final.learner.rng.random() == reference.rng.random()
    assert load_checkpoint(config.checkpoint).iteration == 2


def test_files_that_do_not_belong_together_are_refused(tmp_path):
    config = config_for(tmp_path)
    store = LearnerStore(config.checkpoint)
    run = LearningRun(config.run_config(), store)
    for e in make_episodes(M, seed=2):
        run.observe(e.transition(0))
    old_data = store.data.read_bytes()
    for e in make_episodes(M, seed=3):
        run.observe(e.transition(0))
    store.data.write_bytes(old_data)  # the data set of iteration 1 beside checkpoint 2
    with pytest.raises(CheckpointError, match="does not belong"):
        LearningRun(config.run_config(), store)
    store.data.write_bytes(old_data[: len(old_data) // 2])
    with pytest.raises(CheckpointError, match="cannot read learner data"):
        LearningRun(config.run_config(), store)
    for bad in ({"kind": "greedy"}, {"episodes_per_iteration": 0}, {"cells": ()},
                {"cells": ("/a", "a")}, {"learning_rate": -1.0}, {"checkpoint": " "}):
        with pytest.raises(ValueError):
            dataclasses.replace(config, **bad)


def test_learner_node_publishes_weights_every_m_episodes_and_resumes_after_sigkill(tmp_path):
    config = config_for(tmp_path)
    params = {"cells": ["/cell0"], "kind": config.kind, "seed": config.seed,
              "episodes_per_iteration": M, "unclassified_iterations": 1,
              "updates_per_iteration": 2, "checkpoint": config.checkpoint}
    episodes = make_episodes(2 * M, seed=5)
    transitions = [e.transition(i) for i, e in enumerate(episodes)]
    log1, log2 = tmp_path / "learner1.log", tmp_path / "learner2.log"
    learner = launch("learner", params=params, log_path=log1)
    try:
        with driver_node() as (node, executor):
            driver = EpisodeDriver(node, "/cell0")
            weights: list[bytes] = []
            diagnostics: dict[str, str] = {}
            node.create_subscription(UInt8MultiArray, contract.WEIGHTS,
                                     lambda m: weights.append(contract.weights_from_msg(m)),
                                     contract.LATCHED_QOS)

            def on_diagnostics(msg: DiagnosticArray) -> None:
                for status in msg.status:
                    if status.name == "/learner":
                        diagnostics.update({kv.key: kv.value for kv in status.values})

            node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
            acks: list[str] = []  # episode/learned: sent once the episode is on disk
            node.create_subscription(Header, cell_topic("/cell0", contract.EPISODE_LEARNED),
                                     lambda m: acks.append(m.frame_id), contract.LEARNED_QOS)

            def iteration_published(iteration: int, timeout: float = 20.0) -> bytes:
                assert spin_until(executor, lambda: any(
                    weights_iteration(w) == iteration for w in weights), timeout), \
                    f"no iteration {iteration}: {[weights_iteration(w) for w in weights]}"
                return next(w for w in weights if weights_iteration(w) == iteration)

            assert spin_until(executor, lambda: driver.matched(1), 30.0)
            iteration_published(0)
            driver.publish_camera()
            for episode in episodes[:M]:
                driver.publish(episode)
            blob = iteration_published(1)
            expected = reference_learner(config, transitions[:M])
            assert same_weights(weights_from_bytes(blob), expected.net.state_dict())
            # The update's weights go out before the M-th episode's acknowledgement: wait
            # for all M, or a late one would count below as an acknowledgement of the next.
            assert spin_until(executor, lambda: acks.count("learned") == M, 20.0), acks

            acks.clear()
            for episode in episodes[M:M + 2]:
                driver.publish(episode)
            # Kill once both are acknowledged: what the node has acknowledged must survive.
            # (Its diagnostics count an episode as observed before its pending write ends.)
            assert spin_until(executor, lambda: acks.count("learned") == 2, 20.0), acks
            assert spin_until(executor, lambda: diagnostics.get("observed") == str(M + 2), 10.0)
            readers = {t: {tuple(i.endpoint_gid) for i in node.get_subscriptions_info_by_topic(
                p.topic_name)} for t, p in driver.publishers.items()}
            learner.kill()  # SIGKILL: no chance to save anything
            learner.wait()
            weights.clear()
            diagnostics.clear()

            learner = launch("learner", params=params, log_path=log2)
            # At once, from the checkpoint, once the new process is up: its start (torch's
            # import included) took over 20 s in a CI run beside a 2-worker protocol run.
            blob = iteration_published(1, timeout=60.0)
            assert same_weights(weights_from_bytes(blob), expected.net.state_dict())
            # The restarted node's first diagnostics can take longer on a loaded machine.
            assert spin_until(executor, lambda: diagnostics.get("observed") == str(M + 2), 30.0)
            assert diagnostics["pending"] == "2" and diagnostics["iteration"] == "1"

            def new_readers() -> bool:  # the dead learner's readers linger in DDS for a while
                return all(any(tuple(i.endpoint_gid) not in readers[t]
                               for i in node.get_subscriptions_info_by_topic(p.topic_name))
                           for t, p in driver.publishers.items())

            assert spin_until(executor, new_readers, 20.0)
            time.sleep(0.2)
            driver.publish(episodes[-1])
            blob = iteration_published(2)
            uninterrupted = reference_learner(config, transitions)
            assert same_weights(weights_from_bytes(blob), uninterrupted.net.state_dict())
            assert spin_until(executor, lambda: diagnostics.get("records")
                              == str(len(uninterrupted.data)), 5.0)
    finally:
        stop(learner)
    assert "resumed a mixed learner at iteration 1 with" in log2.read_text()
    assert load_checkpoint(config.checkpoint).iteration == 2


def test_config_file_sets_every_parameter_at_its_default():
    import yaml
    from ros_harness import ROOT

    values = yaml.safe_load((ROOT / "config" / "learner.yaml").read_text())
    values = values["/learner"]["ros__parameters"]
    assert set(values) == {f.name for f in dataclasses.fields(LearnerNodeConfig)}
    config = LearnerNodeConfig(**{k: tuple(v) if isinstance(v, list) else v
                                  for k, v in values.items()})
    assert config == LearnerNodeConfig()


def test_settings_are_described_once_and_bad_values_are_refused_by_name():
    from mixadv_ros.graph.runtime import node_help
    from mixadv_ros.learning.algorithm import LearnerConfig

    text = node_help("learner", LearnerNodeConfig)
    for f in dataclasses.fields(LearnerNodeConfig):
        assert f.metadata["description"] and f"  {f.name} (" in text, f.name
    # Every option of Algorithm 1's classifier is a node setting, at LearnerConfig's default.
    assert LearnerNodeConfig().learner_config() == LearnerConfig()
    assert LearnerNodeConfig(vote_min_gain=0.02).learner_config().vote_min_gain == 0.02
    assert LearnerNodeConfig(vote_tolerance=0.1).learner_config().vote_tolerance == 0.1
    assert LearnerNodeConfig(vote_rescale=1.2).learner_config().vote_rescale == 1.2
    table = LearnerNodeConfig(vote_view="table", lifted_magnification=1.222).learner_config()
    assert (table.vote_view, table.lifted_magnification) == ("table", 1.222)
    for bad, name in (({"max_clock_skew": 0.0}, "max_clock_skew"),
                      ({"max_queued_transitions": 0}, "max_queued_transitions"),
                      ({"vote_min_gain": float("nan")}, "vote_min_gain"),
                      ({"vote_min_gain": 0.1, "vote_tolerance": 0.1}, "vote_tolerance"),
                      ({"force_rule": "intent_oracle"}, "force_rule"),
                      ({"force_rule": "far_help_oracle"}, "lever arm"),
                      ({"vote_view": "table"}, "lifted_magnification"),
                      ({"vote_view": "side"}, "vote_view"),
                      ({"force_rule": "coin"}, "force_rule"),
                      ({"vote_samples": 0}, "vote_samples")):
        with pytest.raises(ValueError, match=name):
            LearnerNodeConfig(**bad)
    assert math.isinf(LearnerNodeConfig(max_clock_skew=math.inf).max_clock_skew)
