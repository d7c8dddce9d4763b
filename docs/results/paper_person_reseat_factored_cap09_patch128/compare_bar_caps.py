"""The bar at the full 128 px patch against the person's help cap: the README's rules K0-K3
(last section), written before ``rows_cap0/`` and ``rows_cap05/`` existed.

    python docs/results/paper_person_reseat_factored_cap09_patch128/compare_bar_caps.py

Caps 0 and 0.5: ``rows_cap0/``, ``rows_cap05/`` (seeds 0-2, vote and baseline). Cap 0.9:
``rows/`` and ``rows_seeds345/`` (seeds 0-5, on another machine: other priors). Caps 0 and
0.5 on seeds 3-5 (rules K1', K2', K3', written before their runs): ``rows_cap0_seeds345/``,
``rows_cap05_seeds345/``, each read with its seeds 0-2.
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored"))
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_table_vote"))
from compare import interval, over_seeds, rates, welch, welch_p  # noqa: E402
from compare_table_vote import held_votes, load, same_prior_rows  # noqa: E402

sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap0"))
from help_cap_figure import figure  # noqa: E402

sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_pool128_tshape_controls"))
from compare_tshape_controls import per_seed, seeds_above  # noqa: E402

OBJ = "bar"
CAPS = {0.0: [HERE / "rows_cap0"], 0.5: [HERE / "rows_cap05"],
        0.9: [HERE / "rows", HERE / "rows_seeds345"]}


def called_right(forces: pd.DataFrame, intent: str) -> str:
    held = held_votes(forces[forces.object == OBJ], "mixed")
    mine = held[held.intent == intent]
    return f"{(mine.label == intent).mean():.2f} ({len(mine)})" if len(mine) else "—"


def said(rows: pd.DataFrame) -> str:
    """K1-K2's test: the vote against the baseline, Welch over seeds × tests at p < 0.05."""
    mixed, baseline = rates(rows, OBJ, "mixed"), rates(rows, OBJ, "baseline")
    diff = mixed.robust_rate.mean() - baseline.robust_rate.mean()
    if welch_p(mixed, baseline) >= 0.05:
        return "within noise of"
    return "above" if diff > 0 else "below"


