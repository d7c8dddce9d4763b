"""Help dilution: what the kept helps do to the hold target of a learner that keeps them.

A learner that calls every force adversarial (the baseline) records a help as a force the
object survived. For grasps of one fragility (here: the lever arm, centre of mass minus
grasp centre, in bins) the baseline's hold target is therefore

    b(l) = 1 - (1 - h(l)) p(l)

where h(l) is the share of forces there that were helps and p(l) the share of attacks that
snatched; a learner that ignores exactly the helps (the intent oracle; a right vote) has
m(l) = 1 - p(l). While (1 - h(l)) p(l) still rises with l, b is a compressed copy of m
that ranks the grasps the same way, and a greedy policy that takes the best-ranked grasp
cannot be misled by the kept helps; only the weight of the hold against the lift changes.

    python docs/results/paper_person_reseat_factored_cap09/dilution.py [--cap C ...] CSV ...

Each CSV is a protocol run's classification.csv(.gz). For each object it prints, from the
baseline learner's forces: per lever-arm bin the forces, the helps' share h, the attacks'
snatch rate p, b (observed: the share of all forces the object survived) and m; then, for
each --cap, the b that the same p(l) would give under a person who helps with
probability min(cap, l / help_lever) (the bin's mean lever arm).
"""

import argparse

import numpy as np
import pandas as pd

from mixadv_ros.learning.agents import DEFAULT_HELP_LEVER

BINS_CM = (0, 1, 2, 3, 4, 6, 100)


def dilution_table(forces: pd.DataFrame, caps: tuple[float, ...]) -> pd.DataFrame:
    """One row per lever-arm bin of one object's baseline forces (see the module doc)."""
    forces = forces.assign(bin=pd.cut(forces.lever_arm_cm, BINS_CM))
    rows = []
    for interval, group in forces.groupby("bin", observed=True):
        attacks = group[group.intent == "adversarial"]
        p = attacks.snatched.mean() if len(attacks) else np.nan
        row = {"lever arm cm": str(interval), "forces": len(group),
               "h": 1 - len(attacks) / len(group), "attacks": len(attacks), "p": p,
               "b observed": 1 - group.snatched.mean(), "m": 1 - p}
        lever_m = group.lever_arm_cm.mean() / 100
        for cap in caps:
            row[f"b at cap {cap:g}"] = 1 - (1 - min(cap, lever_m / DEFAULT_HELP_LEVER)) * p
        rows.append(row)
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    cell = lambda v: f"{v:.3f}" if isinstance(v, float) else str(v)  # noqa: E731
    lines = ["| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("csv", nargs="+")
    parser.add_argument("--cap", type=float, nargs="*", default=[0.5, 0.9])
    args = parser.parse_args(argv)
    forces = pd.concat([pd.read_csv(path) for path in args.csv])
    forces = forces[forces.learner == "baseline"]
    for obj, group in forces.groupby("object"):
        print(f"\n### {obj}: {len(group)} forces of the baseline learner "
              f"({group.seed.nunique()} seeds)\n")
        print(markdown(dilution_table(group, tuple(args.cap))))


if __name__ == "__main__":
    main()
