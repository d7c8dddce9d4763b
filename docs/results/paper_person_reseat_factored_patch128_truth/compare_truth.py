"""The true-change oracle through the protocol, full 128 px patch, help_cap 0.9, seeds 3-5:
the README's rules T0-T5, written and committed before this folder's rows existed.

    python docs/results/paper_person_reseat_factored_patch128_truth/compare_truth.py

Reads ``rows/`` beside this file (run T: the T-shape and the bottle, seeds 3-5, the
learner ``mixed_truth`` with 6 ground-truth trials per configuration) and the committed
rows of the same seeds, setting and machine kind: the baseline, the printed vote and the
coin (``../paper_person_reseat_factored_cap09_patch128_tb/rows_seeds345/``) and the intent
oracle (``../paper_person_reseat_factored_patch128_tb_controls/rows_intent345/``). Held
forces are the ones the object survived; snatches are counted apart.
"""

import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_patch128_tb_caps"))
from compare_tb_caps import exists, load, pooled, priors_agree, rules_table, wall_time  # noqa: E402

sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_patch128_rescaled_vote"))
from compare_rescaled_vote import rate_table  # noqa: E402

sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_table_vote"))
from compare_table_vote import called_right  # noqa: E402

RUN_T = HERE / "rows"
LATE = RESULTS / "paper_person_reseat_factored_cap09_patch128_tb" / "rows_seeds345"
INTENT = RESULTS / "paper_person_reseat_factored_patch128_tb_controls" / "rows_intent345"
TRUTH = "mixed_truth"
LEARNERS = ("prior", "baseline", "mixed", "mixed_random", "mixed_intent", TRUTH)
RECORDING = ("mixed", "mixed_random", "mixed_intent", TRUTH)
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "printed vote",
         "mixed_random": "coin at the vote's share", "mixed_intent": "intent oracle",
         TRUTH: "true-change oracle"}
RULES = (("T1", TRUTH, "baseline"), ("T2", TRUTH, "mixed_intent"),
         ("T3", TRUTH, "mixed_random"), ("T4", TRUTH, "mixed"),
         ("(reference) intent oracle − baseline", "mixed_intent", "baseline"),
         ("(reference) printed vote − baseline", "mixed", "baseline"))
MIN_ABOVE = 2  # of 3 seeds, as the earlier three-seed rules


def held_table_ii(forces: pd.DataFrame, learner: str) -> str:
    """The learner's labels on all its held forces against intent, attacks / helps (n):
    ``pooled.table_ii`` without its restriction to voted forces (an oracle takes no vote)."""
    own = forces[(forces.learner == learner) & ~forces.snatched.astype(bool)]
    return " / ".join(called_right(own[own.intent == i])
                      for i in ("adversarial", "collaborative"))


def one_object(obj: str, rows_t: pd.DataFrame, forces_t: pd.DataFrame) -> None:
    late_rows, late_forces = load(LATE)
    intent_rows, intent_forces = load(INTENT)
    print(f"\n## {obj}, help_cap 0.9, seeds 3–5\n")
    if not priors_agree(rows_t, late_rows, obj, "T0: run T's prior against rows_seeds345's"):
        print("T0 failed: the rows are not comparable; nothing below is read.")
        return
    rows = pd.concat([
        late_rows[(late_rows.object == obj) & late_rows.learner.isin(LEARNERS)],
        intent_rows[(intent_rows.object == obj) & (intent_rows.learner == "mixed_intent")],
        rows_t[(rows_t.object == obj) & (rows_t.learner == TRUTH)]])
    forces = pd.concat([
        late_forces[(late_forces.object == obj) & late_forces.learner.isin(RECORDING)],
        intent_forces[(intent_forces.object == obj)
                      & (intent_forces.learner == "mixed_intent")],
        forces_t[(forces_t.object == obj) & (forces_t.learner == TRUTH)]])
    print("Robust rate, mean over seeds [95 % CI over seeds], 5 tests × 98 greedy episodes "
          "per seed; per seed; the share of held forces recorded\n")
    rate_table(rows, forces, obj, LEARNERS, NAMES, RECORDING, "seeds 3–5")
    print()
    rules_table(rows, obj, NAMES, RULES, MIN_ABOVE)
    print("\nT5, each learner's labels on its held forces against intent, attacks / helps "
          "(n), seeds pooled (the true-change oracle's: the truth at the training scale, "
          "6 trials):\n")
    print(f"- {NAMES['mixed']} (the forces it voted on): {pooled.table_ii(forces, 'mixed')}")
    print(f"- {NAMES[TRUTH]}: {held_table_ii(forces, TRUTH)}")
    snatched = forces[forces.learner == TRUTH].snatched.astype(bool)
    print(f"\nSnatches among the true-change oracle's forces (adversarial by rule): "
          f"{int(snatched.sum())} of {len(snatched)}")


def main() -> None:
    if not exists(RUN_T):
        raise SystemExit(f"{RUN_T}: no rows yet")
    print(f"Run T: {wall_time(RUN_T)}")
    rows_t, forces_t = load(RUN_T)
    for obj in ("t_shape", "bottle"):
        one_object(obj, rows_t, forces_t)


if __name__ == "__main__":
    main()
