"""The T-shape and the bottle at the full 128 px patch against the help_cap 0.9 person
(factored R): the README's reading rule P1-P2, written before the run had finished (and
before any of its rows were read), to be run once seeds 0-2 have all run.

    python docs/results/paper_person_reseat_factored_cap09_patch128_tb/compare_tb.py [ROWS]

Reads ``ROWS`` (default ``rows/`` beside this file: the finished run's ``results.csv``,
``classification.csv.gz`` and ``runs.json``); beside it, read side by side (other priors,
the same tests), the pooled 128 px view's rows of the same seeds
(``../paper_person_reseat_factored_cap09_pool128/rows/``) and, for P2, the pooled view's
bottle on seeds 3-5 (``../paper_person_reseat_factored_cap09_pool128_bottle/rows_seeds345/``),
the 64 px run of this setting (``../paper_person_reseat_factored_cap09/rows/``) and the
64 px run whose T-shape vote the README quotes (``../paper_person_reseat_factored/rows/``).

P1's verdict per object: the vote above the baseline where Welch's test over seeds x
tests gives p < 0.05 and the vote's mean is higher, below where p < 0.05 and it is lower,
else level (the seeds' means and the two-way ANOVA with seeds as a factor beside it).
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored"))
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_table_vote"))
from compare import interval, over_seeds, rates, welch, welch_p  # noqa: E402
from compare_table_vote import anova_over_seeds, kept_share, load, table_ii  # noqa: E402

OBJECTS = ("t_shape", "bottle")
SEEDS = (0, 1, 2)
LEARNERS = ("prior", "baseline", "mixed")
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)"}
POOLED = RESULTS / "paper_person_reseat_factored_cap09_pool128" / "rows"
POOLED_BOTTLE_345 = RESULTS / "paper_person_reseat_factored_cap09_pool128_bottle" / "rows_seeds345"
SMALL = RESULTS / "paper_person_reseat_factored_cap09" / "rows"
SMALL_CAP1 = RESULTS / "paper_person_reseat_factored" / "rows"


def verdict(rows: pd.DataFrame, obj: str, a: str = "mixed", b: str = "baseline") -> str:
    """P1's rule: above / below where Welch over seeds x tests gives p < 0.05, else level."""
    mine, theirs = rates(rows, obj, a), rates(rows, obj, b)
    if welch_p(mine, theirs) >= 0.05:
        return "level"
    return "above" if mine.robust_rate.mean() > theirs.robust_rate.mean() else "below"


def held_on(forces: pd.DataFrame, obj: str, learner: str = "mixed") -> str:
    """Table II of ``learner`` on ``obj``'s held forces against intent, or a dash."""
    mine = forces[forces.object == obj]
    return table_ii(mine, learner) if (mine.learner == learner).any() else "—"


def per_object(rows: pd.DataFrame, forces: pd.DataFrame, pooled: pd.DataFrame,
               obj: str) -> None:
    """P1 on one object: rates beside the pooled view, the tests, the per-seed rates."""
    print(f"\n## {obj}\n")
    print("| learner | full 128 px patch (this run) | pooled 128 px view, same seeds | "
          "held forces recorded (this run) |")
    print("|---|---|---|---|")
    for learner in LEARNERS:
        cells = [interval(rates(r, obj, learner)) if len(rates(r, obj, learner)) else "—"
                 for r in (rows, pooled)]
        share = kept_share(forces[forces.object == obj], learner) \
            if learner != "prior" else "–"
        print(f"| {NAMES[learner]} | " + " | ".join(cells) + f" | {share} |")
    print("\n| this run | Welch over seeds × tests | seeds' means | two-way ANOVA |")
    print("|---|---|---|---|")
    for name, a, b in (("P1: vote − baseline", "mixed", "baseline"),
                       ("baseline − prior", "baseline", "prior"),
                       ("vote − prior", "mixed", "prior")):
        mine, theirs = rates(rows, obj, a), rates(rows, obj, b)
        print(f"| {name} | {welch(mine, theirs)} | {over_seeds(mine, theirs)} | "
              f"{anova_over_seeds(rows, obj, a, b)} |")
    said = {"above": "above", "level": "level with", "below": "below"}[verdict(rows, obj)]
    print(f"\nP1 on the {obj}: the vote is **{said}** the baseline.")
    per_seed = rows[rows.object == obj].groupby(["learner", "seed"]).robust_rate.mean()
    table = per_seed.unstack()
    print("\nPer seed (robust rate, mean of the tests):\n")
    print(table.reindex(list(LEARNERS)).round(3).to_string())
    fell = [int(s) for s in table.columns
            if table.loc["baseline", s] < table.loc["prior", s]]
    print(f"\nSeeds whose baseline is below its prior: {fell or 'none'}")


def load_run(folder: Path):
    """The run's rows and forces and the pooled view's of the same seeds, or None (said)
    where the run's rows are not there."""
    if not (folder / "results.csv").exists():
        print(f"{folder}: no results.csv (the run has not finished, or its rows were not "
              "copied there); nothing to read")
        return None
    rows, forces = load(folder)
    seeds = sorted(set(rows.seed))
    print(f"Rows: {folder} (seeds {seeds}; the reading rule asks for seeds {list(SEEDS)})")
    pooled, pooled_forces = load(POOLED)
    return rows, forces, pooled[pooled.seed.isin(seeds)], pooled_forces


def main(folder: Path) -> None:
    loaded = load_run(folder)
    if loaded is None:
        return
    rows, forces, pooled, pooled_forces = loaded
    for obj in OBJECTS:
        per_object(rows, forces, pooled, obj)

    print("\n## P2: Table II of the vote on held forces against intent, attacks / helps (n)\n")
    bottle345 = load(POOLED_BOTTLE_345)[1] if (POOLED_BOTTLE_345 / "results.csv").exists() \
        else None
    small, small_cap1 = load(SMALL)[1], load(SMALL_CAP1)[1]
    print("| object | full 128 px patch (this run) | pooled view, seeds 0–2 | "
          "pooled view, seeds 0–5 | 64 px, cap 0.9 | 64 px, cap 1 (the README's 0.95 / 0.91) |")
    print("|---|---|---|---|---|---|")
    for obj in OBJECTS:
        six = (held_on(pd.concat([pooled_forces, bottle345]), obj)
               if obj == "bottle" and bottle345 is not None else "—")
        print(f"| {obj} | {held_on(forces, obj)} | {held_on(pooled_forces, obj)} | {six} | "
              f"{held_on(small, obj)} | {held_on(small_cap1, obj)} |")
    print("\nIssue 7's target: ≥ 0.80 on both classes. Counted with the bar's full-patch "
          "result (the vote above the baseline, `../paper_person_reseat_factored_cap09_"
          "patch128/`), P1 says on how many of the three long objects the full patch wins.")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "rows")
