"""The help_cap 0.9 runs against their help_cap 0.5 twins (`../paper_person_reseat_factored/`):
the README's reading rule, H1–H3, and the determinism check of the shared priors.

    python docs/results/paper_person_reseat_factored_cap09/compare_caps.py

Reads ``rows/`` (T-shape, bottle) and ``rows_rest/`` (bar, nuts) beside this file, where
present, and the cap 0.5 run's ``rows/`` and ``rows_rest/``; then the replication on seeds
3–5 (``rows_seeds345/``), alone and pooled with seeds 0–2; last, where the vote misses the
helps (seeds 0–5 pooled); then the intent oracle on the bar and the half nut
(``rows_intent_rest/``, rule B1–B2) and the oracle's bound over the five objects; then
the true-change oracle on the T-shape and the bottle (``rows_truth/``, rule C1–C2), and a
learner that records no held force (``rows_keep0/``, rule D1–D2).
"""

import functools
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

HERE = Path(__file__).resolve().parent
CAP05 = HERE.parent / "paper_person_reseat_factored"
TABLE_VIEW = HERE.parent / "paper_person_reseat_factored_cap09_table_vote"
sys.path.insert(0, str(CAP05))
sys.path.insert(0, str(TABLE_VIEW))
from compare import OBJECTS, interval, over_seeds, rates, table_ii, welch  # noqa: E402
from compare_table_vote import (  # noqa: E402
    anova_over_seeds,
    kept_share,
    round_nut_rows,
    same_prior_rows,
)
from compare_table_vote import table_ii as learner_table_ii  # noqa: E402


