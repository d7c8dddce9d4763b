"""The round nut at the full 128 px patch: its controls (seeds 0-2) and replication (seeds
3-5), read by the README's rule C1, C2 and R (last section), written before either run had
finished and before any of their rows were read.

    python docs/results/paper_person_reseat_factored_cap09_patch128_nuts/compare_roundnut.py

Reads ``rows/`` (seeds 0-2: prior, baseline, vote), ``rows_controls012/`` (seeds 0-2: the
intent oracle and the coin at 0.474, with their own priors, which must equal ``rows/``'s
test for test) and, once it exists, ``rows_seeds345/`` (seeds 3-5: prior, baseline, vote,
intent oracle, coin). Each part is read when its rows are there.
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_pool128_bottle"))
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_pool128_tshape_controls"))
import compare_pool128_bottle as pooled  # noqa: E402  (the shared statistics)
from compare_tshape_controls import rules_table  # noqa: E402

OBJ = "round_nut"
LEARNERS = ("prior", "baseline", "mixed", "mixed_random", "mixed_intent")
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)",
         "mixed_random": "coin at 0.474", "mixed_intent": "intent oracle"}


def rate_table(rows: pd.DataFrame, forces: pd.DataFrame, seed_sets) -> None:
    print("| learner | " + " | ".join(f"seeds {s[0]}–{s[-1]}" for s in seed_sets)
          + " | held forces recorded |")
    print("|---|" + "---|" * (len(seed_sets) + 1))
    for learner in LEARNERS:
        cells = []
        for seeds in seed_sets:
            mine = pooled.rates(rows[rows.seed.isin(seeds)], OBJ, learner)
            cells.append(pooled.interval(mine) if len(mine) else "—")
        share = pooled.kept_share(forces, learner) if learner != "prior" else "–"
        print(f"| {NAMES[learner]} | " + " | ".join(cells) + f" | {share} |")


def main() -> None:
    first, first_forces = pooled.load(HERE / "rows")
    if not (HERE / "rows_controls012" / "results.csv").exists():
        print("rows_controls012/: no results.csv yet; nothing to read")
        return
    controls, controls_forces = pooled.load(HERE / "rows_controls012")
    n, same = pooled.same_prior_rows(controls, first, OBJ)
    print(f"Check: the controls run's priors, test for test the nut run's: "
          f"{'the same' if same else 'DIFFERENT'} ({n} tests)")
    rows = pd.concat([first, controls[controls.learner != "prior"]])
    rows = rows[rows.object == OBJ]
    forces = pd.concat([first_forces, controls_forces])
    forces = forces[forces.object == OBJ]
    seed_sets = [(0, 1, 2)]
    again = HERE / "rows_seeds345"
    if (again / "results.csv").exists():
        more, more_forces = pooled.load(again)
        rows = pd.concat([rows, more[more.object == OBJ]])
        forces = pd.concat([forces, more_forces[more_forces.object == OBJ]])
        seed_sets += [(3, 4, 5), (0, 1, 2, 3, 4, 5)]
    else:
        print("rows_seeds345/: not there yet; seeds 0–2 only")

    print("\nRound nut at the full 128 px patch, robust rate, mean over seeds [95 % CI over "
          "seeds], 5 tests × 98 greedy episodes per seed\n")
    rate_table(rows, forces, seed_sets)
    rules = (("C1", "mixed", "mixed_random"), ("C2", "mixed_intent", "baseline"),
             ("–", "mixed", "baseline"), ("–", "mixed_random", "baseline"),
             ("–", "mixed_intent", "mixed"))
    for seeds in seed_sets[:1] + seed_sets[2:]:
        print(f"\nSeeds {list(seeds)}:\n")
        # C1/C2's rule: p < 0.05 and above in the mean on two thirds of the seeds
        rules_table(rows[rows.seed.isin(seeds)], OBJ, NAMES, rules,
                    min_above=-(-2 * len(seeds) // 3))
    if len(seed_sets) > 1:
        late = rows[rows.seed.isin((3, 4, 5))]
        higher = (pooled.rates(late, OBJ, "mixed").robust_rate.mean()
                  > pooled.rates(late, OBJ, "baseline").robust_rate.mean())
        p = pooled.welch_p(pooled.rates(rows, OBJ, "mixed"), pooled.rates(rows, OBJ, "baseline"))
        met = higher and p < 0.05
        said = "replicates" if met else "does not replicate"
        print(f"\nR: the vote above the baseline in the mean on seeds 3–5: {higher}; "
              f"seeds 0–5 pooled p = {p:.2g}: the gain {said}")
        held = forces[forces.seed.isin((3, 4, 5)) & (forces.learner == "mixed")]
        print(f"Table II of the vote on seeds 3–5's held forces, attacks / helps (n): "
              f"{pooled.table_ii(held, 'mixed') if len(held) else '—'}")

    print("\nPer seed (robust rate, mean of 5 tests):\n")
    table = rows.groupby(["learner", "seed"]).robust_rate.mean().unstack()
    print(table.reindex(list(LEARNERS)).round(3).to_string())
    fell = [int(s) for s in table.columns if table.loc["baseline", s] < table.loc["prior", s]]
    print(f"\nSeeds whose baseline is below its prior: {fell or 'none'}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
