"""The paper's experiment (Sec. VI), end to end, over objects and training seeds.

Per object and training seed: initialise W on R^R (random grasps, grasp success only),
test that prior, train the first ``unclassified_iterations`` iterations treating every
force as adversarial (shared by every learner, as all start from the same prior), then
fork into the learners of ``ExperimentConfig.learners`` (the baseline: every force
adversarial, Duan et al.; the mixed learner: force classification by the vote; the
oracle ablations) for the remaining iterations; finally ``tests`` x ``test_episodes``
greedy episodes without updates, with the paper's random forces, give pre-success,
post-success and robust rate.

The stages run as jobs in worker processes (one thread each): a prior job per (object,
seed), a shared-iterations job per (object, seed, second agent), a branch job per
(object, seed, second agent, learner). Each job seeds itself from its key and receives
its parent's learner and random streams, so the same seeds give the same numbers
whichever worker runs which job. Every branch of one (object, seed, agent) continues
the same episode streams (object poses, agent draws): common random numbers between
the learners, and the tests of every learner and the prior share their poses and forces.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import heapq
import json
import logging
import math
import multiprocessing as mp
import os
import pickle
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from mixadv_ros.cell.cell import RobotCell, lifted_magnification
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import PAPER_OBJECTS, resolve_object
from mixadv_ros.experiment import episodes as episodes_module
from mixadv_ros.experiment.episodes import EpisodeResult, EpisodeStreams, safe_episode
from mixadv_ros.experiment.stages import (
    StageError,
    StageState,
    load_stage,
    remove_stage,
    save_stage,
)
from mixadv_ros.experiment.stats import ForceRecord, TestResult
from mixadv_ros.learning.agents import (
    AGENT_KINDS,
    ATTACK_MODES,
    HELP_MODES,
    PersonAgent,
    RandomAgent,
    make_agent,
)
from mixadv_ros.learning.algorithm import (
    Decision,
    Learner,
    LearnerConfig,
    fastest_update_precision,
)
from mixadv_ros.learning.checkpoints import save_checkpoint
from mixadv_ros.learning.grasp_net import REWARD_MODELS, GraspNet, GraspNetConfig, configure_cpu
from mixadv_ros.learning.policy import ExplorationRule, GraspPolicy, GraspPolicyConfig
from mixadv_ros.learning.rewards import ALPHA_MAX
from mixadv_ros.learning.run import LearningRun

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class Variant:
    """What a protocol learner sets in ``LearnerConfig``."""

    kind: str  # LearnerConfig.kind
    force_rule: str = "vote"  # LearnerConfig.force_rule
    vote_weights: str = "current"  # LearnerConfig.vote_weights
    vote_view: str = "lifted"  # LearnerConfig.vote_view
    # LearnerConfig.vote_rescale: True sets it to the cell's lifted magnification (the
    # vote undoes the lifted view's scale), False leaves it None.
    vote_rescale: bool = False
    vote_samples: int = LearnerConfig.vote_samples  # LearnerConfig.vote_samples
    vote_sigma_px: float = LearnerConfig.vote_sigma_px  # LearnerConfig.vote_sigma_px


#: The learners a protocol can train. "mixed" is Algorithm 1 with the vote; the two
#: oracles replace the vote on the forces the object survived (issue 7's ablation: they
#: bound what any classifier can gain).
LEARNER_VARIANTS: dict[str, Variant] = {
    "mixed": Variant("mixed"),
    "baseline": Variant("baseline"),
    "mixed_intent": Variant("mixed", "intent_oracle"),
    "mixed_truth": Variant("mixed", "true_change_oracle"),
    # A control: keeps a random share of the forces the object survived (per object,
    # ExperimentConfig.random_keep_shares), to tell how many forces the vote keeps from
    # which ones it keeps.
    "mixed_random": Variant("mixed", "random_keep"),
    # The vote as printed, but comparing the R^R prior's predicted reward (a frozen copy)
    # instead of the trained net's.
    "mixed_prior_vote": Variant("mixed", vote_weights="prior"),
    # Not trained beyond the shared, unclassified iterations every learner starts from:
    # tests what those iterations alone did to the prior (see UNTRAINED_AFTER_FORK).
    "shared": Variant("baseline"),
    # (Last, so that the torch seeds of the learners above stay as they were.) The vote
    # as printed, but asking the CNN on the table view s at the grasps that
    # hold the object as s+ and s++ show it held (LearnerConfig.vote_view "table").
    "mixed_table_vote": Variant("mixed", vote_view="table"),
    # An ablation of the bar at 128 px (docs/results/paper_person_reseat_factored_cap09_patch128/,
    # read after the runs): records every held force except the helps on grasps whose
    # lever arm is at least ExperimentConfig.far_help_lever_cm.
    "mixed_far_help": Variant("mixed", "far_help_oracle"),
    # The vote as printed, on s+ and s++ shrunk by the lifted magnification about the
    # principal point (LearnerConfig.vote_rescale): the trained nets' P(hold | lift) on
    # those views tells the bottle's held helps from its attacks better than on the
    # views as taken (docs/results/vote_evidence/: a probe screen, not confirmed).
    "mixed_rescaled_vote": Variant("mixed", vote_rescale=True),
}
#: Variants tested at the fork itself, without iterations of their own.
UNTRAINED_AFTER_FORK: frozenset[str] = frozenset({"shared"})
#: The agents that help at times, so that their help mode matters.
HELPING_AGENTS: frozenset[str] = frozenset({"collaborative", "mixed", "person"})
#: The agents that attack at times, so that their attack mode matters.
ATTACKING_AGENTS: frozenset[str] = frozenset({"adversarial", "mixed", "person"})

#: Where the calibrated test force scales live (``calibrate`` in ``experiment.study``).
CALIBRATION_FILE = Path(__file__).resolve().parents[2] / "config" / "experiment.yaml"


def installed_calibration_file() -> Path | None:
    """The calibration a run reads: the source tree's ``config/experiment.yaml``
    (:data:`CALIBRATION_FILE`, the one ``study`` writes) where there is a source tree,
    else the installed package's (``share/mixadv_ros/config``, a colcon or pip install),
    else ``None``."""
    if CALIBRATION_FILE.is_file():
        return CALIBRATION_FILE
    from mixadv_ros.paths import config_path

    try:
        return config_path("experiment.yaml")
    except FileNotFoundError:
        return None


def variant_name(config: LearnerConfig) -> str:
    """The protocol's name of a learner configuration (``LEARNER_VARIANTS`` key)."""
    for name, v in LEARNER_VARIANTS.items():
        if config.kind == v.kind and (v.kind == "baseline" or (
                config.force_rule == v.force_rule and config.vote_weights == v.vote_weights
                and config.vote_view == v.vote_view
                and (config.vote_rescale is not None) == v.vote_rescale
                and config.vote_samples == v.vote_samples
                and config.vote_sigma_px == v.vote_sigma_px)):
            return name
    raise ValueError(f"no learner variant for kind {config.kind!r}, rule {config.force_rule!r}")


