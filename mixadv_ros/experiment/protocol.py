"""The paper's experiment (Sec. VI), end to end, in one process per object.

Per object: initialise W on R^R (random grasps, grasp success only), train the first
``unclassified_iterations`` iterations treating every force as adversarial (shared by
both learners, as both start from the same prior), then fork into the baseline (every
force adversarial, Duan et al.) and the mixed learner (force classification) for the
remaining iterations; finally ``tests`` x ``test_episodes`` greedy episodes without
updates, with the paper's random forces, give pre-success, post-success and robust rate.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import multiprocessing as mp
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from mixadv_ros.cell.cell import RobotCell
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import PAPER_OBJECTS, resolve_object
from mixadv_ros.experiment.episodes import EpisodeStreams, safe_episode
from mixadv_ros.experiment.stats import ForceRecord, TestResult
from mixadv_ros.learning.agents import AGENT_KINDS, RandomAgent, make_agent
from mixadv_ros.learning.algorithm import LEARNER_KINDS, Learner, LearnerConfig
from mixadv_ros.learning.checkpoints import save_checkpoint
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig
from mixadv_ros.learning.policy import ExplorationRule, GraspPolicy, GraspPolicyConfig

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExperimentConfig:
    """The protocol's sizes. ``paper`` is the paper's; ``quick`` a smoke run."""

    objects: tuple[str, ...] = PAPER_OBJECTS
    learners: tuple[str, ...] = LEARNER_KINDS
    pretrain_episodes: int = 800  # random grasps for the R^R initialisation
    pretrain_updates: int = 600
    iterations: int = 100  # batches of Algorithm 1
    episodes_per_iteration: int = 10  # M
    unclassified_iterations: int = 25  # first iterations: every force adversarial
    updates_per_iteration: int = 12
    tests: int = 5
    test_episodes: int = 98
    agent: str = "mixed"  # the second agent during training
    p_help: float = 0.5  # mixed agent: probability of helping
    label_trials: int = 6  # ground-truth robustness trials per configuration (Table II)
    num_patches: int = 128  # Ng
    map_trials: int = 20  # grasps per point of the ground-truth map of Fig. 4 (0: no map)
    map_grid_step: int = 10  # px between its grid points
    seed: int = 0
    net: GraspNetConfig = field(default_factory=lambda: GraspNetConfig(patch_size=64))

    def __post_init__(self) -> None:
        for obj in self.objects:
            resolve_object(obj)
        for kind in self.learners:
            if kind not in LEARNER_KINDS:
                raise ValueError(f"unknown learner {kind!r}: expected {LEARNER_KINDS}")
        if self.agent not in AGENT_KINDS:
            raise ValueError(f"unknown agent {self.agent!r}: expected {AGENT_KINDS}")
        if not 0 <= self.unclassified_iterations <= self.iterations:
            raise ValueError("unclassified_iterations must be within [0, iterations]")
        for name in ("pretrain_episodes", "iterations", "episodes_per_iteration", "tests",
                     "test_episodes", "num_patches"):
            if getattr(self, name) < 1:
                raise ValueError(f"ExperimentConfig.{name} must be >= 1")


PROFILES: dict[str, ExperimentConfig] = {
    "paper": ExperimentConfig(),
    "quick": ExperimentConfig(
        objects=("bar", "round_nut"), pretrain_episodes=250, pretrain_updates=300,
        iterations=8, episodes_per_iteration=6, unclassified_iterations=2,
        updates_per_iteration=15, tests=2, test_episodes=15, label_trials=3, num_patches=64,
        map_trials=2, map_grid_step=20,
    ),
}


@dataclass
class ForceOutcome:
    object: str
    learner: str
    iteration: int
    true_label: str
    predicted_label: str
    intent: str
    snatched: bool


@dataclass
class ObjectRun:
    object: str
    tests: list[TestResult]
    forces: list[ForceOutcome]
    seconds: dict[str, float]
    training: dict[str, dict]


def train_iteration(learner: Learner, cell: RobotCell, judge: RobotCell, obj: str,
                     policy: GraspPolicy, agent, streams: EpisodeStreams,
                     config: ExperimentConfig, scale: float,
                     forces_log: list[ForceOutcome], state: dict) -> None:
    """One iteration of Algorithm 1 (lines 3-22): M observed episodes, then one update.

    Episodes in which MuJoCo went unstable do not count towards M (the learner node,
    which never sees them, counts the same way). ``state`` carries the episode counter
    and whether the last grasp failed (the exploration rule) across iterations.
    """
    observed = 0
    while observed < config.episodes_per_iteration:
        label = learner.classifying and config.label_trials > 0
        result = safe_episode(cell, obj, policy, agent, streams, state["episode"],
                              previous_failed=state["failed"], scale=scale, judge=judge,
                              label_trials=config.label_trials if label else 0,
                              forces=agent.forces)
        state["episode"] += 1
        if result is None:
            continue  # MuJoCo went unstable: never learn from it
        observed += 1
        t = result.transition
        state["failed"] = not t.pre_success
        decision = learner.observe(t)
        if decision.label is not None and t.true_label is not None:
            forces_log.append(ForceOutcome(
                obj, learner.config.kind, learner.iteration, t.true_label.value,
                decision.label.value, result.force.intent.value, bool(t.snatched)))
    loss = learner.update()
    s = learner.stats
    log.info("%s %s iteration %d: loss %.3f, %d recorded, %d forces, %d ignored as "
             "collaborative", obj, learner.config.kind, learner.iteration, loss, len(learner.data),
             s.forces, s.ignored_collaborative)


def _progress(iterable, desc: str, total: int | None = None):
    """A progress bar on stderr (several worker processes share the terminal, so bars
    refresh at most every 10 s)."""
    from tqdm import tqdm

    return tqdm(iterable, desc=desc, total=total, mininterval=10.0, leave=False,
                dynamic_ncols=True)


def pretrain_prior(learner: Learner, cell: RobotCell, obj: str, policy: GraspPolicy,
                   streams: EpisodeStreams, episodes: int, updates: int, scale: float) -> int:
    """Initialise W on R^R only (the paper's prior, in place of Pinto et al.'s weights):
    random grasps on the object, -1 failed / +1 lifted, then ``updates`` gradient steps.
    Leaves the learner at iteration 0; returns how many grasps lifted."""
    lifted = 0
    agent = RandomAgent()  # never called: no force in this phase
    for k in _progress(range(episodes), f"{obj} prior"):
        result = safe_episode(cell, obj, policy, agent, streams, k, previous_failed=True,
                              scale=scale, apply_force=False, images=False)
        if result is not None:
            lifted += result.transition.pre_success
            learner.observe(result.transition)
    learner.update(updates)
    learner.iteration = 0
    return lifted


def evaluate(net: GraspNet, cell: RobotCell, obj: str, config: ExperimentConfig, scale: float,
             learner: str, seed: int) -> list[TestResult]:
    """The paper's tests: greedy policy, no updates, random forces."""
    policy = GraspPolicy(net, GraspPolicyConfig(num_patches=config.num_patches,
                                                exploration=ExplorationRule.OFF))
    agent = RandomAgent(ForceRange())
    outcomes = []
    for test in range(1, config.tests + 1):
        streams = EpisodeStreams.from_seed([seed, test])
        pre = post = done = 0
        while done < config.test_episodes:
            result = safe_episode(cell, obj, policy, agent, streams, done, scale=scale,
                                  images=False)
            if result is None:
                continue
            done += 1
            t = result.transition
            pre += t.pre_success
            post += bool(t.pre_success and not t.snatched)
        outcomes.append(TestResult(obj, learner, test, config.test_episodes, pre, post))
        log.info("%s %s test %d: pre %d post %d of %d", obj, learner, test, pre, post,
                 config.test_episodes)
    return outcomes


