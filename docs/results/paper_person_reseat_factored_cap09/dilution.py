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

    python docs/results/paper_person_reseat_factored_cap09/dilution.py CSV ... [--cap C ...]

Each CSV is a protocol run's classification.csv(.gz). For each object it prints, from the
baseline learner's forces (``mixadv_ros.experiment.stats.help_dilution``, the report's
"Kept helps" table): per lever-arm bin the forces, the helps' share h, the attacks' snatch
rate p, b (observed: the share of all forces the object survived) and m; then, for each
--cap, the b that the same p(l) would give under a person who helps with probability
min(cap, l / help_lever) (at the bin's mean lever arm).
"""

import argparse

import numpy as np

from mixadv_ros.experiment.report import read_classification_csv
from mixadv_ros.experiment.stats import BASELINE, help_dilution
from mixadv_ros.learning.agents import DEFAULT_HELP_LEVER


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("csv", nargs="+")
    parser.add_argument("--cap", type=float, nargs="*", default=[0.5, 0.9])
    args = parser.parse_args(argv)
    records = [r for path in args.csv for r in read_classification_csv(path)]
    mine = [r for r in records if r.learner == BASELINE]
    rows = help_dilution(records)
    for name in dict.fromkeys(row.object for row in rows):
        seeds = len({r.seed for r in mine if r.object == name})
        print(f"\n### {name}: {sum(r.object == name for r in mine)} forces of the "
              f"baseline learner ({seeds} seeds)\n")
        header = ["lever arm cm", "forces", "h", "attacks", "p", "b observed", "m",
                  *(f"b at cap {cap:g}" for cap in args.cap)]
        print("| " + " | ".join(header) + " |\n|" + "---|" * len(header))
        for row in (row for row in rows if row.object == name):
            lever_m = row.mean_lever_arm_cm / 100
            predicted = [1 - (1 - min(cap, lever_m / DEFAULT_HELP_LEVER)) * row.snatch_rate
                         for cap in args.cap]
            band = (f"≥ {row.low_cm:g}" if np.isinf(row.high_cm)
                    else f"{row.low_cm:g}–{row.high_cm:g}")
            cells = [band, str(row.forces),
                     *(f"{v:.3f}" for v in (row.help_share,)), str(row.attacks),
                     *(f"{v:.3f}" for v in (row.snatch_rate, row.kept_target,
                                            row.ignored_target, *predicted))]
            print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
