"""How far apart are held attacks and held helps in the vote's own evidence? (issue 7)

    python docs/results/vote_evidence/vote_evidence.py

Reads the committed rows of the full 128 px patch at help_cap 0.9 (factored R, the person
agent with the second hand; six training seeds per object) and, for the vote learner
("mixed") on the forces the object survived and the vote was taken on, scores three
signals against the person's intent:

* the printed vote (Algorithm 1: collaborative iff most of the 17 samples have
  R(s++) >= R(s+); in these runs R is the factored net's P(hold | lift));
* the vote's mean change, mean R(s++) - mean R(s+) over the 17 samples, and the share of
  samples that voted collaborative: thresholded at every cut seen in the rows;
* the in-hand displacement of the object (px, from the simulator), the physics the
  camera would have to see: also thresholded.

For each signal it prints the area under the ROC curve (helps against attacks) and the
best cut's accuracy on the weaker class (the cut chosen on the same rows: an optimistic
bound for any threshold rule on that signal, not a rule fixed in advance). Issue 7's
target is >= 0.80 on both classes.
"""

import sys
from functools import cache
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_table_vote"))
from compare_table_vote import held_votes  # noqa: E402

#: Per object, the committed rows with the vote learner at help_cap 0.9, full 128 px
#: patch, seeds 0-2 and 3-5 (the T-shape's and the bottle's seeds 0-2 from the machine
#: kind of their seeds 3-5, as in the findings' items 24 and 25).
ROWS = {
    "bar": ["paper_person_reseat_factored_cap09_patch128/rows",
            "paper_person_reseat_factored_cap09_patch128/rows_seeds345"],
    "t_shape": ["paper_person_reseat_factored_patch128_tb_caps/rows_tshape_cap09_012",
                "paper_person_reseat_factored_cap09_patch128_tb/rows_seeds345"],
    "bottle": ["paper_person_reseat_factored_patch128_tb_onekind/rows_bottle_cap09_012",
               "paper_person_reseat_factored_cap09_patch128_tb/rows_seeds345"],
    "round_nut": ["paper_person_reseat_factored_cap09_patch128_nuts/rows",
                  "paper_person_reseat_factored_cap09_patch128_nuts/rows_seeds345"],
    "half_nut": ["paper_person_reseat_factored_cap09_patch128_nuts/rows",
                 "paper_person_reseat_factored_cap09_patch128_nuts/rows_halfnut345"],
}
TARGET = 0.80


@cache
def _forces(folder: str) -> pd.DataFrame:
    """A rows folder's forces, read once (the nuts' and seeds 3-5 folders serve two
    objects)."""
    return pd.read_csv(RESULTS / folder / "classification.csv.gz")


@cache
def load(obj: str) -> pd.DataFrame:
    """The vote learner's held, voted forces on ``obj`` over its six seeds (read once;
    callers do not change it)."""
    parts = []
    for folder in ROWS[obj]:
        forces = _forces(folder)
        parts.append(held_votes(forces[forces.object == obj], "mixed"))
    held = pd.concat(parts)
    seeds = sorted(held.seed.unique())
    if seeds != list(range(6)):
        raise SystemExit(f"{obj}: expected seeds 0-5, got {seeds}")
    return held.assign(change=held.predicted_after - held.predicted_before,
                       share=held.votes_collaborative / held.votes)


def auc(helps: np.ndarray, attacks: np.ndarray) -> float:
    """P(a help's signal > an attack's), ties count half (Mann-Whitney)."""
    ranks = pd.Series(np.concatenate([helps, attacks])).rank().to_numpy()
    n_h, n_a = len(helps), len(attacks)
    return float((ranks[:n_h].sum() - n_h * (n_h + 1) / 2) / (n_h * n_a))


def best_cut(helps: np.ndarray, attacks: np.ndarray) -> tuple[float, float, float, float]:
    """The cut c ("collaborative iff signal >= c") that maximises the weaker class's
    accuracy: (weaker, helps right, attacks right, c)."""
    best = (-1.0, 0.0, 0.0, float("nan"))
    for c in np.unique(np.concatenate([helps, attacks])):
        h, a = float((helps >= c).mean()), float((attacks < c).mean())
        if min(h, a) > best[0]:
            best = (min(h, a), h, a, float(c))
    return best


def main() -> None:
    print("Vote learner, help_cap 0.9, full 128 px patch, six seeds pooled; held forces "
          "the vote was taken on (snatches apart, adversarial by rule). Right = against "
          "the person's intent; attacks / helps.\n")
    print("| object | n (attacks / helps) | printed vote | signal | AUC | best cut: "
          "attacks / helps | cut | both >= 0.80 |")
    print("|---|---|---|---|---|---|---|---|")
    for obj in ROWS:
        held = load(obj)
        attacks, helps = (held[held.intent == i] for i in ("adversarial", "collaborative"))
        printed = " / ".join(f"{(g.label == g.intent).mean():.2f}" for g in (attacks, helps))
        for name, column, sign in (("mean change", "change", 1),
                                   ("collaborative share", "share", 1),
                                   ("displacement (physics)", "displacement_px", -1)):
            h = sign * helps[column].to_numpy(float)
            a = sign * attacks[column].to_numpy(float)
            weaker, h_right, a_right, cut = best_cut(h, a)
            cut_text = f"{'<' if sign < 0 else '>='} {sign * cut:.3g}"
            print(f"| {obj} | {len(attacks)} / {len(helps)} | {printed} | {name} | "
                  f"{auc(h, a):.2f} | {a_right:.2f} / {h_right:.2f} | {cut_text} | "
                  f"{'yes' if weaker >= TARGET else 'no'} |")
    print("\nThe mean change's AUC and best cut by training iteration (the rows' 0-based "
          "numbers; the vote's net learns as it goes, and votes after the 25 shared "
          "iterations):\n")
    print("| object | iterations | n (attacks / helps) | printed vote | AUC | best cut |")
    print("|---|---|---|---|---|---|")
    for obj in ROWS:
        held = load(obj)
        bands = pd.cut(held.iteration, [0, 40, 60, 80, 100])
        for _, g in held.groupby(bands, observed=True):
            attacks, helps = (g[g.intent == i] for i in ("adversarial", "collaborative"))
            printed = " / ".join(f"{(c.label == c.intent).mean():.2f}" for c in (attacks, helps))
            h, a = helps.change.to_numpy(float), attacks.change.to_numpy(float)
            _, h_right, a_right, _ = best_cut(h, a)
            print(f"| {obj} | {g.iteration.min()}-{g.iteration.max()} | "
                  f"{len(attacks)} / {len(helps)} | "
                  f"{printed} | {auc(h, a):.2f} | {a_right:.2f} / {h_right:.2f} |")


if __name__ == "__main__":
    main()