def run_object(obj: str, config: ExperimentConfig, out_dir: Path) -> ObjectRun:
    """Train both learners on one object and test them."""
    out_dir.mkdir(parents=True, exist_ok=True)
    seed = [config.seed, PAPER_OBJECTS.index(obj) if obj in PAPER_OBJECTS else 99]
    torch.manual_seed(int(np.random.SeedSequence(seed).generate_state(1)[0]))
    torch.set_num_threads(1)
    streams = EpisodeStreams.from_seed(seed)
    scale = resolve_object(obj).force_scale
    cell, judge = RobotCell(render=True), RobotCell(render=False)
    net = GraspNet(config.net)
    policy_config = GraspPolicyConfig(num_patches=config.num_patches)
    seconds: dict[str, float] = {}
    start = time.perf_counter()

    learner = Learner(net, LearnerConfig(kind="baseline", seed=config.seed,
                                         unclassified_iterations=config.unclassified_iterations,
                                         updates_per_iteration=config.updates_per_iteration))
    policy = GraspPolicy(net, policy_config)
    agent = make_agent(config.agent, ForceRange(), config.p_help)
    lifted = pretrain_prior(learner, cell, obj, policy, streams, config.pretrain_episodes,
                            config.pretrain_updates, scale)
    seconds["pretrain"] = time.perf_counter() - start
    log.info("%s: initialised on %d random grasps (%.0f %% lifted) in %.0f s", obj,
             config.pretrain_episodes, 100 * lifted / config.pretrain_episodes,
             seconds["pretrain"])
    save_checkpoint(out_dir / f"{obj}_prior.safetensors", net, iteration=0,
                    learner_kind="prior", seed=config.seed)

    forces_log: list[ForceOutcome] = []
    state = {"episode": config.pretrain_episodes, "failed": False}
    t0 = time.perf_counter()
    for _ in _progress(range(config.unclassified_iterations), f"{obj} shared iterations"):
        train_iteration(learner, cell, judge, obj, policy, agent, streams, config, scale,
                         forces_log, state)
    seconds["shared_iterations"] = time.perf_counter() - t0

    tests: list[TestResult] = []
    training: dict[str, dict] = {}
    for kind in config.learners:
        t0 = time.perf_counter()
        branch = learner.fork(kind)
        branch_policy = GraspPolicy(branch.net, policy_config)
        branch_streams = EpisodeStreams.from_seed([*seed, 1 + LEARNER_KINDS.index(kind)])
        branch_state = dict(state)
        bar = _progress(None, f"{obj} {kind}", total=config.iterations - branch.iteration)
        while branch.iteration < config.iterations:
            bar.update(1)
            train_iteration(branch, cell, judge, obj, branch_policy, agent, branch_streams,
                             config, scale, forces_log, branch_state)
        seconds[f"train_{kind}"] = time.perf_counter() - t0
        save_checkpoint(out_dir / f"{obj}_{kind}.safetensors", branch.net,
                        iteration=branch.iteration, learner_kind=kind, seed=config.seed)
        training[kind] = dataclasses.asdict(branch.stats) | {"recorded_total": len(branch.data)}
        t0 = time.perf_counter()
        tests += evaluate(branch.net, cell, obj, config, scale, kind, config.seed + 1000)
        seconds[f"test_{kind}"] = time.perf_counter() - t0
        if kind == "mixed" and config.map_trials > 0:
            t0 = time.perf_counter()
            write_reward_maps(branch.net, obj, config, out_dir)
            seconds["reward_maps"] = time.perf_counter() - t0
    cell.close()
    seconds["total"] = time.perf_counter() - start
    return ObjectRun(obj, tests, forces_log, seconds, training)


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


