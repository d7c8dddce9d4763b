"""The bar at 128 px (help_cap 0.9 person, factored R): the far-help learner, which records
every held force but the helps on grasps with a lever arm of 6 cm or more, against the
baseline and the vote. The README's reading rule F1-F2 (last section), decided before the
runs: verdicts only once all six seeds have run, per-seed rates before that.

    python docs/results/paper_person_reseat_factored_cap09_patch128/compare_farhelp.py

Reads ``rows/`` and ``rows_seeds345/`` (prior, baseline, intent oracle, vote; the coin on
seeds 3-5), ``rows_coin012/`` (the coin on seeds 0-2) and ``rows_farhelp01/``,
``rows_farhelp23/`` and ``rows_farhelp45/``, those that are there (the far-help learner on
two seeds each, with its own priors, which must equal the committed runs' test for test).
"""

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored_cap09_pool128_tshape_controls"))
from compare_tshape_controls import pooled, tables  # noqa: E402

OBJ = "bar"
FAR_CM = 6.0
LEARNERS = ("prior", "baseline", "mixed_intent", "mixed", "mixed_random", "mixed_far_help")
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)",
         "mixed_random": "coin at 0.616", "mixed_intent": "intent oracle",
         "mixed_far_help": "far-help oracle (6 cm)"}
FAR_HELP_RUNS = ("rows_farhelp01", "rows_farhelp23", "rows_farhelp45")


def main() -> None:
    committed, committed_forces = pooled.load(HERE / "rows", HERE / "rows_seeds345")
    coin, coin_forces = pooled.load(HERE / "rows_coin012")
    far, far_forces, walls = [], [], {}
    for folder in FAR_HELP_RUNS:
        if not (HERE / folder / "results.csv").exists():
            continue
        rows, forces = pooled.load(HERE / folder)
        twin = committed[committed.seed.isin(set(rows.seed))]
        n, same = pooled.same_prior_rows(rows, twin, OBJ)
        print(f"Check: {folder}'s priors, test for test the committed runs': "
              f"{'the same' if same else 'DIFFERENT'} ({n} tests)")
        far.append(rows[rows.learner != "prior"])
        far_forces.append(forces)
        walls[folder] = json.loads((HERE / folder / "runs.json").read_text())["wall_seconds"]
    far_rows, far_forces = pd.concat(far), pd.concat(far_forces)
    six = pd.concat([committed, coin[coin.learner != "prior"], far_rows])
    six = six[six.object == OBJ]
    forces = pd.concat([committed_forces, coin_forces, far_forces])
    forces = forces[forces.object == OBJ]
    seeds = sorted(set(far_rows.seed))

    print(f"\nThe far-help learner has run on seeds {seeds}.")
    print("\nPer seed (robust rate, mean of 5 tests x 98 greedy episodes):\n")
    print(six.groupby(["learner", "seed"]).robust_rate.mean().unstack()
          .reindex(list(LEARNERS)).round(3).to_string())
    if seeds == list(range(6)):
        print("\nBar at 128 px, robust rate, mean over seeds [95 % CI over seeds]; the share "
              "of held forces each learner recorded\n")
        tables(six, forces, OBJ, LEARNERS, NAMES,
               (("F1", "mixed_far_help", "baseline"), ("F2", "mixed_far_help", "mixed"),
                ("–", "mixed_far_help", "mixed_random"), ("–", "mixed", "baseline")))
        per_seed = six.groupby(["learner", "seed"]).robust_rate.mean().unstack()
        lead = per_seed.loc["mixed_far_help"] - per_seed.loc["baseline"]
        rest = lead.drop(1)
        print(f"\nFar-help oracle - baseline per seed: {lead.round(3).to_dict()}; without seed "
              f"1 (its baseline below its prior): mean {rest.mean():+.3f}, above on "
              f"{int((rest > 0).sum())} of {len(rest)}")
    else:
        print("\nNot all six seeds yet: by the rule written before the runs, no verdict.")
    by_construction(far_forces[far_forces.object == OBJ])
    base = committed_forces[(committed_forces.object == OBJ)
                            & (committed_forces.learner == "baseline")
                            & ~committed_forces.snatched.astype(bool)]
    print(f"\nThe pre-registration's count: the baseline's held forces at a lever arm of 6-10 "
          f"cm, six seeds: {int(base.lever_arm_cm.between(6, 10, 'left').sum())} of "
          f"{len(base)}")
    for folder, wall in walls.items():
        print(f"\n{folder}'s wall time: {wall:.0f} s ({wall / 60:.0f} min)")


def by_construction(forces: pd.DataFrame) -> None:
    """What the far-help learner recorded, by intent and lever arm, after the fork: the
    rule says every held force but the helps at a lever arm of 6 cm or more, so the far
    helps' share must be 0 and every other share 1 (snatches are adversarial by rule)."""
    fork = forces[(forces.iteration >= 25) & (forces.learner == "mixed_far_help")]
    held = fork[~fork.snatched.astype(bool)]
    far = held.lever_arm_cm >= FAR_CM
    recorded = held.label == "adversarial"
    print("\nThe far-help learner's held forces after the fork, recorded share (n):")
    for name, part in (("helps at ≥ 6 cm", (held.intent == "collaborative") & far),
                       ("helps at < 6 cm", (held.intent == "collaborative") & ~far),
                       ("attacks", held.intent == "adversarial")):
        print(f"- {name}: {recorded[part].mean():.2f} ({int(part.sum())})")
    print(f"- the share of held forces recorded: {pooled.kept_share(fork, 'mixed_far_help')} "
          f"({len(held)} held forces, {int((~recorded).sum())} left out)")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
