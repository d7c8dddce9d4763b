"""What in Algorithm 1's rewards keeps the CNN from learning a grasp's robustness?

    python docs/results/label_probe/label_probe.py --object t_shape > t_shape.md

`../patch_probe/` fitted the CNN, supervised, to the in-hand robustness of lifted grasps
(the share of 8 random forces held) and found a 64 px patch ranks held-out T-shape and
bottle grasps at +0.81 / +0.63, while the nets that Algorithm 1 trains rank them at
+0.15 to +0.40 / +0.42 to +0.56. Algorithm 1's target differs from that fit in two ways:
each lifted grasp meets one force, not eight (its label is one Bernoulli draw of the
robustness), and the lifted grasps share one output with the failed ones (Eq. 4: failed
-1, snatched 0, held +1, i.e. targets 0 / 0.5 / 1). This probe fits the same CNN on the
same random grasps with each of seven targets, so each difference is measured alone:

- ``lifted, 8 forces``: lifted grasps only, target the share of the 8 forces held (the
  patch probe's fit);
- ``lifted, 1 force``: lifted grasps only, target 1 held / 0 snatched for the first of
  the 8 forces;
- ``Eq. 4, 1 force``: every grasp, Eq. 4's target with the first force (Algorithm 1's
  own target, as the baseline records every force);
- ``Eq. 4, 8 forces``: every grasp, failed 0, lifted 0.5 + 0.5 x share held;
- ``Eq. 2 alpha 2, 1 force``: every grasp, Eq. 2 with alpha = 2 (the largest that keeps r
  in [-1, 1]): failed and snatched both -1, held +1, i.e. targets 0 / 0 / 1 with the first
  force;
- ``R^R only``: every grasp, target 1 lifted / 0 failed, no force at all (the prior's
  target: how much of the robustness ranking the lift alone carries);
- ``two heads: hold`` and ``two heads: Eq. 4``: one net, one trunk, two sets of Na
  outputs: P(lift) learnt from every grasp, P(hold | lift) from the lifted ones (the
  first force); scored by the hold head, and by the Eq. 4 reward the two give,
  P(lift) (0.5 + 0.5 P(hold | lift)).

Data: ``--grasps`` random grasps (``probe.random_grasp``: centre uniform on the object's
foreground pixels, angle uniform, a fresh random pose each; seed 31, none of the patch
probe's), each lifted one met by ``--trials`` random forces of the object's training
scale, each from the same held state (snapshot, push, restore). The grasps are split
70 / 30 at random; every fit trains a fresh 64 px ``GraspNet`` (the protocol's; Adam as
``Learner``, mirror augmentation, float32) for ``--steps`` steps of batch 64 on the
training split's examples of its target, for net seeds 0 and 1, and is scored on the
held-out lifted grasps: the rank correlation of its output with their share held (the
same score for every fit). ``--save`` keeps the patches and outcomes (npz) to refit.
"""

import argparse
import time

import numpy as np
import torch
from scipy.stats import spearmanr

from mixadv_ros.cell.cell import CellConfig, RobotCell
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.cell.robustness import SCORE_HELD, score_push
from mixadv_ros.experiment.probe import random_grasp
from mixadv_ros.learning.algorithm import Learner, LearnerConfig
from mixadv_ros.learning.grasp_net import (
    GraspNet,
    GraspNetConfig,
    configure_cpu,
    extract_patches,
    nearest_angle_index,
)

PATCH = 64
NUM_ANGLES = GraspNetConfig().num_angles


def collect(obj: str, grasps: int, trials: int, seed: int = 31) -> dict[str, np.ndarray]:
    """Patches, angle bins, lifted flags and each force's outcome (held) of random grasps."""
    cell = RobotCell(CellConfig(), render=True)
    rng = np.random.default_rng(seed)
    forces, scale = ForceRange(), resolve_object(obj).force_scale
    patches, angles, lifted, held = [], [], [], []
    for _ in range(grasps):
        image, u, v, theta, outcome = random_grasp(cell, obj, rng)
        patches.append(extract_patches(image, np.array([[u, v]]), PATCH)[0])
        angles.append(int(nearest_angle_index(theta, NUM_ANGLES)))
        lifted.append(bool(outcome.pre_success))
        outcomes = np.zeros(trials, dtype=bool)
        if outcome.pre_success:
            now = cell.snapshot()
            force_rng = np.random.default_rng(int(rng.integers(2**31)))
            for k in range(trials):
                cell.restore(now)
                outcomes[k] = score_push(cell, forces, force_rng, scale) == SCORE_HELD
            cell.restore(now)
        held.append(outcomes)
    cell.close()
    return {"patches": np.stack(patches), "angles": np.array(angles),
            "lifted": np.array(lifted), "held": np.stack(held)}


def targets(data: dict[str, np.ndarray], scheme: str) -> tuple[np.ndarray, np.ndarray]:
    """(indices of the grasps the scheme trains on, their targets in [0, 1])."""
    lifted, held = data["lifted"], data["held"]
    share, first = held.mean(axis=1), held[:, 0].astype(float)
    if scheme == "lifted, 8 forces":
        return np.flatnonzero(lifted), share[lifted]
    if scheme == "lifted, 1 force":
        return np.flatnonzero(lifted), first[lifted]
    everyone = np.arange(len(lifted))
    if scheme == "Eq. 4, 1 force":
        return everyone, np.where(lifted, 0.5 + 0.5 * first, 0.0)
    if scheme == "Eq. 4, 8 forces":
        return everyone, np.where(lifted, 0.5 + 0.5 * share, 0.0)
    if scheme == "Eq. 2 alpha 2, 1 force":
        return everyone, np.where(lifted, first, 0.0)
    if scheme == "R^R only":
        return everyone, lifted.astype(float)
    raise ValueError(f"unknown scheme {scheme!r}")