def _run_object_job(args: tuple[str, ExperimentConfig, Path]) -> ObjectRun:
    os.environ.setdefault("MUJOCO_GL", "egl")
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    return run_object(*args)


def run_experiment(config: ExperimentConfig, out_dir: Path, workers: int | None = None
                   ) -> list[ObjectRun]:
    """Run every object (in parallel, one process per object) and write the report."""
    out_dir.mkdir(parents=True, exist_ok=True)
    workers = max(1, min(workers or os.cpu_count() or 1, len(config.objects)))
    jobs = [(obj, config, out_dir) for obj in config.objects]
    start = time.perf_counter()
    if workers == 1:
        runs = [run_object(*job) for job in jobs]
    else:
        with mp.get_context("spawn").Pool(workers) as pool:
            runs = pool.map(_run_object_job, jobs)
    wall = time.perf_counter() - start
    (out_dir / "runs.json").write_text(json.dumps(
        {"config": dataclasses.asdict(config), "wall_seconds": wall,
         "runs": [dataclasses.asdict(r) for r in runs]}, indent=1, default=str))
    _write_report(config, runs, out_dir, wall)
    return runs


def _write_report(config: ExperimentConfig, runs: list[ObjectRun], out_dir: Path,
                  wall: float) -> None:
    from mixadv_ros.experiment import report

    results = [t for r in runs for t in r.tests]
    records = [ForceRecord(f.object, f.true_label, f.predicted_label)
               for r in runs for f in r.forces if f.learner == "mixed"]
    extra = [f"wall time {wall:.0f} s on {os.cpu_count()} cores"]
    extra += [f"{r.object}: " + ", ".join(f"{k} {v:.0f} s" for k, v in r.seconds.items())
              for r in runs]
    report.write_report(out_dir, results, records, seeds={"seed": config.seed}, extra=extra)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", choices=sorted(PROFILES), default="quick")
    parser.add_argument("--objects", nargs="*", default=None)
    parser.add_argument("--agent", choices=AGENT_KINDS, default=None)
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", type=Path, default=Path("out/experiment"))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    config = PROFILES[args.profile]
    changes = {k: v for k, v in (("objects", tuple(args.objects) if args.objects else None),
                                 ("agent", args.agent), ("seed", args.seed)) if v is not None}
    config = dataclasses.replace(config, **changes)
    run_experiment(config, args.out, args.workers)
    log.info("report -> %s", args.out / "report.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
