"""The paper's protocol end to end at a tiny size, and learning that works."""

import dataclasses

import numpy as np
import torch

from mixadv_ros.cell import RobotCell
from mixadv_ros.experiment.episodes import EpisodeStreams, safe_episode
from mixadv_ros.experiment.pretrain import pretrain
from mixadv_ros.experiment.protocol import PROFILES, pretrain_prior, run_object
from mixadv_ros.learning.agents import RandomAgent
from mixadv_ros.learning.algorithm import Learner, LearnerConfig
from mixadv_ros.learning.checkpoints import load_checkpoint
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig
from mixadv_ros.learning.policy import ExplorationRule, GraspPolicy, GraspPolicyConfig

TINY = dataclasses.replace(
    PROFILES["quick"], objects=("bar",), pretrain_episodes=40, pretrain_updates=20,
    iterations=3, unclassified_iterations=1, episodes_per_iteration=3,
    updates_per_iteration=3, tests=2, test_episodes=4, label_trials=2, num_patches=16,
    map_trials=1, map_grid_step=40, net=GraspNetConfig(patch_size=48),
)


def test_tiny_protocol_trains_both_learners_and_tests_them(tmp_path):
    run = run_object("bar", TINY, tmp_path)
    assert {(t.learner, t.test) for t in run.tests} == {
        (k, n) for k in ("mixed", "baseline") for n in (1, 2)}
    assert all(0 <= t.post_success <= t.pre_success <= 4 for t in run.tests)
    for name in ("prior", "mixed", "baseline"):
        checkpoint = load_checkpoint(tmp_path / f"bar_{name}.safetensors")
        assert checkpoint.learner_kind == name
    assert load_checkpoint(tmp_path / "bar_mixed.safetensors").iteration == 3
    maps = np.load(tmp_path / "bar_reward_maps.npz")
    assert maps["truth"].shape == maps["predicted"].shape == (285, 285)
    assert (tmp_path / "fig4_bar.png").stat().st_size > 1000
    assert run.training["mixed"]["observed"] >= TINY.pretrain_episodes + 9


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


def test_pretrain_command_writes_a_prior_checkpoint(tmp_path):
    config = dataclasses.replace(TINY, net=GraspNetConfig(patch_size=48))
    path = pretrain("bar", 10, 2, 0, tmp_path / "prior.safetensors", config)
    checkpoint = load_checkpoint(path)
    assert checkpoint.learner_kind == "prior" and checkpoint.config.patch_size == 48
