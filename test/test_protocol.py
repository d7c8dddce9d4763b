"""The paper's protocol end to end at a tiny size, and learning that works."""

import dataclasses
import logging
import math

import numpy as np
import pytest
import torch

from mixadv_ros.cell import RobotCell, resolve_object
from mixadv_ros.experiment.episodes import EpisodeStreams, safe_episode
from mixadv_ros.experiment.pretrain import pretrain
from mixadv_ros.experiment.protocol import (
    PROFILES,
    ExperimentConfig,
    PhaseClock,
    Setting,
    load_test_force_scales,
    pretrain_prior,
    read_progress,
    run_experiment,
    run_object,
    update_in_chunks,
    variant_name,
)
from mixadv_ros.learning.agents import RandomAgent
from mixadv_ros.learning.algorithm import Learner, LearnerConfig
from mixadv_ros.learning.checkpoints import load_checkpoint
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig
from mixadv_ros.learning.policy import ExplorationRule, GraspPolicy, GraspPolicyConfig

TINY = dataclasses.replace(
    PROFILES["quick"], objects=("bar",), pretrain_episodes=40, pretrain_updates=20,
    iterations=3, unclassified_iterations=1, episodes_per_iteration=3,
    updates_per_iteration=3, tests=2, test_episodes=4, label_trials=2, num_patches=16,
    map_trials=1, map_grid_step=40, net=GraspNetConfig(patch_size=48), agent="person",
)


def _numbers(run):
    tests = sorted((t.object, t.learner, t.seed, t.test, t.pre_success, t.post_success)
                   for t in [*(t for p in run.priors for t in p.tests),
                             *(t for b in run.branches for t in b.tests)])
    forces = sorted((f.learner, f.seed, f.iteration, f.intent, f.snatched, f.label,
                     round(f.predicted_before, 9) if not math.isnan(f.predicted_before) else None)
                    for b in run.branches for f in b.forces)
    return tests, forces


def test_tiny_protocol_trains_every_learner_and_tests_them_and_the_prior(tmp_path):
    kinds = ("mixed", "baseline", "mixed_intent", "mixed_truth", "mixed_random",
             "mixed_prior_vote", "shared", "mixed_table_vote", "mixed_far_help",
             "mixed_rescaled_vote")
    config = dataclasses.replace(TINY, seeds=(1,), test_force_scales=(("bar", 2.5),),
                                 learners=kinds, random_keep_shares=(("bar", 0.4),),
                                 far_help_lever_cm=3.0)
    run = run_object("bar", config, tmp_path)
    assert {(b.learner, b.seed) for b in run.branches} == {(k, 1) for k in kinds}
    assert {(p.seed, t.test) for p in run.priors for t in p.tests} == {(1, 1), (1, 2)}
    tests = [t for b in run.branches for t in b.tests]
    assert all(0 <= t.post_success <= t.pre_success <= 4 for t in tests)
    assert {t.learner for b in run.branches for t in b.tests} == set(kinds)
    for kind in ("mixed", "baseline"):
        checkpoint = load_checkpoint(tmp_path / f"bar_seed1_person_{kind}.safetensors")
        assert checkpoint.iteration == 3 and checkpoint.seed == 1
    # "shared" is tested where every learner starts: after the unclassified iterations.
    assert load_checkpoint(tmp_path / "bar_seed1_person_shared.safetensors").iteration == 1
    assert not [f for b in run.branches if b.learner == "shared" for f in b.forces]
    assert load_checkpoint(tmp_path / "bar_seed1_prior.safetensors").learner_kind == "prior"
    maps = np.load(tmp_path / "bar_reward_maps.npz")
    assert maps["truth"].shape == maps["predicted"].shape == (285, 285)
    forces = [f for b in run.branches for f in b.forces]
    assert forces and {f.learner for f in forces} <= set(kinds)
    # Every applied force is recorded; the baseline takes no vote and no true label.
    assert all(f.votes == 0 and f.true_label is None for f in forces if f.learner == "baseline")
    # The table-view vote is taken on the forces its learner classified, on s: its first
    # vote (the same first episode after the fork as the printed vote's) predicts other
    # rewards than the printed vote on s+ and s++.
    def first_vote(learner):  # forces are recorded in the order they came
        return next(f for f in forces if f.learner == learner and not f.snatched
                    and f.iteration >= TINY.unclassified_iterations)

    table, printed = first_vote("mixed_table_vote"), first_vote("mixed")
    assert table.votes == printed.votes == 17
    assert (table.iteration, table.intent, table.lever_arm_cm) == \
        (printed.iteration, printed.intent, printed.lever_arm_cm)
    assert table.predicted_before != printed.predicted_before
    # So is the vote on the rescaled views: the same force, other predicted rewards.
    rescaled = first_vote("mixed_rescaled_vote")
    assert rescaled.votes == 17 and (rescaled.iteration, rescaled.intent) == \
        (printed.iteration, printed.intent)
    assert rescaled.predicted_before != printed.predicted_before
    assert all(f.label == "adversarial" for f in forces if f.snatched)
    # The far-help ablation leaves out exactly the held helps at a lever arm >= 3 cm.
    far = [f for f in forces if f.learner == "mixed_far_help" and not f.snatched
           and f.iteration >= TINY.unclassified_iterations]
    assert far and all((f.label == "collaborative")
                       == (f.intent == "collaborative" and f.lever_arm_cm >= 3.0) for f in far)
    # Phases were timed: the prior, the shared stage (once per setting), each branch.
    seconds = run.phase_seconds()
    for key in ("prior_episodes", "prior_updates", "prior_tests", "shared", "train", "tests",
                "planner", "cnn_updates"):
        assert seconds[key] > 0, key
    assert run.branches[0].training["observed"] >= TINY.pretrain_episodes
    # The progress file rebuilds the run.
    again = read_progress(tmp_path / "progress.json", config, run.settings)
    assert _numbers(again) == _numbers(run)


