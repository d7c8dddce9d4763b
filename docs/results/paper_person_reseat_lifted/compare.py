"""The lifted-views learners beside their s-only twins of the reseat run, on the same
tests (same seeds, priors and test streams): robust rate per object, mean over seeds
[95 % CI over seeds], and Welch's t over seeds x tests for each difference.

    python docs/results/paper_person_reseat_lifted/compare.py
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from mixadv_ros.experiment.stats import mean_interval, object_order

HERE = Path(__file__).resolve().parent
RESEAT = HERE.parent / "paper_person_reseat" / "rows" / "results.csv"
LIFTED = [HERE / "rows" / "results.csv", HERE / "rows_nuts" / "results.csv"]


def frame(path: Path, suffix: str) -> pd.DataFrame:
    rows = pd.read_csv(path)
    rows["learner"] = np.where(rows["learner"] == "prior", "prior", rows["learner"] + suffix)
    return rows


def main() -> int:
    lifted = pd.concat([frame(p, " (s+ too)") for p in LIFTED if p.is_file()])
    if lifted.empty:
        print("no lifted-views results yet", file=sys.stderr)
        return 1
    reseat = frame(RESEAT, " (s only)")
    reseat = reseat[reseat["object"].isin(set(lifted["object"]))
                    & reseat["seed"].isin(set(lifted["seed"]))]
    # The prior is tested by both runs on the same streams: it must agree test for test.
    key = ["object", "seed", "test"]
    priors = lifted[lifted.learner == "prior"].merge(reseat[reseat.learner == "prior"],
                                                     on=key, suffixes=("", "_s"))
    if len(priors) == 0 or (priors["post_success"] != priors["post_success_s"]).any():
        print("the two runs' priors differ: not the same tests", file=sys.stderr)
        return 1
    rows = pd.concat([lifted, reseat[reseat.learner != "prior"]])

    def rates(obj: str, learner: str) -> pd.DataFrame:
        return rows[(rows.object == obj) & (rows.learner == learner)]

    def cell(obj: str, learner: str) -> str:
        per_seed = rates(obj, learner).groupby("seed")["robust_rate"].mean()
        mean, low, high = mean_interval(per_seed.to_numpy())
        return f"{mean:.3f} [{low:.3f}, {high:.3f}]"

    def diff(obj: str, a: str, b: str) -> str:
        x = rates(obj, a)["robust_rate"].to_numpy()
        y = rates(obj, b)["robust_rate"].to_numpy()
        p = stats.ttest_ind(x, y, equal_var=False).pvalue
        return f"{x.mean() - y.mean():+.3f} (p {p:.2g})"

    seeds = ", ".join(map(str, sorted(set(lifted.seed))))
    print(f"Robust rate, seeds {seeds}; mean over seeds [95 % CI over seeds]; differences "
          "with Welch's p over seeds x tests.\n")
    print("| object | mixed (s+ too) | baseline (s+ too) | mixed − baseline (s+ too) | "
          "mixed (s only) | baseline (s only) | mixed: s+ too − s only | "
          "baseline: s+ too − s only | R^R prior |")
    print("|---|---|---|---|---|---|---|---|---|")
    for obj in object_order(lifted.object.unique()):
        print(f"| {obj} | {cell(obj, 'mixed (s+ too)')} | {cell(obj, 'baseline (s+ too)')} | "
              f"{diff(obj, 'mixed (s+ too)', 'baseline (s+ too)')} | "
              f"{cell(obj, 'mixed (s only)')} | {cell(obj, 'baseline (s only)')} | "
              f"{diff(obj, 'mixed (s+ too)', 'mixed (s only)')} | "
              f"{diff(obj, 'baseline (s+ too)', 'baseline (s only)')} | {cell(obj, 'prior')} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
