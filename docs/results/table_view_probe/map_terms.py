"""What the CNN's predicted reward on the table view ranks: grasps that lift the object,
or lifted grasps that hold against a force?

    python docs/results/table_view_probe/map_terms.py OBJECT WEIGHTS... > OBJECT.md

For ``--grasps`` random grasps on the object (centre uniform on its foreground pixels,
angle uniform; a fresh random object pose each, seed 11) the simulator plays the grasp
and, if it lifts the object, one random force of the object's own training scale
(``ForceRange().sample``, as ``cell.robustness.score_push``). The outcomes do not depend on
the weights, so every weights file is scored on the same trials: the area under the ROC
curve of R(s, a) for "lifted" against "not lifted" (all grasps), and for "held" against
"snatched" (lifted grasps only); 0.5 is chance. And, on the lifted grasps, the rank
correlation of R with the grasp's in-hand robustness (``episodes.in_hand_robustness``:
the paper's score, 0.5 snatched / 1 held, over ``--trials`` random forces from the held
state, before the single force above); 0 is no information. ``--output hold`` (or
``lift``) scores a factored net's P(hold | lift) (P(lift)) in place of R.
"""

import argparse
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from mixadv_ros.cell.cell import CellConfig, RobotCell
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.experiment.episodes import in_hand_robustness
from mixadv_ros.experiment.probe import random_grasp
from mixadv_ros.learning.checkpoints import load_checkpoint
from mixadv_ros.learning.grasp_net import NET_OUTPUTS, GraspNet
from mixadv_ros.learning.policy import predict_rewards


def auc(scores: np.ndarray, positive: np.ndarray) -> float:
    """P(score of a positive > score of a negative), ties count half."""
    pos, neg = scores[positive], scores[~positive]
    if not len(pos) or not len(neg):
        return float("nan")
    greater = (pos[:, None] > neg[None, :]).mean()
    ties = (pos[:, None] == neg[None, :]).mean()
    return float(greater + 0.5 * ties)


def trials(obj: str, grasps: int, robustness_trials: int, seed: int = 11) -> list[tuple]:
    cell = RobotCell(CellConfig(), render=True)
    rng = np.random.default_rng(seed)
    forces, scale = ForceRange(), resolve_object(obj).force_scale
    out = []
    for _ in range(grasps):
        image, u, v, theta, outcome = random_grasp(cell, obj, rng)
        lifted = outcome.pre_success
        held, robustness = False, float("nan")
        if lifted:
            robustness = in_hand_robustness(cell, forces, scale, robustness_trials,
                                            int(rng.integers(2**31)))
            direction, magnitude = forces.sample(rng, scale)
            held = cell.perturb(direction, magnitude).withstood
        out.append((image, u, v, theta, lifted, held, robustness))
    cell.close()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("object")
    parser.add_argument("weights", nargs="+", type=Path)
    parser.add_argument("--grasps", type=int, default=300)
    parser.add_argument("--trials", type=int, default=8)
    parser.add_argument("--output", choices=NET_OUTPUTS, default="reward",
                        help="the net's output to score (hold, lift: a factored net's)")
    args = parser.parse_args()
    rows = trials(args.object, args.grasps, args.trials)
    lifted = np.array([r[4] for r in rows])
    held = np.array([r[5] for r in rows])
    robustness = np.array([r[6] for r in rows])
    print(f"{args.object}: {len(rows)} random grasps, {lifted.sum()} lifted, "
          f"{held.sum()} held against the force ({held.sum() / max(1, lifted.sum()):.2f} "
          "of the lifted)" + ("" if args.output == "reward" else
                              f"; R here is the net's {args.output} output") + "\n")
    print("| weights | AUC of R: lifted vs not | AUC of R: held vs snatched (lifted only) | "
          f"rank corr. of R with in-hand robustness ({args.trials} forces; lifted only) |")
    print("|---|---|---|---|")
    for path in args.weights:
        checkpoint = load_checkpoint(path)
        net = GraspNet(checkpoint.config)
        net.load_state_dict(checkpoint.state_dict)
        net.eval()
        r = np.array([float(predict_rewards(net, img, np.array([u]), np.array([v]),
                                            np.array([t]), output=args.output)[0])
                      for img, u, v, t, *_ in rows])
        rho = spearmanr(r[lifted], robustness[lifted]).statistic
        print(f"| {path.name} | {auc(r, lifted):.2f} | {auc(r[lifted], held[lifted]):.2f} | "
              f"{rho:+.2f} |")


if __name__ == "__main__":
    main()
