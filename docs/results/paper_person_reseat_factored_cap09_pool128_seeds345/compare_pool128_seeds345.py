"""The pooled 128 px view on the T-shape and the round nut, seeds 3-5, against the
help_cap 0.9 person (factored R): the README's reading rule S1-S3, beside the committed
seeds 0-2 run of the same setting.

    python docs/results/paper_person_reseat_factored_cap09_pool128_seeds345/\
compare_pool128_seeds345.py

Reads ``rows/`` beside this file (seeds 3-5: prior, baseline, vote) and the seeds 0-2 rows
of ``../paper_person_reseat_factored_cap09_pool128/rows/``; then, where it is there,
``rows_coin/`` (a coin at the vote's share on the T-shape, seeds 3-5: rule C1-C2).
"""

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored_cap09_pool128_bottle"))
import compare_pool128_bottle as pooled  # noqa: E402  (the pooled view's statistics)

OBJECTS = ("t_shape", "round_nut")
LEARNERS = ("prior", "baseline", "mixed")
TESTS = (("S1: vote − baseline", "mixed", "baseline"),
         ("baseline − prior", "baseline", "prior"),
         ("vote − prior", "mixed", "prior"))


def main() -> None:
    first, first_forces = pooled.load(pooled.POOL128 / "rows")
    again, again_forces = pooled.load(HERE / "rows")
    first, again = (r[r.object.isin(OBJECTS)] for r in (first, again))
    first_forces, again_forces = (f[f.object.isin(OBJECTS)] for f in (first_forces, again_forces))
    six = pd.concat([first, again])
    six_forces = pd.concat([first_forces, again_forces])
    groups = (("seeds 0–2", first), ("seeds 3–5", again), ("seeds 0–5", six))

    print("Robust rate, mean over seeds [95 % CI over seeds], 5 tests x 98 greedy episodes "
          "per seed\n")
    print("| object | learner | seeds 0–2 | seeds 3–5 | seeds 0–5 |")
    print("|---|---|---|---|---|")
    for obj in OBJECTS:
        for learner in LEARNERS:
            cells = (pooled.interval(pooled.rates(r, obj, learner)) for _, r in groups)
            print(f"| {obj} | {learner} | " + " | ".join(cells) + " |")

    counted = []
    for obj in OBJECTS:
        print(f"\n{obj}:\n")
        print("| test | seeds | Welch over seeds × tests | seeds' means | two-way ANOVA |")
        print("|---|---|---|---|---|")
        for test, learner, other in TESTS:
            for name, r in groups:
                mine, theirs = pooled.rates(r, obj, learner), pooled.rates(r, obj, other)
                print(f"| {test} | {name} | {pooled.welch(mine, theirs)} | "
                      f"{pooled.over_seeds(mine, theirs)} | "
                      f"{pooled.anova_over_seeds(r, obj, learner, other)} |")
        late = (pooled.rates(again, obj, "mixed").robust_rate.mean()
                > pooled.rates(again, obj, "baseline").robust_rate.mean())
        mine, base = pooled.rates(six, obj, "mixed"), pooled.rates(six, obj, "baseline")
        if late and pooled.welch_p(mine, base) < 0.05 and (
                mine.robust_rate.mean() > base.robust_rate.mean()):
            counted.append(obj)
    print(f"\nS1: the vote's gain counts (six seeds p < 0.05, above on seeds 3–5) on "
          f"{len(counted)} of {len(OBJECTS)}: {', '.join(counted) or 'none'}")

    print("\nS2, per seed (robust rate, mean of 5 tests):\n")
    print(six.groupby(["object", "learner", "seed"]).robust_rate.mean().unstack().round(3)
          .to_string())

    print("\nS3: Table II of the vote on held forces against intent, attacks / helps called "
          "right (n), and the share of held forces it recorded:\n")
    print("| object | seeds | Table II | recorded |")
    print("|---|---|---|---|")
    for obj in OBJECTS:
        for name, f in (("0–2", first_forces), ("3–5", again_forces), ("0–5", six_forces)):
            here = f[f.object == obj]
            print(f"| {obj} | {name} | {pooled.table_ii(here, 'mixed')} | "
                  f"{pooled.kept_share(here, 'mixed')} |")

    wall = json.loads((HERE / "rows" / "runs.json").read_text())["wall_seconds"]
    print(f"\nThe run's wall time: {wall:.0f} s ({wall / 60:.0f} min)")
    if (HERE / "rows_coin" / "results.csv").exists():
        coin(again)


def coin(again: pd.DataFrame) -> None:
    """C1-C2: the coin at the vote's share (0.390) on the T-shape, seeds 3-5."""
    rows, forces = pooled.load(HERE / "rows_coin")
    n, same = pooled.same_prior_rows(rows, again, "t_shape")
    print(f"\nCheck: the coin run's prior, seeds 3–5, test for test this run's: "
          f"{'the same' if same else 'DIFFERENT'} ({n} tests)")
    both = pd.concat([again, rows[rows.learner == "mixed_random"]])
    coin_rate = pooled.interval(pooled.rates(both, "t_shape", "mixed_random"))
    print(f"\nThe coin, T-shape seeds 3–5: {coin_rate}, "
          f"recorded {pooled.kept_share(forces, 'mixed_random')} of the held forces\n")
    print("| test | Welch over seeds × tests | seeds' means | two-way ANOVA |")
    print("|---|---|---|---|")
    for test, learner, other in (("C1: vote − coin", "mixed", "mixed_random"),
                                 ("C2: coin − baseline", "mixed_random", "baseline")):
        mine, theirs = pooled.rates(both, "t_shape", learner), pooled.rates(both, "t_shape", other)
        print(f"| {test} | {pooled.welch(mine, theirs)} | {pooled.over_seeds(mine, theirs)} | "
              f"{pooled.anova_over_seeds(both, 't_shape', learner, other)} |")
    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(both[both.object == "t_shape"].groupby(["learner", "seed"]).robust_rate.mean()
          .unstack().round(3).to_string())
    wall = json.loads((HERE / "rows_coin" / "runs.json").read_text())["wall_seconds"]
    print(f"\nThe coin run's wall time: {wall:.0f} s ({wall / 60:.0f} min)")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
