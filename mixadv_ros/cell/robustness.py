"""Ground-truth grasp-robustness maps (paper Fig. 3).

For every grid point (every ``grid_step`` pixels of the state image) the cell attempts
``trials`` grasps at random orientations; each lifted object receives a random force in
one of the four directions. Scores: 0 failed to grip, 0.5 gripped but lost to the
force, 1 gripped and withstood it. The per-point mean is interpolated to every pixel.
Grid points are shared out to worker processes; each point has its own seed, so the
map does not depend on the number of workers. A trial whose hand cannot touch the object
(``RobotCell.grasp_can_touch_object``, a geometric guarantee) is scored 0 without being
simulated: about four in five grid points are that far from the object, and the map is
the same as with every trial simulated (``MapConfig.skip_out_of_reach=False``; tested).
"""

from __future__ import annotations

import argparse
import logging
import math
import multiprocessing as mp
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from mixadv_ros.cell.cell import CellConfig, ObjectPose, RobotCell, SimulationError
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.cell.settings import load_cell_settings

log = logging.getLogger(__name__)

SCORE_FAILED, SCORE_SNATCHED, SCORE_HELD = 0.0, 0.5, 1.0


@dataclass(frozen=True)
class MapConfig:
    """What a ground-truth map samples."""

    grid_step: int = 10  # pixels between grid points (paper: 10 px of a 285 px image)
    trials: int = 50  # grasps at random orientations per grid point (paper: 50)
    forces: ForceRange = field(default_factory=ForceRange)
    seed: int = 0
    # Score 0 without simulating a trial whose hand cannot touch the object
    # (RobotCell.grasp_can_touch_object: a geometric guarantee, so the map is the same).
    skip_out_of_reach: bool = True

    def __post_init__(self) -> None:
        if self.grid_step < 1:
            raise ValueError(f"grid_step must be >= 1 pixel, got {self.grid_step}")
        if self.trials < 1:
            raise ValueError(f"trials must be >= 1, got {self.trials}")


@dataclass
class RobustnessMap:
    """A ground-truth map: per-grid-point mean scores and the interpolated image."""

    object_name: str
    pose: ObjectPose
    grid_u: np.ndarray  # pixel columns of the grid points
    grid_v: np.ndarray  # pixel rows of the grid points
    grid_scores: np.ndarray  # (len(grid_v), len(grid_u)) mean score per point
    dense: np.ndarray  # (H, W) interpolated to every pixel
    invalid_trials: int  # trials dropped because MuJoCo went unstable
    seconds: float
    skipped_trials: int = 0  # scored 0 unsimulated: the hand could not touch the object

    def save(self, out_dir: Path, image: np.ndarray | None = None) -> dict[str, Path]:
        """Write ``<object>_map.npz`` and, with ``image``, a heatmap PNG over it."""
        import cv2

        out_dir.mkdir(parents=True, exist_ok=True)
        paths = {"npz": out_dir / f"{self.object_name}_map.npz"}
        np.savez_compressed(
            paths["npz"], grid_u=self.grid_u, grid_v=self.grid_v, grid_scores=self.grid_scores,
            dense=self.dense, pose=np.array([self.pose.x, self.pose.y, self.pose.yaw]),
        )
        if image is not None:
            paths["png"] = out_dir / f"{self.object_name}_map.png"
            cv2.imwrite(str(paths["png"]), heatmap_overlay(image, self.dense)[:, :, ::-1])
        return paths


def heatmap_overlay(image: np.ndarray, scores: np.ndarray, alpha: float = 0.55) -> np.ndarray:
    """Blend a 0..1 score field (viridis: yellow = robust) over an RGB image."""
    import cv2

    heat = cv2.applyColorMap(np.uint8(np.clip(scores, 0, 1) * 255), cv2.COLORMAP_VIRIDIS)
    heat = heat[:, :, ::-1].astype(np.float32)
    return np.uint8((1 - alpha) * image.astype(np.float32) + alpha * heat)


def score_grasp(cell: RobotCell, obj: str, pose: ObjectPose, u: float, v: float, theta: float,
                forces: ForceRange, rng: np.random.Generator, force_scale: float,
                reset: bool = True) -> float:
    """One trial of the paper's robustness score: 0, 0.5 or 1 (``reset=False``: the cell
    was just reset to ``obj`` at ``pose`` and nothing has happened since)."""
    if reset:
        cell.reset(obj, pose=pose)
    outcome = cell.grasp(u, v, theta)
    if not outcome.pre_success:
        return SCORE_FAILED
    return score_push(cell, forces, rng, force_scale)


def score_push(cell: RobotCell, forces: ForceRange, rng: np.random.Generator,
               force_scale: float) -> float:
    """The rest of a trial on a lifted object: one random force, 1 if held, 0.5 if not."""
    direction, magnitude = forces.sample(rng, force_scale)
    return SCORE_HELD if cell.perturb(direction, magnitude).withstood else SCORE_SNATCHED


# Worker state: one cell per process, built once by the pool initialiser.
_WORKER: dict = {}


def _init_worker(obj: str, cell_config: CellConfig) -> None:
    _WORKER["cell"] = RobotCell(cell_config, render=False)
    _WORKER["object"] = obj
    _WORKER["scale"] = resolve_object(obj).force_scale


