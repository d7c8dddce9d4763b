"""Benchmark of the learning code: planner latency (Ng = 128 patches x Na = 18 angles in
patch mode, and the dense fully convolutional pass), the force-classification vote, and
one training update of W.

    python -m mixadv_ros.learning.benchmark --threads 2
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from mixadv_ros.cell.cell import RobotCell
from mixadv_ros.experiment.protocol import ExperimentConfig
from mixadv_ros.learning.algorithm import Learner, LearnerConfig
from mixadv_ros.learning.grasp_net import GraspNet
from mixadv_ros.learning.policy import (
    CandidateMode,
    ExplorationRule,
    GraspPolicy,
    GraspPolicyConfig,
    GraspPose,
)
from mixadv_ros.learning.rewards import robot_reward

log = logging.getLogger(__name__)


def _median_ms(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(1000 * (time.perf_counter() - start))
    return statistics.median(times)


def run(threads: int, repeats: int) -> dict[str, float]:
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    net = GraspNet(ExperimentConfig().net)
    cell = RobotCell(render=True)
    image = cell.reset("round_nut", seed=0)
    cell.close()
    rng = np.random.default_rng(0)
    patch = GraspPolicy(net, GraspPolicyConfig(num_patches=128, exploration=ExplorationRule.OFF))
    dense = GraspPolicy(net, GraspPolicyConfig(candidates=CandidateMode.DENSE,
                                               exploration=ExplorationRule.OFF))
    learner = Learner(net, LearnerConfig(batch_size=64))
    for k in range(256):
        pose = GraspPose(float(rng.uniform(60, 220)), float(rng.uniform(60, 220)), 0.3 * k)
        learner.record(image, pose, robot_reward(bool(k % 2), None))
    votes = (np.full(17, 142.0), np.full(17, 142.0), np.zeros(17))
    results = {
        "planner.patch_128x18_ms": _median_ms(lambda: patch.act(image, rng), repeats),
        "planner.dense_ms": _median_ms(lambda: net.dense_scores(image), repeats),
        "planner.dense_policy_ms": _median_ms(lambda: dense.act(image, rng), repeats),
        "classifier.vote_17_ms": _median_ms(lambda: patch.predict_rewards(image, *votes),
                                            repeats),
        "learner.update_batch64_ms": _median_ms(lambda: learner.update(1), repeats),
    }
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    results = run(args.threads, args.repeats)
    for key, value in results.items():
        log.info("%s: %.1f ms (median of %d, %d threads)", key, value, args.repeats,
                 args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "learning_benchmark.json").write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
