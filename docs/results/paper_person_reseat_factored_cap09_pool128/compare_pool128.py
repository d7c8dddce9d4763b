"""The pooled 128 px view (128 px patch averaged 2 x 2) on all five objects against the
help_cap 0.9 person (factored R): the README's reading rule Q1-Q3, beside the 64 px run of
the same setting and, on the bar, the full 128 px patch (other priors, the same tests:
read side by side).

    python docs/results/paper_person_reseat_factored_cap09_pool128/compare_pool128.py

Reads ``rows/`` beside this file (``results.csv``, ``classification.csv.gz``); the 64 px
rows from ``../paper_person_reseat_factored_cap09/`` (``rows/``: T-shape and bottle;
``rows_rest/``: bar, round nut, half nut) and the bar's full 128 px rows from
``../paper_person_reseat_factored_cap09_patch128/rows/``, all seeds 0-2.
"""

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
CAP09 = HERE.parent / "paper_person_reseat_factored_cap09"
PATCH128 = HERE.parent / "paper_person_reseat_factored_cap09_patch128"
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored"))
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored_cap09_table_vote"))
from compare import interval, over_seeds, rates, welch, welch_p  # noqa: E402
from compare_table_vote import anova_over_seeds, kept_share, load, table_ii  # noqa: E402

OBJECTS = ("t_shape", "bottle", "bar", "round_nut", "half_nut")
LEARNERS = ("prior", "baseline", "mixed")


def main() -> None:
    rows, forces = load(HERE / "rows")
    small, small_forces = load(CAP09 / "rows", CAP09 / "rows_rest")
    small = small[small.seed.isin([0, 1, 2])]
    small_forces = small_forces[small_forces.seed.isin([0, 1, 2])]
    full, full_forces = load(PATCH128 / "rows")

    print("Robust rate, mean over seeds 0-2 [95 % CI over seeds], 5 tests x 98 greedy "
          "episodes per seed\n")
    print("| object | learner | pooled 128 px (this run) | 64 px, same setting | "
          "full 128 px (bar only) |")
    print("|---|---|---|---|---|")
    for obj in OBJECTS:
        for learner in LEARNERS:
            cells = [interval(rates(r, obj, learner)) if len(rates(r, obj, learner)) else "—"
                     for r in (rows, small, full)]
            print(f"| {obj} | {learner} | " + " | ".join(cells) + " |")

    print("\nQ1: the vote against the baseline in this run (Welch over seeds x tests; "
          "the seeds' means; two-way ANOVA learner x seed)\n")
    print("| object | mixed − baseline | seeds' means | ANOVA | baseline − prior | "
          "mixed − prior | 64 px mixed − baseline |")
    print("|---|---|---|---|---|---|---|")
    above = []
    for obj in OBJECTS:
        mine, base, prior = (rates(rows, obj, le) for le in ("mixed", "baseline", "prior"))
        if welch_p(mine, base) < 0.05 and mine.robust_rate.mean() > base.robust_rate.mean():
            above.append(obj)
        print(f"| {obj} | {welch(mine, base)} | {over_seeds(mine, base)} | "
              f"{anova_over_seeds(rows, obj, 'mixed', 'baseline')} | {welch(base, prior)} | "
              f"{welch(mine, prior)} | "
              f"{welch(rates(small, obj, 'mixed'), rates(small, obj, 'baseline'))} |")
    print(f"\nQ1: the vote is above the baseline (p < 0.05) on {len(above)} of "
          f"{len(OBJECTS)} objects: {', '.join(above) or 'none'} (issue 7: ≥ 4 of 5)")

    print("\nPooled 128 px − 64 px, the same setting and seeds 0-2 (other priors, the same "
          "tests; Welch over seeds x tests)\n")
    print("| object | " + " | ".join(LEARNERS) + " |")
    print("|---|" + "---|" * len(LEARNERS))
    for obj in OBJECTS:
        print(f"| {obj} | " + " | ".join(welch(rates(rows, obj, le), rates(small, obj, le))
                                         for le in LEARNERS) + " |")

    print("\nQ2, the bar: pooled against full 128 px (Welch over seeds x tests)\n")
    for learner in LEARNERS:
        print(f"- {learner}: pooled − full "
              f"{welch(rates(rows, 'bar', learner), rates(full, 'bar', learner))}")
    print("- mixed − baseline, full 128 px: "
          f"{welch(rates(full, 'bar', 'mixed'), rates(full, 'bar', 'baseline'))}")

    print("\nQ3: Table II of the vote on held forces against intent, attacks / helps called "
          "right (n), and the share of held forces it recorded\n")
    print("| object | pooled 128 px (this run) | recorded | 64 px, same setting | recorded |")
    print("|---|---|---|---|---|")
    for obj in OBJECTS:
        here, there = forces[forces.object == obj], small_forces[small_forces.object == obj]
        print(f"| {obj} | {table_ii(here, 'mixed')} | {kept_share(here, 'mixed')} | "
              f"{table_ii(there, 'mixed')} | {kept_share(there, 'mixed')} |")
    bar = full_forces[full_forces.object == "bar"]
    print(f"| bar, full 128 px | {table_ii(bar, 'mixed')} | {kept_share(bar, 'mixed')} | | |")

    wall = json.loads((HERE / "rows" / "runs.json").read_text())["wall_seconds"]
    print(f"\nThe run's wall time: {wall:.0f} s ({wall / 60:.0f} min)")
    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(rows.groupby(["object", "learner", "seed"]).robust_rate.mean().unstack().round(3)
          .to_string())


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
