"""The printed vote's mean change of P(hold | lift), R(s++) - R(s+), on the held forces it
voted on, by intent, for run U's pull and the committed twist rows of the same seeds
(looked at after compare_pull.py's rules had been read).

    python docs/results/paper_person_pull_factored_patch128/vote_change.py
"""

from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
RUNS = {"t_shape": {"pull": HERE / "rows_tshape",
                    "twist": RESULTS / "paper_person_reseat_factored_patch128_tb_caps"
                    / "rows_tshape_cap09_012"},
        "bottle": {"pull": HERE / "rows_bottle",
                   "twist": RESULTS / "paper_person_reseat_factored_patch128_tb_onekind"
                   / "rows_bottle_cap09_012"}}


def main() -> None:
    print("| object | attack | intent | n | mean change | sd |\n|---|---|---|---|---|---|")
    for obj, runs in RUNS.items():
        for attack, folder in runs.items():
            if not (folder / "classification.csv.gz").exists():
                continue
            forces = pd.read_csv(folder / "classification.csv.gz")
            voted = forces[(forces.learner == "mixed") & ~forces.snatched.astype(bool)
                           & (forces.votes > 0) & (forces.object == obj)]
            for intent in ("adversarial", "collaborative"):
                mine = voted[voted.intent == intent]
                change = mine.predicted_after - mine.predicted_before
                print(f"| {obj} | {attack} | {intent} | {len(mine)} | {change.mean():+.3f} | "
                      f"{change.std():.3f} |")


if __name__ == "__main__":
    main()
