"""Algorithm 1: what the baseline and the mixed learner learn from each episode."""

import numpy as np
import pytest
import torch

from mixadv_ros.learning.algorithm import Learner, LearnerConfig, Transition
from mixadv_ros.learning.force_classifier import ForceLabel
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig
from mixadv_ros.learning.policy import GraspPose

NET = GraspNetConfig(patch_size=48)
IMAGE = np.full((96, 96, 3), 120, np.uint8)
GRASP = GraspPose(48.0, 48.0, 0.5)


def _force(snatched: bool, episode: int = 0) -> Transition:
    return Transition(episode, IMAGE, GRASP, True, IMAGE, GRASP, True, IMAGE,
                      None if snatched else GRASP, snatched)


def _learner(kind: str, predictor=None, unclassified: int = 0) -> Learner:
    torch.manual_seed(0)
    config = LearnerConfig(kind=kind, unclassified_iterations=unclassified, seed=0)
    return Learner(GraspNet(NET), config, predictor)


def rising(image, u, v, theta):
    """Fake R_s: s++ (the image marked with 200) scores higher than s+."""
    return np.full(len(np.atleast_1d(u)), 0.5 if image[0, 0, 0] == 200 else 0.1)


def test_failed_grasp_is_recorded_with_minus_one():
    learner = _learner("mixed")
    decision = learner.observe(Transition(0, IMAGE, GRASP, False))
    assert decision.recorded and decision.reward.total == -1 and decision.label is None
    assert learner.data.targets().tolist() == [0.0]  # (r + 1) / 2


def test_baseline_records_every_force_as_adversarial():
    learner = _learner("baseline", rising)
    after = IMAGE.copy()
    after[0, 0] = 200
    held = Transition(0, IMAGE, GRASP, True, IMAGE, GRASP, True, after, GRASP, False)
    decision = learner.observe(held)
    assert decision.label is ForceLabel.ADVERSARIAL and decision.reward.total == 1
    snatched = learner.observe(_force(True))
    assert snatched.reward.total == 0
    assert learner.data.targets().tolist() == [1.0, 0.5]


def test_mixed_learner_ignores_a_force_that_raised_the_predicted_reward():
    learner = _learner("mixed", rising)
    after = IMAGE.copy()
    after[0, 0] = 200
    t = Transition(0, IMAGE, GRASP, True, IMAGE, GRASP, True, after, GRASP, False)
    decision = learner.observe(t)
    assert decision.label is ForceLabel.COLLABORATIVE and not decision.recorded
    assert decision.classification.votes_collaborative == 17
    assert len(learner.data) == 0 and learner.stats.ignored_collaborative == 1
    # the reverse (quality fell) is an ineffective adversarial force: recorded as +1
    reverse = Transition(1, after, GRASP, True, after, GRASP, True, IMAGE, GRASP, False)
    assert learner.observe(reverse).reward.total == 1


def test_lifted_views_record_the_outcome_on_s_plus_at_the_held_configuration():
    """lifted_views: a recorded force adds (s+, a^{R+}, r) beside (s, a^R, r); a force
    the vote ignores adds neither, a failed grasp only its table sample."""
    torch.manual_seed(0)
    learner = Learner(GraspNet(NET), LearnerConfig(kind="mixed", unclassified_iterations=0,
                                                   lifted_views=True, seed=0), rising)
    lifted = IMAGE.copy()
    lifted[20:40, 50:70] = 7  # the object seen lifted, where the held grasp is
    held = GraspPose(60.0, 30.0, 0.5)
    after = lifted.copy()
    after[0, 0] = 90  # R(s++) = R(s+): the printed ">=" would call it collaborative
    snatched = Transition(0, IMAGE, GRASP, True, lifted, held, True, after, None, True)
    decision = learner.observe(snatched)
    assert decision.recorded and decision.rule == "snatched"
    assert learner.data.targets().tolist() == [0.5, 0.5]  # r = 0 on s and on s+
    patches, _, _ = learner.data.arrays()
    assert (patches[0] == 120).all()  # the table's patch at a^R
    assert (patches[1] == 7).any() and (patches[1][24, 24] == 7).all()  # s+ at a^{R+}
    assert learner.stats.recorded == 2 and learner.stats.recorded_lifted == 1
    rise = lifted.copy()
    rise[0, 0] = 200
    helped = Transition(1, IMAGE, GRASP, True, lifted, held, True, rise, held, False)
    assert not learner.observe(helped).recorded and len(learner.data) == 2
    learner.observe(Transition(2, IMAGE, GRASP, False))
    assert len(learner.data) == 3 and learner.stats.recorded_lifted == 1
    plain = _learner("baseline")
    plain.observe(snatched)
    assert len(plain.data) == 1 and plain.stats.recorded_lifted == 0
    # A force without s+ is refused before anything is counted or recorded.
    blind = Transition(3, IMAGE, GRASP, True, None, held, True, None, None, True)
    with pytest.raises(ValueError, match="lifted_views needs the image s\\+"):
        learner.observe(blind)
    assert len(learner.data) == 3 and learner.stats.forces == 2


