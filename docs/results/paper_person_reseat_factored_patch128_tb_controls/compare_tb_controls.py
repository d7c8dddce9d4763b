"""The intent oracle (T-shape, bottle) and the T-shape's help-cap curve at the full 128 px
patch, seeds 3-5: the README's rules C0, I1-I3 and Z1-Z3, written before any of this
folder's rows existed (Z1b, the bottle at help_cap 0, before its run D).

    python docs/results/paper_person_reseat_factored_patch128_tb_controls/compare_tb_controls.py

Reads the committed seeds 3-5 rows of ``../paper_person_reseat_factored_cap09_patch128_tb/
rows_seeds345/`` (help_cap 0.9: prior, baseline, vote, coin) and this folder's
``rows_intent345/`` (the intent oracle), ``rows_tshape_cap0_345/`` and
``rows_tshape_cap05_345/`` (the T-shape at help_cap 0 and 0.5: prior, baseline, vote) and
``rows_bottle_cap0_345/`` (run D, rule Z1b: the bottle at help_cap 0), each where it exists.
Held forces are the ones the object survived; snatches are counted apart.
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
CAP09 = RESULTS / "paper_person_reseat_factored_cap09_patch128_tb" / "rows_seeds345"
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_pool128_tshape_controls"))
from compare_tshape_controls import (  # noqa: E402
    fell_below_prior,
    per_seed,
    pooled,
    rules_table,
    verdict,
    wall_time,
)

sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap0"))
from help_cap_figure import figure  # noqa: E402

OBJECTS = ("t_shape", "bottle")
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)",
         "mixed_random": "coin at the vote's seeds 0–2 share", "mixed_intent": "intent oracle"}
MIN_ABOVE = 2  # of the 3 seeds
CAP_FOLDERS = {0.0: HERE / "rows_tshape_cap0_345", 0.5: HERE / "rows_tshape_cap05_345"}
FIGURE = HERE / "fig_tshape128_help_cap.png"
BOTTLE_CAP0 = HERE / "rows_bottle_cap0_345"


def exists(folder: Path) -> bool:
    return (folder / "results.csv").exists()


def same_priors(rows: pd.DataFrame, committed: pd.DataFrame, name: str) -> None:
    """C0: the run's prior rows against the committed seeds 3-5 rows, per object."""
    for obj in sorted(set(rows.object)):
        n, same = pooled.same_prior_rows(rows, committed, obj)
        print(f"C0, {name}, {obj}: its prior, test for test the committed seeds 3–5 "
              f"prior's: {'the same' if same else 'DIFFERENT'} ({n} tests)")


def rate_table(rows: pd.DataFrame, forces: pd.DataFrame, obj: str,
               learners: tuple[str, ...]) -> None:
    print("| learner | robust rate, seeds 3–5 [95 % CI over seeds] | held forces recorded |")
    print("|---|---|---|")
    for learner in learners:
        share = pooled.kept_share(forces, learner) if learner != "prior" else "–"
        print(f"| {NAMES[learner]} | {pooled.interval(pooled.rates(rows, obj, learner))} | "
              f"{share} |")


def intent_oracle(committed: pd.DataFrame, committed_forces: pd.DataFrame
                  ) -> pd.DataFrame | None:
    """Run A's rules I1-I3; returns its rows (None before they exist)."""
    folder = HERE / "rows_intent345"
    if not exists(folder):
        print("rows_intent345/: no results.csv yet; I1-I3 not read\n")
        return None
    oracle, oracle_forces = pooled.load(folder)
    same_priors(oracle, committed, "run A (intent oracle)")
    rows = pd.concat([committed, oracle[oracle.learner != "prior"]])
    forces = pd.concat([committed_forces, oracle_forces])
    for obj in OBJECTS:
        mine, held = rows[rows.object == obj], forces[forces.object == obj]
        print(f"\n## {obj}, help_cap 0.9: the intent oracle\n")
        print("Robust rate, mean over seeds 3–5 × 5 tests of 98 greedy episodes; the share of "
              "held forces each learner recorded\n")
        rate_table(mine, held, obj, ("prior", "baseline", "mixed", "mixed_random",
                                     "mixed_intent"))
        print()
        rules_table(mine, obj, NAMES, (("I1", "mixed_intent", "baseline"),
                                       ("I2", "mixed_intent", "mixed"),
                                       ("I3", "mixed_intent", "mixed_random"),
                                       ("–", "mixed", "baseline")), min_above=MIN_ABOVE)
        print("\nPer seed (robust rate, mean of 5 tests):\n")
        print(per_seed(mine, ("prior", "baseline", "mixed", "mixed_random", "mixed_intent")))
        snatched = held[held.learner == "mixed_intent"].snatched.astype(bool)
        print(f"\nThe intent oracle's forces: {len(snatched)}, of them {int(snatched.sum())} "
              f"snatched (recorded by rule)")
    print(f"\nRun A's wall time: {wall_time(folder)}\n")
    return oracle


