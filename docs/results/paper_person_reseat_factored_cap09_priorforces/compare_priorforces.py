"""The help_cap 0.9 run with ``--prior-forces`` against the same run without it
(`../paper_person_reseat_factored_cap09/`, seeds 0–2): the README's reading rule P1–P3.

    python docs/results/paper_person_reseat_factored_cap09_priorforces/compare_priorforces.py

Reads ``rows/`` beside this file and the cap 0.9 run's ``rows/``; then the random-keep
control (``rows_random/``) and the replication on seeds 3–5 (``rows_seeds345/``).
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
CAP09 = HERE.parent / "paper_person_reseat_factored_cap09"
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored"))
from compare import OBJECTS, interval, over_seeds, rates, table_ii, welch  # noqa: E402

LEARNERS = ("mixed", "baseline", "mixed_intent")


def load(folder: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    return (pd.read_csv(folder / "results.csv"),
            pd.read_csv(folder / "classification.csv.gz"))


def fragile_helps(forces: pd.DataFrame) -> str:
    """The mixed learner's voted helps on grasps with a lever arm >= 4 cm that the object
    survived: the share called collaborative (n)."""
    helps = forces[(forces.learner == "mixed") & ~forces.snatched.astype(bool)
                   & (forces.votes > 0) & (forces.intent == "collaborative")
                   & (forces.lever_arm_cm >= 4)]
    return f"{(helps.label == 'collaborative').mean():.2f} ({len(helps)})"


def main() -> None:
    new, new_forces = load(HERE / "rows")
    old, old_forces = load(CAP09 / "rows")
    objects = [o for o in OBJECTS if o in set(new.object)]
    print("Robust rate, mean over seeds [95 % CI over seeds]; *before*: the cap 0.9 run "
          "without prior forces, the same seeds and tests.\n")
    print("| object | prior (forced) | prior (R^R), before | "
          + " | ".join(f"{le} | {le}, before" for le in LEARNERS) + " |")
    print("|---|---|---|" + "---|---|" * len(LEARNERS))
    for obj in objects:
        cells = [interval(rates(new, obj, "prior")), interval(rates(old, obj, "prior"))]
        for learner in LEARNERS:
            cells += [interval(rates(new, obj, learner)), interval(rates(old, obj, learner))]
        print(f"| {obj} | " + " | ".join(cells) + " |")
    print("\n| object | P2: mixed − baseline | P3: intent oracle − baseline | "
          + " | ".join(f"{le}: forced − before" for le in ("prior", *LEARNERS))
          + " | P1: Table II, mixed, held vs intent: attacks / helps (n), before → forced "
            "| fragile-grasp helps called right (n), before → forced |")
    print("|---|---|---|" + "---|" * (len(LEARNERS) + 1) + "---|---|")
    for obj in objects:
        base = rates(new, obj, "baseline")
        cells = []
        for learner in ("mixed", "mixed_intent"):
            mine = rates(new, obj, learner)
            cells.append(f"{welch(mine, base)}, seeds {over_seeds(mine, base)}")
        for learner in ("prior", *LEARNERS):
            cells.append(welch(rates(new, obj, learner), rates(old, obj, learner)))
        mine, theirs = new_forces[new_forces.object == obj], old_forces[old_forces.object == obj]
        cells.append(f"{table_ii(theirs)} → {table_ii(mine)}")
        cells.append(f"{fragile_helps(theirs)} → {fragile_helps(mine)}")
        print(f"| {obj} | " + " | ".join(cells) + " |")


def control() -> None:
    """The random-keep control (``rows_random/``): the README's rule for it."""
    if not (HERE / "rows_random" / "results.csv").exists():
        return
    new, _ = load(HERE / "rows")
    random, forces = load(HERE / "rows_random")
    keys = ["object", "seed", "test", "pre_success", "post_success"]
    mine = rates(random, "bottle", "prior")[keys].sort_values(keys).to_numpy()
    twin = rates(new, "bottle", "prior")[keys].sort_values(keys).to_numpy()
    same = mine.shape == twin.shape and (mine == twin).all()
    held = forces[~forces.snatched.astype(bool)]
    print(f"\n### Random-keep control (bottle)\n\n- the prior's {len(mine)} test rows equal "
          f"the run's: {same}\n- mixed_random keeps {(held.label == 'adversarial').mean():.3f} "
          f"of its {len(held)} held forces\n")
    kept = rates(random, "bottle", "mixed_random")
    print("| mixed_random | − baseline | − mixed |\n|---|---|---|")
    cells = [interval(kept)]
    for other in ("baseline", "mixed"):
        theirs = rates(new, "bottle", other)
        cells.append(f"{welch(kept, theirs)}, seeds {over_seeds(kept, theirs)}")
    print("| " + " | ".join(cells) + " |")


def anova(a: pd.DataFrame, b: pd.DataFrame) -> str:
    """One-way ANOVA of two learners over the seeds' mean robust rates."""
    from scipy.stats import f_oneway

    ma, mb = (x.groupby("seed").robust_rate.mean() for x in (a, b))
    return f"ANOVA over seeds p = {f_oneway(ma, mb).pvalue:.2g}"


def replication() -> None:
    """Seeds 3–5 (``rows_seeds345/``), alone and pooled with seeds 0–2 (``rows/`` and
    ``rows_random/``): the README's rule for the replication."""
    if not (HERE / "rows_seeds345" / "results.csv").exists():
        return
    first = pd.concat([load(HERE / "rows")[0], load(HERE / "rows_random")[0]])
    again, forces = load(HERE / "rows_seeds345")
    print("\n### Replication on the bottle: seeds 3–5, and seeds 0–5 pooled\n")
    print("| seeds | prior | mixed | baseline | intent oracle | mixed_random | mixed − baseline "
          "| intent oracle − baseline | mixed_random − mixed | mixed_random − baseline | "
          "Table II, mixed: attacks / helps (n) |")
    print("|---|" + "---|" * 10)
    for name, rows in (("3–5", again), ("0–5", pd.concat([first, again]))):
        cells = [interval(rates(rows, "bottle", le)) for le in
                 ("prior", "mixed", "baseline", "mixed_intent", "mixed_random")]
        for a, b in (("mixed", "baseline"), ("mixed_intent", "baseline"),
                     ("mixed_random", "mixed"), ("mixed_random", "baseline")):
            mine, theirs = rates(rows, "bottle", a), rates(rows, "bottle", b)
            cells.append(f"{welch(mine, theirs)}, seeds {over_seeds(mine, theirs)}, "
                         f"{anova(mine, theirs)}")
        cells.append(table_ii(forces) if name == "3–5" else "")
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
    control()
    replication()
