"""The seeded study of issue 7: calibration of the test forces, the main comparison
under the person-like agent with the oracle ablations, and robust rate against the
helper's share (a figure the paper does not have).

Commands (each writes under ``--out``, default ``out/study``):

* ``calibrate``: per object, train the R^R prior (the study's prior sizes, calibration
  seed 100, never a study seed) and test it at a grid of test force scales; the scale
  at which the prior's robust rate crosses ``--target`` (linear interpolation between
  grid points) becomes the object's test force scale, written to
  ``config/experiment.yaml``. Only the prior is looked at, never a learner.
* ``measure``: one (object, seed, learner) branch at the study's sizes, to size the
  study to the time available (time by phase).
* ``run``: the study itself: ``main`` (person agent, every object, mixed and baseline,
  the oracle ablations on ``--ablation-objects``), and ``p_help_<p>`` (the mixed agent
  helping with probability p, mixed and baseline, on ``--p-help-objects``); all share
  the priors of each (object, seed). Reports per setting, the p_help figure and CSV.
* ``report``: the same reports from ``progress.json`` of a run that was stopped (whole
  (object, seed) pairs only).
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import multiprocessing as mp
import os
import re
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from mixadv_ros.cell.objects import PAPER_OBJECTS, resolve_object
from mixadv_ros.experiment.protocol import (
    CALIBRATION_FILE,
    ExperimentConfig,
    ExperimentRun,
    ResumeError,
    Setting,
    evaluate,
    load_test_force_scales,
    prior_job,
    read_progress,
    run_experiment,
    write_setting_report,
)
from mixadv_ros.experiment.stats import BASELINE, MIXED, seed_summary

log = logging.getLogger(__name__)

#: The study's sizes, reduced from the paper's (800 prior grasps / 600 updates, 100
#: iterations of which 25 shared, 5 x 98 tests) to fit 3 seeds x 5 objects x 4 learners
#: plus the p_help sweep into the time available on 2 cores; the report says so.
STUDY = ExperimentConfig(
    pretrain_episodes=400, pretrain_updates=300, iterations=20, unclassified_iterations=8,
    episodes_per_iteration=10, updates_per_iteration=12, tests=2, test_episodes=49,
    label_trials=4, num_patches=128, map_trials=0, agent="person", seeds=(0, 1, 2),
    # What the published study (docs/results/study, code 2678146) ran with.
    candidates="sampled", update_precision="float32",
)
CALIBRATION_SEED = 100
#: Multiples of the object's (training) force scale at which the prior is tested.
CALIBRATION_GRID = (1.0, 1.5, 2.0, 2.5, 3.0, 3.5)
#: The prior's robust rate the test forces are calibrated to: below issue 7's 0.85 (tests
#: that separate policies), above 0.5 so that a better policy has room to show.
CALIBRATION_TARGET = 0.70
P_HELP = (0.0, 0.5, 0.9)
P_HELP_OBJECTS = ("t_shape", "bar")
ABLATION_OBJECTS = P_HELP_OBJECTS
ABLATION_LEARNERS = ("mixed_intent", "mixed_truth")


def study_settings(objects: Sequence[str] = PAPER_OBJECTS,
                   ablation_objects: Sequence[str] = ABLATION_OBJECTS,
                   p_help_objects: Sequence[str] = P_HELP_OBJECTS,
                   p_help: Sequence[float] = P_HELP) -> tuple[Setting, ...]:
    """The study's settings in the order they are scheduled: the main comparison, its
    ablations, then the p_help sweep."""
    main = Setting("main", "person", 0.5, tuple(objects), (MIXED, BASELINE),
                   ablation_objects=tuple(o for o in ablation_objects if o in objects),
                   ablation_learners=ABLATION_LEARNERS, group=0)
    sweep = tuple(Setting(f"p_help_{p:g}", "mixed", float(p), tuple(p_help_objects),
                          (MIXED, BASELINE), group=1) for p in p_help)
    return (main, *sweep)


# ------------------------------------------------------------------------ calibration
def _calibrate_object(obj: str, config: ExperimentConfig, out_dir: Path,
                      grid: Sequence[float]) -> list[dict]:
    from mixadv_ros.experiment.protocol import _cells, _init_worker, _test_seed

    _init_worker()
    start = time.perf_counter()
    _, stage = prior_job(obj, CALIBRATION_SEED, dataclasses.replace(config, test_prior=False),
                         out_dir)
    cell, _ = _cells()
    base = resolve_object(obj).force_scale
    rows = []
    for multiple in grid:
        tests = evaluate(stage.learner.net, cell, obj, config, base * multiple, "prior",
                         _test_seed(CALIBRATION_SEED), training_seed=CALIBRATION_SEED)
        pre = sum(t.pre_success for t in tests)
        post = sum(t.post_success for t in tests)
        rows.append({"object": obj, "multiple": multiple, "test_force_scale": base * multiple,
                     "pre_success": pre, "post_success": post,
                     "episodes": sum(t.episodes for t in tests),
                     "robust_rate": post / pre if pre else float("nan")})
        log.info("%s: test force scale %.2f -> prior robust rate %.3f (%d / %d)", obj,
                 base * multiple, rows[-1]["robust_rate"], post, pre)
    log.info("%s calibrated in %.0f s", obj, time.perf_counter() - start)
    return rows


def crossing(scales: Sequence[float], rates: Sequence[float], target: float) -> float:
    """The smallest scale at which the robust rate falls to ``target``: linear
    interpolation between the grid points that bracket it; the largest scale if the
    rate never falls that low, the smallest if it is already below."""
    pairs = [(s, r) for s, r in zip(scales, rates, strict=True) if not math.isnan(r)]
    if not pairs:
        raise ValueError("no robust rate measured")
    if pairs[0][1] <= target:
        return pairs[0][0]
    for (s0, r0), (s1, r1) in zip(pairs, pairs[1:], strict=False):
        if r1 <= target:
            return s0 + (s1 - s0) * (r0 - target) / (r0 - r1)
    return pairs[-1][0]


def calibrate(config: ExperimentConfig, out_dir: Path, objects: Sequence[str],
              workers: int, target: float = CALIBRATION_TARGET,
              grid: Sequence[float] = CALIBRATION_GRID, write: Path | None = CALIBRATION_FILE,
              command: str = "") -> pd.DataFrame:
    """Measure the prior's robust rate over the grid per object and write the test force
    scales that bring it to ``target`` (see the module docstring)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [(obj, config, out_dir, tuple(grid)) for obj in objects]
    if workers == 1:
        rows = [row for job in jobs for row in _calibrate_object(*job)]
    else:
        with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
            rows = [row for rs in pool.map(_calibrate_object, *zip(*jobs, strict=True))
                    for row in rs]
    frame = pd.DataFrame(rows)
    frame.to_csv(out_dir / "calibration.csv", index=False)
    write_calibration(frame, config, target, write, command)
    return frame


