"""The T-shape at the full 128 px patch over six seeds of one machine kind (help_cap 0.9
and 0.5) and the bottle's help-cap curve there (seeds 3-5): the README's rules C0, C1,
S6a, S6b, Z2b and Z3b, written before any of this folder's rows existed; S6c and Z3c
(the T-shape at help_cap 0, run H) before run H and before runs G's and E's rows.

    python docs/results/paper_person_reseat_factored_patch128_tb_caps/compare_tb_caps.py

Reads this folder's ``rows_tshape_cap09_012/`` (run F: the T-shape, seeds 0-2, cap 0.9),
``rows_tshape_cap05_012/`` (run G: the same at cap 0.5), ``rows_tshape_cap0_012/``
(run H: the same at cap 0) and ``rows_bottle_cap05_345/``
(run E: the bottle, seeds 3-5, cap 0.5), each where it exists, beside the committed
seeds 3-5 rows of ``../paper_person_reseat_factored_cap09_patch128_tb/rows_seeds345/``
(cap 0.9) and ``../paper_person_reseat_factored_patch128_tb_controls/`` (caps 0 and 0.5),
and, for C1's description only, the committed seeds 0-2 rows of
``../paper_person_reseat_factored_cap09_patch128_tb/rows/`` (another machine kind).
Held forces are the ones the object survived; snatches are counted apart.
"""

import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
TB = RESULTS / "paper_person_reseat_factored_cap09_patch128_tb"
CONTROLS = RESULTS / "paper_person_reseat_factored_patch128_tb_controls"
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

sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap0"))
from help_cap_figure import figure  # noqa: E402

sys.path.insert(0, str(CONTROLS))
from compare_tb_controls import one_cap  # noqa: E402

sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_table_vote"))
from compare_table_vote import held_votes  # noqa: E402

NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)"}
LEARNERS = ("prior", "baseline", "mixed")
RUN_F = HERE / "rows_tshape_cap09_012"
RUN_G = HERE / "rows_tshape_cap05_012"
RUN_H = HERE / "rows_tshape_cap0_012"
RUN_E = HERE / "rows_bottle_cap05_345"
EARLY = {0.9: ("F", "S6a", RUN_F), 0.5: ("G", "S6b", RUN_G), 0.0: ("H", "S6c", RUN_H)}
SEEDS_LATE = {0.9: TB / "rows_seeds345", 0.5: CONTROLS / "rows_tshape_cap05_345",
              0.0: CONTROLS / "rows_tshape_cap0_345"}
BOTTLE_CAPS = {0.0: CONTROLS / "rows_bottle_cap0_345", 0.5: RUN_E, 0.9: TB / "rows_seeds345"}
FIGURE = HERE / "fig_bottle128_help_cap.png"
FIGURE_SIX = HERE / "fig_tshape128_help_cap_six_seeds.png"


# Read once: the committed seeds 3-5 rows serve the T-shape's cap 0.9 and the bottle's.
load = lru_cache(maxsize=None)(pooled.load)


def exists(folder: Path) -> bool:
    return (folder / "results.csv").exists()


def only(rows: pd.DataFrame, obj: str) -> pd.DataFrame:
    return rows[(rows.object == obj) & rows.learner.isin(LEARNERS)]


def priors_agree(a: pd.DataFrame, b: pd.DataFrame, obj: str, what: str) -> bool:
    n, same = pooled.same_prior_rows(a, b, obj)
    print(f"{what}, {obj}: {'the same' if same else 'DIFFERENT'} ({n} tests)")
    return same


def table_ii_target(forces: pd.DataFrame, what: str) -> None:
    """Table II of the vote on held forces against intent, issue 7's >= 0.80 target on both
    classes (it does not apply where a class is absent: no helps at cap 0), and the
    snatches, counted apart."""
    held = held_votes(forces, "mixed")
    right = (held.label == held.intent).groupby(held.intent).mean()
    target = ("does not apply (a class has no forces)" if len(right) < 2
              else "met" if bool((right >= 0.80).all()) else "missed")
    print(f"Table II of the vote on held forces against intent, {what}, attacks / helps (n): "
          f"{pooled.table_ii(forces, 'mixed')}; issue 7's >= 0.80 on both classes: {target}")
    snatched = forces[forces.learner == "mixed"].snatched.astype(bool)
    print(f"Snatches among the vote learner's forces (adversarial by rule, not voted): "
          f"{int(snatched.sum())} of {len(snatched)}")


def crossing(rule: str, words: dict[float, str], seeds: str) -> None:
    """The help-cap curve crosses if the vote is above the baseline at cap 0.9 and at
    neither cap 0 nor cap 0.5 (``words``: each cap's verdict); undecided without all three."""
    if len(words) < 3:
        print(f"{rule}: not decided ({seeds} at caps {sorted(words)} only)")
        return
    pays = words[0.9].startswith("above")
    elsewhere = [cap for cap in (0.0, 0.5) if words[cap].startswith("above")]
    print(f"{rule} ({seeds}): the vote above the baseline at 0.9: {pays}; above at "
          f"{elsewhere or 'neither 0 nor 0.5'}: the curve "
          f"{'crosses' if pays and not elsewhere else 'does not cross'}")


