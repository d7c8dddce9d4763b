"""Oracle force rules of the ablation (contract C5) and the per-force record (C6)."""

import dataclasses

import numpy as np
import pytest
import torch

from mixadv_ros.learning.agents import Intent
from mixadv_ros.learning.algorithm import Learner, LearnerConfig, Transition
from mixadv_ros.learning.force_classifier import ForceLabel
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig
from mixadv_ros.learning.policy import GraspPose

NET = GraspNetConfig(patch_size=48)
IMAGE = np.full((96, 96, 3), 120, np.uint8)
GRASP = GraspPose(48.0, 48.0, 0.5)


def falling(image, u, v, theta):
    """Fake R_s: every force lowers the predicted reward, so the vote says adversarial."""
    return np.full(len(np.atleast_1d(u)), 0.1 if image[0, 0, 0] == 200 else 0.5)


def _force(intent, true_label, snatched=False, episode=0, lever_arm_cm=None) -> Transition:
    after = IMAGE.copy()
    after[0, 0] = 200
    return Transition(episode, IMAGE, GRASP, True, IMAGE, GRASP, True, after,
                      None if snatched else GRASP, snatched, true_label, intent, lever_arm_cm)


def _learner(rule: str, kind: str = "mixed", share: float | None = None) -> Learner:
    torch.manual_seed(0)
    if rule == "random_keep" and share is None:
        share = 0.5
    config = LearnerConfig(kind=kind, unclassified_iterations=0, force_rule=rule, seed=0,
                           random_keep_share=share,
                           far_help_lever_cm=6.0 if rule == "far_help_oracle" else None)
    return Learner(GraspNet(NET), config, falling)


def test_intent_oracle_ignores_exactly_the_helps():
    learner = _learner("intent_oracle")
    intents = [Intent.COLLABORATIVE, Intent.ADVERSARIAL, Intent.COLLABORATIVE,
               Intent.UNKNOWN, Intent.ADVERSARIAL]
    decisions = [learner.observe(_force(i, ForceLabel.ADVERSARIAL, episode=k))
                 for k, i in enumerate(intents)]
    ignored = [not d.recorded for d in decisions]
    assert ignored == [i is Intent.COLLABORATIVE for i in intents]
    assert all(d.rule == "intent_oracle" for d in decisions)
    # The vote is still taken and reported (it said adversarial every time).
    assert all(d.classification.votes_adversarial == 17 for d in decisions)


def test_true_change_oracle_follows_the_true_label_not_the_vote():
    learner = _learner("true_change_oracle")
    labels = [ForceLabel.COLLABORATIVE, ForceLabel.ADVERSARIAL, ForceLabel.COLLABORATIVE]
    decisions = [learner.observe(_force(Intent.ADVERSARIAL, lab, episode=k))
                 for k, lab in enumerate(labels)]
    assert [d.label for d in decisions] == labels
    assert [d.recorded for d in decisions] == [False, True, False]


def test_far_help_oracle_ignores_only_the_helps_on_long_lever_arms():
    learner = _learner("far_help_oracle")  # far_help_lever_cm 6.0
    cases = [(Intent.COLLABORATIVE, 7.5), (Intent.COLLABORATIVE, 6.0),
             (Intent.COLLABORATIVE, 5.9), (Intent.ADVERSARIAL, 8.0), (Intent.UNKNOWN, 9.0)]
    decisions = [learner.observe(_force(i, None, episode=k, lever_arm_cm=arm))
                 for k, (i, arm) in enumerate(cases)]
    assert [d.recorded for d in decisions] == [False, False, True, True, True]
    assert all(d.rule == "far_help_oracle" for d in decisions)


