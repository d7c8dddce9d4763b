"""The T-shape's and the bottle's controls at the full 128 px patch over six seeds of one
machine kind: the README's rules C2, T1-T2, B1-B4, written and committed before any of
this folder's rows existed; B5 and Z4 (run L, the bottle at help_cap 0) after run J's rows
were read and before run K's existed.

    python docs/results/paper_person_reseat_factored_patch128_tb_onekind/compare_tb_onekind.py

Reads this folder's ``rows_tshape_coin09_012/`` (run I: the T-shape, seeds 0-2, cap 0.9,
the coin at 0.488), ``rows_bottle_cap09_012/`` (run J: the bottle, seeds 0-2, cap 0.9,
baseline, vote and the coin at 0.698) and ``rows_bottle_cap05_012/`` (run K: the bottle,
seeds 0-2, cap 0.5, baseline and vote) and ``rows_bottle_cap0_012/`` (run L: the same at
cap 0), each where it exists, beside the committed rows of
this machine kind: the T-shape's seeds 0-2 at cap 0.9 (run F,
``../paper_person_reseat_factored_patch128_tb_caps/rows_tshape_cap09_012/``), both objects'
seeds 3-5 at cap 0.9 (``../paper_person_reseat_factored_cap09_patch128_tb/rows_seeds345/``)
the bottle's seeds 3-5 at cap 0.5 (run E, ``.../patch128_tb_caps/rows_bottle_cap05_345/``)
and at cap 0 (``../paper_person_reseat_factored_patch128_tb_controls/rows_bottle_cap0_345/``);
and, for C2's description only, the committed seeds 0-2 rows of another machine kind
(``../paper_person_reseat_factored_cap09_patch128_tb/rows/``). Held forces are the ones the
object survived; snatches are counted apart.
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
TB = RESULTS / "paper_person_reseat_factored_cap09_patch128_tb"
CAPS = RESULTS / "paper_person_reseat_factored_patch128_tb_caps"
CONTROLS = RESULTS / "paper_person_reseat_factored_patch128_tb_controls"
sys.path.insert(0, str(CAPS))
# compare_tb_caps's ``load`` reads each rows folder once (the seeds 3-5 rows serve both objects).
from compare_tb_caps import (  # noqa: E402
    crossing,
    exists,
    fell_below_prior,
    figure,
    load,
    per_seed,
    pooled,
    priors_agree,
    rules_table,
    table_ii_target,
    tables,
    verdict,
    wall_time,
)

NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)",
         "mixed_random": "coin at the vote's share"}
RUN_I = HERE / "rows_tshape_coin09_012"
RUN_J = HERE / "rows_bottle_cap09_012"
RUN_K = HERE / "rows_bottle_cap05_012"
RUN_L = HERE / "rows_bottle_cap0_012"
RUN_F = CAPS / "rows_tshape_cap09_012"
LATE_09 = TB / "rows_seeds345"
LATE_BOTTLE_05 = CAPS / "rows_bottle_cap05_345"
LATE_BOTTLE_0 = CONTROLS / "rows_bottle_cap0_345"
FIGURE = HERE / "fig_bottle128_help_cap_six_seeds.png"
OTHER_KIND = TB / "rows"

def of(folder: Path, obj: str, learners: tuple[str, ...]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``folder``'s rows and forces of ``obj`` and ``learners``."""
    rows, forces = load(folder)
    return (rows[(rows.object == obj) & rows.learner.isin(learners)],
            forces[(forces.object == obj) & forces.learner.isin(learners)])


def six_seeds(obj: str, title: str, early: tuple[pd.DataFrame, pd.DataFrame],
              late: tuple[pd.DataFrame, pd.DataFrame], learners: tuple[str, ...],
              rules: tuple[tuple[str, str, str], ...]) -> tuple[dict[str, str], pd.DataFrame]:
    """The rate table and ``rules`` over seeds 0-5 (4 of 6 seeds needed), seeds 0-2 alone
    beside (2 of 3); returns each rule's verdict and the six seeds' rows."""
    rows, forces = pd.concat([early[0], late[0]]), pd.concat([early[1], late[1]])
    print(f"\n## {obj}, {title}: seeds 0–5 of this machine kind\n")
    print("Robust rate, mean over seeds [95 % CI over seeds], 5 tests × 98 greedy episodes "
          "per seed; the share of held forces each learner recorded (seeds 0–5)\n")
    tables(rows, forces, obj, learners, NAMES, rules)
    print()
    rules_table(rows[rows.seed.isin((0, 1, 2))], obj, NAMES,
                tuple((f"{rule}, seeds 0–2 alone", a, b) for rule, a, b in rules),
                min_above=2)
    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(per_seed(rows, learners))
    print(f"\nSeeds whose baseline is below its prior: {fell_below_prior(rows) or 'none'}")
    if "mixed" in learners:
        table_ii_target(forces, "seeds 0–5")
    words = {rule: verdict(rows, a, b, obj) for rule, a, b in rules}
    for rule, word in words.items():
        print(f"{rule}: {word}")
    return words, rows