_LOG_LINE = re.compile(r"(\S+): test force scale ([0-9.]+) -> prior robust rate \S+ "
                       r"\((\d+) / (\d+)\)")


def calibration_from_log(path: Path, config: ExperimentConfig,
                         grid: Sequence[float] = CALIBRATION_GRID) -> pd.DataFrame:
    """The measurements of a calibration run, read back from its log (one line per
    object and scale: post / pre successes), for objects whose whole grid is logged.
    The scale is recomputed exactly from the object's force scale and the grid."""
    rows: dict[str, list[dict]] = {}
    for line in Path(path).read_text(encoding="utf-8", errors="replace").splitlines():
        match = _LOG_LINE.search(line)
        if not match:
            continue
        obj, logged, post, pre = match.group(1), float(match.group(2)), *map(
            int, match.groups()[2:])
        base = resolve_object(obj).force_scale
        multiple = min(grid, key=lambda m: abs(base * m - logged))
        rows.setdefault(obj, []).append({
            "object": obj, "multiple": multiple, "test_force_scale": base * multiple,
            "pre_success": pre, "post_success": post,
            "episodes": config.tests * config.test_episodes,
            "robust_rate": post / pre if pre else float("nan")})
    complete = [r for obj_rows in rows.values() if len(obj_rows) == len(grid) for r in obj_rows]
    return pd.DataFrame(complete)


