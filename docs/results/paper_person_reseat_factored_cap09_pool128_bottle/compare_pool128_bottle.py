"""The bottle at the pooled 128 px view against the help_cap 0.9 person (factored R): the
README's reading rule R1-R3 — the vote's replication on seeds 3-5, the intent oracle and
a coin at the vote's share (0.674) — beside the committed seeds 0-2 run.

    python docs/results/paper_person_reseat_factored_cap09_pool128_bottle/compare_pool128_bottle.py

Reads ``rows_seeds345/`` beside this file (run A: seeds 3-5, baseline, vote, intent oracle,
coin), ``rows_controls012/`` where it is there (run B: seeds 0-2, the oracle and the coin)
and the committed seeds 0-2 rows of ``../paper_person_reseat_factored_cap09_pool128/rows/``
(prior, baseline, vote).
"""

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
POOL128 = HERE.parent / "paper_person_reseat_factored_cap09_pool128"
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored"))
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored_cap09_table_vote"))
# The pooled view's later scripts import this module for these statistics (welch_p too).
from compare import interval, over_seeds, rates, welch, welch_p  # noqa: E402, F401
from compare_table_vote import (  # noqa: E402
    anova_over_seeds,
    kept_share,
    load,
    same_prior_rows,
    table_ii,
)

OBJ = "bottle"
LEARNERS = ("prior", "baseline", "mixed", "mixed_intent", "mixed_random")
TESTS = (("R1: vote − baseline", "mixed", "baseline"),
         ("R2: intent oracle − baseline", "mixed_intent", "baseline"),
         ("R3: vote − coin", "mixed", "mixed_random"),
         ("coin − baseline", "mixed_random", "baseline"),
         ("intent oracle − vote", "mixed_intent", "mixed"),
         ("baseline − prior", "baseline", "prior"))


def cell(r: pd.DataFrame, learner: str) -> str:
    mine = rates(r, OBJ, learner)
    return interval(mine) if len(mine) else "—"


def compared(r: pd.DataFrame, learner: str, other: str) -> list[str]:
    mine, theirs = rates(r, OBJ, learner), rates(r, OBJ, other)
    if not (len(mine) and len(theirs)):
        return ["—"] * 3
    return [welch(mine, theirs), over_seeds(mine, theirs),
            anova_over_seeds(r, OBJ, learner, other)]


def bottle(folder: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    rows, forces = load(folder)
    return rows[rows.object == OBJ], forces[forces.object == OBJ]


def main() -> None:
    first, first_forces = bottle(POOL128 / "rows")
    again, again_forces = bottle(HERE / "rows_seeds345")
    controls = HERE / "rows_controls012"
    if (controls / "results.csv").exists():
        extra, extra_forces = bottle(controls)
        n, same = same_prior_rows(extra, first, OBJ)
        print(f"Check: run B's prior, seeds 0–2, test for test the committed run's: "
              f"{'the same' if same else 'DIFFERENT'} ({n} tests)\n")
        # The prior of seeds 0-2 is in both; keep the committed run's rows of it.
        first = pd.concat([first, extra[extra.learner != "prior"]])
        first_forces = pd.concat([first_forces, extra_forces])
    pooled = pd.concat([first, again])
    pooled_forces = pd.concat([first_forces, again_forces])

    print("Robust rate, mean over seeds [95 % CI over seeds], 5 tests x 98 greedy episodes "
          "per seed\n")
    print("| learner | seeds 0–2 | seeds 3–5 | seeds 0–5 |")
    print("|---|---|---|---|")
    for learner in LEARNERS:
        print(f"| {learner} | " + " | ".join(cell(r, learner) for r in (first, again, pooled))
              + " |")
    groups = (("seeds 0–2", first), ("seeds 3–5", again), ("seeds 0–5", pooled))
    for name, r in groups:
        print(f"\n{name}:\n")
        print("| test | Welch over seeds × tests | seeds' means | two-way ANOVA |")
        print("|---|---|---|---|")
        for test, learner, other in TESTS:
            print(f"| {test} | " + " | ".join(compared(r, learner, other)) + " |")

    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(pooled.groupby(["learner", "seed"]).robust_rate.mean().unstack().round(3)
          .to_string())
    print("\nTable II of the vote on held forces against intent, attacks / helps called "
          "right (n):")
    for name, f in (("seeds 0–2", first_forces), ("seeds 3–5", again_forces),
                    ("seeds 0–5", pooled_forces)):
        print(f"- {name}: {table_ii(f, 'mixed')}")
    print("\nShare of held forces recorded (seeds 3–5; seeds 0–5):")
    for learner in ("mixed", "mixed_intent", "mixed_random"):
        print(f"- {learner}: {kept_share(again_forces, learner)}; "
              f"{kept_share(pooled_forces, learner)}")
    for name in ("rows_seeds345", "rows_controls012"):
        runs = HERE / name / "runs.json"
        if runs.exists():
            wall = json.loads(runs.read_text())["wall_seconds"]
            print(f"\n{name}: the run's wall time {wall:.0f} s ({wall / 60:.0f} min)")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