@dataclass(frozen=True)
class ExperimentConfig:
    """The protocol's sizes. ``paper`` is the paper's; ``quick`` a smoke run."""

    objects: tuple[str, ...] = PAPER_OBJECTS
    learners: tuple[str, ...] = ("mixed", "baseline")  # LEARNER_VARIANTS names
    pretrain_episodes: int = 800  # random grasps for the R^R initialisation
    pretrain_updates: int = 600
    iterations: int = 100  # batches of Algorithm 1
    episodes_per_iteration: int = 10  # M
    unclassified_iterations: int = 25  # first iterations: every force adversarial
    updates_per_iteration: int = 12
    tests: int = 5
    test_episodes: int = 98
    agent: str = "mixed"  # the second agent during training
    # The second agent of the shared iterations (None: ``agent``); "random" is the
    # paper's "refine the network by training it briefly with random external forces".
    shared_agent: str | None = None
    # The prior's lifted random grasps also meet the random agent's force (at the training
    # scale) and are recorded by Eq. 2, so that P(hold | lift) (or the direct R) has seen
    # held configurations all over the object, not only the policy's, before the vote
    # first compares two of them: the paper's "refine the network by training it briefly
    # with random external forces", on the prior's random grasps. False: the R^R-only
    # prior (the paper's initialisation).
    prior_forces: bool = False
    p_help: float = 0.5  # mixed agent: probability of helping
    # Person agent: its largest probability of helping (PersonAgent.help_cap; 1 = helps
    # every grasp beyond help_lever).
    help_cap: float = 1.0
    # How the helping agents help (learning.agents.HELP_MODES): "push" at the centre of
    # mass, or "reseat" with a second hand (RobotCell.reseat).
    help_mode: str = "push"
    # How the attacking agents attack (learning.agents.ATTACK_MODES): "twist" (a push
    # beyond the centre of mass) or "pull" with a second hand (RobotCell.pull_through).
    # The setting is named ``..._pull`` unless it is "twist".
    attack_mode: str = "twist"
    label_trials: int = 6  # ground-truth robustness trials per configuration (Table II)
    num_patches: int = 128  # Ng
    # The planner's candidates (learning.policy.CandidateMode): "sampled_dense" scores the
    # Ng sampled centres, moved to the CNN's dense grid, in one pass (the documented
    # equivalent, ~6x cheaper); "sampled" is the paper's patch-by-patch policy.
    candidates: str = "sampled_dense"
    # Arithmetic of the CNN updates (learning.algorithm.UPDATE_PRECISIONS): "bfloat16"
    # autocast (~2x cheaper where the CPU has AMX, ~9x dearer where it emulates it) or
    # "float32"; "auto" (the default) becomes the cheaper of the two on this CPU
    # (learning.algorithm.fastest_update_precision), so a config always names the one used.
    update_precision: str = "auto"
    map_trials: int = 20  # grasps per point of the ground-truth map of Fig. 4 (0: no map)
    map_grid_step: int = 10  # px between its grid points
    seed: int = 0  # the training seed when ``seeds`` is empty
    seeds: tuple[int, ...] = ()  # training seeds (the unit of replication)
    # Force scale of the TEST forces per object ((name, scale) pairs); an object not
    # named is tested at its own force_scale (the training forces' scale).
    test_force_scales: tuple[tuple[str, float], ...] = ()
    test_prior: bool = True  # also test the R^R prior on the same tests
    # The "mixed_random" learner's share of kept forces per object ((name, share) pairs;
    # every object must have one when that learner runs).
    random_keep_shares: tuple[tuple[str, float], ...] = ()
    # The "mixed_far_help" learner's lever arm (cm): the helps it leaves out are those on
    # grasps at least this far from the centre of mass (required when that learner runs).
    far_help_lever_cm: float | None = None
    # Train (shared and learner iterations) at the test forces' scale instead of the
    # object's own force_scale; the prior is the same either way (it meets no force).
    train_at_test_scale: bool = False
    # Every learner of the run (from the shared iterations on) also records each force's
    # outcome on the lifted view s+ (LearnerConfig.lifted_views); the setting is named
    # ``..._lifted``. The prior is the same either way (it meets no force).
    lifted_views: bool = False
    # alpha of Eq. 2 for every learner (the paper's Eq. 4 is alpha = 1: a snatch scores 0,
    # half-way between a failed grasp and a held one; alpha = 2 scores it as a failed
    # grasp). The setting is named ``..._alpha<a>`` unless it is 1. The prior is the same
    # either way (it meets no force).
    alpha: float = 1.0
    # The CNN. With ``reward_model`` "factored" (GraspNetConfig) the net combines its
    # P(lift) and P(hold | lift) at this config's alpha, and every learner's vote compares
    # P(hold | lift) (LearnerConfig.vote_head "hold"); the setting is named
    # ``..._factored``, and the prior, a net of two output sets, learns P(lift) only.
    net: GraspNetConfig = field(default_factory=lambda: GraspNetConfig(patch_size=64))

    def __post_init__(self) -> None:
        for obj in self.objects:
            resolve_object(obj)
        for kind in self.learners:
            if kind not in LEARNER_VARIANTS:
                raise ValueError(f"unknown learner {kind!r}: expected {tuple(LEARNER_VARIANTS)}")
        if len(set(self.learners)) != len(self.learners):
            raise ValueError(f"ExperimentConfig.learners repeats a learner: {self.learners}")
        if self.agent not in AGENT_KINDS:
            raise ValueError(f"unknown agent {self.agent!r}: expected {AGENT_KINDS}")
        if self.shared_agent is not None and self.shared_agent not in AGENT_KINDS:
            raise ValueError(f"unknown shared agent {self.shared_agent!r}: expected "
                             f"{AGENT_KINDS}")
        PersonAgent(help_cap=self.help_cap, help_mode=self.help_mode,
                    attack_mode=self.attack_mode)  # refuses bad values
        if not 0 <= self.unclassified_iterations <= self.iterations:
            raise ValueError("unclassified_iterations must be within [0, iterations]")
        for name in ("pretrain_episodes", "iterations", "episodes_per_iteration", "tests",
                     "test_episodes", "num_patches"):
            if getattr(self, name) < 1:
                raise ValueError(f"ExperimentConfig.{name} must be >= 1")
        if any(s < 0 for s in self.seeds) or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"ExperimentConfig.seeds must be distinct and >= 0: {self.seeds}")
        for name, scale in self.test_force_scales:
            if not (math.isfinite(scale) and scale > 0):
                raise ValueError(f"test force scale of {name!r} must be positive, got {scale}")
        GraspPolicyConfig(candidates=self.candidates)  # refuses an unknown mode
        if self.update_precision == "auto":
            object.__setattr__(self, "update_precision", fastest_update_precision())
        LearnerConfig(update_precision=self.update_precision)  # refuses an unknown one
        if isinstance(self.alpha, bool) or not isinstance(self.alpha, (int, float)) \
                or not 0.0 <= self.alpha <= ALPHA_MAX:
            raise ValueError(f"ExperimentConfig.alpha must be a number in [0, {ALPHA_MAX:g}] "
                             f"(Eq. 2 keeps r in [-1, 1]), got {self.alpha!r}")
        if self.net.factored and self.net.factored_alpha != self.alpha:
            object.__setattr__(self, "net", dataclasses.replace(
                self.net, factored_alpha=float(self.alpha)))
        if not (isinstance(self.label_trials, int) and self.label_trials >= 0):
            raise ValueError(f"ExperimentConfig.label_trials must be an integer >= 0, got "
                             f"{self.label_trials!r}")
        if "mixed_truth" in self.learners and self.label_trials < 1:
            raise ValueError("learner 'mixed_truth' needs ground-truth labels: label_trials >= 1")
        shares = dict(self.random_keep_shares)
        for _name, share in self.random_keep_shares:
            LearnerConfig(force_rule="random_keep", random_keep_share=share)  # in [0, 1]
        missing = [o for o in self.objects if o not in shares]
        if "mixed_random" in self.learners and missing:
            raise ValueError(f"learner 'mixed_random' needs a random_keep_share for {missing}")
        if self.far_help_lever_cm is not None:
            LearnerConfig(force_rule="far_help_oracle",
                          far_help_lever_cm=self.far_help_lever_cm)  # finite, >= 0
        prior_voters = [le for le in self.learners if LEARNER_VARIANTS[le].vote_weights == "prior"]
        if prior_voters and self.net.factored:
            raise ValueError(f"learner {prior_voters[0]!r} votes with the R^R prior's "
                             "P(hold | lift), which a factored prior never learns (it learns "
                             "P(lift) only): its vote would call every held force "
                             "collaborative; run it with the direct R (reward_model 'direct')")
        if "mixed_far_help" in self.learners and self.far_help_lever_cm is None:
            raise ValueError("learner 'mixed_far_help' needs far_help_lever_cm "
                             "(--far-help-lever-cm)")

    @property
    def run_seeds(self) -> tuple[int, ...]:
        """The training seeds this protocol runs."""
        return self.seeds or (self.seed,)

    def test_scale(self, obj: str) -> float:
        """Force scale of the test forces on ``obj``."""
        return dict(self.test_force_scales).get(obj, resolve_object(obj).force_scale)

    def train_scale(self, obj: str) -> float:
        """Force scale of the second agent's forces while learning on ``obj``."""
        return self.test_scale(obj) if self.train_at_test_scale else resolve_object(
            obj).force_scale


def load_test_force_scales(path: Path = CALIBRATION_FILE) -> tuple[tuple[str, float], ...]:
    """The calibrated test force scales (``test_force_scale:`` mapping of ``path``).

    Raises
    ------
    ValueError
        If the file has no ``test_force_scale`` mapping of positive numbers.
    """
    import yaml

    data = yaml.safe_load(Path(path).read_text(encoding="utf-8")) or {}
    scales = data.get("test_force_scale")
    if not isinstance(scales, dict) or not scales:
        raise ValueError(f"{path}: no test_force_scale mapping")
    try:
        return tuple((str(k), float(v)) for k, v in scales.items())
    except (TypeError, ValueError):
        raise ValueError(f"{path}: test_force_scale values must be numbers") from None


PROFILES: dict[str, ExperimentConfig] = {
    "paper": ExperimentConfig(),
    "quick": ExperimentConfig(
        objects=("bar", "round_nut"), pretrain_episodes=250, pretrain_updates=300,
        iterations=8, episodes_per_iteration=6, unclassified_iterations=2,
        updates_per_iteration=15, tests=2, test_episodes=15, label_trials=3, num_patches=64,
        map_trials=2, map_grid_step=20,
    ),
}


def force_record(obj: str, learner: Learner, iteration: int, result: EpisodeResult,
                 decision: Decision) -> ForceRecord:
    """The classification CSV's row of one applied force (contract C6)."""
    t = result.transition
    c = decision.classification
    voted = c is not None and (c.votes_collaborative + c.votes_adversarial) > 0

    def number(value: float | None) -> float:
        return float("nan") if value is None else float(value)

    return ForceRecord(
        object=obj, learner=variant_name(learner.config), seed=learner.config.seed,
        iteration=iteration,
        intent=result.force.intent.value if result.force is not None else "unknown",
        snatched=bool(t.snatched), label=decision.label.value,
        true_label=None if t.true_label is None else t.true_label.value,
        displacement_px=number(result.displacement_px),
        rotation_rad=number(result.rotation_rad),
        predicted_before=number(c.mean_predicted_before) if voted else float("nan"),
        predicted_after=number(c.mean_predicted_after) if voted else float("nan"),
        votes_collaborative=c.votes_collaborative if voted else 0,
        votes=(c.votes_collaborative + c.votes_adversarial) if voted else 0,
        robustness_before=number(result.robustness_before),
        robustness_after=number(result.robustness_after),
        lever_arm_cm=number(result.lever_arm_cm),
    )


