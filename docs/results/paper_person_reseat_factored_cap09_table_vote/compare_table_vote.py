"""The table-view vote at help_cap 0.9 (factored R) against the printed vote, the baseline
and the intent oracle of the same setting, priors and tests
(`../paper_person_reseat_factored_cap09/rows/`, seeds 0–2, and `rows_seeds345/`): the
README's reading rule T1–T3.

    python docs/results/paper_person_reseat_factored_cap09_table_vote/compare_table_vote.py

Reads ``rows/`` beside this file (``results.csv``, ``classification.csv.gz``), then
``rows_rest/`` (the bar and the nuts, seeds 0–2) against the cap 0.9 run's ``rows_rest/``
(the printed vote and the baseline only), then ``rows_priorforces/`` (and
``rows_priorforces_seeds345/``, the bottle's seeds 3–5) against the prior-forces run's
``rows/`` and ``rows_seeds345/``, then ``rows_random_round_nut/`` (a coin at the table
view's share on the round nut) against the table view and the baseline, and
``rows_round_nut_seeds345/`` (the round nut's replication, rule R1–R2), and
``rows_intent_round_nut/`` (the intent oracle there, seeds 0–5, rule O1–O2).
"""

import sys
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
CAP09 = HERE.parent / "paper_person_reseat_factored_cap09"
FORCED = HERE.parent / "paper_person_reseat_factored_cap09_priorforces"
sys.path.insert(0, str(HERE.parent / "paper_person_reseat_factored"))
from compare import OBJECTS, interval, over_seeds, rates, welch  # noqa: E402

TABLE = "mixed_table_vote"
LEARNERS = (TABLE, "mixed", "baseline", "mixed_intent")