def test_the_prior_vote_compares_a_frozen_copy_of_the_prior_not_the_trained_net():
    """vote_weights "prior": the vote's predicted rewards are those of the net given to
    Learner.vote_with, as it was then, however the learner's own net trains; forks keep
    it; without vote_with the learner refuses to classify."""
    from mixadv_ros.learning.policy import predict_rewards

    torch.manual_seed(0)
    learner = Learner(GraspNet(NET), LearnerConfig(kind="mixed", unclassified_iterations=0,
                                                   vote_weights="prior", seed=0))
    after = IMAGE.copy()
    after[:40] = 30
    t = Transition(0, IMAGE, GRASP, True, IMAGE, GRASP, True, after, GRASP, False)
    with pytest.raises(ValueError, match="vote_with"):
        learner.observe(t)
    prior = GraspNet(NET)
    learner.vote_with(prior)
    with torch.no_grad():  # the trained net and the given one change after the copy
        for net in (learner.net, prior):
            for parameter in net.parameters():
                parameter.add_(0.5 * torch.randn_like(parameter))
    child = learner.fork("mixed")
    for who in (learner, child):
        evidence = who.classify(t)
        frozen = who.vote_net
        assert frozen is not None and frozen is not prior
        want = predict_rewards(frozen, IMAGE, np.array([GRASP.u]), np.array([GRASP.v]),
                               np.array([GRASP.theta]))[0]
        trained = predict_rewards(who.net, IMAGE, np.array([GRASP.u]), np.array([GRASP.v]),
                                  np.array([GRASP.theta]))[0]
        assert abs(want - trained) > 1e-6
        # The vote's samples lie around the held configuration: their mean R(s+) is the
        # frozen net's, not the trained one's.
        assert abs(evidence.mean_predicted_before - want) < abs(
            evidence.mean_predicted_before - trained)
    with pytest.raises(ValueError, match="vote_weights"):
        LearnerConfig(vote_weights="latest")


def test_mixed_learner_treats_all_forces_as_adversarial_during_the_prior_phase():
    learner = _learner("mixed", rising, unclassified=2)
    after = IMAGE.copy()
    after[0, 0] = 200
    t = Transition(0, IMAGE, GRASP, True, IMAGE, GRASP, True, after, GRASP, False)
    assert learner.observe(t).label is ForceLabel.ADVERSARIAL
    learner.update(1)
    learner.update(1)
    assert learner.classifying and learner.observe(t).label is ForceLabel.COLLABORATIVE


def test_a_snatch_is_adversarial_for_the_mixed_learner():
    learner = _learner("mixed", rising)
    decision = learner.observe(_force(True))
    assert decision.label is ForceLabel.ADVERSARIAL and decision.reward.total == 0


def test_update_fits_the_recorded_targets():
    learner = _learner("baseline")
    rng = np.random.default_rng(0)
    for k in range(40):
        bright = k % 2 == 0
        image = np.full((96, 96, 3), 230 if bright else 30, np.uint8)
        image += rng.integers(0, 10, image.shape, dtype=np.uint8)
        learner.observe(Transition(k, image, GRASP, bright))
    first = learner.update(3)
    for _ in range(4):
        last = learner.update(15)
    assert last < first * 0.5
    assert learner.iteration == 5


def test_fork_is_independent_of_its_parent():
    parent = _learner("baseline")
    parent.observe(Transition(0, IMAGE, GRASP, False))
    child = parent.fork("mixed")
    assert child.config.kind == "mixed" and len(child.data) == 1
    before = [p.detach().clone() for p in parent.net.parameters()]
    child.observe(Transition(1, IMAGE, GRASP, True))
    child.update(3)
    assert len(parent.data) == 1
    assert all(torch.equal(a, b) for a, b in zip(before, parent.net.parameters(), strict=True))


def test_fork_copies_the_optimizer_state_instead_of_sharing_it():
    # Branches forked from one parent in two worker processes used to step the parent's
    # Adam state (shared memory) together: the second branch's numbers depended on timing.
    parent = _learner("baseline")
    parent.observe(Transition(0, IMAGE, GRASP, False))
    parent.update(2)
    state = parent.optimizer.state_dict()["state"]
    before = {i: {k: v.clone() for k, v in s.items()} for i, s in state.items()}
    child = parent.fork("mixed")
    child.update(3)
    after = parent.optimizer.state_dict()["state"]
    assert all(torch.equal(before[i][k], after[i][k]) for i in before for k in before[i])
    assert float(child.optimizer.state_dict()["state"][0]["step"]) == 5


