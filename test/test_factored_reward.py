"""The factored R: one trunk, P(lift) and P(hold | lift), the policy on their Eq. 2
combination and the vote on P(hold | lift) (GraspNetConfig.reward_model "factored")."""

import dataclasses

import numpy as np
import pytest
import torch

from mixadv_ros.learning.algorithm import Learner, LearnerConfig, Transition
from mixadv_ros.learning.checkpoints import load_checkpoint, save_checkpoint
from mixadv_ros.learning.force_classifier import ForceLabel, reward_predictor
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig, extract_patches, preprocess
from mixadv_ros.learning.policy import GraspPolicy, GraspPose
from mixadv_ros.learning.rewards import robot_reward

FACTORED = GraspNetConfig(patch_size=48, reward_model="factored")
NA = FACTORED.num_angles
RNG = np.random.default_rng(3)
IMAGE = RNG.integers(0, 255, (96, 96, 3), dtype=np.uint8)
GRASP = GraspPose(48.0, 40.0, 0.5)  # angle bin 3 of 18
BIN = 3


def _net(config: GraspNetConfig = FACTORED, seed: int = 0) -> GraspNet:
    torch.manual_seed(seed)
    return GraspNet(config)


def _constant_heads(net: GraspNet, lift_logit: float, hold_logit: float) -> None:
    """Make the last layer ignore its input: P(lift), P(hold | lift) the same everywhere."""
    last = list(net.classifier.children())[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias[:NA] = lift_logit
        last.bias[NA:] = hold_logit


def test_a_factored_net_has_two_output_sets_and_combines_them_as_eq2():
    patches = extract_patches(IMAGE, np.array([[20, 30], [60, 50], [48, 48]]), 48)
    for alpha in (1.0, 2.0, 0.5):
        net = _net(dataclasses.replace(FACTORED, factored_alpha=alpha))
        logits = net(preprocess(patches)).detach()
        assert logits.shape == (3, 2 * NA)
        lift, hold = torch.sigmoid(logits[:, :NA]), torch.sigmoid(logits[:, NA:])
        np.testing.assert_allclose(net.predict(patches, output="lift"), lift, rtol=1e-6)
        np.testing.assert_allclose(net.predict(patches, output="hold"), hold, rtol=1e-6)
        # The expected Eq. 2 target: failed 0, snatched 1 - alpha / 2, held 1.
        expected = lift * (1 - alpha / 2 + alpha / 2 * hold)
        np.testing.assert_allclose(net.predict(patches), expected, rtol=1e-5)
    # The dense modes score the combination too, equal to the patch mode.
    net = _net()
    us, vs = net.dense_centres(96, 96)
    dense = net.dense_scores(IMAGE)
    grid = np.stack(np.meshgrid(us, vs), axis=-1).reshape(-1, 2)
    by_patch = net.predict(extract_patches(IMAGE, grid, 48))
    np.testing.assert_allclose(dense.reshape(NA, -1).T, by_patch, atol=1e-5)
    centres = grid[[0, 5, 17]]
    np.testing.assert_allclose(net.dense_scores_at(IMAGE, centres), by_patch[[0, 5, 17]],
                               atol=1e-5)
    # The policy's score is the combination.
    grasp = GraspPolicy(net).act(IMAGE, np.random.default_rng(0))
    patch = extract_patches(IMAGE, np.array([[grasp.u, grasp.v]]), 48)
    assert grasp.probability == pytest.approx(net.predict(patch)[0, grasp.angle_index],
                                              abs=1e-5)


def test_a_direct_net_is_the_paper_s_and_refuses_the_factored_outputs():
    direct = _net(GraspNetConfig(patch_size=48))
    patches = extract_patches(IMAGE, np.array([[48, 48]]), 48)
    assert direct(preprocess(patches)).shape == (1, NA)
    with pytest.raises(ValueError, match="factored"):
        direct.predict(patches, output="hold")
    with pytest.raises(ValueError, match="factored"):
        reward_predictor(direct, "hold")
    with pytest.raises(ValueError, match="output"):
        _net().predict(patches, output="robustness")
    with pytest.raises(ValueError, match="reward_model"):
        GraspNetConfig(reward_model="product")
    with pytest.raises(ValueError, match="factored_alpha"):
        GraspNetConfig(reward_model="factored", factored_alpha=3.0)
    # Checkpoints written before the keys existed are direct nets.
    old = GraspNetConfig().to_dict()
    del old["reward_model"], old["factored_alpha"]
    assert GraspNetConfig.from_dict(old) == GraspNetConfig()


def test_a_factored_checkpoint_loads_as_the_same_factored_net(tmp_path):
    net = _net()
    path = save_checkpoint(tmp_path / "w.safetensors", net, iteration=4,
                           learner_kind="mixed", seed=0)
    loaded = load_checkpoint(path).build_net()
    assert loaded.config == FACTORED
    patches = extract_patches(IMAGE, np.array([[30, 30]]), 48)
    np.testing.assert_array_equal(loaded.predict(patches, output="hold"),
                                  net.predict(patches, output="hold"))


def _transition(pre_success=True, force=True, snatched=False, episode=0) -> Transition:
    if not pre_success:
        return Transition(episode, IMAGE, GRASP, False)
    if not force:
        return Transition(episode, IMAGE, GRASP, True, IMAGE, GRASP)
    return Transition(episode, IMAGE, GRASP, True, IMAGE, GRASP, True, IMAGE,
                      None if snatched else GRASP, snatched)


def _recorded(learner: Learner) -> list[tuple[int, float]]:
    _, angles, targets = learner.data.arrays()
    return list(zip(angles.tolist(), targets.tolist(), strict=True))


def test_the_learner_records_the_lift_and_the_hold_apart():
    learner = Learner(_net(), LearnerConfig(kind="baseline", vote_head="hold"))
    learner.observe(_transition(pre_success=False))  # failed: P(lift) 0
    learner.observe(_transition(force=False))  # lifted, no force (prior): P(lift) 1
    learner.observe(_transition(snatched=False))  # held: lift 1, hold 1
    learner.observe(_transition(snatched=True))  # snatched: lift 1, hold 0
    assert _recorded(learner) == [(BIN, 0.0), (BIN, 1.0), (BIN, 1.0), (NA + BIN, 1.0),
                                  (BIN, 1.0), (NA + BIN, 0.0)]
    assert learner.stats.recorded == 4
    # A mirror image keeps each example in its own output set.
    assert learner._mirrored_angles(np.array([BIN, NA + BIN, 0, NA])).tolist() == [
        NA - BIN, 2 * NA - BIN, 0, NA]


def test_a_collaborative_force_is_ignored_but_its_lift_is_recorded():
    net = _net()
    _constant_heads(net, 2.0, 0.0)
    learner = Learner(net, LearnerConfig(kind="mixed", unclassified_iterations=0,
                                         vote_head="hold"))
    # The same image before and after: every vote sample has R(s++) = R(s+), which
    # Algorithm 1's printed rule calls collaborative.
    decision = learner.observe(_transition(snatched=False))
    assert decision.label is ForceLabel.COLLABORATIVE and not decision.recorded
    assert _recorded(learner) == [(BIN, 1.0)]
    assert learner.stats.recorded_lift_only == 1 and learner.stats.recorded == 0
    # A snatch is adversarial by rule and records both parts.
    learner.observe(_transition(snatched=True, episode=1))
    assert _recorded(learner)[1:] == [(BIN, 1.0), (NA + BIN, 0.0)]


def test_the_vote_compares_the_hold_output_when_asked():
    net = _net()
    lift_logit, hold_logit = 1.5, -0.7
    _constant_heads(net, lift_logit, hold_logit)
    lift, hold = 1 / (1 + np.exp(-lift_logit)), 1 / (1 + np.exp(-hold_logit))
    for head, p in (("hold", hold), ("reward", lift * (0.5 + 0.5 * hold))):
        learner = Learner(net, LearnerConfig(kind="mixed", unclassified_iterations=0,
                                             vote_head=head))
        evidence = learner.classify(_transition(snatched=False))
        assert evidence.mean_predicted_before == pytest.approx(2 * p - 1, abs=1e-6)
        assert evidence.mean_predicted_after == pytest.approx(2 * p - 1, abs=1e-6)
    # A fork (the protocol's learners) keeps the head and votes with its own net.
    fork = Learner(net, LearnerConfig(kind="baseline", vote_head="hold")).fork("mixed")
    assert fork.config.vote_head == "hold"


def test_factored_settings_that_cannot_work_are_refused():
    with pytest.raises(ValueError, match="vote_head 'hold' needs a factored net"):
        Learner(_net(GraspNetConfig(patch_size=48)), LearnerConfig(vote_head="hold"))
    with pytest.raises(ValueError, match="alpha"):
        Learner(_net(), LearnerConfig(alpha=2.0))
    with pytest.raises(ValueError, match="vote_head"):
        LearnerConfig(vote_head="lift")


def test_training_teaches_each_output_its_own_target():
    """A patch always lifted and always snatched: P(lift) goes up, P(hold | lift) down,
    and R's response stays between (a snatch scores 0.5 at alpha 1)."""
    net = _net()
    learner = Learner(net, LearnerConfig(kind="baseline", seed=0, augment=False))
    for episode in range(8):
        learner.observe(_transition(snatched=True, episode=episode))
    patch = extract_patches(IMAGE, np.array([[GRASP.u, GRASP.v]]), 48)
    before = (net.predict(patch, output="lift")[0, BIN], net.predict(patch, output="hold")[0, BIN])
    learner.update(60)
    lift = net.predict(patch, output="lift")[0, BIN]
    hold = net.predict(patch, output="hold")[0, BIN]
    assert lift > max(before[0], 0.9) and hold < min(before[1], 0.1)
    assert net.predict(patch)[0, BIN] == pytest.approx(lift * (0.5 + 0.5 * hold), rel=1e-5)


def test_the_protocol_runs_factored_learners_that_vote_on_the_hold(tmp_path, monkeypatch):
    """``--reward-model factored``: every learner's net is factored at the run's alpha,
    the mixed learner's vote asks P(hold | lift), and the setting is named so."""
    from mixadv_ros.experiment import protocol

    config = dataclasses.replace(
        protocol.PROFILES["quick"], objects=("bar",), pretrain_episodes=40,
        pretrain_updates=20, iterations=4, unclassified_iterations=1,
        episodes_per_iteration=5, updates_per_iteration=3, tests=1, test_episodes=3,
        label_trials=0, num_patches=16, map_trials=0, agent="person", seeds=(0,),
        test_prior=False, net=FACTORED)
    heads = []
    real = Learner.classify

    def spy(self, t):
        heads.append((self.config.kind, self.config.vote_head, self.classifying))
        return real(self, t)

    monkeypatch.setattr(Learner, "classify", spy)
    run = protocol.run_object("bar", config, tmp_path)
    assert {b.setting for b in run.branches} == {"person_factored"}
    assert ("mixed", "hold", True) in heads and {h for _, h, _ in heads} == {"hold"}
    for variant in ("mixed", "baseline"):
        saved = load_checkpoint(tmp_path / f"bar_seed0_person_factored_{variant}.safetensors")
        assert saved.config == FACTORED
    # The net combines at the run's alpha; the CLI sets the model.
    assert dataclasses.replace(config, alpha=2.0).net.factored_alpha == 2.0
    seen = []
    monkeypatch.setattr(protocol, "run_experiment", lambda c, *a, **k: seen.append(c))
    assert protocol.main(["--reward-model", "factored", "--alpha", "2",
                          "--patch-size", "48"]) == 0
    assert seen[0].net == dataclasses.replace(FACTORED, factored_alpha=2.0)
    with pytest.raises(SystemExit):
        protocol.main(["--reward-model", "product"])


def test_a_learning_run_and_the_learner_node_take_a_factored_net_from_its_checkpoint(
        tmp_path):
    """The node's way in: initial_weights of a factored net give a factored learner,
    new or resumed, that votes on the hold; a direct net with vote_head "hold" is
    refused with a message that says why, and so is the node without initial_weights."""
    from mixadv_ros.learning.run import LearnerStore, LearningRun, RunConfig
    from mixadv_ros.nodes.learner import LearnerNodeConfig

    factored, direct = tmp_path / "factored.safetensors", tmp_path / "direct.safetensors"
    save_checkpoint(factored, _net(), iteration=0, learner_kind="prior", seed=0)
    save_checkpoint(direct, _net(GraspNetConfig(patch_size=48)), iteration=0,
                    learner_kind="prior", seed=0)
    config = RunConfig(LearnerConfig(kind="mixed", vote_head="hold"), 4, str(factored))
    store = LearnerStore(tmp_path / "learner.safetensors")
    for _ in range(2):  # new, then resumed from the store
        run = LearningRun(config, store)
        assert run.learner.net.config == FACTORED
    with pytest.raises(ValueError, match="vote_head 'hold' needs a factored net"):
        LearningRun(RunConfig(LearnerConfig(kind="mixed", vote_head="hold"), 4, str(direct)))
    node = LearnerNodeConfig(vote_head="hold", initial_weights=str(factored))
    assert node.learner_config().vote_head == "hold"
    with pytest.raises(ValueError, match="initial_weights"):
        LearnerNodeConfig(vote_head="hold")


def test_a_vote_on_an_untaught_hold_output_is_logged(caplog):
    """With no recorded force the hold output is what the prior left (0.5 everywhere):
    the learner says so once, naming the setting that avoids it."""
    net = _net()
    _constant_heads(net, 1.0, 0.0)
    learner = Learner(net, LearnerConfig(kind="mixed", unclassified_iterations=0,
                                         vote_head="hold"))
    with caplog.at_level("WARNING", logger="mixadv_ros.learning.algorithm"):
        learner.observe(_transition(snatched=False))
        learner.observe(_transition(snatched=False, episode=1))
    warnings = [r for r in caplog.records if "no recorded force" in r.getMessage()]
    assert len(warnings) == 1 and "unclassified_iterations" in warnings[0].getMessage()
    caplog.clear()
    taught = Learner(net, LearnerConfig(kind="mixed", unclassified_iterations=0,
                                        vote_head="hold"))
    taught.record(IMAGE, GRASP, robot_reward(True, True), force_met=True)  # a snatch
    with caplog.at_level("WARNING", logger="mixadv_ros.learning.algorithm"):
        taught.observe(_transition(snatched=False, episode=1))
    assert not [r for r in caplog.records if "no recorded force" in r.getMessage()]