def train_iteration(learner: Learner | LearningRun, cell: RobotCell, judge: RobotCell, obj: str,
                    policy: GraspPolicy, agent, streams: EpisodeStreams,
                    config: ExperimentConfig, scale: float,
                    forces_log: list[ForceRecord], state: dict) -> None:
    """One iteration of Algorithm 1 (lines 3-22): M observed episodes, then one update,
    by the schedule the learner node runs (``learning.run.LearningRun``).

    Episodes in which MuJoCo went unstable do not count towards M (the learner node,
    which never sees them, counts the same way). ``state`` carries the episode counter
    and whether the last grasp failed (the exploration rule) across iterations.
    """
    run = learner if isinstance(learner, LearningRun) else LearningRun.around(
        learner, config.episodes_per_iteration, label=f"{obj} {learner.config.kind}", log=log)
    learner = run.learner
    updated = False
    while not updated:
        label = learner.classifying and config.label_trials > 0
        result = safe_episode(cell, obj, policy, agent, streams, state["episode"],
                              previous_failed=state["failed"], scale=scale, judge=judge,
                              label_trials=config.label_trials if label else 0,
                              forces=agent.forces)
        state["episode"] += 1
        if result is None:
            continue  # MuJoCo went unstable: never learn from it
        t = result.transition
        state["failed"] = not t.pre_success
        iteration = learner.iteration  # the iteration this transition belongs to
        observation = run.observe(t)
        if observation is None:
            return  # the run's max_iterations is reached
        decision, updated = observation.decision, observation.updated
        if decision.label is not None:
            forces_log.append(force_record(obj, learner, iteration, result, decision))


def _progress(iterable, desc: str, total: int | None = None):
    """A progress bar on stderr (several worker processes share the terminal, so bars
    refresh at most every 10 s)."""
    from tqdm import tqdm

    return tqdm(iterable, desc=desc, total=total, mininterval=10.0, leave=False,
                dynamic_ncols=True)


def pretrain_prior(learner: Learner, cell: RobotCell, obj: str, policy: GraspPolicy,
                   streams: EpisodeStreams, episodes: int, updates: int, scale: float,
                   forces: bool = False) -> int:
    """Initialise W on R^R only (the paper's prior, in place of Pinto et al.'s weights):
    random grasps on the object, -1 failed / +1 lifted, then ``updates`` gradient steps.
    With ``forces`` every lifted grasp also meets the paper's random force at ``scale``
    and the learner records its outcome (Eq. 2; ``ExperimentConfig.prior_forces``).
    Leaves the learner at iteration 0; returns how many grasps lifted."""
    lifted = prior_grasps(learner, cell, obj, policy, streams, episodes, scale, forces)
    update_in_chunks(learner, updates, f"{obj} prior updates")
    learner.iteration = 0
    return lifted


def prior_grasps(learner: Learner, cell: RobotCell, obj: str, policy: GraspPolicy,
                 streams: EpisodeStreams, episodes: int, scale: float,
                 forces: bool = False) -> int:
    """The prior's random grasps (``pretrain_prior``), recorded by ``learner``; returns
    how many lifted."""
    lifted = 0
    agent = RandomAgent(ForceRange())  # without ``forces`` never called
    for k in _progress(range(episodes), f"{obj} prior"):
        result = safe_episode(cell, obj, policy, agent, streams, k, previous_failed=True,
                              scale=scale, apply_force=forces, images=False)
        if result is not None:
            lifted += result.transition.pre_success
            learner.observe(result.transition)
    return lifted


#: A learner branch keeps its state for a resume after every this many seconds of
#: training (``branch_job``), a prior between chunks of its updates (``prior_job``); the
#: files are as large as the kept shared iterations and grow with the data set.
KEEP_SECONDS = 600.0

#: The prior's updates run in chunks of this many steps, so that its progress bar moves
#: (600 updates at 128 px are half an hour on a CPU without AVX-512).
PRIOR_UPDATE_CHUNK = 25


def chunk_sizes(updates: int, chunk: int) -> list[int]:
    """The steps of each chunk that ``update_in_chunks`` splits ``updates`` into."""
    return [min(chunk, updates - n) for n in range(0, updates, chunk)]


def update_in_chunks(learner: Learner, updates: int, desc: str,
                     chunk: int = PRIOR_UPDATE_CHUNK, done: int = 0,
                     after_chunk: Callable[[], None] | None = None) -> float:
    """``learner.update(updates)`` with a progress bar: the same steps in chunks of
    ``chunk`` (the same batches, the same weights: a step depends only on the data, the
    learner's generators and the optimiser), booked as one update call — one iteration,
    one mean loss in ``learner.stats.losses``. Returns the mean loss.

    Each chunk is an update call of its own until the last has run (one iteration and one
    loss each), so that ``after_chunk``, called after every chunk but the last, can keep
    the learner part-way; ``done``: the chunks a learner so kept has run already."""
    if updates <= 0:
        return learner.update(updates)
    start, booked = learner.iteration - done, len(learner.stats.losses) - done
    sizes = chunk_sizes(updates, chunk)
    bar = _progress(None, desc, total=len(sizes))
    bar.update(done)
    for k in range(done, len(sizes)):
        learner.update(sizes[k])
        bar.update(1)
        if after_chunk is not None and k < len(sizes) - 1:
            after_chunk()
    bar.close()
    learner.iteration = start + 1
    chunks = learner.stats.losses[booked:]
    if not chunks:  # nothing recorded: update() returned NaN without booking a loss
        return float("nan")
    mean = float(np.average(chunks, weights=sizes))
    learner.stats.losses[booked:] = [mean]
    return mean


def evaluate(net: GraspNet, cell: RobotCell, obj: str, config: ExperimentConfig, scale: float,
             learner: str, seed: int, training_seed: int = 0) -> list[TestResult]:
    """The paper's tests: greedy policy, no updates, random forces at ``scale``.

    ``seed`` seeds the tests (test k plays the streams of ``[seed, k]``, the same for
    every learner); ``training_seed`` is recorded on the results."""
    policy = _policy(net, config, exploration=ExplorationRule.OFF)
    outcomes = []
    for test in range(1, config.tests + 1):
        played = [result.transition for result in
                  play_test(policy, cell, obj, config, scale, seed, test)]
        pre = sum(t.pre_success for t in played)
        post = sum(bool(t.pre_success and not t.snatched) for t in played)
        outcomes.append(TestResult(obj, learner, test, config.test_episodes, pre, post,
                                   seed=training_seed))
        log.info("%s %s seed %d test %d: pre %d post %d of %d", obj, learner, training_seed,
                 test, pre, post, config.test_episodes)
    return outcomes


def play_test(policy: GraspPolicy, cell: RobotCell, obj: str, config: ExperimentConfig,
              scale: float, seed: int, test: int) -> list[EpisodeResult]:
    """Test ``test`` of the tests seeded by ``seed``: ``test_episodes`` valid episodes of
    ``policy`` against the paper's random forces at ``scale`` (an episode that went
    unstable is played again on the next draw of the same streams)."""
    agent = RandomAgent(ForceRange())
    streams = EpisodeStreams.from_seed([seed, test])
    played: list[EpisodeResult] = []
    while len(played) < config.test_episodes:
        result = safe_episode(cell, obj, policy, agent, streams, len(played), scale=scale,
                              images=False)
        if result is not None:
            played.append(result)
    return played