def test_inconsistent_transitions_are_refused():
    with pytest.raises(ValueError, match="snatched without a successful grasp"):
        Transition(0, IMAGE, GRASP, False, snatched=True)
    with pytest.raises(ValueError, match="missing"):
        Transition(0, IMAGE, GRASP, True, force_applied=True)
    with pytest.raises(ValueError, match="not finite"):
        Transition(0, IMAGE, GraspPose(float("nan"), 1.0, 0.0), False)
    with pytest.raises(ValueError, match="unknown learner kind"):
        LearnerConfig(kind="greedy")


def test_a_force_that_changes_nothing_is_ineffective_adversarial_unless_ties_count():
    unchanged = Transition(0, IMAGE, GRASP, True, IMAGE, GRASP, True, IMAGE, GRASP, False)
    printed = _learner("mixed", rising)  # default: Algorithm 1's R(s++) >= R(s+)
    assert printed.observe(unchanged).label is ForceLabel.COLLABORATIVE
    torch.manual_seed(0)
    strict = Learner(GraspNet(NET), LearnerConfig(kind="mixed", unclassified_iterations=0,
                                                  vote_min_gain=0.02), rising)
    decision = strict.observe(unchanged)  # the force must raise R by more than 0.02
    assert decision.label is ForceLabel.ADVERSARIAL and decision.reward.total == 1
    with pytest.raises(ValueError, match="vote_min_gain"):
        LearnerConfig(vote_min_gain=-0.1)


def test_update_precision_is_a_learner_setting():
    import pytest as _pytest

    from mixadv_ros.learning.algorithm import LearnerConfig
    assert LearnerConfig().update_precision == "float32"
    assert LearnerConfig(update_precision="bfloat16").update_precision == "bfloat16"
    with _pytest.raises(ValueError, match="update_precision"):
        LearnerConfig(update_precision="float16")


def test_a_learning_run_votes_with_its_initial_weights_when_asked(tmp_path):
    """RunConfig with vote_weights "prior": the run's learner votes with a frozen copy of
    initial_weights, new or resumed; without initial_weights the config is refused."""
    from mixadv_ros.learning.checkpoints import save_checkpoint
    from mixadv_ros.learning.run import LearnerStore, LearningRun, RunConfig

    torch.manual_seed(3)
    prior = GraspNet(NET)
    path = tmp_path / "prior.safetensors"
    save_checkpoint(path, prior, iteration=0, learner_kind="prior", seed=0)
    config = RunConfig(LearnerConfig(kind="mixed", vote_weights="prior"), 4, str(path))
    store = LearnerStore(tmp_path / "learner.safetensors")
    for _ in range(2):  # new, then resumed from the store
        run = LearningRun(config, store)
        frozen = run.learner.vote_net
        assert frozen is not None
        for mine, theirs in zip(frozen.parameters(), prior.parameters(), strict=True):
            assert torch.equal(mine, theirs)
    with pytest.raises(ValueError, match="initial_weights"):
        LearningRun(RunConfig(LearnerConfig(kind="mixed", vote_weights="prior"), 4, ""))
    from mixadv_ros.nodes.learner import LearnerNodeConfig

    assert LearnerNodeConfig(vote_weights="prior", initial_weights=str(path)
                             ).learner_config().vote_weights == "prior"
    with pytest.raises(ValueError, match="initial_weights"):
        LearnerNodeConfig(vote_weights="prior")


