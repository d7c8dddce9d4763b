"""The intent oracle on the pooled 128 px round nut, six seeds: the README's reading rule
R1-R3.

    python docs/results/paper_person_reseat_factored_cap09_pool128_roundnut_intent/\\
compare_roundnut_intent.py

Reads the prior, baseline and vote rows of seeds 0-2
(``../paper_person_reseat_factored_cap09_pool128/rows/``) and 3-5
(``../paper_person_reseat_factored_cap09_pool128_seeds345/rows/``), and this folder's
``rows/`` (the intent oracle, seeds 0-5).
"""

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored_cap09_pool128_tshape_controls"))
from compare_tshape_controls import SEEDS345, pooled, tables  # noqa: E402

OBJ = "round_nut"
LEARNERS = ("prior", "baseline", "mixed", "mixed_intent")
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)",
         "mixed_intent": "intent oracle"}


def main() -> None:
    main_rows, main_forces = pooled.load(pooled.POOL128 / "rows", SEEDS345 / "rows")
    oracle, oracle_forces = pooled.load(HERE / "rows")
    n, same = pooled.same_prior_rows(oracle, main_rows, OBJ)
    print(f"Check: the run's prior, test for test the committed runs': "
          f"{'the same' if same else 'DIFFERENT'} ({n} tests)")
    six = pd.concat([main_rows[main_rows.object == OBJ], oracle[oracle.learner != "prior"]])
    forces = pd.concat([main_forces, oracle_forces])
    forces = forces[forces.object == OBJ]

    print("\nRound nut, robust rate, mean over seeds [95 % CI over seeds], 5 tests x 98 greedy "
          "episodes per seed; the share of held forces each learner recorded\n")
    tables(six, forces, OBJ, LEARNERS, NAMES,
           (("R1", "mixed_intent", "baseline"), ("R2", "mixed_intent", "mixed"),
            ("–", "mixed", "baseline")))

    print("\nR3, per seed (robust rate, mean of 5 tests):\n")
    print(six.groupby(["learner", "seed"]).robust_rate.mean().unstack()
          .reindex(list(LEARNERS)).round(3).to_string())
    wall = json.loads((HERE / "rows" / "runs.json").read_text())["wall_seconds"]
    print(f"\nThe run's wall time: {wall:.0f} s ({wall / 60:.0f} min)")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
