"""The person's pull through the protocol, full 128 px patch, help_cap 0.9, seeds 0-2: the
README's rules U0-U6, written and committed before this folder's rows existed.

    python docs/results/paper_person_pull_factored_patch128/compare_pull.py

Reads ``rows_tshape/`` and ``rows_bottle/`` beside this file (run U: the person attacks
with the second hand's pull, ``--attack-mode pull``; the baseline, the printed vote and the
intent oracle) and, for the same seeds, priors, tests and machine kind, the committed rows
of the same setting with the twist attack: the T-shape's
``../paper_person_reseat_factored_patch128_tb_caps/rows_tshape_cap09_012/`` and the
bottle's ``../paper_person_reseat_factored_patch128_tb_onekind/rows_bottle_cap09_012/``.
Held forces are the ones the object survived; snatches are counted apart.
"""

import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_patch128_tb_caps"))
from compare_tb_caps import exists, load, pooled, priors_agree, rules_table, wall_time  # noqa: E402

sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_patch128_rescaled_vote"))
from compare_rescaled_vote import evidence, rate_table, right  # noqa: E402

RUNS = {"t_shape": HERE / "rows_tshape", "bottle": HERE / "rows_bottle"}
TWIST = {"t_shape": RESULTS / "paper_person_reseat_factored_patch128_tb_caps"
         / "rows_tshape_cap09_012",
         "bottle": RESULTS / "paper_person_reseat_factored_patch128_tb_onekind"
         / "rows_bottle_cap09_012"}
LEARNERS = ("prior", "baseline", "mixed", "mixed_intent")
RECORDING = ("mixed", "mixed_intent")
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "printed vote",
         "mixed_intent": "intent oracle"}
RULES = (("U1", "mixed", "baseline"), ("U2", "mixed_intent", "baseline"),
         ("U3", "mixed", "mixed_intent"))
MIN_ABOVE = 2  # of 3 seeds, as the earlier three-seed rules


def agent_report(forces: pd.DataFrame, learner: str) -> str:
    """Issue 7 item 3's report from one learner's forces in training: per intent, the share
    snatched and the median in-hand displacement of the held ones (px)."""
    own = forces[forces.learner == learner]
    parts = []
    for intent, name in (("adversarial", "attacks"), ("collaborative", "helps")):
        mine = own[own.intent == intent]
        snatched = mine.snatched.astype(bool)
        parts.append(f"{name}: {snatched.mean():.2f} snatched of {len(mine)}, held moved "
                     f"{mine[~snatched].displacement_px.median():.1f} px (median)")
    return "; ".join(parts)


def one_object(obj: str) -> None:
    print(f"\n## {obj}, help_cap 0.9, seeds 0–2\n")
    if not exists(RUNS[obj]):
        print(f"{RUNS[obj].name}/: no rows yet")
        return
    print(f"Run U ({obj}): {wall_time(RUNS[obj])}\n")
    rows, forces = load(RUNS[obj])
    twist_rows, twist_forces = load(TWIST[obj])
    if not priors_agree(rows, twist_rows, obj, "U0: run U's prior against the twist run's"):
        print("U0 failed: the rows are not comparable with the twist run's; the pull's own "
              "rules below still hold, the twist columns are not read.")
    print("\nRobust rate, mean over seeds [95 % CI over seeds], 5 tests × 98 greedy episodes "
          "per seed; per seed; the share of held forces recorded. The person attacks with "
          "the pull:\n")
    # The bottle's run has no intent oracle (dropped for time before its rows; README).
    present = tuple(le for le in LEARNERS if le in set(rows.learner))
    rate_table(rows, forces, obj, present, NAMES, RECORDING, "seeds 0–2")
    print("\nThe same seeds, priors and tests, the person attacking with the twist "
          "(committed rows):\n")
    rate_table(twist_rows, twist_forces, obj, ("baseline", "mixed"), NAMES, ("mixed",),
               "seeds 0–2")
    print()
    rules_table(rows, obj, NAMES, tuple(r for r in RULES if {r[1], r[2]} <= set(present)),
                MIN_ABOVE)
    for rule, a, b in RULES:
        if not {a, b} <= set(present):
            print(f"- {rule} ({NAMES[a]} − {NAMES[b]}): not run")
    print("\nU4, Table II of the printed vote on held forces against intent, attacks / helps "
          "(n), seeds pooled, issue 7's target >= 0.80 on both classes:\n")
    for name, f in (("pull", forces), ("twist", twist_forces)):
        attacks, helps = right(f, "mixed")
        target = "met" if min(attacks, helps) >= 0.80 else "missed"
        print(f"- {name}: {pooled.table_ii(f, 'mixed')}; {target}; the vote's evidence "
              f"(helps against attacks): {evidence(f, 'mixed')}")
    print("\nU5, the person's forces in the vote learner's training (issue 7 item 3):\n")
    for name, f in (("pull", forces), ("twist", twist_forces)):
        print(f"- {name}: {agent_report(f, 'mixed')}")


def main() -> None:
    for obj in RUNS:
        one_object(obj)


if __name__ == "__main__":
    main()
