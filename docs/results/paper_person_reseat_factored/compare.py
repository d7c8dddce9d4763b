"""The factored R's run against this machine's direct (one-output) runs of the same
setting: robust rates per learner with 95 % CIs over seeds, Welch tests over seeds x tests
(within the factored run, and each factored learner against its direct twin), and
Table II of each run's mixed learner on the forces the object survived, against intent.

    python docs/results/paper_person_reseat_factored/compare.py [FACTORED_ROWS ...]

Each FACTORED_ROWS holds a factored run's ``results.csv`` and ``classification.csv.gz``
(default: ``rows/`` and ``rows_rest/`` beside this file, the five objects). The direct rows
are the ones the README's reading rules name: for the T-shape, the bottle and the bar,
mixed from ``../paper_person_reseat_lifted/`` (s only), baseline and prior from
``../paper_person_reseat_table_vote/rows_baseline/``; for the nuts, their direct twin
``rows_direct_nuts/``.
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from mixadv_ros.experiment.stats import mean_interval

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
OBJECTS = ("bottle", "t_shape", "bar", "half_nut", "round_nut")
DIRECT = {
    ("t_shape", "mixed"): RESULTS / "paper_person_reseat_lifted/rows_t_shape/s_only",
    ("bottle", "mixed"): RESULTS / "paper_person_reseat_lifted/rows/s_only",
    ("bar", "mixed"): RESULTS / "paper_person_reseat_lifted/rows/s_only",
    **{(obj, learner): RESULTS / "paper_person_reseat_table_vote/rows_baseline"
       for obj in ("t_shape", "bottle", "bar") for learner in ("baseline", "prior")},
    **{(obj, learner): HERE / "rows_direct_nuts" for obj in ("half_nut", "round_nut")
       for learner in ("mixed", "baseline", "prior")},
}


def rates(rows: pd.DataFrame, obj: str, learner: str) -> pd.DataFrame:
    return rows[(rows.object == obj) & (rows.learner == learner)]


def interval(r: pd.DataFrame) -> str:
    per_seed = r.groupby("seed").robust_rate.mean().to_numpy()
    mean, low, high = mean_interval(per_seed)
    return f"{mean:.3f} [{low:.3f}, {high:.3f}]"


def welch_p(a: pd.DataFrame, b: pd.DataFrame) -> float:
    """Welch's p over the rows (seeds x tests)."""
    return float(stats.ttest_ind(a.robust_rate, b.robust_rate, equal_var=False).pvalue)


def welch(a: pd.DataFrame, b: pd.DataFrame) -> str:
    return f"{a.robust_rate.mean() - b.robust_rate.mean():+.3f} (p = {welch_p(a, b):.2g})"


def over_seeds(a: pd.DataFrame, b: pd.DataFrame) -> str:
    """Welch's test on the per-seed means (seeds as the replicates)."""
    ma, mb = (x.groupby("seed").robust_rate.mean() for x in (a, b))
    return f"p = {stats.ttest_ind(ma, mb, equal_var=False).pvalue:.2g}"


def table_ii(forces: pd.DataFrame) -> str:
    held = forces[(forces.learner == "mixed") & ~forces.snatched.astype(bool)
                  & (forces.votes > 0)]
    parts = []
    for intent in ("adversarial", "collaborative"):
        mine = held[held.intent == intent]
        right = (mine.label == intent).mean() if len(mine) else float("nan")
        parts.append(f"{right:.2f} ({len(mine)})")
    return " / ".join(parts)


def main() -> None:
    folders = [Path(a) for a in sys.argv[1:]] or [HERE / "rows", HERE / "rows_rest"]
    folders = [f for f in folders if (f / "results.csv").exists()]
    factored = pd.concat(pd.read_csv(f / "results.csv") for f in folders)
    forces = pd.concat(pd.read_csv(f / "classification.csv.gz") for f in folders)
    objects = [o for o in OBJECTS if o in set(factored.object)]
    print("| object | learner | direct R (earlier runs) | factored R (this run) | "
          "factored − direct (Welch over seeds × tests) |")
    print("|---|---|---|---|---|")
    for obj in objects:
        for learner in ("mixed", "baseline", "prior"):
            direct = rates(pd.read_csv(DIRECT[obj, learner] / "results.csv"), obj, learner)
            mine = rates(factored, obj, learner)
            print(f"| {obj} | {learner} | {interval(direct)} | {interval(mine)} | "
                  f"{welch(mine, direct)} |")
    print("\n| object | factored: mixed − baseline (Welch over seeds × tests) | the same "
          "over the seeds' means | Table II, mixed, held forces vs intent: attacks / helps "
          "(n), direct → factored |")
    print("|---|---|---|---|")
    for obj in objects:
        direct_forces = pd.read_csv(DIRECT[obj, "mixed"] / "classification.csv.gz")
        mixed, baseline = rates(factored, obj, "mixed"), rates(factored, obj, "baseline")
        print(f"| {obj} | {welch(mixed, baseline)} | {over_seeds(mixed, baseline)}"
              f" | {table_ii(direct_forces[direct_forces.object == obj])} → "
              f"{table_ii(forces[forces.object == obj])} |")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
