"""The T-shape and the bottle at the full 128 px patch against the help_cap 0.9 person, six
seeds: the README's reading rule S1-S3 (last section), written before ``rows_seeds345/``
existed.

    python docs/results/paper_person_reseat_factored_cap09_patch128_tb/compare_tb_seeds.py

Reads ``rows/`` (seeds 0-2: prior, baseline, vote) and ``rows_seeds345/`` (seeds 3-5:
prior, baseline, vote and the coin ``mixed_random`` at the vote's seeds 0-2 share) beside
this file. Held forces are the ones the object survived; snatches are counted apart
(they are adversarial by rule and need no vote).
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_pool128_tshape_controls"))
from compare_tshape_controls import (  # noqa: E402
    fell_below_prior,
    per_seed,
    pooled,
    rules_table,
    tables,
    verdict,
    wall_time,
)

OBJECTS = ("t_shape", "bottle")
LEARNERS = ("prior", "baseline", "mixed", "mixed_random")
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)",
         "mixed_random": "coin at the vote's seeds 0–2 share"}
SEEDS345 = (3, 4, 5)


def per_object(six: pd.DataFrame, forces: pd.DataFrame, obj: str) -> tuple[str, str]:
    """S1-S3 on one object; returns (S1's verdict, S2's verdict)."""
    rows, mine = six[six.object == obj], forces[forces.object == obj]
    late = rows[rows.seed.isin(SEEDS345)]
    print(f"\n## {obj}\n")
    print("Robust rate, mean over seeds [95 % CI over seeds], 5 tests × 98 greedy episodes "
          "per seed; the share of held forces each learner recorded (seeds it ran)\n")
    tables(rows, mine, obj, LEARNERS[:3], NAMES, (("S1", "mixed", "baseline"),))
    coin = pooled.rates(rows, obj, "mixed_random")
    print(f"\n{NAMES['mixed_random']}, seeds 3–5: {pooled.interval(coin)}; recorded "
          f"{pooled.kept_share(mine, 'mixed_random')} of its held forces\n")
    rules_table(late, obj, NAMES, (("seeds 3–5 alone", "mixed", "baseline"),
                                   ("S2", "mixed", "mixed_random"),
                                   ("S3", "mixed_random", "baseline")), min_above=2)

    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(per_seed(rows, LEARNERS))
    print(f"\nSeeds whose baseline is below its prior: {fell_below_prior(rows) or 'none'}")
    print(f"Table II of the vote on held forces against intent, seeds 0–5, attacks / helps "
          f"(n): {pooled.table_ii(mine, 'mixed')}; seeds 3–5 alone: "
          f"{pooled.table_ii(mine[mine.seed.isin(SEEDS345)], 'mixed')}")
    snatched = mine[mine.learner == "mixed"].snatched.astype(bool)
    print(f"Snatches among the vote learner's forces (adversarial by rule, not voted): "
          f"{int(snatched.sum())} of {len(snatched)}")
    s2 = verdict(late, "mixed", "mixed_random", obj, min_above=2)
    return verdict(rows, "mixed", "baseline", obj), s2


def main() -> None:
    if not (HERE / "rows_seeds345" / "results.csv").exists():
        print("rows_seeds345/: no results.csv yet; nothing to read")
        return
    six, forces = pooled.load(HERE / "rows", HERE / "rows_seeds345")
    said = {obj: per_object(six, forces, obj) for obj in OBJECTS}

    print("\n## Issue 7's count at the full patch, help_cap 0.9 (these two objects)\n")
    for obj, (s1, s2) in said.items():
        bar_standard = s1.startswith("above") and s2.startswith("above")
        print(f"- {obj}: S1 {s1}; S2 {s2}; counts by p alone: "
              f"{'yes' if s1.startswith('above') else 'no'}; by the bar's standard: "
              f"{'yes' if bar_standard else 'no'}")
    print(f"\nThe seeds 3–5 run's wall time: {wall_time(HERE / 'rows_seeds345')}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
