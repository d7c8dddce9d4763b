"""The bar at the full 128 px patch, help_cap 0.5: a coin at the vote's share against the
vote and the baseline, the README's rules C1'' and C2'' (last section), written before
``rows_cap05_coin012/`` existed.

    python docs/results/paper_person_reseat_factored_cap09_patch128/compare_cap05_coin.py

Reads ``rows_cap05/`` (vote and baseline, seeds 0-2) and ``rows_cap05_coin012/`` (the coin,
``mixed_random``, seeds 0-2, the same priors).
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored"))
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_table_vote"))
from compare import interval, over_seeds, rates, welch  # noqa: E402
from compare_table_vote import kept_share, load, same_prior_rows  # noqa: E402

sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_pool128_tshape_controls"))
from compare_tshape_controls import per_seed  # noqa: E402
from compare_tshape_controls import verdict as seeds_rule  # noqa: E402

OBJ = "bar"


def verdict(rows: pd.DataFrame, a: str, b: str) -> str:
    """p < 0.05 over seeds × tests and the same sign in the mean on at least two thirds of
    the seeds (2 of 3), else level: the shared seeds rule."""
    mine, theirs = rates(rows, OBJ, a), rates(rows, OBJ, b)
    return (f"{a} − {b}: {welch(mine, theirs)}; seeds' means {over_seeds(mine, theirs)}: "
            f"{seeds_rule(rows, a, b, OBJ, min_above=2)}")


def main() -> None:
    vote_rows, vote_forces = load(HERE / "rows_cap05")
    if not (HERE / "rows_cap05_coin012" / "results.csv").exists():
        print("rows_cap05_coin012/: no results.csv yet; nothing to read")
        return
    coin_rows, coin_forces = load(HERE / "rows_cap05_coin012")
    n, same = same_prior_rows(vote_rows, coin_rows, OBJ)
    print(f"Check: the coin run's priors {'equal' if same else 'DIFFER FROM'} the vote run's "
          f"({n} tests)\n")
    rows = pd.concat([vote_rows[vote_rows.learner != "prior"], coin_rows])
    rows = rows[rows.object == OBJ]
    for learner in ("prior", "baseline", "mixed", "mixed_random"):
        print(f"- {learner}: {interval(rates(rows, OBJ, learner))}")
    forces = pd.concat([vote_forces, coin_forces])
    print(f"- share of held forces recorded: vote {kept_share(forces, 'mixed')}, coin "
          f"{kept_share(forces, 'mixed_random')}\n")
    print(f"C1'': {verdict(rows, 'mixed', 'mixed_random')}")
    print(f"C2'': {verdict(rows, 'mixed_random', 'baseline')}\n")
    print(per_seed(rows))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
