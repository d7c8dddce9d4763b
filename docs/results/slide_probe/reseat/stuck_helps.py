"""Where the second hand's help does not move the object (issue 7, item 3).

    python docs/results/slide_probe/reseat/stuck_helps.py [--grasps 20]

1. From the help_cap 0.9 runs' per-force CSVs (`../../paper_person_reseat_factored_cap09/`,
   mixed learner, helps the object survived on grasps with a lever arm >= 4 cm): the
   share that moved the grasp less than 5 px on the object, per object and seed set.
2. On ``--grasps`` lifted random grasps per object (reset pose, lever arm >= 4 cm, seed
   1): the lever arm, its part along the fingers' closing axis (the grasp site's x axis,
   which a slide cannot take in without pushing the object into a finger), the lever arm
   after ``RobotCell.reseat`` and the share of grasps whose lever arm shrank by less
   than 1 cm.
"""

import argparse
import math
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd

from mixadv_ros.cell.cell import ObjectPose, RobotCell
from mixadv_ros.cell.objects import PAPER_OBJECTS
from mixadv_ros.learning.policy import foreground_mask

RUNS = Path(__file__).resolve().parents[2] / "paper_person_reseat_factored_cap09"


def from_runs() -> None:
    print("| object | seeds | fragile-grasp helps held | moved < 5 px |\n|---|---|---|---|")
    for folder, seeds in (("rows", "0–2"), ("rows_seeds345", "3–5"), ("rows_rest", "0–2")):
        forces = pd.read_csv(RUNS / folder / "classification.csv.gz")
        helps = forces[(forces.learner == "mixed") & (forces.intent == "collaborative")
                       & ~forces.snatched.astype(bool) & (forces.lever_arm_cm >= 4)]
        for obj, rows in helps.groupby("object"):
            print(f"| {obj} | {seeds} | {len(rows)} | {(rows.displacement_px < 5).mean():.2f} |")


def probe(obj: str, grasps: int) -> str:
    cell, rng = RobotCell(render=True), np.random.default_rng(1)
    rows = []
    while len(rows) < grasps:
        image = cell.reset(obj, pose=ObjectPose(0.0, 0.0, 0.0, 0.0))
        ys, xs = np.nonzero(foreground_mask(image))
        k = int(rng.integers(len(xs)))
        if not cell.grasp(float(xs[k]), float(ys[k]), float(rng.uniform(0, math.pi))).pre_success:
            continue
        arm = cell.lever_arm()
        if np.hypot(*arm) < 0.04:
            continue
        site = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_SITE, "grasp_centre")
        closing = cell.data.site_xmat[site].reshape(3, 3)[:2, 0]
        along = abs(float(arm @ (closing / np.linalg.norm(closing))))
        outcome = cell.reseat()
        after = np.hypot(*cell.lever_arm()) if outcome.withstood else np.nan
        rows.append((np.hypot(*arm), along, after))
    cell.close()
    r = 100 * np.array(rows)
    return (f"| {obj} | {len(rows)} | {r[:, 0].mean():.2f} | {r[:, 1].mean():.2f} | "
            f"{np.nanmean(r[:, 2]):.2f} | {np.mean(r[:, 0] - r[:, 2] < 1):.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=20)
    args = parser.parse_args()
    from_runs()
    print("\n| object | grasps | lever arm (cm) | along the closing axis (cm) | after the "
          "reseat (cm) | shrank < 1 cm |\n|---|---|---|---|---|---|")
    for obj in PAPER_OBJECTS:
        print(probe(obj, args.grasps))


if __name__ == "__main__":
    main()
