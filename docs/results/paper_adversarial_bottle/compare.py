"""The numbers of this folder's README: the bottle's robust rate after 75 iterations
against the attack on every grasp, beside the person-trained learners of
``paper_shared_random`` (same priors and shared stage). Run from the repository root:
``.venv/bin/python docs/results/paper_adversarial_bottle/compare.py``.

Robust rate: post-successes among pre-successes of each test (5 tests x 98 greedy
episodes per training seed, seeds 0-2, calibrated test forces); the mean and 95 %
interval are over the seeds' means; p: Welch's t-test over seeds x tests."""

import pandas as pd
from scipy import stats

from mixadv_ros.experiment.stats import mean_interval

HERE = "docs/results/paper_adversarial_bottle"
PERSON = "docs/results/paper_shared_random"
#: row name -> (run folder, learner); every row is compared with the first.
RUNS = {
    "attack on every grasp: baseline (= intent oracle)": (HERE, "baseline"),
    "shared weights": (HERE, "shared"),
    "R^R prior": (HERE, "prior"),
    "person agent: baseline": (PERSON, "baseline"),
    "person agent: intent oracle": (f"{PERSON}/intent", "mixed_intent"),
}


def robust_rates(path: str, learner: str) -> pd.DataFrame:
    frame = pd.read_csv(f"{path}/results.csv")
    return frame[(frame.object == "bottle") & (frame.learner == learner)]


def main() -> None:
    rows = {name: robust_rates(*where) for name, where in RUNS.items()}
    first_name, first = next(iter(rows.items()))
    print(f"| bottle | robust rate [95 % CI over seeds] | {first_name} minus it | p |")
    print("|---|---|---|---|")
    for name, frame in rows.items():
        mean, low, high = mean_interval(frame.groupby("seed").robust_rate.mean().tolist())
        if name == first_name:
            print(f"| {name} | {mean:.3f} [{low:.3f}, {high:.3f}] | | |")
            continue
        diff = first.robust_rate.mean() - frame.robust_rate.mean()
        p = stats.ttest_ind(first.robust_rate, frame.robust_rate, equal_var=False).pvalue
        print(f"| {name} | {mean:.3f} [{low:.3f}, {high:.3f}] | {diff:+.3f} | {p:.2g} |")
    forces = pd.read_csv(f"{HERE}/classification.csv.gz")
    classified = forces[forces.iteration >= 25]
    print(f"\nsnatched: {classified.snatched.mean():.3f} of the {len(classified)} forces of "
          "iterations 25-99")


if __name__ == "__main__":
    main()