def write_calibration(frame: pd.DataFrame, config: ExperimentConfig, target: float,
                      write: Path | None, command: str) -> dict[str, float]:
    """The test force scale per object at which the prior falls to ``target``, written
    with the measurements and the command as comments."""
    chosen = {obj: round(crossing(list(cell["test_force_scale"]), list(cell["robust_rate"]),
                                  target), 3)
              for obj, cell in frame.groupby("object", sort=False)}
    if write is not None:
        lines = [
            "# Test force scales of the protocol (experiment.protocol --calibration, "
            "experiment.study run).",
            f"# Calibrated on the R^R prior only (seed {CALIBRATION_SEED}, "
            f"{config.pretrain_episodes} random grasps, {config.pretrain_updates} updates, "
            f"{config.tests} x {config.test_episodes} test episodes per scale): the scale at "
            f"which the prior's robust rate falls to {target:g}.",
            f"# Command: {command or 'python -m mixadv_ros.experiment.study calibrate'}",
            "# Measured (test force scale: prior robust rate):",
        ]
        for obj, cell in frame.groupby("object", sort=False):
            lines.append(f"#   {obj}: " + ", ".join(
                f"{s:.2f}: {r:.3f}" for s, r in zip(cell["test_force_scale"],
                                                    cell["robust_rate"], strict=True)))
        lines.append("test_force_scale:")
        lines += [f"  {obj}: {scale}" for obj, scale in chosen.items()]
        write.write_text("\n".join(lines) + "\n", encoding="utf-8")
        log.info("wrote %s: %s", write, chosen)
    return chosen


# --------------------------------------------------------------------------- p_help
def p_help_frame(run: ExperimentRun) -> pd.DataFrame:
    """Robust rate per (object, p_help, learner): mean over seeds and 95 % CI."""
    frames = []
    for setting in run.settings:
        if not setting.name.startswith("p_help_"):
            continue
        results = [t for t in run.results(setting.name) if t.learner in (MIXED, BASELINE)]
        if not results:
            continue
        summary = seed_summary(results, "robust_rate")
        summary.insert(1, "p_help", setting.p_help)
        frames.append(summary)
    if not frames:
        return pd.DataFrame(columns=["object", "p_help", "learner", "seeds", "tests", "mean",
                                     "low", "high"])
    return pd.concat(frames, ignore_index=True).sort_values(["object", "learner", "p_help"])


def plot_p_help(path: Path, frame: pd.DataFrame) -> Path:
    """Robust rate of both learners against the helper's share p_help, per object, with
    the 95 % interval over seeds."""
    from mixadv_ros.experiment.report import LEARNER_COLOURS, LEARNER_TITLES

    objects = list(dict.fromkeys(frame["object"]))
    fig = Figure(figsize=(1.0 + 3.6 * max(1, len(objects)), 3.8), layout="constrained")
    axes = fig.subplots(1, max(1, len(objects)), squeeze=False)[0]
    for ax, obj in zip(axes, objects, strict=False):
        for k, learner in enumerate((MIXED, BASELINE)):
            rows = frame[(frame["object"] == obj) & (frame["learner"] == learner)]
            x = rows["p_help"].to_numpy(float) + (k - 0.5) * 0.015
            mean = rows["mean"].to_numpy(float)
            low = np.nan_to_num(mean - rows["low"].to_numpy(float))
            high = np.nan_to_num(rows["high"].to_numpy(float) - mean)
            ax.errorbar(x, mean, yerr=[low, high], marker="o", capsize=3,
                        color=LEARNER_COLOURS[learner], label=LEARNER_TITLES[learner])
        ax.set_title(obj)
        ax.set_xlabel("helper's share p_help (mixed agent)")
        ax.set_ylabel("robust rate (tests)")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=2)
    fig.savefig(path, format="png", dpi=100)
    return path


def write_study(run: ExperimentRun, out_dir: Path) -> None:
    """Every setting's report, the p_help CSV and figure."""
    for setting in run.settings:
        results = run.results(setting.name)
        if not results:
            log.warning("setting %s: no finished (object, seed) pair, no report", setting.name)
            continue
        write_setting_report(run, setting, out_dir / setting.name)
    frame = p_help_frame(run)
    if len(frame):
        frame.to_csv(out_dir / "p_help.csv", index=False)
        plot_p_help(out_dir / "fig_p_help.png", frame)