def tshape_coin() -> dict[str, str]:
    """T1 (the vote against the coin) and T2 (the coin against the baseline), T-shape, cap
    0.9, seeds 0-5; the vote and the baseline of seeds 0-2 are run F's."""
    if not exists(RUN_I):
        print(f"{RUN_I.name}/: no results.csv yet; T1 and T2 not read")
        return {}
    coin, coin_forces = of(RUN_I, "t_shape", ("prior", "mixed_random"))
    f_rows, f_forces = of(RUN_F, "t_shape", ("prior", "baseline", "mixed"))
    priors_agree(coin, f_rows, "t_shape", "C2: run I's prior, test for test run F's")
    early = (pd.concat([f_rows, coin[coin.learner == "mixed_random"]]),
             pd.concat([f_forces, coin_forces]))
    learners = ("prior", "baseline", "mixed", "mixed_random")
    words, _ = six_seeds("t_shape", "help_cap 0.9, the vote, the baseline and a coin at 0.488",
                         early, of(LATE_09, "t_shape", learners), learners,
                         (("T1: vote − coin", "mixed", "mixed_random"),
                          ("T2: coin − baseline", "mixed_random", "baseline"),
                          ("S6a (item 24): vote − baseline", "mixed", "baseline")))
    print(f"Run I's wall time (seeds 0–2, the coin alone): {wall_time(RUN_I)}")
    return words


# The bottle's runs of this folder: (run, rows, committed seeds 3-5 rows, cap, learners,
# rules); B1 at cap 0.9, B4 at 0.5 and B5 at 0 are the vote against the baseline.
BOTTLE_RUNS = (
    ("J", RUN_J, LATE_09, 0.9, ("prior", "baseline", "mixed", "mixed_random"),
     (("B1: vote − baseline", "mixed", "baseline"),
      ("B2: vote − coin", "mixed", "mixed_random"),
      ("B3: coin − baseline", "mixed_random", "baseline"))),
    ("K", RUN_K, LATE_BOTTLE_05, 0.5, ("prior", "baseline", "mixed"),
     (("B4: vote − baseline", "mixed", "baseline"),)),
    ("L", RUN_L, LATE_BOTTLE_0, 0.0, ("prior", "baseline", "mixed"),
     (("B5: vote − baseline", "mixed", "baseline"),)),
)


def bottle() -> dict[str, str]:
    """B1-B3 (run J, cap 0.9), B4 (run K, cap 0.5), B5 (run L, cap 0) and Z4 (the bottle's
    help-cap curve over seeds 0-5, with its figure)."""
    runs = [run for run in BOTTLE_RUNS if exists(run[1])]
    for name, folder, *_ in BOTTLE_RUNS:
        if not exists(folder):
            print(f"\n{folder.name}/: no results.csv yet; run {name}'s rules not read")
    other = of(OTHER_KIND, "bottle", ("prior",))[0]
    for name, folder, *_ in runs:
        if name != runs[0][0]:
            priors_agree(of(runs[0][1], "bottle", ("prior",))[0],
                         of(folder, "bottle", ("prior",))[0], "bottle",
                         f"C2: run {runs[0][0]}'s prior, test for test run {name}'s")
        priors_agree(of(folder, "bottle", ("prior",))[0], other, "bottle",
                     f"described: run {name}'s prior against the committed seeds 0–2 prior "
                     "(another machine kind)")
    words: dict[str, str] = {}
    curve: dict[float, pd.DataFrame] = {}
    by_cap: dict[float, str] = {}
    for name, folder, late, cap, learners, rules in runs:
        shown = ("the vote, the baseline and a coin at 0.698" if "mixed_random" in learners
                 else "the vote and the baseline")
        read, curve[cap] = six_seeds("bottle", f"help_cap {cap}, {shown}",
                                     of(folder, "bottle", learners),
                                     of(late, "bottle", learners), learners, rules)
        words |= read
        by_cap[cap] = read[rules[0][0]]
        if cap == 0.0:
            p = pooled.welch_p(pooled.rates(curve[cap], "bottle", "mixed"),
                               pooled.rates(curve[cap], "bottle", "baseline"))
            print(f"B5, issue 7's 'within noise' (p >= 0.05): p = {p:.3g}, "
                  f"{'within noise' if p >= 0.05 else 'not within noise'}")
        print(f"Run {name}'s wall time (seeds 0–2): {wall_time(folder)}")
    if len(curve) >= 2:  # the figure's learners: the prior, the baseline and the vote
        figure(dict(sorted(curve.items())), ["bottle"], FIGURE, seeds="seeds 0–5",
               title=", 128 px patch")
        print(f"\nwrote {FIGURE.relative_to(RESULTS.parent.parent)}")
    crossing("Z4", by_cap, "seeds 0–5")
    return words


def count(words: dict[str, str]) -> None:
    """Issue 7's count at the full patch and cap 0.9, for these two objects, one kind:
    by p alone (the vote above the baseline), by the bar's standard (and above the coin)."""
    print("\n## Issue 7's count at the full patch, help_cap 0.9, one machine kind\n")
    for obj, against_base, against_coin in (("t_shape", "S6a (item 24): vote − baseline",
                                             "T1: vote − coin"),
                                            ("bottle", "B1: vote − baseline", "B2: vote − coin")):
        if against_base not in words:
            print(f"{obj}: not read")
            continue
        by_p = words[against_base].startswith("above")
        by_bar = by_p and words[against_coin].startswith("above")
        print(f"{obj}: counts by p alone: {by_p}; by the bar's standard: {by_bar}")


def main() -> None:
    words = tshape_coin() | bottle()
    count(words)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
