"""Does the table view ask the CNN about picking the object up, not about holding it?

    python docs/results/table_view_probe/pickup.py OBJECT EPISODES [WEIGHTS] > pickup_OBJECT.md

The table-view vote compares R(s, a) at the grasps on the table image s that hold the
object as s+ (before the force) and s++ (after it) show it held. R is learnt from
grasps picked up from the table: it also scores whether the fingers can close on the
object there and lift it. A help that slides the object towards its centre of mass
moves the held grasp to where holding is more robust; if that is also where a grasp
from the table fails (on a T-shape: near the junction of bar and stem), R falls
although the force helped.

For random grasps (centre uniform on the object's foreground, angle uniform, a fresh
random pose each; seed 5) that lift the object, the collaborative agent's second hand
(reseat) and the adversarial agent act in turn; for each force the object survives, the
simulator's true table configurations before and after the force
(``RobotCell.held_grasp_on_table``) are each grasped again from the table, at the same
object pose: did the pick-up succeed? With WEIGHTS, the net's R(s, a) at both too.
"""

import math
import sys
from pathlib import Path

import numpy as np

from mixadv_ros.cell.cell import CellConfig, RobotCell
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.experiment.episodes import apply_force
from mixadv_ros.learning.agents import make_agent
from mixadv_ros.learning.checkpoints import load_checkpoint
from mixadv_ros.learning.policy import foreground_mask, predict_rewards

AGENTS = ("collaborative", "adversarial")


def picked_up(cell: RobotCell, obj: str, pose_seed: int, reference: np.ndarray,
              grasp) -> bool | None:
    """A grasp at ``grasp`` from the table, the object at the pose of ``pose_seed``;
    None if the configuration leaves the image."""
    image = cell.reset(obj, seed=pose_seed)
    if not np.array_equal(image, reference):
        raise RuntimeError("reset with the same seed gave another scene")
    height, width = image.shape[:2]
    if not (0 <= grasp.u < width and 0 <= grasp.v < height):
        return None
    return bool(cell.grasp(grasp.u, grasp.v, grasp.theta).pre_success)


def run(obj: str, episodes: int, weights: str | None, seed: int = 5) -> list[tuple]:
    cell = RobotCell(CellConfig(), render=True)
    net = load_checkpoint(Path(weights)).build_net().eval() if weights else None
    rng = np.random.default_rng(seed)
    agents = {k: make_agent(k, ForceRange(), help_mode="reseat") for k in AGENTS}
    scale = resolve_object(obj).force_scale
    rows = []
    for k in range(episodes):
        kind = AGENTS[k % 2]
        pose_seed = int(rng.integers(2**31))
        image = cell.reset(obj, seed=pose_seed)
        ys, xs = np.nonzero(foreground_mask(image))
        i = rng.integers(len(xs))
        u, v, theta = float(xs[i]), float(ys[i]), float(rng.uniform(0, math.pi))
        if not cell.grasp(u, v, theta).pre_success:
            continue
        before = cell.held_grasp_on_table()
        force = agents[kind].act(rng, cell.lever_arm(), scale)
        if not apply_force(cell, force).withstood:
            continue
        after = cell.held_grasp_on_table()
        lift_before = picked_up(cell, obj, pose_seed, image, before)
        lift_after = picked_up(cell, obj, pose_seed, image, after)
        if lift_before is None or lift_after is None:
            continue
        r_before = r_after = math.nan
        if net is not None:
            r_before, r_after = predict_rewards(
                net, image, np.array([before.u, after.u]), np.array([before.v, after.v]),
                np.array([before.theta, after.theta]))
        rows.append((kind, lift_before, lift_after, float(r_before), float(r_after),
                     math.dist((before.u, before.v), (after.u, after.v))))
    cell.close()
    return rows


def main(obj: str, episodes: int, weights: str | None) -> None:
    rows = run(obj, episodes, weights)
    print(f"# Picking up at the held configurations: {obj}\n\n{episodes} random grasps, "
          f"seed 5; weights: {weights or 'none'}\n")
    print("| agent | held forces | lifted from the table at the configuration before | "
          "after | R before (mean) | R after (mean) | R after < R before | "
          "in-hand motion px (median) |")
    print("|---|---|---|---|---|---|---|---|")
    for kind in AGENTS:
        r = [row for row in rows if row[0] == kind]
        if not r:
            continue
        a = np.array([row[1:] for row in r], dtype=np.float64)
        print(f"| {kind} | {len(r)} | {a[:, 0].mean():.2f} | {a[:, 1].mean():.2f} | "
              f"{np.nanmean(a[:, 2]) if weights else math.nan:+.3f} | "
              f"{np.nanmean(a[:, 3]) if weights else math.nan:+.3f} | "
              f"{np.mean(a[:, 3] < a[:, 2]) if weights else math.nan:.2f} | "
              f"{np.median(a[:, 4]):.1f} |")
    if weights:
        print("\nR after − R before, by whether the pick-up at the configuration after the "
              "force succeeded (all held forces):\n")
        print("| lifted from the table after | forces | R after − R before (mean) |")
        print("|---|---|---|")
        for lifted in (True, False):
            d = [row[4] - row[3] for row in rows if row[2] is lifted]
            if d:
                print(f"| {'yes' if lifted else 'no'} | {len(d)} | {np.mean(d):+.3f} |")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3] if len(sys.argv) > 3 else None)