# ----------------------------------------------------------------------- time by phase
class PhaseClock:
    """Seconds per phase of a job, including the parts of an episode that the
    protocol does not call itself (planner, CNN updates, vote, ground-truth labels),
    timed by wrapping those calls for the duration of a ``with`` block."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    @contextlib.contextmanager
    def phase(self, name: str) -> Iterator[None]:
        start, cpu = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            self._add(name, start, cpu)

    def _add(self, name: str, start: float, cpu: float) -> None:
        # Wall time, and this process's CPU time (``name:cpu``): on a shared machine the
        # wall time grows with the others' load, the CPU time of a one-thread job not.
        self.seconds[name] += time.perf_counter() - start
        self.seconds[f"{name}:cpu"] += time.process_time() - cpu

    @contextlib.contextmanager
    def timing(self, owner: object, attribute: str, name: str) -> Iterator[None]:
        """Count the time of every call of ``owner.attribute`` under ``name``."""
        original = getattr(owner, attribute)
        own = attribute in vars(owner)

        def timed(*args, **kwargs):
            start, cpu = time.perf_counter(), time.process_time()
            try:
                return original(*args, **kwargs)
            finally:
                self._add(name, start, cpu)

        setattr(owner, attribute, timed)
        try:
            yield
        finally:
            # Restore the object as it was, so that a learner pickles afterwards.
            if own or isinstance(owner, type(os)):
                setattr(owner, attribute, original)
            else:
                delattr(owner, attribute)

    @contextlib.contextmanager
    def training(self, learner: Learner, policy: GraspPolicy) -> Iterator[None]:
        """Time the planner, the CNN updates, the vote and the ground-truth labels."""
        with contextlib.ExitStack() as stack:
            stack.enter_context(self.timing(policy, "act", "planner"))
            stack.enter_context(self.timing(learner, "update", "cnn_updates"))
            stack.enter_context(self.timing(learner, "classify", "vote"))
            stack.enter_context(self.timing(episodes_module, "configuration_robustness",
                                            "ground_truth_labels"))
            yield


#: Phases of the time table, in order: (key, description).
PHASES: tuple[tuple[str, str], ...] = (
    ("prior_episodes", "R^R prior: random grasps"),
    ("prior_updates", "R^R prior: CNN updates"),
    ("prior_tests", "tests of the prior"),
    ("shared", "shared iterations (all forces adversarial)"),
    ("train", "learner iterations after the fork"),
    ("tests", "tests of the trained learners"),
    ("reward_maps", "Fig. 4 reward maps"),
    ("planner", "  of which: planner (CNN pass, policy.act)"),
    ("cnn_updates", "  of which: CNN updates"),
    ("vote", "  of which: force classification vote"),
    ("ground_truth_labels", "  of which: ground-truth labels (judge cell)"),
)


# --------------------------------------------------------------------------- the jobs
@dataclass(frozen=True)
class Setting:
    """A second agent to train against, the objects and learners it is run for, and
    optionally ablation learners on some of its objects (they share the setting's
    prior and shared iterations). ``group``: lower groups are scheduled first."""

    name: str
    agent: str
    p_help: float
    objects: tuple[str, ...]
    learners: tuple[str, ...]
    ablation_objects: tuple[str, ...] = ()
    ablation_learners: tuple[str, ...] = ()
    group: int = 0
    # The second agent of the shared, unclassified iterations; None: ``agent``. The paper
    # refines its prior "briefly with random external forces" whatever comes after.
    shared_agent: str | None = None
    help_cap: float = 1.0  # the person agent's largest help probability
    help_mode: str = "push"  # how the helping agents help (learning.agents.HELP_MODES)
    lifted_views: bool = False  # LearnerConfig.lifted_views of every learner, shared stage on
    attack_mode: str = "twist"  # how the attacking agents attack (learning.agents.ATTACK_MODES)

    @property
    def shared_stage_agent(self) -> str:
        """The second agent of the shared iterations."""
        return self.shared_agent or self.agent

    def __post_init__(self) -> None:
        for agent in (self.agent, self.shared_stage_agent):
            if agent not in AGENT_KINDS:
                raise ValueError(f"setting {self.name!r}: unknown agent {agent!r}")
        for kind in (*self.learners, *self.ablation_learners):
            if kind not in LEARNER_VARIANTS:
                raise ValueError(f"setting {self.name!r}: unknown learner {kind!r}")
        if not set(self.ablation_objects) <= set(self.objects):
            raise ValueError(f"setting {self.name!r}: ablation objects must be among its "
                             "objects")

    def learners_for(self, obj: str) -> tuple[tuple[str, int], ...]:
        """(learner, tier) pairs trained on ``obj``: tier 0 the setting's learners, tier 1
        the ablations."""
        main = tuple((kind, 0) for kind in self.learners)
        if obj not in self.ablation_objects:
            return main
        return main + tuple((kind, 1) for kind in self.ablation_learners
                            if kind not in self.learners)

    @property
    def all_learners(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys((*self.learners, *self.ablation_learners)))


@dataclass
class BranchRun:
    """One trained learner on one (object, seed, second agent): its tests and forces."""

    setting: str
    object: str
    seed: int
    learner: str
    tests: list[TestResult]
    forces: list[ForceRecord]
    seconds: dict[str, float]
    training: dict


@dataclass
class PriorRun:
    object: str
    seed: int
    tests: list[TestResult]
    lifted: int
    seconds: dict[str, float]


@dataclass
class ExperimentRun:
    """Everything a protocol run measured."""

    config: ExperimentConfig
    settings: tuple[Setting, ...]
    priors: list[PriorRun]
    branches: list[BranchRun]
    wall_seconds: float
    workers: int

    def results(self, setting: str) -> list[TestResult]:
        """The tests of the prior and of every learner trained against ``setting``, for
        the (object, seed) pairs on which all the setting's main learners finished (a
        run stopped early reports whole pairs only)."""
        spec = next(s for s in self.settings if s.name == setting)
        mine = [b for b in self.branches if b.setting == setting]
        done = defaultdict(set)
        for b in mine:
            done[(b.object, b.seed)].add(b.learner)
        complete = {key for key, kinds in done.items() if set(spec.learners) <= kinds}
        tests = [t for p in self.priors if (p.object, p.seed) in complete for t in p.tests]
        return tests + [t for b in mine if (b.object, b.seed) in complete for t in b.tests]

    def forces(self, setting: str) -> list[ForceRecord]:
        return [f for b in self.branches if b.setting == setting for f in b.forces]

    def phase_seconds(self, setting: str | None = None) -> dict[str, float]:
        """Seconds per phase summed over jobs (each job's wall time, and ``phase:cpu`` its
        CPU time); the priors count for every setting."""
        total: dict[str, float] = defaultdict(float)
        jobs = [p.seconds for p in self.priors]
        jobs += [b.seconds for b in self.branches if setting in (None, b.setting)]
        for seconds in jobs:
            for key, value in seconds.items():
                total[key] += value
        return dict(total)


_WORKER_CELLS: dict[str, RobotCell] = {}


def _policy(net: GraspNet, config: ExperimentConfig, **options) -> GraspPolicy:
    """The protocol's greedy policy on ``net``: Ng = ``num_patches`` candidates of the
    config's candidate mode."""
    return GraspPolicy(net, GraspPolicyConfig(num_patches=config.num_patches,
                                              candidates=config.candidates, **options))


def _cells() -> tuple[RobotCell, RobotCell]:
    """This process's rendering cell and judge cell (built once: a renderer is costly)."""
    if not _WORKER_CELLS:
        _WORKER_CELLS["cell"] = RobotCell(render=True)
        _WORKER_CELLS["judge"] = RobotCell(render=False)
    return _WORKER_CELLS["cell"], _WORKER_CELLS["judge"]


def _object_index(obj: str) -> int:
    return PAPER_OBJECTS.index(obj) if obj in PAPER_OBJECTS else 99


def _seed_torch(key: Sequence[int]) -> None:
    torch.manual_seed(int(np.random.SeedSequence(list(key)).generate_state(1)[0]))


def _test_seed(seed: int) -> int:
    return 1000 + seed


def _setting_key(setting: Setting) -> int:
    return int(np.random.SeedSequence(list(setting.name.encode())).generate_state(1)[0])


def _prior_learner_config(config: ExperimentConfig, seed: int) -> LearnerConfig:
    """The learner that the prior of ``seed`` trains (the shared iterations go on with it,
    as ``_shared_learner_config``)."""
    return LearnerConfig(kind="baseline", seed=seed, alpha=config.alpha,
                         vote_head="hold" if config.net.factored else "reward",
                         unclassified_iterations=config.unclassified_iterations,
                         updates_per_iteration=config.updates_per_iteration,
                         update_precision=config.update_precision)


def _shared_learner_config(config: ExperimentConfig, seed: int, setting: Setting
                           ) -> LearnerConfig:
    """The prior's learner as the setting's shared iterations train it (and keep it)."""
    return dataclasses.replace(_prior_learner_config(config, seed),
                               lifted_views=setting.lifted_views)


def _stage_path(out_dir: Path, setting: Setting, obj: str, seed: int) -> Path:
    """Where the shared iterations of (``setting``, ``obj``, ``seed``) are kept while a
    branch of theirs is left to run (``experiment.stages``)."""
    return out_dir / "stages" / f"{obj}_seed{seed}_{setting.name}.safetensors"


def _load_stage(out_dir: Path, setting: Setting, obj: str, seed: int, config: ExperimentConfig,
                freeze: bool) -> tuple[StageState, dict[str, float]] | None:
    """The kept shared iterations of (``setting``, ``obj``, ``seed``), or None (logged)
    where none are kept or they are refused."""
    return _load_kept(_stage_path(out_dir, setting, obj, seed),
                      "its prior and shared iterations are played again", obj, seed,
                      _shared_learner_config(config, seed, setting),
                      config.unclassified_iterations, config.net,
                      vote_net=out_dir / f"{obj}_seed{seed}_prior.safetensors" if freeze
                      else None)


def _load_kept(path: Path, then: str, *args, check: Callable[[StageState], None] | None = None,
               **kwargs) -> tuple[StageState, dict[str, float]] | None:
    """``load_stage(path, *args, **kwargs)`` where a state is kept at ``path``, else None;
    a state it refuses, or ``check`` does (raising a StageError), is logged with what
    happens ``then`` and gives None too."""
    if not path.with_suffix(".json").exists():
        return None
    try:
        kept = load_stage(path, *args, **kwargs)
        if check is not None:
            check(kept[0])
    except StageError as error:
        log.warning("%s; %s", error, then)
        return None
    return kept


def _keep_stage(path: Path, stage: StageState, seconds: dict[str, float],
                what: str = "the shared iterations") -> None:
    """Keep ``what`` for a resume; a failure to write them (a full disk) is logged and the
    run goes on without (a resume would play them again)."""
    try:
        save_stage(path, stage, seconds)
    except OSError as error:
        log.warning("%s: cannot keep %s (%s); the run goes on, and a resume would play "
                    "them again", path, what, error)
        _drop_stage(path)


def _drop_stage(path: Path) -> None:
    """Remove a kept state; a failure is logged (the files only take room)."""
    try:
        remove_stage(path)
    except OSError as error:
        log.warning("%s: cannot remove a kept state (%s)", path, error)


