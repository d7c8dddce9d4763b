"""The vote on the rescaled views through the protocol, full 128 px patch, help_cap 0.9:
the README's rules C3 and Q1-Q3, written and committed before this folder's rows existed.

    python docs/results/paper_person_reseat_factored_patch128_rescaled_vote/compare_rescaled_vote.py

Reads ``rows/`` beside this file (run R: the bottle and the T-shape, seeds 0-2, the
learner ``mixed_rescaled_vote``) and the committed rows of the same seeds, setting and
machine kind: the bottle's run J
(``../paper_person_reseat_factored_patch128_tb_onekind/rows_bottle_cap09_012/``: baseline,
printed vote, coin) and the T-shape's run F
(``../paper_person_reseat_factored_patch128_tb_caps/rows_tshape_cap09_012/``: baseline,
printed vote). Where ``rows_bottle_345/`` exists (run R2: the bottle, seeds 3-5, the same
learner; rules C4 and Q4, written before run R's rows existed), the bottle over six seeds
beside the committed seeds 3-5 rows
(``../paper_person_reseat_factored_cap09_patch128_tb/rows_seeds345/``: baseline, printed
vote, coin at 0.698). Held forces are the ones the object survived; snatches are counted
apart.
"""

import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_patch128_tb_caps"))
from compare_tb_caps import exists, load, pooled, priors_agree, rules_table, wall_time  # noqa: E402

sys.path.insert(0, str(RESULTS / "vote_evidence"))
from vote_evidence import auc, best_cut  # noqa: E402

sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_table_vote"))
from compare_table_vote import held_votes  # noqa: E402

RUN_R = HERE / "rows"
RUN_R2 = HERE / "rows_bottle_345"
LATE = RESULTS / "paper_person_reseat_factored_cap09_patch128_tb" / "rows_seeds345"
REFERENCE = {"bottle": RESULTS / "paper_person_reseat_factored_patch128_tb_onekind"
                       / "rows_bottle_cap09_012",
             "t_shape": RESULTS / "paper_person_reseat_factored_patch128_tb_caps"
                        / "rows_tshape_cap09_012"}
RESCALED = "mixed_rescaled_vote"
VOTERS = ("mixed", RESCALED)
LEARNERS = ("prior", "baseline", "mixed", RESCALED)
NAMES = {"prior": "prior", "baseline": "baseline", "mixed": "printed vote",
         RESCALED: "rescaled vote", "mixed_random": "coin at 0.698"}
RULES = (("Q2a", RESCALED, "baseline"), ("Q2b", RESCALED, "mixed"),
         ("(reference) printed vote − baseline", "mixed", "baseline"))
MIN_ABOVE = 2  # of 3 seeds, as the earlier three-seed rules
SIX = (("Q4a", RESCALED, "baseline"), ("Q4b", RESCALED, "mixed"),
       ("Q4c", RESCALED, "mixed_random"), ("(reference) printed vote − baseline", "mixed",
                                          "baseline"))


def rate_table(rows: pd.DataFrame, forces: pd.DataFrame, obj: str, learners: tuple[str, ...],
               names: dict[str, str], recording: tuple[str, ...], seeds: str) -> None:
    """Each learner's robust rate (mean over seeds [95 % CI over seeds]), per seed, and the
    share of held forces it recorded (for the learners in ``recording``)."""
    print(f"| learner | {seeds} | per seed | recorded |")
    print("|---|---|---|---|")
    for learner in learners:
        rates = pooled.rates(rows, obj, learner)
        per = ", ".join(f"{m:.3f}" for m in rates.groupby("seed").robust_rate.mean())
        share = pooled.kept_share(forces, learner) if learner in recording else "–"
        print(f"| {names[learner]} | {pooled.interval(rates)} | {per} | {share} |")


def right(forces: pd.DataFrame, learner: str) -> tuple[float, float]:
    """Held attacks and helps called right against intent."""
    held = held_votes(forces, learner)
    return tuple(float((g.label == g.intent).mean())
                 for g in (held[held.intent == i] for i in ("adversarial", "collaborative")))


def evidence(forces: pd.DataFrame, learner: str) -> str:
    """AUC of the vote's mean change (helps against attacks) and the best cut (post hoc)."""
    held = held_votes(forces, learner)
    change = held.predicted_after - held.predicted_before
    h = change[held.intent == "collaborative"].to_numpy(float)
    a = change[held.intent == "adversarial"].to_numpy(float)
    _, h_right, a_right, _ = best_cut(h, a)
    return f"AUC {auc(h, a):.3f}; best cut {a_right:.2f} / {h_right:.2f}"


