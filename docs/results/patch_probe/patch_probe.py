"""Can the CNN's patch see what makes a lifted grasp robust?

    python docs/results/patch_probe/patch_probe.py --object bar --patches 64 128 > bar.md

The grasp CNN scores a grasp from the square patch of the table image s centred on it.
A bar is much longer than a 64 px patch (about 160 px on the 285 px image), and on the
bar what makes a lifted grasp robust is its lever arm (the distance to the centre of
mass): in the middle of the bar every patch shows the same straight segment. This probe
fits the CNN, supervised, to the in-hand robustness of lifted grasps and asks how well
it ranks grasps it did not see, for each patch size.

Data: ``--grasps`` random grasps (centre uniform on the object's foreground pixels, angle
uniform, a fresh random object pose each, seed 21); each lifted one is scored by
``episodes.in_hand_robustness`` (the paper's score over ``--trials`` random forces of the
object's own training scale, from the held state), the target being the share of
forces held. Lifted grasps are split 70 / 30 (train / held out) at random. Each patch
size trains a fresh ``GraspNet`` (the protocol's architecture; Adam as ``Learner``, the
binary cross-entropy of the grasp's angle output against the target, mirror
augmentation) for ``--steps`` steps of batch 64, for each of ``--seeds`` net seeds, and is
scored by the rank correlation of its prediction with the held-out robustness. The lever
arm's own rank correlation (minus the distance to the centre of mass, which the robot
cannot see from a patch) is printed beside it.
"""

import argparse
import time

import numpy as np
import torch
from scipy.stats import spearmanr

from mixadv_ros.cell.cell import CellConfig, RobotCell
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.experiment.episodes import in_hand_robustness
from mixadv_ros.experiment.probe import random_grasp
from mixadv_ros.learning.algorithm import Learner, LearnerConfig
from mixadv_ros.learning.benchmark import parse_patch
from mixadv_ros.learning.grasp_net import (
    GraspNet,
    GraspNetConfig,
    extract_patches,
    nearest_angle_index,
)
from mixadv_ros.learning.policy import predict_rewards


def collect(obj: str, grasps: int, trials: int, seed: int = 21) -> list[tuple]:
    cell = RobotCell(CellConfig(), render=True)
    rng = np.random.default_rng(seed)
    forces, scale = ForceRange(), resolve_object(obj).force_scale
    rows = []
    for _ in range(grasps):
        image, u, v, theta, outcome = random_grasp(cell, obj, rng)
        if not outcome.pre_success:
            continue
        lever = float(np.hypot(*cell.lever_arm()))
        score = in_hand_robustness(cell, forces, scale, trials, int(rng.integers(2**31)))
        rows.append((image, u, v, theta, lever, 2.0 * (score - 0.5)))  # share held
    cell.close()
    return rows


def fit(rows: list[tuple], train: np.ndarray, test: np.ndarray, config: GraspNetConfig,
        steps: int, seed: int) -> float:
    torch.manual_seed(seed)
    net = GraspNet(config)
    learner = Learner(net, LearnerConfig(seed=seed, update_precision="float32"))
    for k in train:
        image, u, v, theta, _, held = rows[k]
        p = extract_patches(image, np.array([[u, v]]), net.patch_size)[0]
        learner.data.add(p, nearest_angle_index(theta, net.num_angles), held)
    learner.update(steps)
    predicted = [float(predict_rewards(net, rows[k][0], np.array([rows[k][1]]),
                                       np.array([rows[k][2]]), np.array([rows[k][3]]))[0])
                 for k in test]
    return float(spearmanr(predicted, [rows[k][5] for k in test]).statistic)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="bar")
    parser.add_argument("--patches", nargs="+", default=["64", "128"],
                        help="patch sizes, px; P/K pools a P px patch by K before conv1 "
                             "(GraspNetConfig.input_pool), e.g. 128/2")
    parser.add_argument("--grasps", type=int, default=1200)
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--seeds", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    start = time.perf_counter()
    rows = collect(args.object, args.grasps, args.trials)
    split = np.random.default_rng(0).permutation(len(rows))
    cut = int(0.7 * len(rows))
    train, test = split[:cut], split[cut:]
    held = np.array([r[5] for r in rows])
    lever = np.array([r[4] for r in rows])
    print(f"# Patch probe: {args.object}\n")
    print(f"{args.grasps} random grasps, {len(rows)} lifted ({len(train)} train, {len(test)} "
          f"held out); in-hand robustness over {args.trials} forces: mean share held "
          f"{held.mean():.2f}, sd {held.std():.2f}; {args.steps} steps of batch 64, net "
          f"seeds 0-{args.seeds - 1}. Data in {time.perf_counter() - start:.0f} s.\n")
    print("| predictor | rank corr. with held-out in-hand robustness |")
    print("|---|---|")
    rho = spearmanr(-lever[test], held[test]).statistic
    print(f"| minus the lever arm (the simulator's; not in the image patch) | {rho:+.2f} |")
    for spec in args.patches:
        config = parse_patch(spec)
        patch, pool = config.patch_size, config.input_pool
        t = time.perf_counter()
        rhos = [fit(rows, train, test, config, args.steps, seed)
                for seed in range(args.seeds)]
        pooled = f", pooled {pool}x to {patch // pool} px" if pool > 1 else ""
        print(f"| CNN, {patch} px patch ({patch / 570 * 100:.1f} cm{pooled}) | "
              + ", ".join(f"{r:+.2f}" for r in rhos)
              + f" (seeds; {time.perf_counter() - t:.0f} s) |")


if __name__ == "__main__":
    main()
