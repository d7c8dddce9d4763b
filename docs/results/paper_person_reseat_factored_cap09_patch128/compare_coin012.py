"""The bar at 128 px (help_cap 0.9 person, factored R) with the coin on all six seeds: the
README's reading rule C1-C2 (last section).

    python docs/results/paper_person_reseat_factored_cap09_patch128/compare_coin012.py

Reads ``rows/`` (seeds 0-2: prior, baseline, intent oracle, vote), ``rows_seeds345/``
(seeds 3-5: the same and the coin at 0.616) and ``rows_coin012/`` (seeds 0-2: the coin at
0.616, with its own priors, which must equal ``rows/``'s test for test).
"""

import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored_cap09"))
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored_cap09_pool128_tshape_controls"))
from compare_caps import hold_examples  # noqa: E402
from compare_tshape_controls import pooled, tables  # noqa: E402

OBJ = "bar"
LEARNERS = ("prior", "baseline", "mixed_intent", "mixed", "mixed_random")
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "mixed (the printed vote)",
         "mixed_random": "coin at 0.616", "mixed_intent": "intent oracle"}


def main() -> None:
    first, first_forces = pooled.load(HERE / "rows")
    again, again_forces = pooled.load(HERE / "rows_seeds345")
    coin, coin_forces = pooled.load(HERE / "rows_coin012")
    n, same = pooled.same_prior_rows(coin, first, OBJ)
    print(f"Check: the coin run's priors, test for test the seeds 0–2 run's: "
          f"{'the same' if same else 'DIFFERENT'} ({n} tests)")
    six = pd.concat([first, again, coin[coin.learner != "prior"]])
    six = six[six.object == OBJ]
    forces = pd.concat([first_forces, again_forces, coin_forces])
    forces = forces[forces.object == OBJ]

    print("\nBar at 128 px, robust rate, mean over seeds [95 % CI over seeds], 5 tests x 98 "
          "greedy episodes per seed; the share of held forces each learner recorded\n")
    tables(six, forces, OBJ, LEARNERS, NAMES,
           (("C1", "mixed", "mixed_random"), ("C2", "mixed_random", "baseline"),
            ("–", "mixed", "baseline"), ("–", "mixed_intent", "baseline"),
            ("–", "mixed_intent", "mixed_random"), ("–", "mixed_intent", "mixed")))

    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(six.groupby(["learner", "seed"]).robust_rate.mean().unstack()
          .reindex(list(LEARNERS)).round(3).to_string())
    print(f"\nThe coin's recorded share of held forces, seeds 0–2: "
          f"{pooled.kept_share(coin_forces, 'mixed_random')}")
    early = pd.concat([first_forces, coin_forces])
    print("\nWhat P(hold | lift) met after the fork, seeds 0–2 (forces the learner recorded):\n")
    print(hold_examples(early[early.object == OBJ]).to_string())
    after_the_runs(forces)
    wall = json.loads((HERE / "rows_coin012" / "runs.json").read_text())["wall_seconds"]
    print(f"\nThe coin run's wall time: {wall:.0f} s ({wall / 60:.0f} min)")


def after_the_runs(forces: pd.DataFrame) -> None:
    """Read after the runs, not in the rule: which held helps the vote and the coin record
    by the grasp's lever arm, and how often each learner's late training grasps (iterations
    75-99) sit at a lever arm of 5 cm or more, per seed."""
    fork = forces[forces.iteration >= 25]
    helps = fork[~fork.snatched.astype(bool) & (fork.intent == "collaborative")]
    helps = helps.assign(lever_arm=pd.cut(helps.lever_arm_cm, [0, 2, 4, 6, 10]),
                         recorded=helps.label == "adversarial")
    print("\nRead after the runs: the share of held helps recorded, by lever arm (cm), six "
          "seeds (n)\n")
    for learner in ("mixed", "mixed_random"):
        by_arm = helps[helps.learner == learner].groupby("lever_arm", observed=True).recorded
        share, n = by_arm.mean(), by_arm.size()
        print(f"- {NAMES[learner]}: "
              + ", ".join(f"{arm} {share[arm]:.2f} ({n[arm]})" for arm in share.index))
    late = fork[fork.iteration >= 75]
    print("\nRead after the runs: the share of training grasps with a lever arm ≥ 5 cm, "
          "iterations 75-99\n")
    print(late.assign(far=late.lever_arm_cm >= 5).groupby(["learner", "seed"]).far.mean()
          .unstack().reindex(list(LEARNERS[1:])).round(3).to_string())


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
