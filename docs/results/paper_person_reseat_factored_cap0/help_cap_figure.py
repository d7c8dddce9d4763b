"""Robust rate against the person's help cap (0, 0.5, 0.9), mixed and baseline, with the
intent oracle at 0.9 and the prior as a line; and the tables of the README's rule Z0–Z3.

    python docs/results/paper_person_reseat_factored_cap0/help_cap_figure.py

Reads ``rows/`` beside this file (help_cap 0), ``../paper_person_reseat_factored/rows/``
(0.5) and ``../paper_person_reseat_factored_cap09/rows/`` (0.9), seeds 0–2, and writes
``fig_help_cap.png`` beside this file.
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from mixadv_ros.experiment.stats import mean_interval

HERE = Path(__file__).resolve().parent
RUNS = {0.0: HERE / "rows", 0.5: HERE.parent / "paper_person_reseat_factored" / "rows",
        0.9: HERE.parent / "paper_person_reseat_factored_cap09" / "rows"}
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored"))
from compare import interval, over_seeds, rates, welch  # noqa: E402

OBJECTS = ("t_shape", "bottle")
SEEDS = (0, 1, 2)
STYLE = {"mixed": ("tab:blue", "o", "mixed (vote)"),
         "baseline": ("tab:orange", "s", "baseline"),
         "mixed_intent": ("tab:green", "^", "intent oracle")}


def load() -> tuple[dict[float, pd.DataFrame], dict[float, pd.DataFrame]]:
    rows, forces = {}, {}
    for cap, folder in RUNS.items():
        r = pd.read_csv(folder / "results.csv")
        f = pd.read_csv(folder / "classification.csv.gz")
        rows[cap] = r[r.seed.isin(SEEDS) & r.object.isin(OBJECTS)]
        forces[cap] = f[f.seed.isin(SEEDS) & f.object.isin(OBJECTS)]
    return rows, forces


def held_attacks_called_right(forces: pd.DataFrame, obj: str) -> str:
    held = forces[(forces.object == obj) & (forces.learner == "mixed")
                  & ~forces.snatched.astype(bool) & (forces.votes > 0)
                  & (forces.intent == "adversarial")]
    return f"{(held.label == 'adversarial').mean():.2f} ({len(held)})" if len(held) else "—"


def main() -> None:
    np.seterr(all="ignore")
    rows, forces = load()
    keys = ["object", "seed", "test", "pre_success", "post_success"]
    for obj in OBJECTS:
        mine = rates(rows[0.0], obj, "prior")[keys].sort_values(keys).to_numpy()
        twin = rates(rows[0.5], obj, "prior")[keys].sort_values(keys).to_numpy()
        same = mine.shape == twin.shape and (mine == twin).all()
        print(f"- Z0, {obj}: the prior's {len(mine)} test rows equal help_cap 0.5's: {same}")
    print("\nRobust rate, mean over seeds 0–2 [95 % CI over seeds]; mixed − baseline (Welch "
          "over seeds × tests; over the seeds' means); Z3: held attacks called adversarial "
          "by the vote (n):\n")
    print("| object | help_cap | prior | mixed | baseline | intent oracle | mixed − baseline |"
          " held attacks called adversarial |")
    print("|---|---|---|---|---|---|---|---|")
    for obj in OBJECTS:
        for cap, r in rows.items():
            oracle = rates(r, obj, "mixed_intent")
            m, b = rates(r, obj, "mixed"), rates(r, obj, "baseline")
            print(f"| {obj} | {cap:g} | {interval(rates(r, obj, 'prior'))} | {interval(m)} | "
                  f"{interval(b)} | {interval(oracle) if len(oracle) else '—'} | "
                  f"{welch(m, b)}, seeds {over_seeds(m, b)} | "
                  f"{held_attacks_called_right(forces[cap], obj)} |")
    figure(rows, HERE / "fig_help_cap.png")
    print(f"\nwrote {HERE / 'fig_help_cap.png'}")


def figure(rows: dict[float, pd.DataFrame], path: Path) -> None:
    fig = Figure(figsize=(9, 3.6), layout="constrained")
    axes = fig.subplots(1, len(OBJECTS), sharey=True)
    for ax, obj in zip(axes, OBJECTS, strict=True):
        prior = rates(rows[0.0], obj, "prior").groupby("seed").robust_rate.mean().mean()
        ax.axhline(prior, color="grey", ls="--", lw=1, label="R^R prior")
        for k, (learner, (color, marker, name)) in enumerate(STYLE.items()):
            caps, means, lows, highs = [], [], [], []
            for cap, r in rows.items():
                per_seed = rates(r, obj, learner).groupby("seed").robust_rate.mean()
                if len(per_seed) < 2:
                    continue
                mean, low, high = mean_interval(per_seed.to_numpy())
                caps.append(cap + 0.015 * (k - 1))
                means.append(mean)
                lows.append(mean - low)
                highs.append(high - mean)
            ax.errorbar(caps, means, yerr=[lows, highs], color=color, marker=marker,
                        capsize=3, label=name, lw=1.2)
        ax.set_title(obj.replace("_", "-"))
        ax.set_xlabel("person's help cap (largest help probability)")
        ax.set_xticks(sorted(rows))
    axes[0].set_ylabel("robust rate (3 seeds, 95 % CI)")
    axes[-1].legend(loc="lower left", fontsize=8)
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