def test_a_stage_that_cannot_be_kept_is_logged_and_the_run_goes_on(tmp_path, monkeypatch,
                                                                   caplog):
    from mixadv_ros.experiment import protocol

    def full_disk(path, *args):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"part")  # a part written before the disk filled up
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(protocol, "save_stage", full_disk)
    config = dataclasses.replace(TINY, seeds=(0,), map_trials=0, test_prior=False)
    settings = (Setting("person", "person", 0.5, ("bar",), ("mixed", "baseline")),)
    with caplog.at_level(logging.WARNING, logger="mixadv_ros.experiment.protocol"):
        run = run_experiment(config, tmp_path, workers=1, settings=settings, report=False)
    assert sorted(b.learner for b in run.branches) == ["baseline", "mixed"]
    assert any("bar_seed0_person.safetensors: cannot keep the shared iterations" in
               r.getMessage() and "No space left" in r.getMessage() for r in caplog.records)
    assert not list((tmp_path / "stages").iterdir())


def test_a_resume_refuses_another_config_or_a_broken_progress_file(tmp_path, capsys):
    from mixadv_ros.experiment import protocol

    config = dataclasses.replace(TINY, seeds=(0,))
    settings = (Setting("person", "person", 0.5, ("bar",), ("mixed", "baseline")),)
    protocol.write_progress(protocol.ExperimentRun(config, settings, [], [], 5.0, 1), tmp_path)
    path = tmp_path / "progress.json"
    with pytest.raises(protocol.ResumeError, match=r"config differs in seeds \(was \[0\]"):
        protocol.resume_progress(path, dataclasses.replace(config, seeds=(0, 1)), settings, 1)
    with pytest.raises(protocol.ResumeError, match="settings differ"):
        protocol.resume_progress(path, config, (dataclasses.replace(
            settings[0], learners=("mixed",)),), 1)
    assert protocol.resume_progress(path, config, settings, 2).wall_seconds == 5.0
    with pytest.raises(protocol.ResumeError, match="does not exist"):
        protocol.resume_progress(tmp_path / "nothing.json", config, settings, 1)
    path.write_text('{"wall_seconds": 1')
    with pytest.raises(protocol.ResumeError, match="not readable JSON"):
        protocol.resume_progress(path, config, settings, 1)
    path.write_text('{"wall_seconds": 1, "priors": [], "branches": []}')
    with pytest.raises(protocol.ResumeError, match="older version"):
        protocol.resume_progress(path, config, settings, 1)
    # On the command line: a clear usage error, not a traceback.
    with pytest.raises(SystemExit) as exit_:
        protocol.main(["--profile", "quick", "--resume", "--out", str(tmp_path / "none")])
    assert exit_.value.code == 2
    assert "cannot resume" in capsys.readouterr().err


def test_phase_clock_times_wrapped_calls_and_restores_the_object():
    class Thing:
        def work(self):
            return 7

    thing, clock = Thing(), PhaseClock()
    with clock.timing(thing, "work", "work"):
        assert thing.work() == 7
    assert "work" not in vars(thing) and clock.seconds["work"] > 0