@functools.cache
def _read(folder: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One folder's rows, read once (the sections below share folders); ``load`` hands
    out concatenated copies, so no section changes another's."""
    return pd.read_csv(folder / "results.csv"), pd.read_csv(folder / "classification.csv.gz")


def load(folders: list[Path]) -> tuple[pd.DataFrame, pd.DataFrame]:
    parts = [_read(f) for f in folders if (f / "results.csv").exists()]
    return pd.concat([p[0] for p in parts]), pd.concat([p[1] for p in parts])


def main() -> None:
    cap09, forces09 = load([HERE / "rows", HERE / "rows_rest"])
    cap05, forces05 = load([CAP05 / "rows", CAP05 / "rows_rest"])
    objects = [o for o in OBJECTS if o in set(cap09.object)]
    keys = ["object", "seed", "test", "pre_success", "post_success"]
    for obj in objects:
        mine = rates(cap09, obj, "prior")[keys].sort_values(keys).to_numpy()
        twin = rates(cap05, obj, "prior")[keys].sort_values(keys).to_numpy()
        same = mine.shape == twin.shape and (mine == twin).all()
        print(f"- {obj}: prior's {len(mine)} test rows equal the cap 0.5 run's: {same}")
    learners = [le for le in ("mixed", "baseline", "mixed_intent") if le in set(cap09.learner)]
    print("\n| object | prior | " + " | ".join(f"{le}, cap 0.9" for le in learners)
          + " | mixed, cap 0.5 | baseline, cap 0.5 |")
    print("|---|---|" + "---|" * (len(learners) + 2))
    for obj in objects:
        cells = [interval(rates(cap09, obj, le)) for le in ("prior", *learners)]
        cells += [interval(rates(cap05, obj, le)) for le in ("mixed", "baseline")]
        print(f"| {obj} | " + " | ".join(cells) + " |")
    print("\n| object | H1: intent oracle − baseline | H2: mixed − baseline | H3: baseline "
          "cap 0.9 − cap 0.5 | intent oracle cap 0.9 − mixed cap 0.5 | Table II, mixed, "
          "held vs intent: attacks / helps (n), cap 0.5 → 0.9 |")
    print("|---|---|---|---|---|---|")
    for obj in objects:
        base = rates(cap09, obj, "baseline")
        pairs = [(rates(cap09, obj, "mixed_intent"), base), (rates(cap09, obj, "mixed"), base),
                 (base, rates(cap05, obj, "baseline")),
                 (rates(cap09, obj, "mixed_intent"), rates(cap05, obj, "mixed"))]
        cells = [f"{welch(a, b)}, seeds {over_seeds(a, b)}" if len(a) and len(b) else "n/a"
                 for a, b in pairs]
        cells.append(f"{table_ii(forces05[forces05.object == obj])} → "
                     f"{table_ii(forces09[forces09.object == obj])}")
        print(f"| {obj} | " + " | ".join(cells) + " |")


def replication() -> None:
    if not (HERE / "rows_seeds345" / "results.csv").exists():
        return
    first, _ = load([HERE / "rows"])
    again, forces = load([HERE / "rows_seeds345"])
    pooled = pd.concat([first, again])
    print("\n### Replication: seeds 3–5, and seeds 0–5 pooled\n")
    print("| object | seeds | prior | mixed | baseline | intent oracle | H1: intent oracle − "
          "baseline | H2: mixed − baseline | Table II, mixed: attacks / helps (n) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for obj in [o for o in OBJECTS if o in set(again.object)]:
        for name, rows in (("3–5", again), ("0–5", pooled)):
            cells = [interval(rates(rows, obj, le))
                     for le in ("prior", "mixed", "baseline", "mixed_intent")]
            base = rates(rows, obj, "baseline")
            for learner in ("mixed_intent", "mixed"):
                mine = rates(rows, obj, learner)
                cells.append(f"{welch(mine, base)}, seeds {over_seeds(mine, base)}")
            cells.append(table_ii(forces[forces.object == obj]) if name == "3–5" else "")
            print(f"| {obj} | {name} | " + " | ".join(cells) + " |")


def vote_misses() -> None:
    """The mixed learner's voted helps the object survived, fragile (lever arm >= 4 cm) and
    robust apart: how many the vote called collaborative, how far the help moved the
    object and the vote's predicted P(hold | lift) before it, hits against misses."""
    folders = [HERE / "rows", HERE / "rows_seeds345"]
    if not all((f / "results.csv").exists() for f in folders):
        return
    _, forces = load(folders)
    helps = forces[(forces.learner == "mixed") & ~forces.snatched.astype(bool)
                   & (forces.votes > 0) & (forces.intent == "collaborative")]
    print("\n### Where the vote misses the helps (seeds 0–5 pooled)\n")
    print("| object | grasps | helps | called collaborative | median displacement px, "
          "right / wrong | vote's P(hold) before, right / wrong |")
    print("|---|---|---|---|---|---|")
    for obj in [o for o in OBJECTS if o in set(helps.object)]:
        mine = helps[helps.object == obj]
        for name, part in (("fragile", mine[mine.lever_arm_cm >= 4]),
                           ("robust", mine[mine.lever_arm_cm < 4])):
            right = part.label == "collaborative"
            print(f"| {obj} | {name} | {len(part)} | {right.mean():.2f} | "
                  f"{part[right].displacement_px.median():.1f} / "
                  f"{part[~right].displacement_px.median():.1f} | "
                  f"{part[right].predicted_before.mean():.2f} / "
                  f"{part[~right].predicted_before.mean():.2f} |")


def against(rows: pd.DataFrame, obj: str, a: str, b: str) -> str:
    """Learner ``a`` − learner ``b`` on ``obj``: Welch over seeds × tests; over the seeds'
    means; the two-way ANOVA."""
    mine, theirs = rates(rows, obj, a), rates(rows, obj, b)
    return (f"{welch(mine, theirs)}; seeds {over_seeds(mine, theirs)}; "
            f"{anova_over_seeds(rows, obj, a, b)}")


def oracle_bound() -> None:
    """B1–B2: the intent oracle against the baseline on each object at help_cap 0.9, on
    every seed it ran: the T-shape and the bottle (seeds 0–5, ``rows/`` and
    ``rows_seeds345/``), the round nut (seeds 0–5, the table-view folder's
    ``rows_intent_round_nut/`` against its committed baseline), the bar and the half nut
    (seeds 0–2, ``rows_intent_rest/`` against ``rows_rest/``)."""
    folder = HERE / "rows_intent_rest"
    if not (folder / "results.csv").exists():
        return
    mine, mine_forces = load([folder])
    rest, _ = load([HERE / "rows_rest"])
    print("\n### The intent oracle on the bar and the half nut (B1), and the bound over "
          "five objects (B2)\n")
    for obj in ("bar", "half_nut"):
        n, same = same_prior_rows(mine, rest, obj)
        attacks = mine_forces[(mine_forces.object == obj) & ~mine_forces.snatched.astype(bool)
                              & (mine_forces.intent == "adversarial")]
        print(f"- {obj}: the prior's {n} test rows equal rows_rest/'s: {same}; the oracle "
              f"recorded {kept_share(mine_forces[mine_forces.object == obj], 'mixed_intent')} "
              f"of the held forces ({len(attacks)} held attacks, 3 seeds)")
    six_seeds = load([HERE / "rows", HERE / "rows_seeds345"])[0]
    three_seeds = pd.concat([rest, mine])
    pairs = {
        "t_shape": six_seeds, "bottle": six_seeds, "bar": three_seeds,
        "half_nut": three_seeds,
        "round_nut": pd.concat([round_nut_rows(),
                                load([TABLE_VIEW / "rows_intent_round_nut"])[0]
                                .query("learner == 'mixed_intent'")]),
    }
    print("\n| object | seeds | prior | baseline | intent oracle | intent oracle − baseline "
          "(Welch over seeds × tests; seeds' means; ANOVA) |")
    print("|---|---|---|---|---|---|")
    wins = 0
    for obj in OBJECTS:
        rows = pairs[obj]
        intent, base = rates(rows, obj, "mixed_intent"), rates(rows, obj, "baseline")
        seeds = sorted(set(intent.seed))
        test = stats.ttest_ind(intent.robust_rate, base.robust_rate, equal_var=False)
        wins += bool(test.pvalue < 0.05 and intent.robust_rate.mean() > base.robust_rate.mean())
        print(f"| {obj} | {seeds[0]}–{seeds[-1]} | {interval(rates(rows, obj, 'prior'))} | "
              f"{interval(base)} | {interval(intent)} | "
              f"{against(rows, obj, 'mixed_intent', 'baseline')} |")
    print(f"\nB2: the intent oracle beats the baseline (p < 0.05) on {wins} of "
          f"{len(OBJECTS)} objects.")


def truth_oracle() -> None:
    """C1–C2: the true-change oracle (``rows_truth/``, seeds 0–2) against the baseline and
    the intent oracle of ``rows/``; the share of held forces each recorded, and how the
    true-change labels of the held forces agree with intent."""
    folder = HERE / "rows_truth"
    if not (folder / "results.csv").exists():
        return
    mine, forces = load([folder])
    committed, committed_forces = load([HERE / "rows"])
    rows = pd.concat([committed, mine[mine.learner == "mixed_truth"]])
    print("\n### The true-change oracle (C1–C2), seeds 0–2\n")
    for obj in ("t_shape", "bottle"):
        n, same = same_prior_rows(mine, committed, obj)
        print(f"- {obj}: the prior's {n} test rows equal rows/'s: {same}")
    print("\n| object | true-change oracle | intent oracle | baseline | C1: truth − baseline "
          "| C2: truth − intent | held forces recorded: truth / intent | truth's labels "
          "on held forces, attacks / helps called by intent (n) | mean true change of the held "
          "forces that moved the object, attacks / helps |")
    print("|---|---|---|---|---|---|---|---|---|")
    for obj in ("t_shape", "bottle"):
        truth, intent = rates(rows, obj, "mixed_truth"), rates(rows, obj, "mixed_intent")
        base = rates(rows, obj, "baseline")
        cells = [interval(truth), interval(intent), interval(base)]
        cells += [against(rows, obj, "mixed_truth", other)
                  for other in ("baseline", "mixed_intent")]
        mf, cf = forces[forces.object == obj], committed_forces[committed_forces.object == obj]
        cells.append(f"{kept_share(mf, 'mixed_truth')} / {kept_share(cf, 'mixed_intent')}")
        cells.append(learner_table_ii(mf, "mixed_truth"))
        held = mf[(mf.learner == "mixed_truth") & ~mf.snatched.astype(bool)]
        change = held.robustness_after - held.robustness_before  # NaN: the object did not move
        moved = change[held.intent == "adversarial"].notna().mean()
        cells.append(" / ".join(f"{change[held.intent == i].mean():+.3f}"
                                for i in ("adversarial", "collaborative"))
                     + f" (attacks that moved it: {moved:.2f})")
        print(f"| {obj} | " + " | ".join(cells) + " |")
    truth = mine[mine.learner == "mixed_truth"]
    print("\nThe true-change oracle per seed (robust rate, mean of 5 tests):\n")
    print(truth.groupby(["object", "seed"]).robust_rate.mean().unstack().round(3).to_string())


def keep_none() -> None:
    """D1–D2: the learner that records no held force (``mixed_random`` at share 0,
    ``rows_keep0/``, the T-shape, seeds 0–2) against the baseline and both oracles."""
    folder = HERE / "rows_keep0"
    if not (folder / "results.csv").exists():
        return
    obj = "t_shape"
    mine, forces = load([folder])
    # The prior's rows are in both folders, identical (the determinism check of C1).
    committed = pd.concat([load([HERE / "rows"])[0],
                           load([HERE / "rows_truth"])[0]]).drop_duplicates()
    n, same = same_prior_rows(mine, committed, obj)
    print("\n### A learner that records no held force (D1–D2), T-shape, seeds 0–2\n")
    print(f"- the prior's {n} test rows equal rows/'s: {same}; held forces it recorded: "
          f"{kept_share(forces, 'mixed_random')}")
    rows = pd.concat([committed, mine[mine.learner == "mixed_random"]])
    print("\n| learner | robust rate | records none − it (Welch over seeds × tests; seeds' "
          "means; ANOVA) |\n|---|---|---|")
    for learner in ("mixed_random", "baseline", "mixed_intent", "mixed_truth", "mixed"):
        diff = "—" if learner == "mixed_random" else against(rows, obj, "mixed_random", learner)
        print(f"| {learner} | {interval(rates(rows, obj, learner))} | {diff} |")


def hold_examples(forces: pd.DataFrame) -> pd.DataFrame:
    """What each learner's P(hold | lift) met after the fork (iterations ≥ 25): a factored
    learner teaches it only with the forces it records — a held one as a success, a snatch
    as a failure; an ignored force teaches P(lift) alone. Counts over the seeds given."""
    f = forces.assign(held=~forces.snatched.astype(bool),
                      fragile=forces.lever_arm_cm >= 4)
    kept = f[f.label == "adversarial"]
    table = pd.DataFrame({
        "held forces recorded (successes)": kept[kept.held].groupby("learner").size(),
        "of them helps": kept[kept.held & (kept.intent == "collaborative")]
        .groupby("learner").size(),
        "of them helps on fragile grasps": kept[kept.held & (kept.intent == "collaborative")
                                                & kept.fragile].groupby("learner").size(),
        "snatches (failures)": kept[~kept.held].groupby("learner").size(),
    }).fillna(0).astype(int)
    return table


def coin_truth_share() -> None:
    """E1–E2: a coin at the true-change oracle's recorded share (``mixed_random`` at
    0.031, ``rows_coin031/``, the T-shape, seeds 0–2) against the true-change oracle, the
    no-held-force learner and the baseline; and what every learner's P(hold | lift) met."""
    obj = "t_shape"
    folders = [HERE / k for k in ("rows", "rows_truth", "rows_keep0")]
    committed, committed_forces = load(folders)
    committed = committed.drop_duplicates()
    seeds012 = committed_forces[(committed_forces.object == obj)
                                & committed_forces.seed.isin([0, 1, 2])]
    folder = HERE / "rows_coin031"
    print("\n### What P(hold | lift) met after the fork, T-shape, seeds 0–2 (forces the "
          "learner recorded)\n")
    if (folder / "results.csv").exists():
        mine, forces = load([folder])
        seeds012 = pd.concat([seeds012, forces.assign(learner="mixed_random, share 0.031")])
    seeds012 = seeds012.assign(learner=seeds012.learner.replace(
        {"mixed_random": "mixed_random, share 0"}))
    print(hold_examples(seeds012).to_string())
    if not (folder / "results.csv").exists():
        return
    n, same = same_prior_rows(mine, committed, obj)
    print("\n### A coin at the true-change oracle's share (E1–E2), T-shape, seeds 0–2\n")
    print(f"- the prior's {n} test rows equal rows/'s: {same}; held forces it recorded: "
          f"{kept_share(forces, 'mixed_random')}")
    keep0 = load([HERE / "rows_keep0"])[0]
    rows = pd.concat([committed[committed.learner != "mixed_random"],
                      keep0[keep0.learner == "mixed_random"].assign(learner="keep_none"),
                      mine[mine.learner == "mixed_random"].assign(learner="coin")])
    print("\n| learner | robust rate | coin − it (Welch over seeds × tests; seeds' means; "
          "ANOVA) |\n|---|---|---|")
    for learner in ("coin", "mixed_truth", "keep_none", "baseline", "mixed_intent", "mixed"):
        diff = "—" if learner == "coin" else against(rows, obj, "coin", learner)
        print(f"| {learner} | {interval(rates(rows, obj, learner))} | {diff} |")
    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(rows[rows.object == obj].groupby(["learner", "seed"]).robust_rate.mean()
          .unstack().round(3).to_string())


def coin_table(rows: pd.DataFrame, objects: tuple[str, ...]) -> None:
    """The coin (learner "coin" in ``rows``) against each committed learner, per object,
    and every learner per seed."""
    print("\n| object | learner | robust rate | coin − it (Welch over seeds × tests; seeds' "
          "means; ANOVA) |\n|---|---|---|---|")
    for obj in objects:
        for learner in ("coin", "baseline", "mixed_intent", "mixed", "prior"):
            diff = "—" if learner == "coin" else against(rows, obj, "coin", learner)
            print(f"| {obj} | {learner} | {interval(rates(rows, obj, learner))} | {diff} |")
    print("\nPer seed (robust rate, mean of 5 tests):\n")
    print(rows[rows.object.isin(objects)]
          .groupby(["object", "learner", "seed"]).robust_rate.mean().unstack().round(3)
          .to_string())


def coin_rest() -> None:
    """F1–F2: the same coin (share 0.031, ``rows_coin031_rest/``) on the bottle and the
    round nut, seeds 0–2, against each object's committed baseline and intent oracle."""
    folder = HERE / "rows_coin031_rest"
    if not (folder / "results.csv").exists():
        return
    mine, forces = load([folder])
    committed, committed_forces = load([HERE / "rows", HERE / "rows_rest",
                                        TABLE_VIEW / "rows_intent_round_nut"])
    committed = committed.drop_duplicates()
    committed = committed[committed.seed.isin([0, 1, 2])]
    committed_forces = committed_forces[committed_forces.seed.isin([0, 1, 2])]
    print("\n### The same coin on the bottle and the round nut (F1–F2), seeds 0–2\n")
    rows = pd.concat([committed, mine[mine.learner == "mixed_random"].assign(learner="coin")])
    for obj in ("bottle", "round_nut"):
        n, same = same_prior_rows(mine, committed, obj)
        print(f"- {obj}: the prior's {n} test rows equal the committed ones: {same}; held "
              f"forces it recorded: {kept_share(forces[forces.object == obj], 'mixed_random')}")
    coin_table(rows, ("bottle", "round_nut"))
    both = pd.concat([committed_forces, forces.assign(learner="mixed_random, share 0.031")])
    for obj in ("bottle", "round_nut"):
        print(f"\nWhat P(hold | lift) met after the fork, {obj}, seeds 0–2:\n")
        print(hold_examples(both[both.object == obj]).to_string())


def coin_barnut() -> None:
    """G1–G2: the same coin (``rows_coin031_barnut/``) on the bar and the half nut,
    seeds 0–2, against the baseline (``rows_rest/``) and the intent oracle
    (``rows_intent_rest/``); then the coin against the baseline on all five objects."""
    folder = HERE / "rows_coin031_barnut"
    if not (folder / "results.csv").exists():
        return
    mine, forces = load([folder])
    committed = pd.concat([load([HERE / "rows_rest"])[0],
                           load([HERE / "rows_intent_rest"])[0]]).drop_duplicates()
    print("\n### The same coin on the bar and the half nut (G1–G2), seeds 0–2\n")
    for obj in ("bar", "half_nut"):
        n, same = same_prior_rows(mine, committed, obj)
        print(f"- {obj}: the prior's {n} test rows equal rows_rest/'s: {same}; held forces "
              f"it recorded: {kept_share(forces[forces.object == obj], 'mixed_random')}")
    rows = pd.concat([committed, mine[mine.learner == "mixed_random"].assign(learner="coin")])
    coin_table(rows, ("bar", "half_nut"))
    print("\nThe coin (share 0.031) against the baseline on five objects, seeds 0–2:\n")
    every = pd.concat([load([HERE / "rows"])[0], load([HERE / "rows_rest"])[0]])
    every = every[every.seed.isin([0, 1, 2]) & (every.learner == "baseline")]
    coins = pd.concat([load([HERE / k])[0] for k in
                       ("rows_coin031", "rows_coin031_rest", "rows_coin031_barnut")])
    coins = coins[coins.learner == "mixed_random"].assign(learner="coin")
    both = pd.concat([every, coins])
    print("| object | coin | baseline | coin − baseline |\n|---|---|---|---|")
    for obj in ("t_shape", "bottle", "bar", "half_nut", "round_nut"):
        print(f"| {obj} | {interval(rates(both, obj, 'coin'))} | "
              f"{interval(rates(both, obj, 'baseline'))} | "
              f"{against(both, obj, 'coin', 'baseline')} |")


def coin_seeds345() -> None:
    """H1–H2: the coin on the T-shape's seeds 3–5 (``rows_coin031_seeds345/``) against the
    baseline and the intent oracle of ``rows_seeds345/``, and seeds 0–5 pooled."""
    folder = HERE / "rows_coin031_seeds345"
    if not (folder / "results.csv").exists():
        return
    obj = "t_shape"
    mine = load([folder])[0]
    again = load([HERE / "rows_seeds345"])[0]
    n, same = same_prior_rows(mine, again, obj)
    coin = load([HERE / "rows_coin031"])[0]
    first = pd.concat([load([HERE / "rows"])[0],
                       coin.assign(learner=coin.learner.replace("mixed_random", "coin"))])
    later = pd.concat([again, mine.assign(learner=mine.learner.replace("mixed_random", "coin"))])
    pooled = pd.concat([first, later]).drop_duplicates()
    print("\n### The coin on the T-shape, seeds 3–5 and 0–5 pooled (H1–H2)\n")
    print(f"- the prior's {n} test rows equal rows_seeds345/'s: {same}")
    print("\n| seeds | coin | baseline | intent oracle | coin − baseline | coin − intent "
          "oracle |\n|---|---|---|---|---|---|")
    for name, rows in (("3–5", later), ("0–5", pooled)):
        print(f"| {name} | {interval(rates(rows, obj, 'coin'))} | "
              f"{interval(rates(rows, obj, 'baseline'))} | "
              f"{interval(rates(rows, obj, 'mixed_intent'))} | "
              f"{against(rows, obj, 'coin', 'baseline')} | "
              f"{against(rows, obj, 'coin', 'mixed_intent')} |")
    print("\nPer seed, seeds 3–5 (robust rate, mean of 5 tests):\n")
    print(later[later.object == obj].groupby(["learner", "seed"]).robust_rate.mean()
          .unstack().round(3).to_string())


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
    replication()
    vote_misses()
    oracle_bound()
    truth_oracle()
    keep_none()
    coin_truth_share()
    coin_rest()
    coin_barnut()
    coin_seeds345()