def prior_job(obj: str, seed: int, config: ExperimentConfig, out_dir: Path,
              freeze: bool = False, keep_seconds: float | None = None
              ) -> tuple[PriorRun, StageState]:
    """The R^R prior of (object, seed) and its tests; with ``freeze`` the learner keeps a
    frozen copy of it for the learners that vote with the prior.

    With ``keep_seconds`` the learner is kept on disk between the prior's chunks of
    updates whenever that many seconds have passed since its random grasps or the last
    keep (``_prior_path``), and a prior job that finds it there (a resumed run) goes on
    from it with the chunks left, to the same prior."""
    _seed_torch([seed, _object_index(obj)])
    cell, _ = _cells()
    clock = PhaseClock()
    keep = _prior_path(out_dir, obj, seed)
    chunks = len(chunk_sizes(config.pretrain_updates, PRIOR_UPDATE_CHUNK))
    kept = _load_prior(keep, obj, seed, config, chunks) if keep_seconds is not None else None
    if kept is None:
        learner = Learner(GraspNet(config.net), _prior_learner_config(config, seed))
        streams = EpisodeStreams.from_seed([seed, _object_index(obj)])
        with clock.phase("prior_episodes"):
            lifted = prior_grasps(learner, cell, obj, _policy(learner.net, config), streams,
                                  config.pretrain_episodes, config.train_scale(obj),
                                  forces=config.prior_forces)
    else:
        stage, seconds = kept
        learner, streams, lifted = stage.learner, stage.streams, stage.state["lifted"]
        clock.seconds.update(seconds)
        log.info("%s seed %d: the prior goes on from its learner kept after %d of %d chunks "
                 "of updates", obj, seed, learner.iteration, chunks)
    net = learner.net
    kept_at = time.perf_counter()

    def after_chunk() -> None:
        nonlocal kept_at
        if keep_seconds is not None and time.perf_counter() - kept_at >= keep_seconds:
            state = {"episode": config.pretrain_episodes, "failed": False, "lifted": lifted,
                     "chunk": PRIOR_UPDATE_CHUNK}
            _keep_stage(keep, StageState(obj, seed, learner, streams, state),
                        dict(clock.seconds), what="the prior's learner")
            kept_at = time.perf_counter()

    with clock.timing(learner, "update", "prior_updates"):
        update_in_chunks(learner, config.pretrain_updates, f"{obj} prior updates",
                         chunk=PRIOR_UPDATE_CHUNK, done=learner.iteration,
                         after_chunk=after_chunk)
    learner.iteration = 0
    log.info("%s seed %d: prior on %d random grasps (%.0f %% lifted) in %.0f s", obj, seed,
             config.pretrain_episodes, 100 * lifted / config.pretrain_episodes,
             clock.seconds["prior_episodes"] + clock.seconds["prior_updates"])
    save_checkpoint(out_dir / f"{obj}_seed{seed}_prior.safetensors", net, iteration=0,
                    learner_kind="prior", seed=seed)
    if freeze:
        learner.vote_with(net)
    tests: list[TestResult] = []
    if config.test_prior:
        with clock.phase("prior_tests"):
            tests = evaluate(net, cell, obj, config, config.test_scale(obj), "prior",
                             _test_seed(seed), training_seed=seed)
    state = {"episode": config.pretrain_episodes, "failed": False}
    return (PriorRun(obj, seed, tests, lifted, dict(clock.seconds)),
            StageState(obj, seed, learner, streams, state))


def _prior_path(out_dir: Path, obj: str, seed: int) -> Path:
    """Where the prior of (``obj``, ``seed``) keeps its learner part-way (``prior_job``)."""
    return out_dir / "stages" / f"{obj}_seed{seed}_prior.safetensors"


def _load_prior(path: Path, obj: str, seed: int, config: ExperimentConfig, chunks: int
                ) -> tuple[StageState, dict[str, float]] | None:
    """The prior's learner kept at ``path`` after 1 to ``chunks`` - 1 of its chunks of
    updates, or None (logged where refused)."""
    def check(kept: StageState) -> None:
        if kept.state.get("chunk") != PRIOR_UPDATE_CHUNK or "lifted" not in kept.state:
            raise StageError(f"{path.with_suffix('.json')}: kept with chunks of "
                             f"{kept.state.get('chunk')!r} updates, not {PRIOR_UPDATE_CHUNK}, "
                             "or without the lifted count")

    return _load_kept(path, "the prior starts again", obj, seed,
                      _prior_learner_config(config, seed), range(1, chunks), config.net,
                      check=check)


def shared_job(stage: StageState, setting: Setting, config: ExperimentConfig
               ) -> tuple[dict[str, float], StageState]:
    """The first ``unclassified_iterations`` against the setting's agent (every force
    adversarial), shared by all learners of the setting."""
    obj, seed = stage.object, stage.seed
    _seed_torch([seed, _object_index(obj), _setting_key(setting)])
    cell, judge = _cells()
    learner = stage.learner
    learner.config = _shared_learner_config(config, seed, setting)
    policy = _policy(learner.net, config)
    agent = make_agent(setting.shared_stage_agent, ForceRange(), setting.p_help,
                       help_cap=setting.help_cap, help_mode=setting.help_mode,
                       attack_mode=setting.attack_mode)
    clock = PhaseClock()
    with clock.phase("shared"), clock.training(learner, policy):
        for _ in _progress(range(config.unclassified_iterations),
                           f"{obj} s{seed} {setting.name} shared"):
            train_iteration(learner, cell, judge, obj, policy, agent, stage.streams, config,
                            config.train_scale(obj), [], stage.state)
    return dict(clock.seconds), stage


def branch_job(stage: StageState, setting: Setting, variant: str, config: ExperimentConfig,
               out_dir: Path, shared_seconds: dict[str, float] | None = None,
               keep_seconds: float | None = None) -> BranchRun:
    """One learner from the shared iterations to ``iterations``, then its tests.

    With ``keep_seconds`` the learner's state (and its force records and seconds so far)
    is kept on disk whenever that many seconds of training have passed since the last
    keep (``_branch_path``), and a branch that finds its kept state there (an interrupted
    run, resumed) goes on from it instead of from the fork, to the same end. The seconds
    of a kept state are those of the training it holds; work lost to the interruption
    is in no phase.
    """
    obj, seed = stage.object, stage.seed
    _seed_torch([seed, _object_index(obj), _setting_key(setting),
                 list(LEARNER_VARIANTS).index(variant)])
    cell, judge = _cells()
    v = LEARNER_VARIANTS[variant]
    kind = v.kind
    branch = stage.learner.fork(kind)
    magnification = lifted_magnification(cell.config)
    branch.config = dataclasses.replace(
        branch.config, force_rule=v.force_rule, vote_weights=v.vote_weights,
        vote_view=v.vote_view, lifted_magnification=magnification,
        vote_rescale=magnification if v.vote_rescale else None,
        vote_samples=v.vote_samples, vote_sigma_px=v.vote_sigma_px,
        random_keep_share=(dict(config.random_keep_shares)[obj]
                           if v.force_rule == "random_keep" else None),
        far_help_lever_cm=(config.far_help_lever_cm
                           if v.force_rule == "far_help_oracle" else None))
    clock = PhaseClock()
    forces: list[ForceRecord] = []
    last = (config.unclassified_iterations if variant in UNTRAINED_AFTER_FORK
            else config.iterations)
    keep = _branch_path(out_dir, setting, obj, seed, variant)
    if keep_seconds is not None and last > branch.iteration:
        kept = _load_branch(keep, stage, branch, last, config)
        if kept is not None:
            stage, forces, seconds = kept
            branch = stage.learner
            clock.seconds.update(seconds)
            log.info("%s seed %d %s %s: goes on from its state kept at iteration %d",
                     obj, seed, setting.name, variant, branch.iteration)
    policy = _policy(branch.net, config)
    agent = make_agent(setting.agent, ForceRange(), setting.p_help, help_cap=setting.help_cap,
                       help_mode=setting.help_mode, attack_mode=setting.attack_mode)
    bar = _progress(None, f"{obj} s{seed} {setting.name} {variant}",
                    total=last - branch.iteration)
    kept_at = time.perf_counter()
    with clock.training(branch, policy):
        while branch.iteration < last:
            bar.update(1)
            with clock.phase("train"):
                train_iteration(branch, cell, judge, obj, policy, agent, stage.streams,
                                config, config.train_scale(obj), forces, stage.state)
            if keep_seconds is not None and time.perf_counter() - kept_at >= keep_seconds:
                _keep_stage(keep, StageState(obj, seed, branch, stage.streams, stage.state,
                                             [dataclasses.asdict(f) for f in forces]),
                            dict(clock.seconds), what="the learner's state")
                kept_at = time.perf_counter()
    bar.close()
    save_checkpoint(out_dir / f"{obj}_seed{seed}_{setting.name}_{variant}.safetensors",
                    branch.net, iteration=branch.iteration, learner_kind=kind, seed=seed)
    with clock.phase("tests"):
        tests = evaluate(branch.net, cell, obj, config, config.test_scale(obj), variant,
                         _test_seed(seed), training_seed=seed)
    if variant == "mixed" and config.map_trials > 0 and seed == config.run_seeds[0]:
        with clock.phase("reward_maps"):
            write_reward_maps(branch.net, obj, config, out_dir)
    seconds = dict(clock.seconds)
    for key, value in (shared_seconds or {}).items():
        # The shared iterations are counted once, with the setting's first learner.
        if variant == setting.learners[0]:
            seconds[key] = seconds.get(key, 0.0) + value
    training = dataclasses.asdict(branch.stats) | {"recorded_total": len(branch.data)}
    training.pop("losses", None)
    return BranchRun(setting.name, obj, seed, variant, tests, forces, seconds, training)


def _branch_path(out_dir: Path, setting: Setting, obj: str, seed: int, variant: str) -> Path:
    """Where a learner branch keeps its state while it trains (``branch_job``)."""
    return out_dir / "stages" / f"{obj}_seed{seed}_{setting.name}_{variant}.safetensors"


