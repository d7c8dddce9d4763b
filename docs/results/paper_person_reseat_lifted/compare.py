"""The lifted-views run against its s-only twin (same run: same priors, seeds and test
streams; docs/results/paper_person_reseat_lifted/run.py): robust rates, and the vote on
the forces the object survived (Table II against intent) in each setting.

    python docs/results/paper_person_reseat_lifted/compare.py [ROWS_DIR ...]

Each ROWS_DIR holds ``s_only/`` and ``lifted/`` (each ``results.csv`` and
``classification.csv.gz``); default: this folder's ``rows/`` (bottle, bar) and
``rows_t_shape/``.
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from mixadv_ros.experiment.stats import mean_interval, object_order

HERE = Path(__file__).resolve().parent
SETTINGS = {"s_only": "s only", "lifted": "s+ too"}


def read(rows_dirs: list[Path]) -> tuple[pd.DataFrame, pd.DataFrame]:
    results, forces = [], []
    for rows, (folder, name) in ((r, s) for r in rows_dirs for s in SETTINGS.items()):
        r = pd.read_csv(rows / folder / "results.csv")
        r["learner"] = np.where(r.learner == "prior", "prior", r.learner + f" ({name})")
        results.append(r)
        f = pd.read_csv(rows / folder / "classification.csv.gz")
        f["setting"] = name
        forces.append(f)
    results = pd.concat(results)
    priors = results[results.learner == "prior"]
    per_test = priors.groupby(["object", "seed", "test"]).post_success.nunique()
    if (per_test > 1).any():
        raise SystemExit("the two settings' priors differ: not one run")
    return results.drop_duplicates(["object", "learner", "seed", "test"]), pd.concat(forces)


def robust_rates(results: pd.DataFrame) -> None:
    def values(obj, learner):
        return results[(results.object == obj) & (results.learner == learner)]

    def cell(obj, learner):
        per_seed = values(obj, learner).groupby("seed").robust_rate.mean().to_numpy()
        mean, low, high = mean_interval(per_seed)
        return f"{mean:.3f} [{low:.3f}, {high:.3f}]"

    def diff(obj, a, b):
        x, y = values(obj, a).robust_rate.to_numpy(), values(obj, b).robust_rate.to_numpy()
        return f"{x.mean() - y.mean():+.3f} (p {stats.ttest_ind(x, y, equal_var=False).pvalue:.2g})"

    print("Robust rate, mean over seeds [95 % CI over seeds]; differences with Welch's p "
          "over seeds x tests.\n")
    print("| object | mixed (s only) | mixed (s+ too) | baseline (s+ too) | R^R prior | "
          "mixed − baseline (s+ too) | mixed: s+ too − s only |")
    print("|---|---|---|---|---|---|---|")
    for obj in object_order(results.object.unique()):
        m, ml, bl = "mixed (s only)", "mixed (s+ too)", "baseline (s+ too)"
        print(f"| {obj} | {cell(obj, m)} | {cell(obj, ml)} | {cell(obj, bl)} | "
              f"{cell(obj, 'prior')} | {diff(obj, ml, bl)} | {diff(obj, ml, m)} |")


def table_two(forces: pd.DataFrame) -> None:
    voted = forces[(forces.learner == "mixed") & ~forces.snatched.astype(bool)
                   & (forces.votes > 0)]
    print("\nThe vote on the forces the object survived, against intent (Table II), pooled "
          "over seeds, with each seed's fraction; the mean predicted change R(s++) − R(s+) "
          "of the vote's samples; helps and attacks on grasps >= 4 cm from the centre of "
          "mass apart.\n")
    print("| object | setting | attacks called adversarial | helps called collaborative | "
          "per seed (attacks; helps) | R(s++) − R(s+) after attacks / helps | "
          "grasps >= 4 cm: attacks / helps |")
    print("|---|---|---|---|---|---|---|")
    for obj in object_order(voted.object.unique()):
        for name in SETTINGS.values():
            rows = voted[(voted.object == obj) & (voted.setting == name)]
            right = rows.label == rows.intent
            change = rows.predicted_after - rows.predicted_before
            parts = []
            for intent in ("adversarial", "collaborative"):
                mine = rows.intent == intent
                parts.append(f"{right[mine].mean():.3f} ({right[mine].sum()}/{mine.sum()})")
            seeds = "; ".join(
                ", ".join(f"{right[(rows.intent == i) & (rows.seed == s)].mean():.2f}"
                          for s in sorted(rows.seed.unique()))
                for i in ("adversarial", "collaborative"))
            far = rows.lever_arm_cm.abs() >= 4
            far_parts = [f"{right[far & (rows.intent == i)].mean():.2f} "
                         f"({(far & (rows.intent == i)).sum()})"
                         for i in ("adversarial", "collaborative")]
            print(f"| {obj} | {name} | {parts[0]} | {parts[1]} | {seeds} | "
                  f"{change[rows.intent == 'adversarial'].mean():+.3f} / "
                  f"{change[rows.intent == 'collaborative'].mean():+.3f} | "
                  f"{' / '.join(far_parts)} |")


def main() -> int:
    rows = ([Path(a) for a in sys.argv[1:]] or
            [p for p in (HERE / "rows", HERE / "rows_t_shape") if p.is_dir()])
    results, forces = read(rows)
    robust_rates(results)
    table_two(forces)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
