"""Robust rate against the person's help cap (0, 0.5, 0.9), mixed and baseline, with the
intent oracle at 0.9 and the prior as a line; and the tables of the README's rule Z0–Z3.

    python docs/results/paper_person_reseat_factored_cap0/help_cap_figure.py

Reads ``rows/`` and ``rows_rest/`` beside this file (help_cap 0),
``../paper_person_reseat_factored/rows/`` and ``rows_rest/`` (0.5) and
``../paper_person_reseat_factored_cap09/rows/`` and ``rows_rest/`` (0.9), seeds 0–2, and
writes ``fig_help_cap.png`` beside this file (a panel per object found at help_cap 0).
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from mixadv_ros.experiment.stats import mean_interval

HERE = Path(__file__).resolve().parent
RUNS = {0.0: HERE, 0.5: HERE.parent / "paper_person_reseat_factored",
        0.9: HERE.parent / "paper_person_reseat_factored_cap09"}
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored"))
from compare import interval, over_seeds, rates, welch  # noqa: E402

OBJECTS = ("bottle", "t_shape", "bar", "half_nut", "round_nut")
SEEDS = (0, 1, 2)
STYLE = {"mixed": ("tab:blue", "o", "mixed (vote)"),
         "baseline": ("tab:orange", "s", "baseline"),
         "mixed_intent": ("tab:green", "^", "intent oracle")}


def load() -> tuple[dict[float, pd.DataFrame], dict[float, pd.DataFrame]]:
    rows, forces = {}, {}
    for cap, run in RUNS.items():
        folders = [run / name for name in ("rows", "rows_rest")
                   if (run / name / "results.csv").exists()]
        r = pd.concat(pd.read_csv(f / "results.csv") for f in folders)
        f = pd.concat(pd.read_csv(f / "classification.csv.gz") for f in folders)
        rows[cap] = r[r.seed.isin(SEEDS)]
        forces[cap] = f[f.seed.isin(SEEDS)]
    present = set(rows[0.0].object)
    objects = tuple(o for o in OBJECTS if o in present)
    return ({cap: r[r.object.isin(objects)] for cap, r in rows.items()},
            {cap: f[f.object.isin(objects)] for cap, f in forces.items()})


def held_attacks_called_right(forces: pd.DataFrame, obj: str) -> str:
    held = forces[(forces.object == obj) & (forces.learner == "mixed")
                  & ~forces.snatched.astype(bool) & (forces.votes > 0)
                  & (forces.intent == "adversarial")]
    return f"{(held.label == 'adversarial').mean():.2f} ({len(held)})" if len(held) else "—"


def main() -> None:
    np.seterr(all="ignore")
    rows, forces = load()
    objects = [o for o in OBJECTS if o in set(rows[0.0].object)]
    keys = ["object", "seed", "test", "pre_success", "post_success"]
    for obj in objects:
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
    for obj in objects:
        for cap, r in rows.items():
            oracle = rates(r, obj, "mixed_intent")
            m, b = rates(r, obj, "mixed"), rates(r, obj, "baseline")
            print(f"| {obj} | {cap:g} | {interval(rates(r, obj, 'prior'))} | {interval(m)} | "
                  f"{interval(b)} | {interval(oracle) if len(oracle) else '—'} | "
                  f"{welch(m, b)}, seeds {over_seeds(m, b)} | "
                  f"{held_attacks_called_right(forces[cap], obj)} |")
    figure(rows, objects, HERE / "fig_help_cap.png")
    print(f"\nwrote {HERE / 'fig_help_cap.png'}")


def figure(rows: dict[float, pd.DataFrame], objects: list[str], path: Path,
           seeds: str = "3 seeds", title: str = "") -> None:
    """A panel per object. Where all caps share one prior (the same priors and tests) it is
    a line; otherwise (runs with other priors) it is a series of its own, per cap."""
    fig = Figure(figsize=(3.7 * len(objects), 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(objects), sharey=True))
    for ax, obj in zip(axes, objects, strict=True):
        priors = {cap: rates(r, obj, "prior").groupby("seed").robust_rate.mean().mean()
                  for cap, r in rows.items()}
        style = dict(STYLE)
        if len(set(priors.values())) == 1:
            ax.axhline(next(iter(priors.values())), color="grey", ls="--", lw=1, label="R^R prior")
        else:
            style["prior"] = ("grey", "x", "R^R prior (per run)")
        for k, (learner, (color, marker, name)) in enumerate(style.items()):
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
            if not caps:  # a learner none of these runs played: no empty legend entry
                continue
            ax.errorbar(caps, means, yerr=[lows, highs], color=color, marker=marker,
                        capsize=3, label=name, lw=1.2)
        ax.set_title(obj.replace("_", "-") + title)
        ax.set_xlabel("person's help cap (largest help probability)")
        ax.set_xticks(sorted(rows))
    axes[0].set_ylabel(f"robust rate ({seeds}, 95 % CI)")
    shown: dict = {}  # every panel's series once, in the first panel's order
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            shown.setdefault(label, handle)
    axes[-1].legend(list(shown.values()), list(shown), loc="lower left", fontsize=8)
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