SCHEMES = ("lifted, 8 forces", "lifted, 1 force", "Eq. 4, 1 force", "Eq. 4, 8 forces",
           "Eq. 2 alpha 2, 1 force", "R^R only")


def fit_two_heads(data: dict[str, np.ndarray], train: np.ndarray, test: np.ndarray,
                  steps: int, seed: int) -> tuple[float, float]:
    """The package's factored net (GraspNetConfig.reward_model "factored"; bins
    0..Na-1 P(lift), Na..2Na-1 P(hold | lift), each mirrored within itself). Its rows in
    the tables were computed before the package had it, with a subclass of Learner over a
    net of 2 Na outputs: the same layers, initialisation, examples and augmentation (the
    two gave equal logits after 20 training steps on random patches)."""
    torch.manual_seed(seed)
    net = GraspNet(GraspNetConfig(patch_size=PATCH, reward_model="factored"))
    learner = Learner(net, LearnerConfig(seed=seed, update_precision="float32"))
    lifted, first = data["lifted"], data["held"][:, 0]
    for k in train:
        angle = int(data["angles"][k])
        learner.data.add(data["patches"][k], angle, float(lifted[k]))
        if lifted[k]:
            learner.data.add(data["patches"][k], NUM_ANGLES + angle, float(first[k]))
    learner.update(steps)
    scored = test[lifted[test]]
    rows, angle = np.arange(len(scored)), data["angles"][scored]
    p_lift = net.predict(data["patches"][scored], output="lift")[rows, angle]
    p_hold = net.predict(data["patches"][scored], output="hold")[rows, angle]
    share = data["held"][scored].mean(axis=1)
    return (float(spearmanr(p_hold, share).statistic),
            float(spearmanr(p_lift * (0.5 + 0.5 * p_hold), share).statistic))


def fit(data: dict[str, np.ndarray], train: np.ndarray, test: np.ndarray, scheme: str,
        steps: int, seed: int) -> float:
    torch.manual_seed(seed)
    net = GraspNet(GraspNetConfig(patch_size=PATCH))
    learner = Learner(net, LearnerConfig(seed=seed, update_precision="float32"))
    index, target = targets(data, scheme)
    keep = np.isin(index, train)
    for k, t in zip(index[keep], target[keep], strict=True):
        learner.data.add(data["patches"][k], int(data["angles"][k]), float(t))
    learner.update(steps)
    scored = test[data["lifted"][test]]
    p = net.predict(data["patches"][scored])[np.arange(len(scored)), data["angles"][scored]]
    return float(spearmanr(p, data["held"][scored].mean(axis=1)).statistic)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="t_shape")
    parser.add_argument("--grasps", type=int, default=2000)
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--save", default=None, help="npz file for the collected data")
    parser.add_argument("--load", default=None, help="npz file of an earlier collection")
    parser.add_argument("--schemes", nargs="+", default=list(SCHEMES),
                        choices=(*SCHEMES, "two heads"))
    args = parser.parse_args()
    configure_cpu(1)
    start = time.perf_counter()
    if args.load:
        data = dict(np.load(args.load))
    else:
        data = collect(args.object, args.grasps, args.trials)
        if args.save:
            np.savez_compressed(args.save, **data)
    split = np.random.default_rng(0).permutation(len(data["lifted"]))
    cut = int(0.7 * len(split))
    train, test = split[:cut], split[cut:]
    lifted, share = data["lifted"], data["held"].mean(axis=1)
    print(f"# Label probe: {args.object}\n")
    print(f"{len(lifted)} random grasps ({len(train)} train, {len(test)} held out), "
          f"{lifted.sum()} lifted ({lifted[test].sum()} held out); {data['held'].shape[1]} "
          f"forces per lifted grasp, share held: mean {share[lifted].mean():.2f}, sd "
          f"{share[lifted].std():.2f}; {args.steps} steps of batch 64, net seeds "
          f"0-{args.seeds - 1}. Data in {time.perf_counter() - start:.0f} s.\n")
    print("| target | trains on | rank corr. with held-out in-hand robustness |")
    print("|---|---|---|")
    for scheme in args.schemes:
        t = time.perf_counter()
        if scheme == "two heads":
            pairs = [fit_two_heads(data, train, test, args.steps, s) for s in range(args.seeds)]
            for name, column in (("two heads: hold", 0), ("two heads: Eq. 4", 1)):
                print(f"| {name} | {len(train)} grasps (+ their lifted ones) | "
                      + ", ".join(f"{p[column]:+.2f}" for p in pairs)
                      + f" (net seeds; {time.perf_counter() - t:.0f} s) |", flush=True)
            continue
        index, _ = targets(data, scheme)
        rhos = [fit(data, train, test, scheme, args.steps, s) for s in range(args.seeds)]
        print(f"| {scheme} | {np.isin(index, train).sum()} grasps | "
              + ", ".join(f"{r:+.2f}" for r in rhos)
              + f" (net seeds; {time.perf_counter() - t:.0f} s) |", flush=True)


if __name__ == "__main__":
    main()
