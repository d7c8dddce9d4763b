"""The person's attack in physics: the twist push against the second hand's pull.

For each object, lifted random grasps (``probe.random_grasp``, seed 7); from the same
instant (``RobotCell.snapshot``) each grasp meets the twist attack (``AdversarialAgent``,
the protocol's default) and pulls of 2, 3 and 4 cm through the fingers away from the
grasp (``RobotCell.pull_through`` along the lever arm). Per attack: snatched or held,
and for the held ones the lever arm, the tilt and the true robustness (a fresh grasp at
the held configuration, ``configuration_robustness``, at the object's training scale,
the same forces before and after). The summary weights each grasp by how often the
protocol's person attacks it, 1 - min(0.9, lever arm / 4 cm) (help_cap 0.9).

    python docs/results/pull_screen/pull_screen.py            # rows -> screen_<object>.json
    python docs/results/pull_screen/pull_screen.py --summary  # the table of the README
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OBJECTS = ("bottle", "t_shape", "bar", "half_nut", "round_nut")
SHIFTS = (0.02, 0.03, 0.04)
VARIANTS = ("twist",) + tuple(f"pull{round(s * 100)}" for s in SHIFTS)


def screen(obj: str, grasps: int, trials: int) -> dict:
    from mixadv_ros.cell.cell import CellConfig, RobotCell, SimulationError
    from mixadv_ros.cell.forces import ForceRange
    from mixadv_ros.cell.objects import resolve_object
    from mixadv_ros.experiment.episodes import apply_force, configuration_robustness
    from mixadv_ros.experiment.probe import random_grasp
    from mixadv_ros.learning.agents import AdversarialAgent

    forces = ForceRange()
    scale = resolve_object(obj).force_scale
    cell, judge = RobotCell(CellConfig()), RobotCell(CellConfig(), render=False)
    rng = np.random.default_rng(7)
    rows: list[dict] = []
    start = time.perf_counter()
    while len(rows) < grasps:
        try:
            outcome = random_grasp(cell, obj, rng)[-1]
        except SimulationError:
            continue
        if not outcome.pre_success:
            continue
        arm = cell.lever_arm()
        lever = float(np.hypot(*arm))
        seed = int(rng.integers(2**31))
        row = {"lever_m": lever, "before": configuration_robustness(
            judge, obj, cell, cell.held_grasp_on_table(), forces, scale, trials, seed)}
        snapshot = cell.snapshot()
        attack_rng = np.random.default_rng(seed)
        for name, shift in zip(VARIANTS, (None, *SHIFTS), strict=True):
            cell.restore(snapshot)
            try:
                if shift is None:
                    held = apply_force(cell, AdversarialAgent(forces).act(attack_rng, arm, scale))
                else:
                    away = arm / lever if lever > 1e-4 else np.array([1.0, 0.0])
                    held = cell.pull_through(away, shift=shift)
            except SimulationError as exc:
                row[name] = {"error": str(exc)}
                continue
            result = {"held": bool(held.withstood),
                      "peak_force_n": float(np.hypot(*held.force[:2]))}
            if held.withstood:
                result.update(
                    lever_after_m=float(np.hypot(*cell.lever_arm())),
                    tilt_deg=cell.object_tilt(),
                    after=configuration_robustness(judge, obj, cell, cell.held_grasp_on_table(),
                                                   forces, scale, trials, seed))
            row[name] = result
        rows.append(row)
    cell.close()
    judge.close()
    return {"object": obj, "grasps": grasps, "trials": trials,
            "seconds": round(time.perf_counter() - start, 1), "rows": rows}


def summary() -> str:
    lines = ["| object | attack | snatched | held: lever arm change (cm) | tilt (deg) | "
             "true robustness change | truly adversarial | unchanged |",
             "|---|---|---|---|---|---|---|---|"]
    for obj in OBJECTS:
        rows = json.loads((HERE / f"screen_{obj}.json").read_text())["rows"]
        for name in VARIANTS:
            ok = [r for r in rows if "error" not in r[name]]
            weight = np.array([1 - min(0.9, r["lever_m"] / 0.04) for r in ok])
            snatched = np.array([not r[name]["held"] for r in ok], float)
            held = [(w, r) for w, r in zip(weight, ok, strict=True) if r[name]["held"]]
            w = np.array([h[0] for h in held])

            def mean(values, w=w):
                return float(np.average(np.array(values, float), weights=w))

            change = [r[name]["after"] - r["before"] for _, r in held]
            lines.append(
                f"| {obj} | {name} | {np.average(snatched, weights=weight):.2f} | "
                f"{100 * mean([r[name]['lever_after_m'] - r['lever_m'] for _, r in held]):+.1f}"
                f" | {mean([r[name]['tilt_deg'] for _, r in held]):.0f} | {mean(change):+.3f} | "
                f"{mean([c < 0 for c in change]):.2f} | {mean([c == 0 for c in change]):.2f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", nargs="+", default=list(OBJECTS), choices=OBJECTS)
    parser.add_argument("--grasps", type=int, default=60)
    parser.add_argument("--trials", type=int, default=12)
    parser.add_argument("--summary", action="store_true", help="print the table of the rows")
    args = parser.parse_args(argv)
    if args.summary:
        print(summary())
        return 0
    for obj in args.objects:
        result = screen(obj, args.grasps, args.trials)
        (HERE / f"screen_{obj}.json").write_text(json.dumps(result, indent=1) + "\n")
        print(f"{obj}: {len(result['rows'])} grasps, {result['seconds']} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