def one_object(obj: str) -> None:
    mine_rows, mine_forces = load(RUN_R)
    ref_rows, ref_forces = load(REFERENCE[obj])
    print(f"\n## {obj}, help_cap 0.9, seeds 0–2\n")
    what = f"C3: run R's prior against {REFERENCE[obj].name}'s"
    if not priors_agree(mine_rows, ref_rows, obj, what):
        print("C3 failed: the rows are not comparable; nothing below is read.")
        return
    rows = pd.concat([ref_rows[(ref_rows.object == obj) & ref_rows.learner.isin(LEARNERS)],
                      mine_rows[(mine_rows.object == obj) & (mine_rows.learner == RESCALED)]])
    forces = pd.concat([ref_forces[(ref_forces.object == obj)
                                   & ref_forces.learner.isin(VOTERS)],
                        mine_forces[(mine_forces.object == obj)
                                    & (mine_forces.learner == RESCALED)]])
    print("\nRobust rate, mean over seeds [95 % CI over seeds], 5 tests × 98 greedy episodes "
          "per seed; per seed; the share of held forces recorded\n")
    rate_table(rows, forces, obj, LEARNERS, NAMES, VOTERS, "seeds 0–2")
    print()
    rules_table(rows, obj, NAMES, RULES, MIN_ABOVE)
    print("\nQ1, Table II on held forces against intent, attacks / helps (n), seeds pooled; "
          "issue 7's >= 0.80 on both classes:\n")
    called = {learner: right(forces, learner) for learner in VOTERS}
    for learner, (a, h) in called.items():
        met = "met" if min(a, h) >= 0.80 else "missed"
        print(f"- {NAMES[learner]}: {pooled.table_ii(forces, learner)}: {met}")
    (a_r, h_r), (a_p, h_p) = called[RESCALED], called["mixed"]
    print(f"- the rescaled vote against the printed: attacks {a_r - a_p:+.3f}, "
          f"helps {h_r - h_p:+.3f}")
    print("\nQ3, the vote's own evidence in training (post hoc cut, as in ../vote_evidence/):\n")
    for learner in VOTERS:
        print(f"- {NAMES[learner]}: {evidence(forces, learner)}")
    snatched = forces[forces.learner == RESCALED].snatched.astype(bool)
    print(f"\nSnatches among the rescaled vote's forces (adversarial by rule, not voted): "
          f"{int(snatched.sum())} of {len(snatched)}")


def bottle_six_seeds() -> None:
    """C4 and Q4: the bottle over seeds 0-5 (4 of 6 seeds in the mean for a verdict)."""
    obj, learners = "bottle", ("prior", "baseline", "mixed", "mixed_random", RESCALED)
    late_rows, late_forces = load(LATE)
    r2_rows, r2_forces = load(RUN_R2)
    print(f"\n## bottle, help_cap 0.9, seeds 0–5 (run R2: {wall_time(RUN_R2)})\n")
    if not priors_agree(r2_rows, late_rows, obj, "C4: run R2's prior against rows_seeds345's"):
        print("C4 failed: the rows are not comparable; nothing below is read.")
        return
    early_rows, early_forces = load(REFERENCE[obj])
    r_rows, r_forces = load(RUN_R)
    rows = pd.concat([r[(r.object == obj) & r.learner.isin(learners[:4])]
                      for r in (early_rows, late_rows)]
                     + [r[(r.object == obj) & (r.learner == RESCALED)] for r in (r_rows, r2_rows)])
    forces = pd.concat([f[(f.object == obj) & f.learner.isin(("mixed", "mixed_random"))]
                        for f in (early_forces, late_forces)]
                       + [f[(f.object == obj) & (f.learner == RESCALED)]
                          for f in (r_forces, r2_forces)])
    rate_table(rows, forces, obj, learners, NAMES, learners[2:], "seeds 0–5")
    print()
    rules_table(rows, obj, NAMES, SIX, 4)
    print("\nQ4d, Table II on held forces against intent over six seeds, attacks / helps (n):\n")
    called = {learner: right(forces, learner) for learner in VOTERS}
    for learner, (a, h) in called.items():
        print(f"- {NAMES[learner]}: {pooled.table_ii(forces, learner)}: "
              f"{'met' if min(a, h) >= 0.80 else 'missed'}; {evidence(forces, learner)}")
    (a_r, h_r), (a_p, h_p) = called[RESCALED], called["mixed"]
    print(f"- the rescaled vote against the printed: attacks {a_r - a_p:+.3f}, "
          f"helps {h_r - h_p:+.3f}")


def main() -> None:
    if not exists(RUN_R):
        raise SystemExit(f"{RUN_R}: no rows yet")
    print(f"Run R: {wall_time(RUN_R)}")
    for obj in REFERENCE:
        one_object(obj)
    if exists(RUN_R2):
        bottle_six_seeds()


if __name__ == "__main__":
    main()
