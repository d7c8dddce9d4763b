"""The pooled 128 px T-shape's gain against two controls, six seeds: the README's reading
rule K1-K4 (a coin at the vote's share; the intent oracle).

    python docs/results/paper_person_reseat_factored_cap09_pool128_tshape_controls/\
compare_tshape_controls.py

Reads the prior, baseline and vote rows of seeds 0-2
(``../paper_person_reseat_factored_cap09_pool128/rows/``) and 3-5
(``../paper_person_reseat_factored_cap09_pool128_seeds345/rows/``), the coin of seeds 3-5
(``.../seeds345/rows_coin/``), and this folder's ``rows_012/`` (the coin at 0.446 and the
intent oracle, seeds 0-2) and ``rows_345/`` (the intent oracle, seeds 3-5).
"""

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
SEEDS345 = HERE.parent / "paper_person_reseat_factored_cap09_pool128_seeds345"
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored_cap09_pool128_bottle"))
import compare_pool128_bottle as pooled  # noqa: E402  (the pooled view's statistics)

OBJ = "t_shape"
LEARNERS = ("prior", "baseline", "mixed", "mixed_random", "mixed_intent")
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)",
         "mixed_random": "coin at the vote's share", "mixed_intent": "intent oracle"}
MIN_SEEDS_ABOVE = 4


def seeds_above(rows: pd.DataFrame, a: str, b: str, obj: str = OBJ) -> tuple[int, int]:
    """On how many seeds ``a``'s mean robust rate on ``obj`` is above ``b``'s, of how many."""
    both = rows[(rows.object == obj) & rows.learner.isin((a, b))]
    means = both.groupby(["learner", "seed"]).robust_rate.mean().unstack(0)
    return int((means[a] > means[b]).sum()), len(means)


def per_seed(rows: pd.DataFrame, learners: tuple[str, ...] | None = None) -> str:
    """Each learner's robust rate per seed (the mean of its tests) as a table, in the order
    of ``learners`` where given."""
    table = rows.groupby(["learner", "seed"]).robust_rate.mean().unstack()
    return (table if learners is None else table.reindex(list(learners))).round(3).to_string()


def fell_below_prior(rows: pd.DataFrame) -> list[int]:
    """The seeds whose baseline's mean robust rate is below its prior's."""
    means = rows.groupby(["learner", "seed"]).robust_rate.mean().unstack(0)
    return [int(s) for s in means.index if means.loc[s, "baseline"] < means.loc[s, "prior"]]


def wall_time(folder: Path) -> str:
    """The run's wall time from ``folder/runs.json``, in seconds and minutes."""
    wall = json.loads((folder / "runs.json").read_text())["wall_seconds"]
    return f"{wall:.0f} s ({wall / 60:.0f} min)"


def verdict(rows: pd.DataFrame, a: str, b: str, obj: str = OBJ,
            min_above: int = MIN_SEEDS_ABOVE) -> str:
    """K1/K2's rule: ``a`` above ``b`` if p < 0.05 over seeds x tests and above in the
    mean on at least ``min_above`` seeds (4 of the 6); below by the same rule the other
    way; else level."""
    mine, theirs = pooled.rates(rows, obj, a), pooled.rates(rows, obj, b)
    significant = pooled.welch_p(mine, theirs) < 0.05
    higher = mine.robust_rate.mean() > theirs.robust_rate.mean()
    up, n = seeds_above(rows, a, b, obj)
    down, _ = seeds_above(rows, b, a, obj)
    if significant and higher and up >= min_above:
        return f"above (on {up} of {n} seeds)"
    if significant and not higher and down >= min_above:
        return f"below (under on {down} of {n} seeds)"
    return f"level (above on {up} of {n} seeds)"


def tables(six: pd.DataFrame, forces: pd.DataFrame, obj: str, learners: tuple[str, ...],
           names: dict[str, str], rules: tuple[tuple[str, str, str], ...]) -> None:
    """The rate table (seeds 0-2, 3-5, 0-5, the held forces recorded) and the rules' table
    (each ``(rule, a, b)``: ``a`` against ``b`` over the six seeds, with its verdict)."""
    print("| learner | seeds 0–2 | seeds 3–5 | seeds 0–5 | recorded |")
    print("|---|---|---|---|---|")
    for learner in learners:
        cells = [pooled.interval(pooled.rates(six[six.seed.isin(s)], obj, learner))
                 for s in ((0, 1, 2), (3, 4, 5), tuple(range(6)))]
        share = pooled.kept_share(forces, learner) if learner != "prior" else "–"
        print(f"| {names[learner]} | " + " | ".join(cells) + f" | {share} |")

    print()
    rules_table(six, obj, names, rules)


def rules_table(rows: pd.DataFrame, obj: str, names: dict[str, str],
                rules: tuple[tuple[str, str, str], ...],
                min_above: int = MIN_SEEDS_ABOVE) -> None:
    """Each ``(rule, a, b)``: ``a`` against ``b`` over the seeds of ``rows``, with its
    verdict (``min_above`` seeds needed)."""
    print("| rule | test | Welch over seeds × tests | seeds' means | two-way ANOVA | verdict |")
    print("|---|---|---|---|---|---|")
    for rule, a, b in rules:
        mine, theirs = pooled.rates(rows, obj, a), pooled.rates(rows, obj, b)
        print(f"| {rule} | {names[a]} − {names[b]} | {pooled.welch(mine, theirs)} | "
              f"{pooled.over_seeds(mine, theirs)} | {pooled.anova_over_seeds(rows, obj, a, b)} | "
              f"{verdict(rows, a, b, obj, min_above)} |")


def main() -> None:
    main_rows, main_forces = pooled.load(pooled.POOL128 / "rows", SEEDS345 / "rows")
    coin345, coin345_forces = pooled.load(SEEDS345 / "rows_coin")
    new012, new012_forces = pooled.load(HERE / "rows_012")
    new345, new345_forces = pooled.load(HERE / "rows_345")
    for name, rows in (("seeds 0–2 run", new012), ("seeds 3–5 run", new345),
                       ("seeds 3–5 coin", coin345)):
        twin = main_rows[main_rows.seed.isin(set(rows.seed))]
        n, same = pooled.same_prior_rows(rows, twin, OBJ)
        print(f"Check: the {name}'s prior, test for test the committed runs': "
              f"{'the same' if same else 'DIFFERENT'} ({n} tests)")
    controls = pd.concat([r[r.learner != "prior"] for r in (new012, new345, coin345)])
    six = pd.concat([main_rows[main_rows.object == OBJ], controls])
    forces = pd.concat([main_forces, coin345_forces, new012_forces, new345_forces])
    forces = forces[forces.object == OBJ]

    print("\nT-shape, robust rate, mean over seeds [95 % CI over seeds], 5 tests x 98 greedy "
          "episodes per seed; the share of held forces each learner recorded\n")
    tables(six, forces, OBJ, LEARNERS, NAMES,
           (("K1", "mixed", "mixed_random"), ("K2", "mixed_intent", "mixed"),
            ("K3", "mixed_intent", "baseline"), ("K3", "mixed_random", "baseline"),
            ("–", "mixed", "baseline")))

    print("\nK4, per seed (robust rate, mean of 5 tests):\n")
    print(per_seed(six[six.object == OBJ], LEARNERS))

    for name, folder in (("seeds 0–2", "rows_012"), ("seeds 3–5", "rows_345")):
        print(f"\nThe {name} run's wall time: {wall_time(HERE / folder)}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