def _load_branch(path: Path, stage: StageState, branch: Learner, last: int,
                 config: ExperimentConfig
                 ) -> tuple[StageState, list[ForceRecord], dict[str, float]] | None:
    """The state that the branch forked as ``branch`` from ``stage`` kept at ``path``
    (its streams, learner and force records), or None (logged where refused)."""
    forces: list[ForceRecord] = []

    def check(kept: StageState) -> None:
        try:
            forces.extend(ForceRecord(**row) for row in kept.forces)
        except TypeError as error:
            raise StageError(f"{path.with_suffix('.json')}: a malformed force record "
                             f"({error})") from error

    vote_net = (path.parents[1] / f"{stage.object}_seed{stage.seed}_prior.safetensors"
                if branch.config.vote_weights == "prior" else None)
    loaded = _load_kept(path, "the learner starts again from the fork", stage.object,
                        stage.seed, branch.config, range(branch.iteration + 1, last + 1),
                        config.net, vote_net=vote_net, check=check)
    return None if loaded is None else (loaded[0], forces, loaded[1])


def predicted_reward_map(net: GraspNet, image: np.ndarray) -> np.ndarray:
    """The CNN's grasp-success prediction at every pixel, averaged over the Na angles
    (comparable to the ground-truth map, which averages random orientations)."""
    from mixadv_ros.cell.robustness import interpolate_grid

    scores = net.dense_scores(image).mean(axis=0)
    us, vs = net.dense_centres(*image.shape[:2])
    return interpolate_grid(us.astype(float), vs.astype(float), scores, image.shape[0])


def write_reward_maps(net: GraspNet, obj: str, config: ExperimentConfig, out_dir: Path) -> Path:
    """Fig. 4: ground-truth robustness map beside the learned reward map, object at the
    centre of the table."""
    from mixadv_ros.cell.cell import ObjectPose
    from mixadv_ros.cell.robustness import MapConfig, compute_map
    from mixadv_ros.experiment.report import plot_reward_maps

    pose = ObjectPose(0.0, 0.0, 0.0, 0.0)
    truth = compute_map(obj, pose, MapConfig(config.map_grid_step, config.map_trials,
                                             seed=config.seed), workers=1, progress=False)
    cell = RobotCell(render=True)
    image = cell.reset(obj, pose=pose)
    cell.close()
    predicted = predicted_reward_map(net, image)
    np.savez_compressed(out_dir / f"{obj}_reward_maps.npz", truth=truth.dense,
                        predicted=predicted, image=image)
    return plot_reward_maps(out_dir / f"fig4_{obj}.png", image, np.clip(truth.dense, 0, 1),
                            np.clip(predicted, 0, 1), title=obj)


# ------------------------------------------------------------------------- scheduling
def _die_with_parent() -> None:
    """Ask Linux to kill this worker when the process that started it dies (a protocol
    run killed or stopped by a signal would otherwise leave its workers computing jobs
    that nobody collects, on the cores a resume needs)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    pr_set_pdeathsig = 1
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0) != 0:
        log.warning("cannot tie this worker to its parent (prctl errno %d)", ctypes.get_errno())
    parent = mp.parent_process()
    if parent is not None and os.getppid() != parent.pid:  # it died before the request
        os._exit(1)


def _init_worker() -> None:
    _die_with_parent()
    os.environ.setdefault("MUJOCO_GL", "egl")
    configure_cpu(1)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")


def _run_job(fn, arguments: bytes):
    """Run a job on its arguments, pickled (plain pickle) in the main process when the job
    was submitted, whichever executor runs it: every job gets its own copy of the stage
    as it was then. (A process pool's own pickler would send tensors as shared memory,
    so jobs of one stage running side by side would write into one another's state.)"""
    return fn(*pickle.loads(arguments))


class _InlineExecutor:
    """``ProcessPoolExecutor``'s submit in this process (``workers == 1``)."""

    def submit(self, fn, *args) -> Future:
        future: Future = Future()
        future.set_result(fn(*args))
        return future

    def shutdown(self) -> None:
        pass


def default_settings(config: ExperimentConfig) -> tuple[Setting, ...]:
    """One setting: the config's agent, objects and learners."""
    name = config.agent if config.agent != "mixed" else f"mixed_p{config.p_help:g}"
    capped = config.help_cap < 1 and "person" in (config.agent, config.shared_agent)
    if capped:
        name += f"_cap{config.help_cap:g}"
    if config.help_mode != "push" and {config.agent, config.shared_agent} & HELPING_AGENTS:
        name += f"_{config.help_mode}"
    if config.attack_mode != "twist" and {config.agent, config.shared_agent} & ATTACKING_AGENTS:
        name += f"_{config.attack_mode}"
    shared = config.shared_agent if config.shared_agent != config.agent else None
    if shared is not None:
        name += f"_shared_{shared}"
    if config.lifted_views:
        name += "_lifted"
    if config.alpha != 1.0:
        name += f"_alpha{config.alpha:g}"
    if config.net.factored:
        name += "_factored"
    if config.prior_forces:  # its "prior" rows are not the paper's R^R prior
        name += "_priorforces"
    return (Setting(name, config.agent, config.p_help, config.objects, config.learners,
                    shared_agent=shared, help_cap=config.help_cap,
                    help_mode=config.help_mode, lifted_views=config.lifted_views,
                    attack_mode=config.attack_mode),)


def run_experiment(config: ExperimentConfig, out_dir: Path, workers: int | None = None,
                   settings: Sequence[Setting] | None = None, report: bool = True,
                   resume: bool = False, keep_seconds: float | None = KEEP_SECONDS
                   ) -> ExperimentRun:
    """Run every (object, seed) prior, shared stage and learner branch, in ``workers``
    processes (default: every core), and write the report of each setting.

    The prior of an (object, seed) is shared by every setting that names the object;
    each setting's shared iterations by its learners. Jobs are started in order of
    (setting group, tier, seed, depth first), so that an interrupted run has whole
    seeds of the main comparison; ``progress.json`` holds every finished job.

    With ``resume`` the run continues the one whose ``progress.json`` is in ``out_dir``
    (it must have the same config and settings): its finished learners are kept and not
    run again. The shared iterations of an (object, seed, setting) are kept on disk
    (``<out>/stages/``, see ``experiment.stages``) from when they finish until the last
    of their branches has, so the learners left fork from them as they would have; where
    none are kept (or they are refused, which is logged) the prior and the shared
    iterations are run again, which gives the same learner as before (the jobs seed
    themselves from their keys). Either way the prior's tests of the first run are kept.
    A learner branch also keeps its state every ``keep_seconds`` of training, and a prior
    its learner between chunks of its updates (None: never), until the job has finished;
    a resumed run continues them from there.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    settings = tuple(settings or default_settings(config))
    objects = list(dict.fromkeys(o for s in settings for o in s.objects))
    seeds = config.run_seeds
    workers = max(1, workers or os.cpu_count() or 1)
    if resume:
        run = resume_progress(out_dir / "progress.json", config, settings, workers)
    else:
        if (out_dir / "progress.json").exists():
            log.warning("%s holds an earlier run's progress.json; it is replaced (pass "
                        "resume=True, --resume on the command line, to continue it)", out_dir)
        for stale in sorted((out_dir / "stages").glob("*.json")):
            log.warning("%s: an earlier run's shared iterations; removed", stale)
            _drop_stage(stale.with_suffix(".safetensors"))
        run = ExperimentRun(config, settings, [], [], 0.0, workers)
        write_progress(run, out_dir)  # a run cut off in its first jobs can be resumed
    done_branches = {(b.setting, b.object, b.seed, b.learner) for b in run.branches}
    done_priors = {(p.object, p.seed) for p in run.priors}

    def left(setting: Setting, obj: str, seed: int) -> list[tuple[str, int]]:
        """The setting's learners on (obj, seed) that have not finished."""
        return [(variant, tier) for variant, tier in setting.learners_for(obj)
                if (setting.name, obj, seed, variant) not in done_branches]

    configure_cpu(1)
    executor = (_InlineExecutor() if workers == 1 else
                ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"),
                                    initializer=_init_worker))
    start = time.perf_counter() - run.wall_seconds
    ready: list = []
    count = iter(range(1 << 30))

    def push(key: tuple, fn, args: tuple, tag: tuple) -> None:
        heapq.heappush(ready, (key, next(count), fn, args, tag))

    freeze = any(LEARNER_VARIANTS[v].vote_weights == "prior"
                 for s in settings for v in s.all_learners)

    def needing(obj: str, seed: int) -> list[int]:
        """The settings (indices) with a learner left to run on (obj, seed)."""
        return [k for k, s in enumerate(settings) if obj in s.objects and left(s, obj, seed)]

    # Resumed: the shared iterations kept on disk fork their branches left without
    # playing the prior and the shared iterations again.
    kept: dict[tuple[int, str, int], tuple[StageState, dict[str, float]]] = {}
    for obj, seed in sorted(done_priors) if resume else ():
        for k in needing(obj, seed):
            loaded = _load_stage(out_dir, settings[k], obj, seed, config, freeze)
            if loaded is not None:
                kept[(k, obj, seed)] = loaded
                log.info("%s seed %d %s: the branches left fork from the kept shared "
                         "iterations", obj, seed, settings[k].name)

    def push_branches(k: int, stage: StageState, seconds: dict[str, float]) -> None:
        setting = settings[k]
        for variant, tier in left(setting, stage.object, stage.seed):
            push((setting.group, tier, seeds.index(stage.seed), -2, k,
                  _object_index(stage.object)), branch_job,
                 (stage, setting, variant, config, out_dir, seconds, keep_seconds),
                 ("branch", k))

    for seed_index, seed in enumerate(seeds):
        for obj in objects:
            if (obj, seed) in done_priors and not needing(obj, seed):
                continue  # resumed: this (object, seed) has finished
            if (obj, seed) in done_priors and all((k, obj, seed) in kept
                                                  for k in needing(obj, seed)):
                for k in needing(obj, seed):
                    push_branches(k, *kept[(k, obj, seed)])
                continue
            group = min(s.group for s in settings if obj in s.objects)
            push((group, 0, seed_index, 0, 0, _object_index(obj)), prior_job,
                 (obj, seed, config, out_dir, freeze, keep_seconds), ("prior",))
    in_flight: dict[Future, tuple] = {}
    spent: list[Path] = []  # kept states whose branches have all finished
    try:
        while ready or in_flight:
            while ready and len(in_flight) < workers:
                _, _, fn, args, tag = heapq.heappop(ready)
                in_flight[executor.submit(_run_job, fn, pickle.dumps(args))] = tag
            done, _ = wait(list(in_flight), return_when=FIRST_COMPLETED)
            for future in done:
                tag = in_flight.pop(future)
                if tag[0] == "prior":
                    prior, stage = future.result()
                    spent.append(_prior_path(out_dir, prior.object, prior.seed))
                    if (prior.object, prior.seed) not in done_priors:
                        run.priors.append(prior)
                    seed_index = seeds.index(stage.seed)
                    for k in needing(stage.object, stage.seed):
                        if (k, stage.object, stage.seed) in kept:
                            push_branches(k, *kept[(k, stage.object, stage.seed)])
                            continue
                        push((settings[k].group, 0, seed_index, -1, k,
                              _object_index(stage.object)), shared_job,
                             (stage, settings[k], config), ("shared", k))
                elif tag[0] == "shared":
                    seconds, stage = future.result()
                    k = tag[1]
                    _keep_stage(_stage_path(out_dir, settings[k], stage.object, stage.seed),
                                stage, seconds)
                    push_branches(k, stage, seconds)
                else:
                    branch = future.result()
                    run.branches.append(branch)
                    setting = settings[tag[1]]
                    spent.append(_branch_path(out_dir, setting, branch.object, branch.seed,
                                              branch.learner))
                    finished = {b.learner for b in run.branches
                                if (b.setting, b.object, b.seed)
                                == (setting.name, branch.object, branch.seed)}
                    if all(v in finished for v, _ in setting.learners_for(branch.object)):
                        spent.append(_stage_path(out_dir, setting, branch.object, branch.seed))
                    log.info("done: %s %s seed %d %s (%d branches, %.0f s)", branch.setting,
                             branch.object, branch.seed, branch.learner, len(run.branches),
                             time.perf_counter() - start)
                run.wall_seconds = time.perf_counter() - start
                write_progress(run, out_dir)
                for path in spent:  # after the progress file that holds their branches
                    _drop_stage(path)
                spent.clear()
    finally:
        for future in in_flight:
            future.cancel()
        executor.shutdown()
    run.wall_seconds = time.perf_counter() - start
    write_run(run, out_dir)
    if report:
        for setting in settings:
            write_setting_report(run, setting, out_dir / setting.name if len(settings) > 1
                                 else out_dir)
    return run