def test_the_patch_size_of_a_run_builds_checks_or_refuses_the_net(tmp_path):
    """RunConfig.patch_size (the learner's and planner's parameter): 0 takes the
    checkpoint's, a size builds a fresh net of it, a checkpoint or a run to resume of
    another size is refused with both sizes named."""
    from mixadv_ros.learning.checkpoints import CheckpointError, save_checkpoint
    from mixadv_ros.learning.run import LearnerStore, LearningRun, RunConfig, initial_net
    from mixadv_ros.nodes.learner import LearnerNodeConfig

    assert initial_net("", 0).patch_size == 64
    assert initial_net("", 0, 48).patch_size == 48
    path = tmp_path / "prior48.safetensors"
    save_checkpoint(path, initial_net("", 0, 48), iteration=0, learner_kind="prior", seed=0)
    assert initial_net(str(path), 0).patch_size == 48
    assert initial_net(str(path), 0, 48).patch_size == 48
    with pytest.raises(CheckpointError, match="48 px patches, but patch_size is 64"):
        initial_net(str(path), 0, 64)
    with pytest.raises(ValueError, match="does not fit the net"):
        initial_net("", 0, 100)
    with pytest.raises(ValueError, match="patch_size"):
        initial_net("", 0, -8)
    store = LearnerStore(tmp_path / "learner.safetensors")
    run = LearningRun(RunConfig(LearnerConfig(kind="mixed"), 4, patch_size=48), store)
    assert run.learner.net.patch_size == 48 and run.learner.data.patch_size == 48
    assert LearningRun(RunConfig(LearnerConfig(kind="mixed"), 4), store
                       ).learner.net.patch_size == 48  # resumed, the stored net's
    with pytest.raises(CheckpointError, match=r"\(the run to resume\): a net of 48 px "
                                              "patches, but patch_size is 64"):
        LearningRun(RunConfig(LearnerConfig(kind="mixed"), 4, patch_size=64), store)
    assert LearnerNodeConfig(patch_size=128).run_config().patch_size == 128
    with pytest.raises(ValueError, match="patch_size"):
        LearnerNodeConfig(patch_size=-1)


def test_table_view_vote_scores_the_transitions_table_image():
    """vote_view 'table': the learner hands the vote s (Transition.image); the predictor
    sees only s, and the object slid so the hand sits nearer its centre: collaborative."""
    from test_force_classifier import _scene  # the synthetic T-shaped object on a table

    m = 1.25
    table = _scene(np.array([80.0, 80.0]), 0.0)
    lifted = _scene(np.array([80.0, 80.0]), 0.0, m)
    after = _scene(np.array([92.0, 80.0]), 0.0, m)  # the hand (95 px on s) 3 px from it
    hand = GraspPose(80 + 15 * m, 80.0, 0.0)
    seen = []

    def nearer_centre(image, u, v, theta):
        seen.append(image is table)
        return 1.0 - np.hypot(u - 80.0, v - 80.0) / 100.0

    # The protocol builds a learner and then replaces its config (its learner variants):
    # the vote must follow the config it has when it votes.
    learner = Learner(GraspNet(NET), LearnerConfig(unclassified_iterations=0, seed=0),
                      nearer_centre)
    learner.config = LearnerConfig(unclassified_iterations=0, vote_view="table",
                                   lifted_magnification=m, seed=0)
    t = Transition(0, table, GraspPose(95.0, 80.0, 0.0), True, lifted, hand, True, after,
                   hand, False)
    decision = learner.observe(t)
    assert decision.label is ForceLabel.COLLABORATIVE and not decision.recorded
    assert seen and all(seen)
    with pytest.raises(ValueError, match="lifted_magnification"):
        LearnerConfig(vote_view="table")
    with pytest.raises(ValueError, match="vote_view"):
        LearnerConfig(vote_view="side")
    with pytest.raises(ValueError, match="no vote_rescale"):
        LearnerConfig(vote_view="table", lifted_magnification=m, vote_rescale=m)


def test_the_prior_vote_refuses_a_factored_prior_whose_hold_output_never_learnt():
    """A factored R^R prior learns P(lift) only; weight decay takes its P(hold | lift)
    rows to zero, so a vote on that output ties on every force. vote_with refuses it
    (with vote_head "hold"), and takes a factored net whose hold output has learnt."""
    torch.manual_seed(0)
    factored = GraspNetConfig(patch_size=48, reward_model="factored")
    config = LearnerConfig(kind="mixed", vote_weights="prior", vote_head="hold", seed=0)
    learner = Learner(GraspNet(factored), config)
    prior = GraspNet(factored)
    assert not prior.output_is_flat("hold") and not prior.output_is_flat("lift")
    learner.vote_with(prior)  # a hold output with weights: accepted
    last = list(prior.classifier.children())[-1]
    with torch.no_grad():
        last.weight[prior.num_angles:].zero_()
        last.bias[prior.num_angles:].zero_()
    assert prior.output_is_flat("hold") and not prior.output_is_flat("lift")
    patches = np.random.default_rng(0).integers(0, 255, (4, 48, 48, 3), dtype=np.uint8)
    assert np.all(prior.predict(patches, output="hold") == 0.5)
    with pytest.raises(ValueError, match="P\\(hold \\| lift\\) output is flat"):
        learner.vote_with(prior)
    assert prior.output_scale("hold") == 0.0 and prior.output_scale("lift") > 0.0
    with pytest.raises(ValueError, match="one output of a factored net"):
        prior.output_is_flat("reward")
    with pytest.raises(ValueError, match="needs a factored net"):
        GraspNet(NET).output_is_flat("hold")
