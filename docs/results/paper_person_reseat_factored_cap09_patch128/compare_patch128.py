"""The bar at 128 px against the help_cap 0.9 person (factored R): the README's reading
rule P1–P3, beside the bar's 64 px run of the same setting and the 128 px run at help_cap
0.5 with the direct R (other priors, same tests: read side by side).

    python docs/results/paper_person_reseat_factored_cap09_patch128/compare_patch128.py

Reads ``rows/`` beside this file (``results.csv``, ``classification.csv.gz``); prints the
robust rates per seed, seed 1's per test, and the training grasps' lever arms and help
shares over iterations 75–99.
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
CAP09 = HERE.parent / "paper_person_reseat_factored_cap09"
PATCH128 = HERE.parent / "paper_person_reseat_patch128"
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored"))
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored_cap09_table_vote"))
from compare import interval, over_seeds, rates, welch  # noqa: E402
from compare_table_vote import (  # noqa: E402
    anova_over_seeds,
    fragile_helps,
    kept_share,
    load,
    table_ii,
)

OBJ = "bar"
LEARNERS = ("prior", "baseline", "mixed_intent", "mixed")


def main() -> None:
    rows, forces = load(HERE / "rows")
    small = pd.concat([load(CAP09 / "rows_rest")[0], load(CAP09 / "rows_intent_rest")[0]])
    small = small[small.object == OBJ].drop_duplicates()
    direct, direct_forces = load(PATCH128 / "rows")
    print("| learner | 128 px, cap 0.9, factored (this run) | 64 px, cap 0.9, factored | "
          "128 px, cap 0.5, direct |")
    print("|---|---|---|---|")
    for learner in LEARNERS:
        cells = [interval(rates(r, OBJ, learner)) if len(rates(r, OBJ, learner)) else "—"
                 for r in (rows, small, direct)]
        print(f"| {learner} | " + " | ".join(cells) + " |")
    base = rates(rows, OBJ, "baseline")
    print("\n| against the baseline (this run) | Welch over seeds × tests | seeds' means | "
          "two-way ANOVA |")
    print("|---|---|---|---|")
    for name, learner in (("P1: intent oracle", "mixed_intent"), ("P2: vote", "mixed"),
                          ("prior", "prior")):
        mine = rates(rows, OBJ, learner)
        print(f"| {name} | {welch(mine, base)} | {over_seeds(mine, base)} | "
              f"{anova_over_seeds(rows, OBJ, learner, 'baseline')} |")
    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(rows[rows.object == OBJ].groupby(["learner", "seed"]).robust_rate.mean()
          .unstack().round(3).to_string())
    print("\nSeed 1 by test:\n")
    one = rows[(rows.object == OBJ) & (rows.seed == 1)]
    print(one.pivot_table(index="learner", columns="test", values="robust_rate").round(2)
          .to_string())
    late = forces[forces.iteration >= 75]  # the last 25 iterations of each learner
    print("\nTraining forces of iterations 75–99: the grasps' median lever arm (cm), and the "
          "share of the forces that were helps\n")
    print(late.groupby(["learner", "seed"]).lever_arm_cm.median().unstack().round(2)
          .to_string())
    print()
    print(late.assign(help=late.intent == "collaborative").groupby(["learner", "seed"])
          .help.mean().unstack().round(2).to_string())
    print("\nP3, Table II of the vote on held forces against intent, attacks / helps (n):")
    print(f"- this run: {table_ii(forces, 'mixed')}; fragile grasps' helps (lever arm ≥ 4 cm) "
          f"called collaborative: {fragile_helps(forces, 'mixed')}")
    print(f"- 128 px, cap 0.5, direct R: {table_ii(direct_forces, 'mixed')}")
    print("\nShare of held forces recorded: "
          + ", ".join(f"{le} {kept_share(forces, le)}" for le in ("mixed", "mixed_intent")))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