def main() -> None:
    # The cap 0.5 run was cut for time (README): each cap is read where its rows exist.
    runs = {cap: load(*folders) for cap, folders in CAPS.items()
            if all((f / "results.csv").exists() for f in folders)}
    if 0.0 not in runs:
        print("rows_cap0/: no results.csv yet; nothing to read")
        return
    if 0.5 in runs:
        n, same = same_prior_rows(runs[0.0][0], runs[0.5][0], OBJ)
        print(f"K0: the cap 0 and cap 0.5 runs' priors: "
              f"{'the same' if same else 'DIFFERENT'} ({n} tests)\n")
    else:
        print("K0: not read (no cap 0.5 run)\n")

    print("The bar at 128 px, robust rate, mean over seeds [95 % CI over seeds], 5 tests × 98 "
          "greedy episodes per seed\n")
    print("| help cap | seeds | prior | baseline | vote | vote − baseline (Welch over seeds × "
          "tests; seeds' means) | held attacks called adversarial | held helps called "
          "collaborative |")
    print("|---|---|---|---|---|---|---|---|")
    words = {}
    for cap, (rows, forces) in runs.items():
        rows = rows[rows.object == OBJ]
        mixed, baseline = rates(rows, OBJ, "mixed"), rates(rows, OBJ, "baseline")
        seeds = sorted(set(rows.seed))
        words[cap] = said(rows)
        print(f"| {cap} | {seeds[0]}–{seeds[-1]} | {interval(rates(rows, OBJ, 'prior'))} | "
              f"{interval(baseline)} | {interval(mixed)} | {welch(mixed, baseline)}; "
              f"{over_seeds(mixed, baseline)} | {called_right(forces, 'adversarial')} | "
              f"{called_right(forces, 'collaborative')} |")

    def word(cap: float) -> str:
        return words.get(cap, "not run against")

    print(f"\nK1 (cap 0): the vote {word(0.0)} the baseline")
    print(f"K2 (cap 0.5): the vote {word(0.5)} the baseline")
    pays = word(0.9) == "above"
    elsewhere = [cap for cap in (0.0, 0.5) if word(cap) == "above"]
    missing = [cap for cap in (0.0, 0.5) if cap not in words]
    verdict = ("not decided (no run at cap " + ", ".join(map(str, missing)) + ")" if missing
               else "crosses" if pays and not elsewhere else "does not cross")
    print(f"K3: significant gain at 0.9: {pays}; positive and significant at "
          f"{elsewhere or 'neither 0 nor 0.5'}: the curve {verdict}")

    print("\nPer seed (robust rate, mean of 5 tests):\n")
    for cap, (rows, _) in runs.items():
        table = rows[rows.object == OBJ].groupby(["learner", "seed"]).robust_rate.mean()
        print(f"cap {cap}:\n{table.unstack().round(3).to_string()}\n")

    six, curve = {}, {cap: rows[rows.object == OBJ] for cap, (rows, _) in runs.items()}
    late_rows = {}
    for cap, rule, name in ((0.0, "K1'", "rows_cap0"), (0.5, "K2'", "rows_cap05")):
        if (HERE / f"{name}_seeds345" / "results.csv").exists():
            late_rows[cap] = load(HERE / f"{name}_seeds345")[0]
            if cap == 0.5 and 0.0 in late_rows:
                n, same = same_prior_rows(late_rows[0.0], late_rows[0.5], OBJ)
                print(f"K0 on seeds 3-5: the cap 0 and cap 0.5 runs' priors: "
                      f"{'the same' if same else 'DIFFERENT'} ({n} tests)\n")
            rows, forces = load(HERE / name, HERE / f"{name}_seeds345")
            curve[cap] = rows[rows.object == OBJ]
            six[cap] = six_seeds(curve[cap], forces, cap, rule)
    counts = sorted({len(set(r.seed)) for r in curve.values()})
    figure(curve, [OBJ], HERE / "fig_bar128_help_cap.png",
           seeds=" or ".join(map(str, counts)) + " seeds", title=", 128 px patch")
    print(f"wrote {HERE / 'fig_bar128_help_cap.png'}")
    if len(six) == 2:
        pays = word(0.9) == "above"
        elsewhere = [cap for cap, said in six.items() if said == "above"]
        verdict = "crosses" if pays and not elsewhere else "does not cross"
        print(f"K3' (six seeds at every cap): significant gain at 0.9: {pays}; above at "
              f"{elsewhere or 'neither 0 nor 0.5'}: the curve {verdict}")


def six_seeds(rows: pd.DataFrame, forces: pd.DataFrame, cap: float, rule: str) -> str:
    """Rules K1' and K2': one cap over seeds 0-5, the test of K1, with the seeds' signs."""
    mixed, baseline = rates(rows, OBJ, "mixed"), rates(rows, OBJ, "baseline")
    word = said(rows)
    above, n = seeds_above(rows, "mixed", "baseline", OBJ)
    print(f"{rule} (cap {cap}, seeds 0-5):\n")
    print(f"- prior {interval(rates(rows, OBJ, 'prior'))}, baseline {interval(baseline)}, "
          f"vote {interval(mixed)}")
    print(f"- vote − baseline: {welch(mixed, baseline)}; {over_seeds(mixed, baseline)}; "
          f"above on {above} of {n} seeds")
    print(f"- held attacks called adversarial {called_right(forces, 'adversarial')}, held "
          f"helps called collaborative {called_right(forces, 'collaborative')}")
    late, late_forces = rows[rows.seed.isin((3, 4, 5))], forces[forces.seed.isin((3, 4, 5))]
    m, b = rates(late, OBJ, "mixed"), rates(late, OBJ, "baseline")
    print(f"- seeds 3-5 alone: prior {interval(rates(late, OBJ, 'prior'))}, baseline "
          f"{interval(b)}, vote {interval(m)}; vote − baseline {welch(m, b)}; "
          f"{over_seeds(m, b)}; held attacks called adversarial "
          f"{called_right(late_forces, 'adversarial')}, held helps called collaborative "
          f"{called_right(late_forces, 'collaborative')}")
    print(f"- {rule}: the vote {word} the baseline over six seeds\n")
    print(f"{per_seed(rows)}\n")
    return word


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
