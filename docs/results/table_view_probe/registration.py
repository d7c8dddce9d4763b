"""How well the table-view vote's registration finds the held grasp on the table image.

    python docs/results/table_view_probe/registration.py bar bottle t_shape > registration.md

For random grasps on each object that lift it and hold through a force (the
collaborative agent's second hand and the adversarial agent in turn, seed 5):
``force_classifier.table_configurations`` against the simulator's true table
configuration (``RobotCell.held_grasp_on_table``) before and after the force.
"""

import math
import sys

import numpy as np

from mixadv_ros.cell.cell import CellConfig, RobotCell, lifted_magnification
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.experiment.episodes import apply_force
from mixadv_ros.experiment.probe import random_grasp
from mixadv_ros.learning.agents import make_agent
from mixadv_ros.learning.force_classifier import table_configurations

AGENTS = ("collaborative", "adversarial")


def check(obj: str, episodes: int = 60, seed: int = 5) -> list[tuple]:
    config = CellConfig()
    m = lifted_magnification(config)
    cell = RobotCell(config, render=True)
    rng = np.random.default_rng(seed)
    agents = {k: make_agent(k, ForceRange(), help_mode="reseat") for k in AGENTS}
    rows = []
    for k in range(episodes):
        kind = AGENTS[k % 2]
        image, *_, lifted = random_grasp(cell, obj, rng)
        if not lifted.pre_success:
            continue
        true_before = cell.held_grasp_on_table()
        force = agents[kind].act(rng, cell.lever_arm(), resolve_object(obj).force_scale)
        after = apply_force(cell, force)
        if not after.withstood:
            continue
        true_after = cell.held_grasp_on_table()
        before, moved = table_configurations(image, lifted.image, after.image,
                                             lifted.held_configuration,
                                             after.held_configuration, m)
        true_motion = np.subtract(true_after[:2], true_before[:2])
        motion = np.subtract(moved[:2], before[:2])
        turn = (before.theta - true_before.theta + math.pi / 2) % math.pi - math.pi / 2
        rows.append((kind, math.dist(before[:2], true_before[:2]),
                     math.dist(moved[:2], true_after[:2]), float(np.linalg.norm(true_motion)),
                     float(np.linalg.norm(motion - true_motion)), abs(math.degrees(turn))))
    cell.close()
    return rows


def main(objects: list[str]) -> None:
    print("| object | agent | held grasps | error before px (median) | error after px | "
          "true in-hand motion px | error of the motion px (median, 90th pct.) | "
          "angle error deg |")
    print("|---|---|---|---|---|---|---|---|")
    for obj in objects:
        rows = check(obj)
        for kind in AGENTS:
            r = np.array([row[1:] for row in rows if row[0] == kind])
            if not len(r):
                continue
            print(f"| {obj} | {kind} | {len(r)} | {np.median(r[:, 0]):.1f} | "
                  f"{np.median(r[:, 1]):.1f} | {np.median(r[:, 2]):.1f} | "
                  f"{np.median(r[:, 3]):.1f}, {np.quantile(r[:, 3], 0.9):.1f} | "
                  f"{np.median(r[:, 4]):.1f} |")


if __name__ == "__main__":
    main(sys.argv[1:] or ["bar", "bottle", "t_shape"])
