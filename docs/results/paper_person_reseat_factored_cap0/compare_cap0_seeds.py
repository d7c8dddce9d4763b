"""help_cap 0 over six seeds: the README's rules Z0', Z1', Z4 and Z3' (last section),
written before seeds 3-5's rows existed.

    python docs/results/paper_person_reseat_factored_cap0/compare_cap0_seeds.py

Reads ``rows/`` and ``rows_rest/`` (seeds 0-2) and ``rows_seeds345/`` (seeds 3-5) beside
this file, and for Z0' the committed seeds 3-5 priors of the same setting.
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
from compare_table_vote import held_votes, load, same_prior_rows  # noqa: E402

OBJECTS = ("t_shape", "bottle", "bar", "half_nut", "round_nut")
# Z0': the committed runs whose seeds 3-5 priors are this run's (64 px, factored R).
TWINS = {"t_shape": RESULTS / "paper_person_reseat_factored_cap09" / "rows_seeds345",
         "bottle": RESULTS / "paper_person_reseat_factored_cap09" / "rows_seeds345",
         "round_nut": RESULTS / "paper_person_reseat_factored_cap09_table_vote"
         / "rows_round_nut_seeds345"}
SEED_SETS = ((0, 1, 2), (3, 4, 5), (0, 1, 2, 3, 4, 5))


def held_attacks_called_right(forces: pd.DataFrame, obj: str) -> str:
    held = held_votes(forces[forces.object == obj], "mixed")
    attacks = held[held.intent == "adversarial"]
    if not len(attacks):
        return "—"
    return f"{(attacks.label == 'adversarial').mean():.2f} ({len(attacks)})"


def main() -> None:
    early, early_forces = load(HERE / "rows", HERE / "rows_rest")
    if not (HERE / "rows_seeds345" / "results.csv").exists():
        print("rows_seeds345/: no results.csv yet; nothing to read")
        return
    late, late_forces = load(HERE / "rows_seeds345")
    rows = pd.concat([early, late])

    print("Z0': the seeds 3–5 priors' test rows against the committed twins")
    for obj, twin in TWINS.items():
        n, same = same_prior_rows(late, load(twin)[0], obj)
        print(f"  {obj}: {'the same' if same else 'DIFFERENT'} ({n} tests)")

    print("\nRobust rate at help_cap 0, mean over seeds [95 % CI over seeds], 5 tests × 98 "
          "greedy episodes per seed\n")
    print("| object | seeds | prior | mixed | baseline | mixed − baseline (Welch over seeds × "
          "tests) | seeds' means |")
    print("|---|---|---|---|---|---|---|")
    below, within = 0, []
    for obj in OBJECTS:
        for seeds in SEED_SETS:
            r = rows[rows.seed.isin(seeds)]
            mixed, baseline = rates(r, obj, "mixed"), rates(r, obj, "baseline")
            print(f"| {obj} | {seeds[0]}–{seeds[-1]} | {interval(rates(r, obj, 'prior'))} | "
                  f"{interval(mixed)} | {interval(baseline)} | {welch(mixed, baseline)} | "
                  f"{over_seeds(mixed, baseline)} |")
        mixed, baseline = rates(rows, obj, "mixed"), rates(rows, obj, "baseline")
        below += int(mixed.robust_rate.mean() < baseline.robust_rate.mean())
        if welch_p(mixed, baseline) >= 0.05:
            within.append(obj)

    print(f"\nZ1' (six seeds, Welch p ≥ 0.05): within noise on {len(within)} of "
          f"{len(OBJECTS)}: {', '.join(within) or 'none'}")
    print(f"Z4: the mixed learner's six-seed mean below the baseline's on {below} of "
          f"{len(OBJECTS)} (the prediction: at least 4) — "
          f"{'met' if below >= 4 else 'missed'}")

    print("\nZ3': the vote's held attacks called adversarial (n)\n")
    print("| object | seeds 0–2 | seeds 3–5 |")
    print("|---|---|---|")
    for obj in OBJECTS:
        print(f"| {obj} | {held_attacks_called_right(early_forces, obj)} | "
              f"{held_attacks_called_right(late_forces, obj)} |")

    print("\nPer seed (robust rate, mean of 5 tests):\n")
    table = rows.groupby(["object", "learner", "seed"]).robust_rate.mean().unstack()
    print(table.round(3).to_string())


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
