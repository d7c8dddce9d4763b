"""The full 128 px patch on the T-shape and the bottle against the help_cap 0.9 person
(factored R, seeds 0-2): the README's reading rule P1-P2, beside the pooled 128 px view
and the 64 px run of the same setting (other priors, the same tests: read side by side),
and the bar's full-patch run for the count over the three long objects.

    python docs/results/paper_person_reseat_factored_cap09_patch128_tb/compare_patch128_tb.py

Reads ``rows/`` beside this file (``results.csv``, ``classification.csv.gz``); the pooled
rows from ``../paper_person_reseat_factored_cap09_pool128/rows/`` (and, for the bottle's
Table II over six seeds, ``../paper_person_reseat_factored_cap09_pool128_bottle/
rows_seeds345/``), the 64 px rows from ``../paper_person_reseat_factored_cap09/rows/`` and
the bar's full 128 px rows from ``../paper_person_reseat_factored_cap09_patch128/rows/``.
"""

import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored"))
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_table_vote"))
from compare import interval, over_seeds, rates, welch, welch_p  # noqa: E402
from compare_table_vote import anova_over_seeds, kept_share, load, table_ii  # noqa: E402

OBJECTS = ("t_shape", "bottle")
LEARNERS = ("prior", "baseline", "mixed")
SEEDS = [0, 1, 2]


def main() -> None:
    rows, forces = load(HERE / "rows")
    pooled, pooled_forces = load(RESULTS / "paper_person_reseat_factored_cap09_pool128" / "rows")
    small, small_forces = load(RESULTS / "paper_person_reseat_factored_cap09" / "rows")
    small = small[small.seed.isin(SEEDS)]
    small_forces = small_forces[small_forces.seed.isin(SEEDS)]
    bar, bar_forces = load(RESULTS / "paper_person_reseat_factored_cap09_patch128" / "rows")

    print("Robust rate, mean over seeds 0-2 [95 % CI over seeds], 5 tests x 98 greedy "
          "episodes per seed\n")
    print("| object | learner | full 128 px (this run) | pooled 128 px | 64 px |")
    print("|---|---|---|---|---|")
    for obj in OBJECTS:
        for learner in LEARNERS:
            cells = [interval(rates(r, obj, learner)) for r in (rows, pooled, small)]
            print(f"| {obj} | {learner} | " + " | ".join(cells) + " |")

    print("\nP1: the vote against the baseline (Welch over seeds x tests; the seeds' means; "
          "two-way ANOVA learner x seed)\n")
    print("| object | mixed − baseline | seeds' means | ANOVA | baseline − prior | "
          "mixed − prior | pooled mixed − baseline |")
    print("|---|---|---|---|---|---|---|")
    above = []
    for obj in OBJECTS:
        mine, base, prior = (rates(rows, obj, le) for le in ("mixed", "baseline", "prior"))
        if welch_p(mine, base) < 0.05 and mine.robust_rate.mean() > base.robust_rate.mean():
            above.append(obj)
        print(f"| {obj} | {welch(mine, base)} | {over_seeds(mine, base)} | "
              f"{anova_over_seeds(rows, obj, 'mixed', 'baseline')} | {welch(base, prior)} | "
              f"{welch(mine, prior)} | "
              f"{welch(rates(pooled, obj, 'mixed'), rates(pooled, obj, 'baseline'))} |")
    bar_mine, bar_base = rates(bar, "bar", "mixed"), rates(bar, "bar", "baseline")
    bar_above = welch_p(bar_mine, bar_base) < 0.05 and (
        bar_mine.robust_rate.mean() > bar_base.robust_rate.mean())
    print(f"\nP1: the vote is above the baseline (p < 0.05) on {len(above)} of "
          f"{len(OBJECTS)}: {', '.join(above) or 'none'}; with the bar's full-patch run "
          f"(seeds 0-2: {welch(bar_mine, bar_base)}) on "
          f"{len(above) + int(bar_above)} of 3 long objects")

    print("\nFull 128 px − pooled 128 px, seeds 0-2 (other priors, the same tests; Welch "
          "over seeds x tests)\n")
    print("| object | " + " | ".join(LEARNERS) + " |")
    print("|---|" + "---|" * len(LEARNERS))
    for obj in OBJECTS:
        print(f"| {obj} | " + " | ".join(welch(rates(rows, obj, le), rates(pooled, obj, le))
                                         for le in LEARNERS) + " |")

    bottle6 = load(RESULTS / "paper_person_reseat_factored_cap09_pool128" / "rows",
                   RESULTS / "paper_person_reseat_factored_cap09_pool128_bottle"
                   / "rows_seeds345")[1]
    bottle6 = bottle6[bottle6.object == "bottle"]
    print("\nP2: Table II of the vote on held forces against intent, attacks / helps called "
          "right (n), and the share of held forces it recorded\n")
    print("| object | full 128 px (this run) | recorded | pooled 128 px | 64 px |")
    print("|---|---|---|---|---|")
    for obj in OBJECTS:
        here = forces[forces.object == obj]
        print(f"| {obj} | {table_ii(here, 'mixed')} | {kept_share(here, 'mixed')} | "
              f"{table_ii(pooled_forces[pooled_forces.object == obj], 'mixed')} | "
              f"{table_ii(small_forces[small_forces.object == obj], 'mixed')} |")
    print(f"\nThe bottle's pooled view over seeds 0-5: {table_ii(bottle6, 'mixed')}; the bar's "
          f"full patch, seeds 0-2: {table_ii(bar_forces[bar_forces.object == 'bar'], 'mixed')}")

    wall = json.loads((HERE / "rows" / "runs.json").read_text())["wall_seconds"]
    print(f"\nThe run's wall time: {wall:.0f} s ({wall / 60:.0f} min)")
    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(rows.groupby(["object", "learner", "seed"]).robust_rate.mean().unstack().round(3)
          .to_string())


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
