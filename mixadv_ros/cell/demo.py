"""The cell's main job: render the five objects from the top camera and compute a
ground-truth robustness map, into an output folder."""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path

import numpy as np

from mixadv_ros.cell.cell import CellConfig, ObjectPose, RobotCell
from mixadv_ros.cell.objects import PAPER_OBJECTS
from mixadv_ros.cell.robustness import MapConfig, compute_map
from mixadv_ros.cell.settings import load_cell_settings

log = logging.getLogger(__name__)


def render_objects(out_dir: Path, seed: int, config: CellConfig | None = None) -> Path:
    """Write ``<object>.png`` for each paper object at a seeded random pose and a
    contact sheet ``objects.png`` of all five."""
    import cv2

    out_dir.mkdir(parents=True, exist_ok=True)
    cell = RobotCell(config, render=True)
    rng = np.random.default_rng(seed)
    images = []
    for name in PAPER_OBJECTS:
        image = cell.reset(name, seed=rng)
        cv2.imwrite(str(out_dir / f"{name}.png"), image[:, :, ::-1])
        pose = cell.initial_pose
        log.info("%-9s at x=%+.3f m y=%+.3f m yaw=%+.1f deg, mass %.3f kg", name, pose.x, pose.y,
                 math.degrees(pose.yaw), cell.model.body_mass[cell.model.nbody - 1])
        images.append(image)
    cell.close()
    sheet = out_dir / "objects.png"
    cv2.imwrite(str(sheet), np.concatenate(images, axis=1)[:, :, ::-1])
    return sheet


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/cell"))
    parser.add_argument("--object", default="bottle", help="object of the robustness map")
    parser.add_argument("--grid-step", type=int, default=MapConfig.grid_step)
    parser.add_argument("--trials", type=int, default=MapConfig.trials)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=None, help="default: all cores")
    parser.add_argument("--config", type=Path, default=None,
                        help="cell YAML (default: the installed config/cell.yaml)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    cell_config, forces = load_cell_settings(args.config)

    sheet = render_objects(args.out, args.seed, cell_config)
    log.info("top-camera images -> %s", sheet)
    pose = ObjectPose(0.0, 0.0, 0.0, 0.0)
    config = MapConfig(args.grid_step, args.trials, forces, args.seed)
    result = compute_map(args.object, pose, config, cell_config, workers=args.workers)
    cell = RobotCell(cell_config, render=True)
    paths = result.save(args.out, cell.reset(args.object, pose=pose))
    cell.close()
    log.info("ground-truth robustness map of %s (%d x %d points x %d grasps) in %.1f s: "
             "mean %.3f, max %.3f -> %s", args.object, len(result.grid_u), len(result.grid_v),
             args.trials, result.seconds, result.grid_scores.mean(), result.grid_scores.max(),
             ", ".join(str(p) for p in paths.values()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