def write_progress(run: ExperimentRun, out_dir: Path) -> Path:
    """Every finished prior and branch so far (``progress.json``, rewritten atomically),
    from which ``read_progress`` rebuilds the run."""
    path = out_dir / "progress.json"
    data = {"wall_seconds": run.wall_seconds, "workers": run.workers,
            "config": _as_json(run.config),
            "settings": [_as_json(s) for s in run.settings],
            "priors": [dataclasses.asdict(p) for p in run.priors],
            "branches": [dataclasses.asdict(b) for b in run.branches]}
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, default=str))
    tmp.replace(path)
    return path


def read_progress(path: Path, config: ExperimentConfig, settings: Sequence[Setting]
                  ) -> ExperimentRun:
    """The run as far as ``progress.json`` holds it."""
    return _run_from_progress(json.loads(Path(path).read_text()), config, settings)


def _run_from_progress(data: dict, config: ExperimentConfig, settings: Sequence[Setting]
                       ) -> ExperimentRun:
    """The run that the parsed ``progress.json`` ``data`` holds."""

    def tests(rows: list[dict]) -> list[TestResult]:
        return [TestResult(**row) for row in rows]

    priors = [PriorRun(p["object"], p["seed"], tests(p["tests"]), p["lifted"], p["seconds"])
              for p in data["priors"]]
    branches = [BranchRun(b["setting"], b["object"], b["seed"], b["learner"], tests(b["tests"]),
                          [ForceRecord(**f) for f in b["forces"]], b["seconds"], b["training"])
                for b in data["branches"]]
    return ExperimentRun(config, tuple(settings), priors, branches, data["wall_seconds"],
                         data["workers"])


def _as_json(value) -> object:
    """A dataclass as the plain JSON it is written as (tuples become lists)."""
    return json.loads(json.dumps(dataclasses.asdict(value), default=str))


class ResumeError(ValueError):
    """A run cannot be resumed from its ``progress.json``."""


def resume_progress(path: Path, config: ExperimentConfig, settings: Sequence[Setting],
                    workers: int) -> ExperimentRun:
    """The run that ``progress.json`` holds, to be continued with ``config`` and
    ``settings``; a ResumeError names what is missing, unreadable or different."""
    path = Path(path)
    if not path.is_file():
        raise ResumeError(f"cannot resume: {path} does not exist (nothing to continue)")
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ResumeError(f"cannot resume: {path} is not readable JSON ({error})") from error
    if "config" not in data or "settings" not in data:
        raise ResumeError(f"cannot resume: {path} does not record its run's config and "
                         "settings (written by an older version); start the run again")
    mine = _as_json(config)
    changed = sorted(k for k in set(mine) | set(data["config"])
                     if mine.get(k) != data["config"].get(k))
    if changed:
        raise ResumeError(f"cannot resume {path}: the config differs in "
                         + ", ".join(f"{k} (was {data['config'].get(k)!r}, now "
                                     f"{mine.get(k)!r})" for k in changed))
    if [_as_json(s) for s in settings] != data["settings"]:
        raise ResumeError(f"cannot resume {path}: the settings differ (was "
                         f"{[s['name'] for s in data['settings']]}, now "
                         f"{[s.name for s in settings]}, or their agents or learners)")
    try:
        run = _run_from_progress(data, config, settings)
    except (KeyError, TypeError) as error:
        raise ResumeError(f"cannot resume: {path} has a malformed entry ({error!r})") from error
    log.info("resuming %s: %d priors and %d learners finished in %.0f s", path,
             len(run.priors), len(run.branches), run.wall_seconds)
    run.workers = workers
    return run


def write_run(run: ExperimentRun, out_dir: Path) -> Path:
    """Everything measured, as JSON (``runs.json``)."""
    path = out_dir / "runs.json"
    path.write_text(json.dumps({
        "config": dataclasses.asdict(run.config), "workers": run.workers,
        "wall_seconds": run.wall_seconds,
        "settings": [dataclasses.asdict(s) for s in run.settings],
        "priors": [dataclasses.asdict(p) for p in run.priors],
        "branches": [dataclasses.asdict(b) | {"forces": len(b.forces)} for b in run.branches],
    }, indent=1, default=str))
    return path


def write_setting_report(run: ExperimentRun, setting: Setting, out_dir: Path) -> None:
    """The report (tables, figures, CSV) of one setting."""
    from mixadv_ros.experiment import report

    out_dir.mkdir(parents=True, exist_ok=True)  # a setting's own folder in a multi-setting run
    config = run.config
    extra = [
        f"second agent during training: {setting.agent}"
        + (f" (p_help {setting.p_help:g})" if setting.agent == "mixed" else "")
        + (f" (help_cap {setting.help_cap:g})" if setting.agent == "person"
           and setting.help_cap < 1 else "")
        + (f"; its helps: {setting.help_mode}" if setting.agent in HELPING_AGENTS else "")
        + (f"; its attacks: {setting.attack_mode}" if setting.agent in ATTACKING_AGENTS
           and setting.attack_mode != "twist" else "")
        + (f"; in the {config.unclassified_iterations} shared iterations: "
           f"{setting.shared_agent}" if setting.shared_agent else ""),
        f"training seeds: {', '.join(map(str, config.run_seeds))}; tests seeded by "
        "1000 + training seed, the same for every learner and the prior",
        f"sizes: {config.pretrain_episodes} prior grasps"
        + (" (each lifted one met a random force: prior_forces)" if config.prior_forces
           else "")
        + f", {config.pretrain_updates} prior "
        f"updates; {config.iterations} iterations of M = {config.episodes_per_iteration} "
        f"({config.unclassified_iterations} shared, unclassified), "
        f"{config.updates_per_iteration} updates each; {config.tests} tests x "
        f"{config.test_episodes} episodes; Ng = {config.num_patches} ({config.candidates} "
        f"candidates) of {config.net.patch_size} px patches"
        + (f" (averaged {config.net.input_pool} x {config.net.input_pool} before conv1)"
           if config.net.input_pool > 1 else "")
        + "; CNN updates in "
        f"{config.update_precision}; "
        f"{config.label_trials} ground-truth trials per configuration; Eq. 2 with alpha = "
        f"{config.alpha:g}"
        + ("; R factored (GraspNetConfig.reward_model): P(lift) (1 - alpha/2 + alpha/2 "
           "P(hold | lift)), the vote on P(hold | lift)" if config.net.factored else "")
        + ("; every learner also learns each recorded force's outcome on the lifted view "
           "s+ (lifted_views)" if setting.lifted_views else ""),
        "test force scale per object: " + ", ".join(
            f"{o} {config.test_scale(o):g} (training {config.train_scale(o):g})"
            for o in setting.objects),
        f"wall time {run.wall_seconds:.0f} s for the whole run ({len(run.settings)} "
        f"setting(s)) with {run.workers} worker processes on {os.cpu_count()} cores",
    ]
    if not {"mixed", "baseline"} <= set(setting.learners):
        # A run of other learners (a control, an ablation on its own) has no comparison of
        # its own: its tests and forces, for `python -m mixadv_ros.experiment.report`
        # to combine with a run of the same seeds that has mixed and baseline, and a
        # summary of its rates and Table II.
        report.write_results_csv(out_dir / "results.csv", run.results(setting.name))
        report.write_classification_csv(out_dir / "classification.csv",
                                        run.forces(setting.name))
        report.write_summary(out_dir, run.results(setting.name), run.forces(setting.name),
                             extra=extra)
        log.info("%s: no mixed and baseline to compare; wrote results.csv, "
                 "classification.csv and summary.md (for the comparisons, combine: python "
                 "-m mixadv_ros.experiment.report RUN... --out DIR)", setting.name)
        return
    report.write_report(out_dir, run.results(setting.name), run.forces(setting.name),
                        seeds={"training": ",".join(map(str, config.run_seeds))}, extra=extra,
                        phases=phase_table(run, setting.name),
                        learners=setting.all_learners)  # logs the report's path


