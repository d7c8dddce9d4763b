"""The half nut at the full 128 px patch against the help_cap 0.9 person, six seeds: the
README's rule H1 (last section), written before ``rows_halfnut345/`` existed.

    python docs/results/paper_person_reseat_factored_cap09_patch128_nuts/compare_halfnut_seeds.py

Reads ``rows/`` (seeds 0-2) and ``rows_halfnut345/`` (seeds 3-5) beside this file: the
prior, the baseline and the printed vote. Held forces are the ones the object survived;
snatches are counted apart.
"""

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored_cap09_pool128_tshape_controls"))
from compare_tshape_controls import (  # noqa: E402
    per_seed,
    pooled,
    rules_table,
    tables,
    wall_time,
)

OBJ = "half_nut"
LEARNERS = ("prior", "baseline", "mixed")
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)"}


def main() -> None:
    if not (HERE / "rows_halfnut345" / "results.csv").exists():
        print("rows_halfnut345/: no results.csv yet; nothing to read")
        return
    six, forces = pooled.load(HERE / "rows", HERE / "rows_halfnut345")
    six, forces = six[six.object == OBJ], forces[forces.object == OBJ]
    print("Half nut, robust rate, mean over seeds [95 % CI over seeds], 5 tests × 98 greedy "
          "episodes per seed; the share of held forces each learner recorded\n")
    tables(six, forces, OBJ, LEARNERS, NAMES, (("H1", "mixed", "baseline"),))
    print()
    rules_table(six[six.seed.isin((3, 4, 5))], OBJ, NAMES,
                (("seeds 3–5 alone", "mixed", "baseline"),), min_above=2)
    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(per_seed(six, LEARNERS))
    print(f"\nTable II of the vote on held forces against intent, seeds 0–5, attacks / helps "
          f"(n): {pooled.table_ii(forces, 'mixed')}")
    print(f"\nThe seeds 3–5 run's wall time: {wall_time(HERE / 'rows_halfnut345')}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
