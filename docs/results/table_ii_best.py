"""Issue 7's Table II target across every committed run: per object, the vote learner
whose held forces were called right against intent best on its weaker class.

    python docs/results/table_ii_best.py

Reads every ``classification.csv[.gz]`` under this folder that has the per-force columns
(object, learner, snatched, votes, label, intent); a learner counts if it votes (the
oracles and the coin do not) and met at least 30 held attacks and 30 held helps. Each
file's seeds are pooled, as in the runs' own Table II.
"""

import re
import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "paper_person_reseat_factored_cap09_table_vote"))
from compare_table_vote import held_votes  # noqa: E402

NOT_A_VOTE = "intent|truth|random"  # learners that replace the vote
COLUMNS = {"object", "learner", "snatched", "votes", "label", "intent"}
MIN_PER_CLASS = 30


def scores(path: Path) -> list[tuple]:
    forces = pd.read_csv(path)
    if not COLUMNS <= set(forces.columns):
        return []
    voters = [le for le in forces.learner.unique()
              if le.startswith("mixed") and not re.search(NOT_A_VOTE, le)]
    held = pd.concat([held_votes(forces, le) for le in voters]) if voters else forces[:0]
    out = []
    for (obj, learner), g in held.groupby(["object", "learner"]):
        attacks, helps = g[g.intent == "adversarial"], g[g.intent == "collaborative"]
        if min(len(attacks), len(helps)) < MIN_PER_CLASS:
            continue
        right = [(c.label == c.intent).mean() for c in (attacks, helps)]
        out.append((obj, min(right), *right, len(attacks), len(helps),
                    str(path.relative_to(HERE)), learner))
    return out


def main() -> None:
    rows = [s for p in sorted(HERE.glob("**/classification.csv*")) for s in scores(p)]
    table = pd.DataFrame(rows, columns=["object", "weaker", "attacks", "helps", "n_attacks",
                                        "n_helps", "file", "learner"])
    best = table.loc[table.groupby("object").weaker.idxmax()]
    print(f"{len(table)} (run, object, vote learner) cells from "
          f"{table.file.nunique()} files; the best per object on the weaker class:\n")
    print("| object | attacks | helps | n (attacks / helps) | run | learner | both ≥ 0.80 |")
    print("|---|---|---|---|---|---|---|")
    for r in best.itertuples():
        print(f"| {r.object} | {r.attacks:.2f} | {r.helps:.2f} | {r.n_attacks} / {r.n_helps} "
              f"| {r.file} | {r.learner} | {'yes' if r.weaker >= 0.80 else 'no'} |")


if __name__ == "__main__":
    main()
