"""The bar at 128 px against the help_cap 0.9 person (factored R): the README's reading
rule P1–P3, beside the bar's 64 px run of the same setting and the 128 px run at help_cap
0.5 with the direct R (other priors, same tests: read side by side).

    python docs/results/paper_person_reseat_factored_cap09_patch128/compare_patch128.py

Reads ``rows/`` beside this file (``results.csv``, ``classification.csv.gz``); prints the
robust rates per seed, seed 1's per test, and the training grasps' lever arms and help
shares over iterations 75–99. Where ``rows_seeds345/`` is there too it reads the
replication by the README's rule R1–R3 (seeds 3–5 alone, seeds 0–5 pooled, the coin
``mixed_random`` on seeds 3–5 only).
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
sys.path.insert(0, str(CAP09))
from compare import interval, over_seeds, rates, welch  # noqa: E402
from compare_caps import hold_examples  # noqa: E402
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
    if (HERE / "rows_seeds345" / "results.csv").exists():
        replication(rows, forces, *load(HERE / "rows_seeds345"))


def replication(rows: pd.DataFrame, forces: pd.DataFrame, again: pd.DataFrame,
                again_forces: pd.DataFrame) -> None:
    """R1–R3 of the README: seeds 3–5 alone and seeds 0–5 pooled."""
    pooled = pd.concat([rows, again])
    print("\n## Replication, seeds 3–5 (R1–R3)\n")
    print("| learner | seeds 0–2 | seeds 3–5 | seeds 0–5 |")
    print("|---|---|---|---|")
    for learner in LEARNERS + ("mixed_random",):
        cells = [interval(rates(r, OBJ, learner)) if len(rates(r, OBJ, learner)) else "—"
                 for r in (rows, again, pooled)]
        print(f"| {learner} | " + " | ".join(cells) + " |")
    print("\n| test | seeds 3–5: Welch over seeds × tests | seeds' means | two-way ANOVA | "
          "seeds 0–5: Welch | seeds' means | two-way ANOVA |")
    print("|---|---|---|---|---|---|---|")
    for name, learner, other in (("R1: intent oracle − baseline", "mixed_intent", "baseline"),
                                 ("R2: vote − baseline", "mixed", "baseline"),
                                 ("prior − baseline", "prior", "baseline"),
                                 ("R3: vote − coin", "mixed", "mixed_random"),
                                 ("coin − baseline", "mixed_random", "baseline")):
        cells = []
        for r in (again, pooled):
            if "mixed_random" in (learner, other) and r is pooled:
                cells += ["—"] * 3  # the coin ran on seeds 3–5 only
                continue
            mine, theirs = rates(r, OBJ, learner), rates(r, OBJ, other)
            cells += [welch(mine, theirs), over_seeds(mine, theirs),
                      anova_over_seeds(r, OBJ, learner, other)]
        print(f"| {name} | " + " | ".join(cells) + " |")
    print("\nPer seed, seeds 3–5 (robust rate, mean of 5 tests):\n")
    per_seed = again[again.object == OBJ].groupby(["learner", "seed"]).robust_rate.mean()
    print(per_seed.unstack().round(3).to_string())
    table = per_seed.unstack()
    fell = [int(s) for s in table.columns if table.loc["baseline", s] < table.loc["prior", s]]
    print(f"\nSeeds 3–5 whose baseline is below its prior (mean of 5 tests): {fell or 'none'}")
    print("\nSeeds 3–5, Table II of the vote on held forces against intent, attacks / helps "
          f"(n): {table_ii(again_forces, 'mixed')}; fragile grasps' helps called "
          f"collaborative: {fragile_helps(again_forces, 'mixed')}")
    print("Share of held forces recorded, seeds 3–5: "
          + ", ".join(f"{le} {kept_share(again_forces, le)}"
                      for le in ("mixed", "mixed_intent", "mixed_random")))
    print("\nWhat P(hold | lift) met after the fork, seeds 3–5 (forces the learner recorded):\n")
    print(hold_examples(again_forces[again_forces.object == OBJ]).to_string())


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