def _score_point(task: tuple[int, float, float, ObjectPose, MapConfig, np.random.SeedSequence]
                 ) -> tuple[int, float, int, int]:
    index, u, v, pose, config, seed_seq = task
    cell, obj, scale = _WORKER["cell"], _WORKER["object"], _WORKER["scale"]
    rng = np.random.default_rng(seed_seq)
    scores, invalid, skipped = [], 0, 0
    rested = False  # the cell is at its reset state (the object at rest at pose)
    for _ in range(config.trials):
        theta = float(rng.uniform(0.0, math.pi))
        if config.skip_out_of_reach:
            if not rested:
                cell.reset(obj, pose=pose)
                rested = True
            if not cell.grasp_can_touch_object(u, v, theta):
                scores.append(SCORE_FAILED)  # it would miss: no force is drawn either
                skipped += 1
                continue
        try:
            scores.append(score_grasp(cell, obj, pose, u, v, theta, config.forces, rng, scale,
                                      reset=not rested))
        except SimulationError:
            invalid += 1
        rested = False
    return index, float(np.mean(scores)) if scores else 0.0, invalid, skipped


def compute_map(obj: str, pose: ObjectPose | None = None,
                config: MapConfig | None = None, cell_config: CellConfig | None = None,
                workers: int | None = None, progress: bool = True) -> RobustnessMap:
    """Compute the ground-truth robustness map of ``obj`` at ``pose``.

    Parameters
    ----------
    workers:
        Processes to use (default: every CPU core).
    """
    from tqdm import tqdm

    pose = pose or ObjectPose(0.0, 0.0, 0.0, 0.0)
    config = config or MapConfig()
    cell_config = cell_config or CellConfig()
    resolve_object(obj)  # fail early, with a clear message, on an unknown object
    size = cell_config.image_size
    grid_u = np.arange(0, size, config.grid_step, dtype=float)
    grid_v = np.arange(0, size, config.grid_step, dtype=float)
    seeds = np.random.SeedSequence(config.seed).spawn(len(grid_u) * len(grid_v))
    tasks = [
        (i * len(grid_u) + j, u, v, pose, config, seeds[i * len(grid_u) + j])
        for i, v in enumerate(grid_v) for j, u in enumerate(grid_u)
    ]
    workers = workers or os.cpu_count() or 1
    scores = np.zeros(len(tasks))
    invalid = skipped = 0
    start = time.perf_counter()
    def collect(results) -> None:
        nonlocal invalid, skipped
        for index, score, bad, unsimulated in tqdm(results, total=len(tasks),
                                                   disable=not progress,
                                                   desc=f"robustness map {obj}", unit="pt"):
            scores[index] = score
            invalid += bad
            skipped += unsimulated

    if workers == 1:  # in this process (also from inside a worker of another pool)
        _init_worker(obj, cell_config)
        collect(map(_score_point, tasks))
    else:
        ctx = mp.get_context("fork")
        with ctx.Pool(workers, initializer=_init_worker, initargs=(obj, cell_config)) as pool:
            collect(pool.imap_unordered(_score_point, tasks, chunksize=4))
    grid_scores = scores.reshape(len(grid_v), len(grid_u))
    return RobustnessMap(
        object_name=Path(str(obj)).stem, pose=pose, grid_u=grid_u, grid_v=grid_v,
        grid_scores=grid_scores, dense=interpolate_grid(grid_u, grid_v, grid_scores, size),
        invalid_trials=invalid, seconds=time.perf_counter() - start, skipped_trials=skipped,
    )


def interpolate_grid(grid_u: np.ndarray, grid_v: np.ndarray, grid_scores: np.ndarray,
                     size: int) -> np.ndarray:
    """Bilinear interpolation of grid scores to every pixel of a ``size``² image
    (pixels beyond the last grid point take the nearest grid value)."""
    from scipy.interpolate import RegularGridInterpolator

    interp = RegularGridInterpolator((grid_v, grid_u), grid_scores, method="linear")
    vv, uu = np.meshgrid(np.arange(size, dtype=float), np.arange(size, dtype=float), indexing="ij")
    points = np.stack([np.clip(vv, grid_v[0], grid_v[-1]), np.clip(uu, grid_u[0], grid_u[-1])], -1)
    return interp(points)


def main(argv: list[str] | None = None) -> int:
    """Command line: compute and save a ground-truth robustness map."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", default="bottle", help="built-in object name or MJCF path")
    parser.add_argument("--x", type=float, default=0.0, help="object x on the table, m")
    parser.add_argument("--y", type=float, default=0.0, help="object y on the table, m")
    parser.add_argument("--yaw", type=float, default=0.0, help="object yaw, degrees")
    parser.add_argument("--grid-step", type=int, default=MapConfig.grid_step)
    parser.add_argument("--trials", type=int, default=MapConfig.trials)
    parser.add_argument("--config", type=Path, default=None,
                        help="cell YAML (default: the installed config/cell.yaml)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=None, help="default: all cores")
    parser.add_argument("--out", type=Path, default=Path("out/maps"))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    cell_config, forces = load_cell_settings(args.config)
    config = MapConfig(args.grid_step, args.trials, forces, args.seed)
    pose = ObjectPose(args.x, args.y, 0.0, math.radians(args.yaw))
    result = compute_map(args.object, pose, config, cell_config, workers=args.workers)
    cell = RobotCell(cell_config, render=True)
    image = cell.reset(args.object, pose=pose)
    cell.close()
    paths = result.save(args.out, image)
    log.info("map of %s: %d x %d points x %d trials in %.1f s (%d invalid trials, %d out "
             "of reach), mean %.3f, max %.3f -> %s", result.object_name, len(result.grid_u),
             len(result.grid_v), config.trials, result.seconds, result.invalid_trials,
             result.skipped_trials,
             result.grid_scores.mean(), result.grid_scores.max(),
             ", ".join(str(p) for p in paths.values()))
    log.info("config: %s", asdict(config))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
