"""The round nut and the half nut at the full 128 px patch against the help_cap 0.9
person (factored R): the README's reading rule P1-P2, written while the run ran and
before any of its rows were read, to be run once seeds 0-2 have all run.

    python docs/results/paper_person_reseat_factored_cap09_patch128_nuts/compare_nuts.py [ROWS]

Reads ``ROWS`` (default ``rows/`` beside this file: the finished run's ``results.csv``,
``classification.csv.gz`` and ``runs.json``). Beside it, read side by side (other priors,
the same tests): the pooled 128 px view's rows of the same seeds
(``../paper_person_reseat_factored_cap09_pool128/rows/``) and, for P2, the 64 px run of
this setting (``../paper_person_reseat_factored_cap09/rows_rest/``). The full patch's
count over five objects takes the bar from ``../paper_person_reseat_factored_cap09_patch128/rows/``
and the T-shape and the bottle from ``../paper_person_reseat_factored_cap09_patch128_tb/rows/``,
each on seeds 0-2 by the same rule.

P1's rule is compare_tb's: above / below where Welch's test over seeds x tests gives
p < 0.05 (and the vote's mean is higher / lower), else level.
"""

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
sys.path.insert(0, str(RESULTS / "paper_person_reseat_factored_cap09_patch128_tb"))
from compare_tb import SEEDS, held_on, load, load_run, per_object, rates, verdict  # noqa: E402

OBJECTS = ("round_nut", "half_nut")
SMALL = RESULTS / "paper_person_reseat_factored_cap09" / "rows_rest"
FULL_PATCH = {"bar": RESULTS / "paper_person_reseat_factored_cap09_patch128" / "rows",
              "t_shape": RESULTS / "paper_person_reseat_factored_cap09_patch128_tb" / "rows",
              "bottle": RESULTS / "paper_person_reseat_factored_cap09_patch128_tb" / "rows"}
PRIOR_CEILING = 0.85  # issue 7: a prior above this means the tests cannot separate learners


def main(folder: Path) -> None:
    loaded = load_run(folder)
    if loaded is None:
        return
    rows, forces, pooled, pooled_forces = loaded
    seeds = sorted(set(rows.seed))
    for obj in OBJECTS:
        per_object(rows, forces, pooled, obj)
        prior = rates(rows, obj, "prior").robust_rate.mean()
        above = "above" if prior > PRIOR_CEILING else "not above"
        print(f"\nThe {obj}'s prior scores {prior:.3f}: {above} {PRIOR_CEILING}.")

    print("\n## P2: Table II of the vote on held forces against intent, attacks / helps (n)\n")
    small_forces = load(SMALL)[1]
    print("| object | full 128 px patch (this run) | pooled view, same seeds | 64 px, cap 0.9 |")
    print("|---|---|---|---|")
    for obj in OBJECTS:
        print(f"| {obj} | {held_on(forces, obj)} | "
              f"{held_on(pooled_forces[pooled_forces.seed.isin(seeds)], obj)} | "
              f"{held_on(small_forces, obj)} |")
    print("\nIssue 7's target: ≥ 0.80 on both classes.")

    print("\n## The full 128 px patch over five objects, seeds 0-2, by P1's rule\n")
    verdicts = {obj: verdict(rows, obj) for obj in OBJECTS}
    for obj, where in FULL_PATCH.items():
        theirs = load(where)[0]
        verdicts[obj] = verdict(theirs[theirs.seed.isin(SEEDS)], obj)
    print("| object | the vote against the baseline |")
    print("|---|---|")
    for obj, said in verdicts.items():
        print(f"| {obj} | {said} |")
    wins = sum(said == "above" for said in verdicts.values())
    print(f"\nThe vote above the baseline on {wins} of {len(verdicts)} objects "
          "(issue 7 asks for ≥ 4 of 5).")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "rows")