def consistency(early: dict[float, tuple[pd.DataFrame, pd.DataFrame]]) -> None:
    """C1: runs F, G and H meet one prior per seed; described: the other kind's seeds 0-2."""
    first = min(early, key=lambda cap: -cap)
    for cap in sorted(early, reverse=True):
        if cap != first:
            priors_agree(early[first][0], early[cap][0], "t_shape",
                         f"C1: run {EARLY[first][0]}'s prior, test for test run "
                         f"{EARLY[cap][0]}'s")
    other, _ = load(TB / "rows")
    for cap, (rows, _) in sorted(early.items(), reverse=True):
        priors_agree(rows, other, "t_shape", f"described: run {EARLY[cap][0]}'s prior "
                     "against the committed seeds 0–2 prior (another machine kind)")
    mine = only(other, "t_shape")
    print("described: the committed seeds 0–2 rows of the other kind, cap 0.9, per seed:\n")
    print(per_seed(mine, LEARNERS))
    print()


def six_seeds(cap: float, rule: str, early: tuple[pd.DataFrame, pd.DataFrame],
              folder: Path) -> tuple[str, pd.DataFrame]:
    """S6a (cap 0.9), S6b (cap 0.5) and S6c (cap 0): the vote against the baseline on the
    T-shape over seeds 0-5 of this machine kind; returns the verdict and the rows."""
    late, late_forces = load(SEEDS_LATE[cap])
    rows = pd.concat([only(early[0], "t_shape"), only(late, "t_shape")])
    forces = pd.concat([early[1][early[1].object == "t_shape"],
                        late_forces[late_forces.object == "t_shape"]])
    print(f"\n## t_shape, help_cap {cap}: the vote and the baseline over seeds 0–5\n")
    print("Robust rate, mean over seeds [95 % CI over seeds], 5 tests × 98 greedy episodes "
          "per seed; the share of held forces each learner recorded (seeds 0–5)\n")
    tables(rows, forces, "t_shape", LEARNERS, NAMES, ((rule, "mixed", "baseline"),))
    print()
    rules_table(rows[rows.seed.isin((0, 1, 2))], "t_shape", NAMES,
                (("seeds 0–2 alone", "mixed", "baseline"),), min_above=2)
    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(per_seed(rows, LEARNERS))
    print(f"\nSeeds whose baseline is below its prior: {fell_below_prior(rows) or 'none'}")
    print(f"Seeds 0–2 alone, Table II of the vote on held forces against intent, attacks / "
          f"helps (n): {pooled.table_ii(forces[forces.seed.isin((0, 1, 2))], 'mixed')}")
    table_ii_target(forces, f"T-shape, cap {cap}, seeds 0–5")
    word = verdict(rows, "mixed", "baseline", "t_shape")
    print(f"{rule}: {word}")
    if cap == 0.0:
        p = pooled.welch_p(pooled.rates(rows, "t_shape", "mixed"),
                           pooled.rates(rows, "t_shape", "baseline"))
        print(f"S6c, issue 7's 'within noise' (p >= 0.05): p = {p:.3g}, "
              f"{'within noise' if p >= 0.05 else 'not within noise'}")
    print(f"Run's wall time (seeds 0–2): {wall_time(folder)}")
    return word, rows


def six_seed_curve(read: dict[float, tuple[str, pd.DataFrame]]) -> None:
    """Z3c: the T-shape's curve over seeds 0-5 (caps 0, 0.5, 0.9), and its figure."""
    if len(read) >= 2:
        figure({cap: rows for cap, (_, rows) in sorted(read.items())}, ["t_shape"],
               FIGURE_SIX, seeds="seeds 0–5", title=", 128 px patch")
        print(f"\nwrote {FIGURE_SIX.relative_to(RESULTS.parent.parent)}")
    crossing("Z3c", {cap: word for cap, (word, _) in read.items()}, "seeds 0–5")


def bottle_curve() -> None:
    """Z2b (run E, cap 0.5) and Z3b (the bottle's curve, seeds 3-5, caps 0, 0.5, 0.9)."""
    if not exists(RUN_E):
        print(f"\n{RUN_E.name}/: no results.csv yet; Z2b and Z3b not read")
        return
    curve = {}
    for cap, folder in BOTTLE_CAPS.items():
        rows, forces = load(folder)
        curve[cap] = (only(rows, "bottle"), forces[forces.object == "bottle"])
    print()
    priors_agree(curve[0.5][0], curve[0.9][0], "bottle",
                 "C0: run E's prior, test for test the committed seeds 3–5 prior's")
    # Each cap as the controls' runs B-D were read (rule "Z" there; Z2b at cap 0.5 here).
    words = {cap: one_cap(rows, forces, "bottle", cap, RUN_E if cap == 0.5 else None)
             for cap, (rows, forces) in curve.items()}
    figure({cap: rows for cap, (rows, _) in curve.items()}, ["bottle"], FIGURE,
           seeds="seeds 3–5", title=", 128 px patch")
    print(f"wrote {FIGURE.relative_to(RESULTS.parent.parent)}")
    print(f"Z2b (cap 0.5): {words[0.5]}")
    crossing("Z3b", words, "seeds 3–5")


def main() -> None:
    early = {cap: load(folder) for cap, (_, _, folder) in EARLY.items()
             if exists(folder)}
    for _, _, folder in EARLY.values():
        if not exists(folder):
            print(f"{folder.name}/: no results.csv yet; its rule not read")
    if early:
        consistency(early)
    read = {cap: six_seeds(cap, EARLY[cap][1], early[cap], EARLY[cap][2])
            for cap in EARLY if cap in early}
    six_seed_curve(read)
    bottle_curve()


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
