"""What the vote heard on the held forces, by patch: written after the tb run was read.

    python docs/results/paper_person_reseat_factored_cap09_patch128_tb/vote_signal.py

For the vote learner (``mixed``) on the forces the T-shape and the bottle survived
(seeds 0-2), per intent: the mean and sd of the predicted change R(s++) - R(s+), the
median in-hand displacement, the share of collaborative votes and the share of forces
labelled as the person meant them. Three runs of one setting (the help_cap 0.9 person,
factored R) that differ in the patch: the full 128 px patch (this run), the pooled
128 px view and the 64 px patch.
"""

import sys
from pathlib import Path

import pandas as pd

RESULTS = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_table_vote"))
from compare_table_vote import held_votes  # noqa: E402  (Table II's held, voted forces)

RUNS = {
    "full 128 px": RESULTS / "paper_person_reseat_factored_cap09_patch128_tb" / "rows",
    "pooled 128 px": RESULTS / "paper_person_reseat_factored_cap09_pool128" / "rows",
    "64 px": RESULTS / "paper_person_reseat_factored_cap09" / "rows",
}


def held_forces(rows):
    frame = held_votes(pd.read_csv(rows / "classification.csv.gz"), "mixed")
    frame = frame[frame.object.isin(["t_shape", "bottle"]) & frame.seed.isin([0, 1, 2])].copy()
    frame["change"] = frame.predicted_after - frame.predicted_before
    frame["collaborative_votes"] = frame.votes_collaborative / frame.votes
    frame["right"] = frame.label == frame.intent
    return frame


def main():
    print("| object | intent | patch | n | R(s++) − R(s+), mean (sd) | median displacement px"
          " | collaborative votes | labelled as meant |")
    print("|---|---|---|---|---|---|---|---|")
    frames = {name: held_forces(rows) for name, rows in RUNS.items()}
    for obj in ("t_shape", "bottle"):
        for intent in ("adversarial", "collaborative"):
            for name, frame in frames.items():
                group = frame[(frame.object == obj) & (frame.intent == intent)]
                print(f"| {obj} | {intent} | {name} | {len(group)} "
                      f"| {group.change.mean():+.3f} ({group.change.std():.3f}) "
                      f"| {group.displacement_px.median():.1f} "
                      f"| {group.collaborative_votes.mean():.2f} | {group.right.mean():.2f} |")


if __name__ == "__main__":
    main()