# ------------------------------------------------------------------------------ CLI
def _config(args: argparse.Namespace) -> ExperimentConfig:
    changes = {}
    for name in ("iterations", "unclassified_iterations", "tests", "test_episodes",
                 "pretrain_episodes", "pretrain_updates", "label_trials"):
        value = getattr(args, name, None)
        if value is not None:
            changes[name] = value
    if getattr(args, "seeds", None):
        changes["seeds"] = tuple(args.seeds)
    return dataclasses.replace(STUDY, **changes)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", choices=("calibrate", "measure", "run", "report"))
    parser.add_argument("--out", type=Path, default=Path("out/study"))
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--objects", nargs="*", default=list(PAPER_OBJECTS))
    parser.add_argument("--ablation-objects", nargs="*", default=list(ABLATION_OBJECTS))
    parser.add_argument("--p-help-objects", nargs="*", default=list(P_HELP_OBJECTS))
    parser.add_argument("--p-help", type=float, nargs="*", default=list(P_HELP))
    parser.add_argument("--seeds", type=int, nargs="*", default=None)
    parser.add_argument("--calibration", type=Path, default=CALIBRATION_FILE)
    parser.add_argument("--target", type=float, default=CALIBRATION_TARGET)
    parser.add_argument("--learner", default=MIXED, help="measure: the branch's learner")
    parser.add_argument("--from-log", type=Path, default=None,
                        help="calibrate: read the measurements from a calibration run's log")
    parser.add_argument("--progress", type=Path, nargs="*", default=None,
                        help="report: progress.json files of runs to merge (a job found "
                             "in several is kept once; default: OUT/progress.json)")
    parser.add_argument("--resume", action="store_true",
                        help="run: continue the cut-off run in --out (its progress.json) with "
                             "the same options; finished learners are not run again")
    for name in ("iterations", "unclassified_iterations", "tests", "test_episodes",
                 "pretrain_episodes", "pretrain_updates", "label_trials"):
        parser.add_argument(f"--{name.replace('_', '-')}", type=int, default=None)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    config = _config(args)
    if args.command == "calibrate":
        command = "python -m mixadv_ros.experiment.study " + " ".join(argv or sys.argv[1:])
        if args.from_log is not None:
            frame = calibration_from_log(args.from_log, config)
            frame = frame[frame["object"].isin(args.objects)]
            (args.out / "calibration").mkdir(parents=True, exist_ok=True)
            frame.to_csv(args.out / "calibration" / "calibration.csv", index=False)
            write_calibration(frame, config, args.target, args.calibration, command)
        else:
            calibrate(config, args.out / "calibration", args.objects, args.workers,
                      args.target, write=args.calibration, command=command)
        return 0
    if args.calibration.exists():
        config = dataclasses.replace(config, test_force_scales=load_test_force_scales(
            args.calibration))
    elif args.command != "measure":
        parser.error(f"{args.calibration} is missing: run the calibrate command first")
    if args.command == "measure":
        obj = args.objects[0]
        setting = Setting("measure", "person", 0.5, (obj,), (args.learner,))
        config = dataclasses.replace(config, seeds=config.run_seeds[:1])
        run = run_experiment(config, args.out / "measure", workers=1, settings=(setting,),
                             report=False)
        for key, value in sorted(run.phase_seconds().items()):
            log.info("measure %s %s: %-22s %7.1f s", obj, args.learner, key, value)
        log.info("measure %s %s: wall %.0f s", obj, args.learner, run.wall_seconds)
        return 0
    settings = study_settings(args.objects, args.ablation_objects, args.p_help_objects,
                              args.p_help)
    if args.command == "run":
        try:
            run = run_experiment(config, args.out, args.workers, settings, report=False,
                                 resume=args.resume)
        except ResumeError as error:
            parser.error(str(error))
    else:
        paths = args.progress or [args.out / "progress.json"]
        runs = [read_progress(path, config, settings) for path in paths]
        run = runs[0]
        for other in runs[1:]:
            # Runs may overlap (the same job run twice gives the same numbers): keep one.
            have = {(p.object, p.seed) for p in run.priors}
            run.priors += [p for p in other.priors if (p.object, p.seed) not in have]
            done = {(b.setting, b.object, b.seed, b.learner) for b in run.branches}
            run.branches += [b for b in other.branches
                             if (b.setting, b.object, b.seed, b.learner) not in done]
            run.wall_seconds = max(run.wall_seconds, other.wall_seconds)
    write_study(run, args.out)
    log.info("study reports -> %s", args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