def phase_table(run: ExperimentRun, setting: str | None = None
                ) -> list[tuple[str, float, float]]:
    """(description, wall seconds, CPU seconds) rows of the time by phase, summed over
    jobs, and the run's wall time."""
    seconds = run.phase_seconds(setting)
    rows = [(text, seconds[key], seconds.get(f"{key}:cpu", float("nan")))
            for key, text in PHASES if key in seconds]
    return rows + [(f"wall time of the whole run ({run.workers} worker processes)",
                    run.wall_seconds, float("nan"))]


def run_object(obj: str, config: ExperimentConfig, out_dir: Path) -> ExperimentRun:
    """Train the config's learners on one object (every seed) in this process."""
    return run_experiment(dataclasses.replace(config, objects=(obj,)), out_dir, workers=1,
                          report=False)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", choices=sorted(PROFILES), default="quick")
    parser.add_argument("--objects", nargs="*", default=None)
    parser.add_argument("--learners", nargs="*", choices=tuple(LEARNER_VARIANTS), default=None)
    parser.add_argument("--agent", choices=AGENT_KINDS, default=None)
    parser.add_argument("--p-help", type=float, default=None)
    parser.add_argument("--help-cap", type=float, default=None,
                        help="person agent: its largest probability of helping (default 1: "
                             "it helps every grasp beyond its help_lever)")
    parser.add_argument("--help-mode", choices=HELP_MODES, default=None,
                        help="how the helping agents help: push (at the centre of mass, "
                             "the default) or reseat (a second hand slides the object "
                             "through the fingers towards its centre of mass)")
    parser.add_argument("--attack-mode", choices=ATTACK_MODES, default=None,
                        help="how the attacking agents attack: twist (a push beyond the "
                             "centre of mass, the default) or pull (a second hand pulls the "
                             "object through the fingers away from the grasp)")
    parser.add_argument("--shared-agent", choices=AGENT_KINDS, default=None,
                        help="the second agent of the shared, unclassified iterations "
                             "(default: --agent; random = the paper's prior refinement)")
    parser.add_argument("--prior-forces", action="store_true",
                        help="the prior's lifted random grasps also meet a random force, "
                             "recorded by Eq. 2 (default: the R^R-only prior)")
    parser.add_argument("--seeds", type=int, nargs="*", default=None,
                        help="training seeds (default: the profile's)")
    parser.add_argument("--calibration", type=Path, default=None,
                        help=f"YAML with the calibrated test force scales (e.g. "
                             f"{CALIBRATION_FILE.relative_to(CALIBRATION_FILE.parents[1])}); "
                             "default: test at the training forces' scale")
    parser.add_argument("--candidates", choices=("sampled", "sampled_dense"), default=None,
                        help="planner candidates (default: the profile's, sampled_dense; "
                             "sampled = the paper's patch-by-patch policy)")
    parser.add_argument("--update-precision", choices=("auto", "float32", "bfloat16"),
                        default=None,
                        help="arithmetic of the CNN updates (default: the profile's, auto: "
                             "bfloat16 where the CPU computes it natively, else float32)")
    parser.add_argument("--patch-size", type=int, default=None, metavar="PX",
                        help="side of the CNN's grasp patch (default: the profile's, 64 px; "
                             "the bar is about 160 px long on the 285 px image)")
    parser.add_argument("--input-pool", type=int, default=None, metavar="K",
                        help="average the patch K x K before conv1 (GraspNetConfig.input_pool;"
                             " default 1, none): --patch-size 128 --input-pool 2 sees the "
                             "128 px view at the 64 px net's cost")
    parser.add_argument("--random-keep-shares", nargs="*", default=None, metavar="OBJ=SHARE",
                        help="learner mixed_random: the share of survived forces it keeps "
                             "at random, per object (e.g. bottle=0.354)")
    parser.add_argument("--far-help-lever-cm", type=float, default=None, metavar="CM",
                        help="learner mixed_far_help: it leaves out the helps on grasps "
                             "with a lever arm of at least CM (and records every other "
                             "held force)")
    parser.add_argument("--train-at-test-scale", action="store_true",
                        help="the second agent's training forces at the test forces' scale "
                             "(default: the object's own force_scale)")
    parser.add_argument("--label-trials", type=int, default=None, metavar="N",
                        help="ground-truth robustness trials per configuration for Table "
                             "II's true-change column (default: the profile's; 0: none, "
                             "the training is the same)")
    parser.add_argument("--lifted-views", action="store_true",
                        help="every learner also records each force's outcome on the "
                             "lifted view s+ at the held configuration (the CNN then learns "
                             "the views its vote compares); setting name ..._lifted")
    parser.add_argument("--alpha", type=float, default=None, metavar="A",
                        help="alpha of Eq. 2 for every learner, in [0, 2] (default 1, the "
                             "paper's Eq. 4: a snatch scores 0; 2 scores it as a failed "
                             "grasp); setting name ..._alpha<A>")
    parser.add_argument("--reward-model", choices=REWARD_MODELS, default=None,
                        help="how the CNN predicts R (GraspNetConfig.reward_model): direct "
                             "(the paper's one output) or factored (P(lift) x P(hold | "
                             "lift), the vote on P(hold | lift)); setting name ..._factored")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--resume", action="store_true",
                        help="continue the interrupted run in --out (its progress.json) "
                             "with the same options: finished learners are not run again")
    parser.add_argument("--keep-minutes", type=float, default=KEEP_SECONDS / 60, metavar="M",
                        help="a learner keeps its state for --resume after every M minutes "
                             "of training, a prior between chunks of its updates (default "
                             f"{KEEP_SECONDS / 60:g}; 0: after every iteration or chunk)")
    parser.add_argument("--out", type=Path, default=Path("out/experiment"))
    args = parser.parse_args(argv)
    if not args.keep_minutes >= 0:
        parser.error(f"--keep-minutes: {args.keep_minutes} is not a number of minutes >= 0")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    config = PROFILES[args.profile]
    changes = {k: v for k, v in (("objects", tuple(args.objects) if args.objects else None),
                                 ("learners", tuple(args.learners) if args.learners else None),
                                 ("agent", args.agent), ("p_help", args.p_help),
                                 ("help_cap", args.help_cap),
                                 ("help_mode", args.help_mode),
                                 ("attack_mode", args.attack_mode),
                                 ("shared_agent", args.shared_agent),
                                 ("seeds", tuple(args.seeds) if args.seeds else None),
                                 ("candidates", args.candidates),
                                 ("update_precision", args.update_precision),
                                 ("label_trials", args.label_trials),
                                 ("alpha", args.alpha))
               if v is not None}
    if args.calibration is not None:
        changes["test_force_scales"] = load_test_force_scales(args.calibration)
    if args.train_at_test_scale:
        changes["train_at_test_scale"] = True
    if args.prior_forces:
        changes["prior_forces"] = True
    if args.lifted_views:
        changes["lifted_views"] = True
    if args.patch_size is not None or args.input_pool is not None:
        try:
            changes["net"] = config.net.resized(args.patch_size or 0, args.input_pool or 0)
        except ValueError as error:
            parser.error(f"--patch-size / --input-pool: {error}")
    if args.reward_model is not None:
        changes["net"] = dataclasses.replace(changes.get("net", config.net),
                                             reward_model=args.reward_model)
    if args.far_help_lever_cm is not None:
        changes["far_help_lever_cm"] = args.far_help_lever_cm
    if args.random_keep_shares:
        try:
            changes["random_keep_shares"] = tuple(
                (name, float(share)) for name, share in
                (item.split("=", 1) for item in args.random_keep_shares))
        except ValueError:
            parser.error(f"--random-keep-shares takes OBJ=SHARE items, got "
                         f"{args.random_keep_shares}")
    try:
        config = dataclasses.replace(config, **changes)
    except ValueError as error:
        parser.error(str(error))
    try:
        run_experiment(config, args.out, args.workers, resume=args.resume,
                       keep_seconds=60 * args.keep_minutes)
    except ResumeError as error:
        parser.error(str(error))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
