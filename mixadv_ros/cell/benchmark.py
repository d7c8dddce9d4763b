"""Benchmark of the robot cell: grasp episodes per second per core, with and without
rendering, the CPU cost of one ground-truth label configuration (full trials against the
snapshot path the protocol uses), and the wall time of one paper-size ground-truth map.

Run with ``make bench`` (or ``python -m mixadv_ros.cell.benchmark``); the README quotes
its output.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import time
from pathlib import Path

import numpy as np

from mixadv_ros.cell.cell import ObjectPose, RobotCell
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import PAPER_OBJECTS, resolve_object
from mixadv_ros.cell.robustness import MapConfig, compute_map

log = logging.getLogger(__name__)


def episodes_per_second(render: bool, episodes: int, seed: int = 0) -> dict[str, float]:
    """Run full episodes (reset at a random pose, a random grasp over the object's
    footprint, and a random force if it lifted) on one core, cycling the five objects."""
    cell = RobotCell(render=render)
    rng = np.random.default_rng(seed)
    forces = ForceRange()
    lifted = 0
    per_outcome: dict[bool, list[float]] = {True: [], False: []}
    start = time.perf_counter()
    for k in range(episodes):
        t0 = time.perf_counter()
        obj = PAPER_OBJECTS[k % len(PAPER_OBJECTS)]
        cell.reset(obj, seed=rng)
        pose = cell.initial_pose
        dx, dy = rng.uniform(-0.06, 0.06, size=2)
        u, v = cell.camera.world_to_pixel(pose.x + dx, pose.y + dy, cell.config.grasp_plane)
        outcome = cell.grasp(u, v, float(rng.uniform(0, math.pi)))
        if outcome.pre_success:
            lifted += 1
            cell.perturb(*forces.sample(rng, resolve_object(obj).force_scale))
        per_outcome[outcome.pre_success].append(time.perf_counter() - t0)
    seconds = time.perf_counter() - start
    cell.close()
    lifted_s = float(np.mean(per_outcome[True])) if per_outcome[True] else float("nan")
    failed_s = float(np.mean(per_outcome[False])) if per_outcome[False] else float("nan")
    return {"episodes": episodes, "seconds": seconds, "episodes_per_s": episodes / seconds,
            "lift_fraction": lifted / episodes, "lifted_episodes_per_s": 1.0 / lifted_s,
            "failed_episodes_per_s": 1.0 / failed_s}


def map_skip_cost(obj: str = "bar", trials: int = 4) -> dict[str, object]:
    """CPU s of one ground-truth map (the paper's 10 px grid, ``trials`` per point, one
    worker) with the out-of-reach trials skipped (the default) against every trial
    simulated; ``same`` says whether the two maps are equal."""
    config = MapConfig(trials=trials, seed=0)
    out: dict[str, object] = {"object": obj, "trials_per_point": trials}
    maps = {}
    for name, skip in (("skip", True), ("full", False)):
        start = time.process_time()
        maps[name] = compute_map(obj, ObjectPose(0.0, 0.0, 0.0, 0.0),
                                 dataclasses.replace(config, skip_out_of_reach=skip),
                                 workers=1, progress=False)
        out[f"{name}_cpu_s"] = time.process_time() - start
    out["skipped_trials"] = maps["skip"].skipped_trials
    out["trials"] = maps["skip"].grid_scores.size * trials
    out["speedup"] = out["full_cpu_s"] / out["skip_cpu_s"]
    out["same"] = bool(np.array_equal(maps["skip"].grid_scores, maps["full"].grid_scores))
    return out


def label_cost(configurations: int = 12, trials: int = 6, obj: str = "bar",
               scale: float = 1.6, seed: int = 3) -> dict[str, float]:
    """CPU ms per ground-truth configuration (``trials`` pushes on one grasp): every trial
    simulated in full (``robustness.score_grasp``) against the protocol's
    ``configuration_robustness`` (grasp once, restore before each push). Both must give
    the same scores; ``same`` says whether they did."""
    from mixadv_ros.cell.camera import GraspPose
    from mixadv_ros.cell.robustness import score_grasp
    from mixadv_ros.experiment.episodes import configuration_robustness, lifting_object_grasps

    cell, judge = RobotCell(render=True), RobotCell(render=False)
    pose = ObjectPose(0.0, 0.0, 0.0, 0.0)
    grasps = lifting_object_grasps(cell, obj, pose, np.random.default_rng(seed),
                                   configurations)
    cell.reset(obj, pose=pose)
    start = time.process_time()
    fast = [configuration_robustness(judge, obj, cell, GraspPose(*g), ForceRange(), scale,
                                     trials, seed) for g in grasps]
    fast_s = time.process_time() - start
    start = time.process_time()
    full = []
    for g in grasps:
        trial_rng = np.random.default_rng(seed)
        full.append(float(np.mean([score_grasp(judge, obj, pose, *g, ForceRange(), trial_rng,
                                               scale) for _ in range(trials)])))
    full_s = time.process_time() - start
    cell.close()
    judge.close()
    return {"full_ms": 1000 * full_s / configurations,
            "snapshot_ms": 1000 * fast_s / configurations,
            "speedup": full_s / fast_s, "same": fast == full}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--rendered-episodes", type=int, default=200)
    parser.add_argument("--map-object", default="bottle")
    parser.add_argument("--skip-map", action="store_true")
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    results = {"cpu_cores": os.cpu_count()}
    results["cell.no_render"] = episodes_per_second(False, args.episodes)
    r = results["cell.no_render"]
    log.info("cell.no_render: %.1f episodes/s on one core (%d episodes, %.0f %% lifted); "
             "%.1f/s for episodes that lift and take a force, %.1f/s for failed grasps",
             r["episodes_per_s"], args.episodes, 100 * r["lift_fraction"],
             r["lifted_episodes_per_s"], r["failed_episodes_per_s"])
    results["cell.render"] = episodes_per_second(True, args.rendered_episodes)
    log.info("cell.render: %.1f episodes/s on one core (3 images of %d px per episode)",
             results["cell.render"]["episodes_per_s"], RobotCell().config.image_size)
    results["label"] = r = label_cost()
    log.info("label: one 6-trial ground-truth configuration (bar) %.0f ms CPU with every "
             "trial in full, %.0f ms with the snapshot (%.2fx; same scores: %s)",
             r["full_ms"], r["snapshot_ms"], r["speedup"], r["same"])
    for obj in ("bar", "round_nut"):
        results[f"map.skip.{obj}"] = r = map_skip_cost(obj)
        log.info("map.skip: %s map, 4 trials per point, one worker: %.1f CPU s with the "
                 "%d of %d out-of-reach trials skipped, %.1f CPU s simulating all (%.2fx; "
                 "same map: %s)", r["object"], r["skip_cpu_s"], r["skipped_trials"],
                 r["trials"], r["full_cpu_s"], r["speedup"], r["same"])
    if not args.skip_map:
        config = MapConfig()
        result = compute_map(args.map_object, ObjectPose(0.0, 0.0, 0.0, 0.0), config)
        grasps = len(result.grid_u) * len(result.grid_v) * config.trials
        results["map.paper_size"] = {"object": args.map_object, "grasps": grasps,
                                     "seconds": result.seconds, "workers": os.cpu_count()}
        log.info("map.paper_size: %s, %d grasps in %.1f s on %d cores", args.map_object, grasps,
                 result.seconds, os.cpu_count())
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "cell_benchmark.json").write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
