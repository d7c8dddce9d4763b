"""help_cap 0.9, 64 px, the factored R: the vote, the baseline and the intent oracle over six
seeds on all five objects — the README's rules D0, B1', B2' and V' (last section), written
before ``rows_barnut_seeds345/`` existed.

    python docs/results/paper_person_reseat_factored_cap09/compare_six_seeds.py

Seeds 0-2: ``rows/`` (T-shape, bottle), ``rows_rest/`` (bar, half nut, round nut: vote and
baseline), ``rows_intent_rest/`` (bar, half nut: intent oracle). Seeds 3-5:
``rows_seeds345/`` (T-shape, bottle) and ``rows_barnut_seeds345/`` (bar, half nut). The
round nut's seeds 3-5 and its intent oracle (seeds 0-5) are in
``../paper_person_reseat_factored_cap09_table_vote/``.
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
TABLE_VIEW = RESULTS / "paper_person_reseat_factored_cap09_table_vote"
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored"))
sys.path.insert(0, str(TABLE_VIEW))
from compare import interval, over_seeds, rates, welch, welch_p  # noqa: E402
from compare_table_vote import load, same_prior_rows  # noqa: E402

OBJECTS = ("t_shape", "bottle", "bar", "half_nut", "round_nut")
LEARNERS = ("prior", "baseline", "mixed", "mixed_intent")
NEW = HERE / "rows_barnut_seeds345"
CAP0 = RESULTS / "paper_person_reseat_factored_cap0" / "rows_seeds345"


def six_seeds() -> pd.DataFrame:
    """Every test row of the four learners, seeds 0-5, one prior per (object, seed)."""
    folders = [HERE / "rows", HERE / "rows_rest", HERE / "rows_intent_rest", HERE / "rows_seeds345",
               NEW, TABLE_VIEW / "rows_round_nut_seeds345", TABLE_VIEW / "rows_intent_round_nut"]
    rows = pd.concat(pd.read_csv(f / "results.csv") for f in folders)
    rows = rows[rows.learner.isin(LEARNERS)]
    # Several folders carry the same prior (a determinism check each); keep one copy.
    return rows.drop_duplicates(["object", "learner", "seed", "test"])


def verdict(rows: pd.DataFrame, obj: str, a: str, b: str) -> tuple[str, str]:
    mine, theirs = rates(rows, obj, a), rates(rows, obj, b)
    p = welch_p(mine, theirs)
    higher = mine.robust_rate.mean() > theirs.robust_rate.mean()
    word = "above" if p < 0.05 and higher else "below" if p < 0.05 else "level"
    return word, f"{welch(mine, theirs)}; {over_seeds(mine, theirs)}"


def main() -> None:
    if not (NEW / "results.csv").exists():
        print(f"{NEW.name}/: no results.csv yet; nothing to read")
        return
    new = load(NEW)[0]
    twin = load(CAP0)[0]
    for obj in ("bar", "half_nut"):
        n, same = same_prior_rows(new, twin, obj)
        print(f"D0 {obj}: the seeds 3–5 prior against help_cap 0's: "
              f"{'the same' if same else 'DIFFERENT'} ({n} tests)")

    rows = six_seeds()
    seeds = rows.groupby(["object", "learner"]).seed.nunique().unstack()
    print("\nSeeds per (object, learner):\n")
    print(seeds.reindex(OBJECTS).to_string())

    print("\nRobust rate, seeds 0–5, mean over seeds [95 % CI over seeds], 5 tests × 98 "
          "greedy episodes per seed\n")
    print("| object | prior | baseline | vote | intent oracle | vote − baseline | "
          "intent oracle − baseline |")
    print("|---|---|---|---|---|---|---|")
    counts = {"mixed": [], "mixed_intent": []}
    for obj in OBJECTS:
        cells = [interval(rates(rows, obj, learner)) for learner in LEARNERS]
        tests = []
        for learner in counts:
            word, text = verdict(rows, obj, learner, "baseline")
            tests.append(f"{text} ({word})")
            if word == "above":
                counts[learner].append(obj)
        print(f"| {obj} | " + " | ".join(cells + tests) + " |")
    print("\n(Welch over seeds × tests; then over the seeds' means.)")
    for learner, rule in (("mixed_intent", "B2'"), ("mixed", "V'")):
        above = counts[learner]
        print(f"{rule}: {'the intent oracle' if learner == 'mixed_intent' else 'the vote'} "
              f"beats the baseline on {len(above)} of 5: {', '.join(above) or 'none'}")

    late = rows[rows.seed.isin((3, 4, 5))]
    print("\nSeeds 3–5 alone, the bar and the half nut:\n")
    for obj in ("bar", "half_nut"):
        for learner in ("mixed", "mixed_intent"):
            print(f"  {obj} {learner} − baseline: "
                  f"{welch(rates(late, obj, learner), rates(late, obj, 'baseline'))}")

    print("\nPer seed (robust rate, mean of 5 tests):\n")
    table = rows.groupby(["object", "learner", "seed"]).robust_rate.mean().unstack()
    print(table.round(3).to_string())


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