def test_a_capped_person_gets_a_setting_of_its_own():
    from mixadv_ros.experiment.protocol import default_settings

    config = dataclasses.replace(TINY, agent="person", shared_agent="random", help_cap=0.5)
    (setting,) = default_settings(config)
    assert setting.name == "person_cap0.5_shared_random" and setting.help_cap == 0.5
    (plain,) = default_settings(dataclasses.replace(config, help_cap=1.0))
    assert plain.name == "person_shared_random"
    with pytest.raises(ValueError, match="help_cap"):
        dataclasses.replace(TINY, help_cap=1.5)


def test_a_setting_without_a_comparison_writes_its_rows_into_a_folder_of_its_own(
        tmp_path, caplog):
    """A run of two settings writes each into a sub-folder; one with a single learner (a
    twin, a control) writes results.csv, classification.csv and a summary.md of its rates
    there, creating it, and its log names those files, not a report it did not write."""
    from mixadv_ros.experiment.protocol import (
        BranchRun,
        ExperimentRun,
        PriorRun,
        write_setting_report,
    )
    from mixadv_ros.experiment.stats import TestResult

    twin = Setting("person_twin", "person", 0.5, ("bar",), ("mixed",))
    test = TestResult(object="bar", learner="mixed", test=1, episodes=4, pre_success=3,
                      post_success=2, seed=0)
    prior = dataclasses.replace(test, learner="prior")
    run = ExperimentRun(TINY, (twin,), [PriorRun("bar", 0, [prior], 1, {})],
                        [BranchRun("person_twin", "bar", 0, "mixed", [test], [], {}, {})],
                        1.0, 1)
    with caplog.at_level(logging.INFO):
        write_setting_report(run, twin, tmp_path / "out" / twin.name)
    rows = (tmp_path / "out" / twin.name / "results.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("object,learner")
    assert (tmp_path / "out" / twin.name / "classification.csv").is_file()
    assert not (tmp_path / "out" / twin.name / "report.md").exists()
    summary = (tmp_path / "out" / twin.name / "summary.md").read_text()
    assert "nothing here is compared" in summary and "| bar | 0.667" in summary
    assert "no mixed and baseline to compare" in caplog.text and "summary.md" in caplog.text
    assert "evaluation report" not in caplog.text


def test_auto_precision_is_bfloat16_only_where_the_cpu_computes_it_natively(monkeypatch):
    """The protocol's default update_precision "auto": emulated bfloat16 (an AVX2-only
    CPU) costs ~9x float32, native (AMX) saves ~1/3; the config names the one it uses."""
    import mixadv_ros.experiment.protocol as protocol
    from mixadv_ros.learning import algorithm

    for native, expected in ((True, "bfloat16"), (False, "float32")):
        monkeypatch.setattr(algorithm, "native_bfloat16", lambda n=native: n)
        config = dataclasses.replace(TINY, update_precision="auto")
        assert config.update_precision == expected
        assert dataclasses.replace(config, update_precision="bfloat16"
                                   ).update_precision == "bfloat16"
    assert protocol.ExperimentConfig.update_precision == "auto"
    assert algorithm.fastest_update_precision() in algorithm.UPDATE_PRECISIONS
    with pytest.raises(ValueError, match="update_precision"):
        dataclasses.replace(TINY, update_precision="float16")


def test_a_reseating_helper_gets_a_setting_of_its_own():
    from mixadv_ros.experiment.protocol import default_settings

    config = dataclasses.replace(TINY, agent="person", shared_agent="random", help_cap=0.5,
                                 help_mode="reseat")
    (setting,) = default_settings(config)
    assert setting.name == "person_cap0.5_reseat_shared_random"
    assert setting.help_mode == "reseat"
    # An agent that never helps has no help mode to name.
    (plain,) = default_settings(dataclasses.replace(config, agent="adversarial",
                                                    shared_agent=None))
    assert plain.name == "adversarial"
    with pytest.raises(ValueError, match="help_mode"):
        dataclasses.replace(TINY, help_mode="shove")
    # The pull names its setting too, for an agent that attacks (attack_mode).
    (pulled,) = default_settings(dataclasses.replace(config, attack_mode="pull"))
    assert pulled.name == "person_cap0.5_reseat_pull_shared_random"
    assert pulled.attack_mode == "pull"
    (helper,) = default_settings(dataclasses.replace(config, agent="collaborative",
                                                     shared_agent=None, attack_mode="pull"))
    assert helper.name == "collaborative_reseat"
    with pytest.raises(ValueError, match="attack_mode"):
        dataclasses.replace(TINY, attack_mode="shove")
    with pytest.raises(ValueError, match="label_trials"):
        dataclasses.replace(TINY, label_trials=-1)


def test_settings_and_config_refuse_bad_values(tmp_path):
    with pytest.raises(ValueError, match="unknown learner"):
        ExperimentConfig(learners=("mixed", "oracle"))
    with pytest.raises(ValueError, match="label_trials"):
        ExperimentConfig(learners=("mixed_truth",), label_trials=0)
    with pytest.raises(ValueError, match="test force scale"):
        ExperimentConfig(test_force_scales=(("bar", -1.0),))
    with pytest.raises(ValueError, match="unknown shared agent"):
        ExperimentConfig(shared_agent="teacher")
    with pytest.raises(ValueError, match="unknown agent 'teacher'"):
        Setting("x", "person", 0.5, ("bar",), ("mixed",), shared_agent="teacher")
    with pytest.raises(ValueError, match="ablation objects"):
        Setting("x", "person", 0.5, ("bar",), ("mixed",), ablation_objects=("bottle",))
    assert variant_name(LearnerConfig(kind="mixed", force_rule="intent_oracle")) == "mixed_intent"
    assert variant_name(LearnerConfig(kind="baseline")) == "baseline"
    assert variant_name(LearnerConfig(vote_weights="prior")) == "mixed_prior_vote"
    assert variant_name(LearnerConfig(vote_view="table", lifted_magnification=1.2)) == \
        "mixed_table_vote"
    assert variant_name(LearnerConfig(force_rule="random_keep", random_keep_share=0.3)
                        ) == "mixed_random"
    with pytest.raises(ValueError, match="random_keep_share for"):
        ExperimentConfig(objects=("bar", "bottle"), learners=("mixed_random",),
                         random_keep_shares=(("bar", 0.3),))
    with pytest.raises(ValueError, match="random_keep_share"):
        ExperimentConfig(random_keep_shares=(("bar", 2.0),))
    assert variant_name(LearnerConfig(force_rule="far_help_oracle", far_help_lever_cm=6.0)
                        ) == "mixed_far_help"
    assert variant_name(LearnerConfig(vote_rescale=1.222)) == "mixed_rescaled_vote"
    with pytest.raises(ValueError, match="no learner variant"):
        variant_name(LearnerConfig(vote_sigma_px=3.0))
    with pytest.raises(ValueError, match="mixed_far_help.*far_help_lever_cm"):
        ExperimentConfig(learners=("mixed_far_help",))
    with pytest.raises(ValueError, match="far_help_lever_cm"):
        ExperimentConfig(far_help_lever_cm=-2.0)
    factored = GraspNetConfig(patch_size=48, reward_model="factored")
    with pytest.raises(ValueError, match="mixed_prior_vote.*factored prior never learns"):
        ExperimentConfig(learners=("mixed", "mixed_prior_vote"), net=factored)
    ExperimentConfig(learners=("mixed", "mixed_prior_vote"), net=GraspNetConfig(patch_size=48))
    ExperimentConfig(learners=("mixed", "baseline"), net=factored)
    path = tmp_path / "experiment.yaml"
    path.write_text("test_force_scale:\n  bar: 2.5\n  bottle: 3\n")
    assert load_test_force_scales(path) == (("bar", 2.5), ("bottle", 3.0))
    assert dataclasses.replace(TINY, test_force_scales=(("bar", 2.5),)).test_scale("bar") == 2.5
    # Training forces: the object's own scale, or with train_at_test_scale the tests'.
    own = resolve_object("bar").force_scale
    assert dataclasses.replace(TINY, test_force_scales=(("bar", 2.5),)).train_scale("bar") == own
    assert dataclasses.replace(TINY, test_force_scales=(("bar", 2.5),),
                               train_at_test_scale=True).train_scale("bar") == 2.5
    path.write_text("other: 1\n")
    with pytest.raises(ValueError, match="no test_force_scale"):
        load_test_force_scales(path)


def test_a_tiny_seeded_training_run_lifts_the_bar_more_often_than_random_grasps():
    torch.manual_seed(0)
    net = GraspNet(GraspNetConfig(patch_size=48))
    learner = Learner(net, LearnerConfig(kind="baseline", seed=0, batch_size=48))
    cell = RobotCell(render=True)
    sampling = GraspPolicyConfig(num_patches=48)
    lifted_random = pretrain_prior(learner, cell, "bar", GraspPolicy(net, sampling),
                                   EpisodeStreams.from_seed(1), 150, 150, 1.0)
    greedy = GraspPolicy(net, dataclasses.replace(sampling, exploration=ExplorationRule.OFF))
    streams = EpisodeStreams.from_seed(2)
    lifted_greedy = sum(
        safe_episode(cell, "bar", greedy, RandomAgent(), streams, k, apply_force=False,
                     images=False).transition.pre_success
        for k in range(30)
    )
    cell.close()
    assert lifted_greedy / 30 > lifted_random / 150 + 0.25, (lifted_greedy, lifted_random)


def test_the_priors_updates_in_chunks_are_one_update_call():
    """The prior's progress bar runs its updates in chunks: the same weights, one
    iteration and one mean loss, as a single ``update`` call of as many steps."""
    from mixadv_ros.learning.algorithm import Transition
    from mixadv_ros.learning.policy import GraspPose

    def trained(chunked: bool) -> Learner:
        torch.manual_seed(0)
        learner = Learner(GraspNet(GraspNetConfig(patch_size=48)),
                          LearnerConfig(kind="baseline", seed=0, batch_size=16))
        rng = np.random.default_rng(0)
        for k in range(24):
            image = rng.integers(0, 255, (96, 96, 3), dtype=np.uint8)
            learner.observe(Transition(k, image, GraspPose(48.0, 48.0, 0.3 * k), k % 3 == 0))
        loss = (update_in_chunks(learner, 11, "test", chunk=4) if chunked
                else learner.update(11))
        assert math.isfinite(loss) and learner.stats.losses == [pytest.approx(loss)]
        return learner

    one, chunks = trained(False), trained(True)
    assert chunks.iteration == one.iteration == 1
    assert chunks.stats.losses == [pytest.approx(one.stats.losses[0], rel=1e-9)]
    for a, b in zip(one.net.parameters(), chunks.net.parameters(), strict=True):
        assert torch.equal(a, b)
    empty = Learner(GraspNet(GraspNetConfig(patch_size=48)), LearnerConfig(kind="baseline"))
    assert math.isnan(update_in_chunks(empty, 10, "test", chunk=4))
    assert empty.iteration == 1 and empty.stats.losses == []


def test_a_prior_with_forces_learns_the_hold_from_its_random_grasps(tmp_path, monkeypatch):
    """``prior_forces``: every lifted random grasp of the prior meets a random force and
    its outcome is recorded for a factored prior's P(hold | lift) (without it no example
    reaches that output), the setting's name says so, and the command line sets it."""
    from mixadv_ros.experiment import protocol

    config = dataclasses.replace(TINY, seeds=(0,), pretrain_episodes=60, test_prior=False,
                                 net=GraspNetConfig(patch_size=48, reward_model="factored"))
    for forces in (False, True):
        out = tmp_path / str(forces)
        out.mkdir()
        run, stage = protocol.prior_job("bar", 0, dataclasses.replace(
            config, prior_forces=forces), out)
        learner = stage.learner
        hold_examples = learner.data.angle_bins() >= learner.net.num_angles
        assert learner.stats.forces == hold_examples.sum() == (run.lifted if forces else 0)
        assert len(hold_examples) == learner.stats.observed + hold_examples.sum()
        assert learner.iteration == 0
    assert run.lifted > 0
    (plain,) = protocol.default_settings(config)
    (forced,) = protocol.default_settings(dataclasses.replace(config, prior_forces=True))
    assert forced.name == plain.name + "_priorforces"
    configs = []
    monkeypatch.setattr(protocol, "run_experiment", lambda c, *a, **k: configs.append(c))
    assert protocol.main(["--profile", "quick", "--prior-forces"]) == 0
    assert configs[0].prior_forces and not PROFILES["quick"].prior_forces


def test_pretrain_command_writes_a_prior_checkpoint(tmp_path):
    assert TINY.net.patch_size == 48
    path = pretrain("bar", 10, 2, 0, tmp_path / "prior.safetensors", TINY, patch_size=32)
    checkpoint = load_checkpoint(path)
    assert checkpoint.learner_kind == "prior" and checkpoint.config.patch_size == 32
    pooled = pretrain("bar", 10, 2, 0, tmp_path / "pooled.safetensors", TINY, patch_size=64,
                      input_pool=2)
    config = load_checkpoint(pooled).config
    assert (config.patch_size, config.input_pool, config.stride) == (64, 2, 16)
    # A factored prior combines at the config's alpha.
    factored = pretrain("bar", 10, 2, 0, tmp_path / "factored.safetensors",
                        dataclasses.replace(TINY, alpha=2.0), reward_model="factored")
    config = load_checkpoint(factored).config
    assert (config.reward_model, config.factored_alpha) == ("factored", 2.0)


def test_the_shared_iterations_can_meet_another_agent_than_the_learners(tmp_path, monkeypatch):
    """``shared_agent``: the paper refines its prior with random forces, whoever pushes
    afterwards. The shared stage then asks for that agent, the learners for theirs, and
    the setting's name (its checkpoints) says so."""
    import mixadv_ros.experiment.protocol as protocol

    asked: list[str] = []
    real = protocol.make_agent

    def spy(kind, *args, **kwargs):
        asked.append(kind)
        return real(kind, *args, **kwargs)

    monkeypatch.setattr(protocol, "make_agent", spy)
    config = dataclasses.replace(TINY, seeds=(0,), learners=("baseline",), map_trials=0,
                                 shared_agent="random", lifted_views=True)
    run = run_object("bar", config, tmp_path)
    assert asked == ["random", "person"]  # the shared stage first, then the learner
    assert (tmp_path / "bar_seed0_person_shared_random_lifted_baseline.safetensors").exists()
    assert [b.setting for b in run.branches] == ["person_shared_random_lifted"]
    # lifted_views from the shared stage on: the baseline records every force, so every
    # force (shared stage and its own) adds a lifted view beside its table sample.
    training = run.branches[0].training
    assert training["recorded_lifted"] == training["forces"] > 0
    # Without it, the shared stage meets the learners' agent.
    assert protocol.default_settings(TINY)[0].shared_agent is None


def test_the_patch_size_is_a_protocol_option(monkeypatch):
    from mixadv_ros.experiment import protocol

    seen = []
    monkeypatch.setattr(protocol, "run_experiment", lambda config, *a, **k: seen.append(config))
    assert protocol.main(["--profile", "quick", "--patch-size", "128"]) == 0
    assert seen[0].net.patch_size == 128 and seen[0].net.num_angles == TINY.net.num_angles
    with pytest.raises(SystemExit):
        protocol.main(["--profile", "quick", "--patch-size", "63"])
    assert protocol.main(["--profile", "quick", "--patch-size", "128", "--input-pool", "2"]) == 0
    assert (seen[-1].net.patch_size, seen[-1].net.input_pool, seen[-1].net.stride) == (128, 2, 16)
    with pytest.raises(SystemExit):
        protocol.main(["--profile", "quick", "--patch-size", "128", "--input-pool", "3"])


def test_alpha_is_a_protocol_option_that_reaches_every_learner(tmp_path, monkeypatch):
    """``--alpha``: Eq. 2's trade-off for the prior, the shared stage and every learner;
    the setting's name says so, and a value outside [0, 2] is refused before anything
    runs."""
    import mixadv_ros.learning.algorithm as algorithm
    from mixadv_ros.experiment import protocol

    alphas: list[float] = []
    real = algorithm.robot_reward

    def spy(pre_success, snatched, alpha=1.0):
        alphas.append(alpha)
        return real(pre_success, snatched, alpha)

    monkeypatch.setattr(algorithm, "robot_reward", spy)
    config = dataclasses.replace(TINY, seeds=(0,), learners=("baseline",), map_trials=0,
                                 alpha=2.0)
    run = run_object("bar", config, tmp_path)
    assert [b.setting for b in run.branches] == ["person_alpha2"]
    assert (tmp_path / "bar_seed0_person_alpha2_baseline.safetensors").exists()
    assert alphas and set(alphas) == {2.0}
    # The baseline records every force: with alpha 2 a snatch is worth a failed grasp.
    assert real(True, True, 2.0).total == real(False, None, 2.0).total == -1.0
    assert protocol.default_settings(TINY)[0].name == "person"  # alpha 1: no suffix
    with pytest.raises(ValueError, match="alpha"):
        dataclasses.replace(TINY, alpha=2.5)
    with pytest.raises(ValueError, match="alpha"):
        dataclasses.replace(TINY, alpha=float("nan"))
    seen = []
    monkeypatch.setattr(protocol, "run_experiment", lambda config, *a, **k: seen.append(config))
    assert protocol.main(["--profile", "quick", "--alpha", "2"]) == 0
    assert seen[0].alpha == 2.0
    with pytest.raises(SystemExit):
        protocol.main(["--profile", "quick", "--alpha", "3"])