def test_far_help_oracle_refuses_a_missing_lever_arm_and_a_bad_threshold():
    learner = _learner("far_help_oracle")
    for arm in (None, float("nan")):
        with pytest.raises(ValueError, match="far_help_oracle.*lever_arm_cm"):
            learner.observe(_force(Intent.COLLABORATIVE, None, lever_arm_cm=arm))
    with pytest.raises(ValueError, match="far_help_oracle.*lever_arm_cm"):
        learner.observe(_force(None, None, lever_arm_cm=7.0))
    for bad in (-1.0, float("inf"), float("nan")):
        with pytest.raises(ValueError, match="far_help_lever_cm"):
            LearnerConfig(force_rule="far_help_oracle", far_help_lever_cm=bad)
    with pytest.raises(ValueError, match="goes with force_rule 'far_help_oracle'"):
        LearnerConfig(force_rule="far_help_oracle")
    with pytest.raises(ValueError, match="goes with force_rule 'far_help_oracle'"):
        LearnerConfig(force_rule="vote", far_help_lever_cm=6.0)


@pytest.mark.parametrize("rule", ["vote", "intent_oracle", "true_change_oracle",
                                  "random_keep", "far_help_oracle"])
def test_snatched_forces_are_adversarial_under_every_rule(rule):
    learner = _learner(rule)
    decision = learner.observe(_force(Intent.COLLABORATIVE, ForceLabel.COLLABORATIVE, True,
                                      lever_arm_cm=8.0))
    assert decision.label is ForceLabel.ADVERSARIAL and decision.recorded
    assert decision.rule == "snatched"


def test_baseline_ignores_the_oracles_inputs():
    learner = _learner("intent_oracle", kind="baseline")
    decision = learner.observe(_force(Intent.COLLABORATIVE, ForceLabel.COLLABORATIVE))
    assert decision.label is ForceLabel.ADVERSARIAL and decision.rule == "baseline"


def test_oracles_refuse_missing_inputs_and_unknown_rules():
    with pytest.raises(ValueError, match="intent_oracle.*intent"):
        _learner("intent_oracle").observe(_force(None, ForceLabel.ADVERSARIAL))
    with pytest.raises(ValueError, match="true_label"):
        _learner("true_change_oracle").observe(_force(Intent.ADVERSARIAL, None))
    with pytest.raises(ValueError, match="force_rule"):
        LearnerConfig(force_rule="telepathy")
    with pytest.raises(ValueError, match="vote_rescale"):
        LearnerConfig(vote_rescale=0.0)


def test_fork_keeps_the_rule():
    child = _learner("intent_oracle").fork("baseline")
    assert child.config.force_rule == "intent_oracle"
    assert dataclasses.replace(child.config, kind="mixed").force_rule == "intent_oracle"


def test_random_keep_keeps_its_share_of_survived_forces_whatever_they_did():
    learner = _learner("random_keep", share=0.3)
    decisions = [learner.observe(_force(Intent.COLLABORATIVE, ForceLabel.COLLABORATIVE,
                                        episode=k)) for k in range(400)]
    kept = np.array([d.recorded for d in decisions])
    assert all(d.rule == "random_keep" for d in decisions)
    assert all((d.label is ForceLabel.ADVERSARIAL) == d.recorded for d in decisions)
    assert 0.24 < kept.mean() < 0.36  # 400 draws at 0.3: sd 0.023
    # A draw depends on the seed and the episode, not on the order or on the vote.
    again = _learner("random_keep", share=0.3)
    order = list(range(400))[::-1]
    replay = {k: again.observe(_force(Intent.ADVERSARIAL, ForceLabel.ADVERSARIAL,
                                      episode=k)).recorded for k in order}
    assert [replay[k] for k in range(400)] == kept.tolist()
    assert not any(_learner("random_keep", share=0.0).observe(
        _force(Intent.ADVERSARIAL, ForceLabel.ADVERSARIAL, episode=k)).recorded
        for k in range(20))


def test_random_keep_needs_its_share_and_only_it():
    with pytest.raises(ValueError, match="random_keep_share"):
        LearnerConfig(force_rule="random_keep")
    with pytest.raises(ValueError, match="random_keep_share"):
        LearnerConfig(random_keep_share=0.5)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        LearnerConfig(force_rule="random_keep", random_keep_share=1.5)