def one_cap(rows: pd.DataFrame, forces: pd.DataFrame, obj: str, cap: float,
            folder: Path | None) -> str:
    """The vote against the baseline on ``obj`` at one help cap; returns the verdict."""
    mine, held = rows[rows.object == obj], forces[forces.object == obj]
    print(f"\n## {obj}, help_cap {cap}: the vote and the baseline\n")
    rate_table(mine, held, obj, ("prior", "baseline", "mixed"))
    print()
    rules_table(mine, obj, NAMES, (("Z", "mixed", "baseline"),), min_above=MIN_ABOVE)
    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(per_seed(mine, ("prior", "baseline", "mixed")))
    print(f"\nSeeds whose baseline is below its prior: {fell_below_prior(mine) or 'none'}")
    print(f"Table II of the vote on held forces against intent, attacks / helps (n): "
          f"{pooled.table_ii(held, 'mixed')}")
    word = verdict(mine, "mixed", "baseline", obj, MIN_ABOVE)
    if cap == 0.0:
        p = pooled.welch_p(pooled.rates(mine, obj, "mixed"), pooled.rates(mine, obj, "baseline"))
        print(f"Z1 (issue 7's 'within noise' is p ≥ 0.05): p = {p:.3g}, "
              f"{'within noise' if p >= 0.05 else 'not within noise'}; by the seeds rule {word}")
    if folder is not None:
        print(f"Run's wall time: {wall_time(folder)}")
    return word


def help_cap_curve(committed: pd.DataFrame, committed_forces: pd.DataFrame,
                   oracle: pd.DataFrame | None) -> None:
    obj = "t_shape"
    curve = {}
    for cap, folder in CAP_FOLDERS.items():
        if not exists(folder):
            print(f"{folder.name}/: no results.csv yet; cap {cap} not read\n")
            continue
        rows, forces = pooled.load(folder)
        same_priors(rows, committed[committed.object == obj], f"cap {cap}")
        curve[cap] = (rows, forces)
    if not curve:
        return
    curve[0.9] = (committed[committed.learner.isin(("prior", "baseline", "mixed"))],
                  committed_forces)
    words = {cap: one_cap(*curve[cap], obj, cap, CAP_FOLDERS.get(cap)) for cap in sorted(curve)}

    drawn = {cap: rows[rows.object == obj] for cap, (rows, _) in sorted(curve.items())}
    if oracle is not None:  # run A's intent oracle, drawn at its cap, 0.9
        drawn[0.9] = pd.concat([drawn[0.9], oracle[(oracle.object == obj)
                                                  & (oracle.learner == "mixed_intent")]])
    figure(drawn, [obj], FIGURE, seeds="seeds 3–5", title=", 128 px patch")
    print(f"\nwrote {FIGURE.relative_to(RESULTS.parent.parent)}")
    missing = [cap for cap in CAP_FOLDERS if cap not in curve]
    if missing:
        print(f"Z3: not decided (no run at cap {', '.join(map(str, missing))})")
        return
    pays = words[0.9].startswith("above")
    elsewhere = [cap for cap in CAP_FOLDERS if words[cap].startswith("above")]
    print(f"Z3 (seeds 3–5): the vote above the baseline at 0.9: {pays}; above at "
          f"{elsewhere or 'neither 0 nor 0.5'}: the curve "
          f"{'crosses' if pays and not elsewhere else 'does not cross'}")


def bottle_cap0(committed: pd.DataFrame) -> None:
    """Run D (rule Z1b): the bottle at help_cap 0."""
    if not exists(BOTTLE_CAP0):
        print(f"\n{BOTTLE_CAP0.name}/: no results.csv yet; Z1b not read")
        return
    rows, forces = pooled.load(BOTTLE_CAP0)
    print()
    same_priors(rows, committed[committed.object == "bottle"], "run D (bottle, cap 0)")
    print("Z1b is Z1 on the bottle:")
    one_cap(rows, forces, "bottle", 0.0, BOTTLE_CAP0)


def main() -> None:
    committed, committed_forces = pooled.load(CAP09)
    oracle = intent_oracle(committed, committed_forces)
    help_cap_curve(committed, committed_forces, oracle)
    bottle_cap0(committed)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