def load(*folders: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    return (pd.concat(pd.read_csv(f / "results.csv") for f in folders),
            pd.concat(pd.read_csv(f / "classification.csv.gz") for f in folders))


def held_votes(forces: pd.DataFrame, learner: str) -> pd.DataFrame:
    """The learner's voted forces that the object survived."""
    return forces[(forces.learner == learner) & ~forces.snatched.astype(bool)
                  & (forces.votes > 0)]


def called_right(forces: pd.DataFrame) -> str:
    right = (forces.label == forces.intent).mean() if len(forces) else float("nan")
    return f"{right:.2f} ({len(forces)})"


def table_ii(forces: pd.DataFrame, learner: str) -> str:
    """Held forces against intent: attacks / helps called right (n)."""
    held = held_votes(forces, learner)
    return " / ".join(called_right(held[held.intent == i])
                      for i in ("adversarial", "collaborative"))


def fragile_helps(forces: pd.DataFrame, learner: str) -> str:
    """T1: held, voted helps on grasps with a lever arm >= 4 cm, called collaborative."""
    held = held_votes(forces, learner)
    return called_right(held[(held.intent == "collaborative") & (held.lever_arm_cm >= 4)])


def kept_share(forces: pd.DataFrame, learner: str) -> str:
    """The share of the learner's held forces recorded (labelled adversarial)."""
    held = forces[(forces.learner == learner) & ~forces.snatched.astype(bool)]
    return f"{(held.label == 'adversarial').mean():.3f}"


def anova_over_seeds(rows: pd.DataFrame, obj: str, a: str, b: str) -> str:
    """Two-way ANOVA (learner × seed, tests as replicates): the learner's p."""
    import statsmodels.api as sm
    from statsmodels.formula.api import ols

    frame = pd.concat([rates(rows, obj, a), rates(rows, obj, b)])
    frame = frame.assign(seed=frame.seed.astype(str))
    if frame.seed.nunique() < 2:
        return "ANOVA: one seed"
    fit = ols("robust_rate ~ C(learner) + C(seed)", data=frame).fit()
    return f"ANOVA learner p = {sm.stats.anova_lm(fit, typ=2).loc['C(learner)', 'PR(>F)']:.2g}"


def same_prior_rows(a: pd.DataFrame, b: pd.DataFrame, obj: str) -> tuple[int, bool]:
    """Determinism: the prior's test rows of ``obj`` in ``a`` (how many) equal ``b``'s."""
    keys = ["object", "seed", "test", "pre_success", "post_success"]
    mine, twin = (rates(r, obj, "prior")[keys].sort_values(keys).to_numpy() for r in (a, b))
    return len(mine), bool(mine.shape == twin.shape and (mine == twin).all())


def main(mine: Path | list[Path], theirs: tuple[Path, ...], learners: tuple[str, ...]
         ) -> None:
    new, new_forces = load(*(mine if isinstance(mine, list) else [mine]))
    old, old_forces = load(*theirs)
    objects = [o for o in OBJECTS if o in set(new.object)]
    seeds = sorted(set(new.seed))
    print(f"Seeds {seeds}; 5 tests × 98 episodes each.\n")
    for obj in objects:
        n, same = same_prior_rows(new, old[old.seed.isin(seeds)], obj)
        print(f"- determinism, {obj}: the prior's {n} test rows equal the committed "
              f"rows: {same}")
    rows = pd.concat([new[new.learner == TABLE], old[old.seed.isin(seeds)]])
    forces = pd.concat([new_forces, old_forces[old_forces.seed.isin(seeds)]])
    print("\nRobust rate, mean over seeds [95 % CI over seeds]:\n")
    print("| object | prior | " + " | ".join(learners) + " |")
    print("|---|---|" + "---|" * len(learners))
    for obj in objects:
        cells = [interval(rates(rows, obj, le)) for le in ("prior", *learners)]
        print(f"| {obj} | " + " | ".join(cells) + " |")
    print("\nT3: the table view against each learner (Welch over seeds × tests; the seeds' "
          "means; two-way ANOVA, seeds as a factor):\n")
    print("| object | " + " | ".join(f"{TABLE} − {le}" for le in learners[1:]) + " |")
    print("|---|" + "---|" * (len(learners) - 1))
    for obj in objects:
        table = rates(rows, obj, TABLE)
        cells = [f"{welch(table, rates(rows, obj, le))}, seeds "
                 f"{over_seeds(table, rates(rows, obj, le))}, "
                 f"{anova_over_seeds(rows, obj, TABLE, le)}" for le in learners[1:]]
        print(f"| {obj} | " + " | ".join(cells) + " |")
    print("\nT1, T2: held, voted forces against intent, seeds pooled (n), and the share of "
          "held forces kept:\n")
    print("| object | vote | T2: attacks / helps | T1: fragile helps (≥ 4 cm) called "
          "collaborative | robust helps (< 4 cm) | share kept |")
    print("|---|---|---|---|---|---|")
    for obj in objects:
        of = forces[forces.object == obj]
        for learner, name in ((TABLE, "table view"), ("mixed", "printed (lifted)")):
            held = held_votes(of, learner)
            robust = held[(held.intent == "collaborative") & (held.lever_arm_cm < 4)]
            print(f"| {obj} | {name} | {table_ii(of, learner)} | {fragile_helps(of, learner)}"
                  f" | {called_right(robust)} | {kept_share(of, learner)} |")
    print("\nHeld forces' votes that asked only untaught angle bins (R exactly 0): before / "
          "after the force / both:\n")
    print("| object | table view | printed (lifted) |\n|---|---|---|")
    for obj in objects:
        of = forces[forces.object == obj]
        print(f"| {obj} | {untaught_votes(of, TABLE)} | {untaught_votes(of, 'mixed')} |")


def untaught_votes(forces: pd.DataFrame, learner: str) -> str:
    """Votes whose mean predicted R is exactly 0 (every sample on an angle bin of P(hold |
    lift) that no force has taught): before / after the force / both, held forces."""
    held = held_votes(forces, learner)
    before, after = held.predicted_before == 0, held.predicted_after == 0
    return f"{before.mean():.3f} / {after.mean():.3f} / {(before & after).mean():.3f}"


def coin(folder: Path) -> None:
    """The coin rule: the round nut's win is the vote's choice of forces if the coin
    (``mixed_random`` at the table view's share) is below the table view (Welch over
    seeds × tests, p < 0.05), else the share's."""
    coin_rows, coin_forces = load(folder)
    table_rows, table_forces = load(HERE / "rows_rest")
    base_rows, _ = load(CAP09 / "rows_rest")
    obj, seeds = "round_nut", sorted(set(coin_rows.seed))
    n, same = same_prior_rows(coin_rows, table_rows[table_rows.seed.isin(seeds)], obj)
    print(f"Seeds {seeds}; determinism: the prior's {n} test rows equal the table "
          f"view run's: {same}\n")
    rows = pd.concat([coin_rows[coin_rows.learner == "mixed_random"],
                      table_rows[table_rows.seed.isin(seeds)],
                      base_rows[base_rows.seed.isin(seeds)
                                & (base_rows.learner == "baseline")]])
    print("| object | coin (mixed_random) | table view | baseline | coin − table view | "
          "coin − baseline | share kept: coin / table view |")
    print("|---|---|---|---|---|---|---|")
    c = rates(rows, obj, "mixed_random")
    t, b = rates(rows, obj, TABLE), rates(rows, obj, "baseline")
    print(f"| {obj} | {interval(c)} | {interval(t)} | {interval(b)} | {welch(c, t)}, seeds "
          f"{over_seeds(c, t)} | {welch(c, b)}, seeds {over_seeds(c, b)} | "
          f"{kept_share(coin_forces[coin_forces.object == obj], 'mixed_random')} / "
          f"{kept_share(table_forces[table_forces.object == obj], TABLE)} |")


def replication(folder: Path) -> None:
    """R1–R2: the round nut's table view, printed vote and baseline on seeds 3–5, and the
    six seeds pooled with seeds 0–2 (``rows_rest/`` and the cap 0.9 run's)."""
    obj = "round_nut"
    late, late_forces = load(folder)
    early_forces = load(HERE / "rows_rest", CAP09 / "rows_rest")[1]
    early_forces = early_forces[early_forces.object == obj]
    both = round_nut_rows(late)
    for name, rows in (("seeds 3–5", late), ("seeds 0–5", both)):
        print(f"\n{name}, robust rate, mean over seeds [95 % CI over seeds]:\n")
        print("| learner | robust rate | − baseline (Welch over seeds × tests; seeds' means;"
              " ANOVA) |\n|---|---|---|")
        base = rates(rows, obj, "baseline")
        for learner in ("prior", TABLE, "mixed", "baseline"):
            r = rates(rows, obj, learner)
            if not len(r):
                continue
            diff = ("—" if learner in ("baseline", "prior") else
                    f"{welch(r, base)}, seeds {over_seeds(r, base)}, "
                    f"{anova_over_seeds(rows, obj, learner, 'baseline')}")
            print(f"| {learner} | {interval(r)} | {diff} |")
    print("\nTable II (held, voted forces against intent: attacks / helps) and the share of "
          "held forces kept:\n")
    print("| seeds | vote | attacks / helps | share kept |\n|---|---|---|---|")
    for name, forces in (("3–5", late_forces), ("0–2", early_forces)):
        for learner, label in ((TABLE, "table view"), ("mixed", "printed (lifted)")):
            print(f"| {name} | {label} | {table_ii(forces, learner)} | "
                  f"{kept_share(forces, learner)} |")


def round_nut_rows(late: pd.DataFrame | None = None) -> pd.DataFrame:
    """The round nut's committed rows at help_cap 0.9, seeds 0–5 (``late``: seeds 3–5,
    default ``rows_round_nut_seeds345/``): the table view, the printed vote, the
    baseline and the prior."""
    early = load(HERE / "rows_rest", CAP09 / "rows_rest")[0]
    early = early[(early.object == "round_nut") & early.seed.isin([0, 1, 2])]
    if late is None:
        late = load(HERE / "rows_round_nut_seeds345")[0]
    # The prior's rows are in both early folders, identical (the determinism checks).
    return pd.concat([early.drop_duplicates(), late])


def oracle(folder: Path) -> None:
    """O1–O2: the intent oracle on the round nut against the baseline and the table view."""
    obj = "round_nut"
    mine, mine_forces = load(folder)
    committed = round_nut_rows()
    n, same = same_prior_rows(mine, committed, obj)
    print(f"Determinism: the prior's {n} test rows equal the committed ones: {same}\n")
    rows = pd.concat([committed, mine[mine.learner == "mixed_intent"]])
    intent = rates(rows, obj, "mixed_intent")
    print("| learner | robust rate, seeds 0–5 | intent oracle − it (Welch over seeds × tests; "
          "seeds' means; ANOVA) |\n|---|---|---|")
    for learner in ("mixed_intent", TABLE, "mixed", "baseline", "prior"):
        r = rates(rows, obj, learner)
        diff = ("—" if learner == "mixed_intent" else
                f"{welch(intent, r)}, seeds {over_seeds(intent, r)}, "
                f"{anova_over_seeds(rows, obj, 'mixed_intent', learner)}")
        print(f"| {learner} | {interval(r)} | {diff} |")
    print(f"\nShare of held forces the oracle kept: {kept_share(mine_forces, 'mixed_intent')}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main(HERE / "rows", (CAP09 / "rows", CAP09 / "rows_seeds345"), LEARNERS)
    if (HERE / "rows_rest" / "results.csv").exists():
        print("\n## The bar and the nuts\n")
        main(HERE / "rows_rest", (CAP09 / "rows_rest",), LEARNERS[:3])
    forced = [f for f in (HERE / "rows_priorforces", HERE / "rows_priorforces_seeds345")
              if (f / "results.csv").exists()]
    if forced:
        print("\n## With a forced prior (every hold angle taught)\n")
        main(forced, (FORCED / "rows", FORCED / "rows_seeds345"), LEARNERS)
    if (HERE / "rows_random_round_nut" / "results.csv").exists():
        print("\n## A coin at the table view's share on the round nut\n")
        coin(HERE / "rows_random_round_nut")
    if (HERE / "rows_round_nut_seeds345" / "results.csv").exists():
        print("\n## The round nut on seeds 3–5 (R1–R2)")
        replication(HERE / "rows_round_nut_seeds345")
    if (HERE / "rows_intent_round_nut" / "results.csv").exists():
        print("\n## The intent oracle on the round nut, seeds 0–5 (O1–O2)\n")
        oracle(HERE / "rows_intent_round_nut")
