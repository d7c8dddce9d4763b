"""The bottle's robust rate against the share of survived forces kept: the table of
README.md's share sweep. Run from the repository root:
``.venv/bin/python docs/results/paper_random_keep/share_table.py``."""

import pandas as pd
from scipy import stats

from mixadv_ros.experiment.stats import mean_interval

ORACLES = "docs/results/paper_oracles"
HERE = "docs/results/paper_random_keep"
#: row name -> (run folder, learner); the baseline first: every row is compared with it.
RUNS = {
    "1.000 baseline": (ORACLES, "baseline"),
    "0.650 coin": (f"{HERE}/bottle_share_0.65", "mixed_random"),
    "0.354 coin": (f"{HERE}/run", "mixed_random"),
    "0.150 coin": (f"{HERE}/bottle_share_0.15", "mixed_random"),
    "0.050 coin": (f"{HERE}/bottle_share_0.05", "mixed_random"),
    "0.354 vote (mixed)": (ORACLES, "mixed"),
    "0.047 intent oracle": (ORACLES, "mixed_intent"),
    "0.048 true-change oracle": (ORACLES, "mixed_truth"),
}


def robust_rates(path: str, learner: str) -> pd.DataFrame:
    frame = pd.read_csv(f"{path}/results.csv")
    return frame[(frame.object == "bottle") & (frame.learner == learner)]


def main() -> None:
    priors = {path: robust_rates(path, "prior").sort_values(["seed", "test"])
              .post_success.tolist() for path, _ in RUNS.values()}
    assert len({tuple(p) for p in priors.values()}) == 1, "the runs' priors differ"
    base = robust_rates(*RUNS["1.000 baseline"]).robust_rate.to_numpy()
    coin = robust_rates(*RUNS["0.050 coin"]).robust_rate.to_numpy()
    print("| share kept, rule | robust rate [95 % CI over seeds] | seeds 0 / 1 / 2 | "
          "vs baseline (Welch p) | vs the 0.050 coin (Welch p) |")
    print("|---|---|---|---|---|")
    for name, (path, learner) in RUNS.items():
        tests = robust_rates(path, learner)
        per_seed = tests.groupby("seed").robust_rate.mean()
        mean, low, high = mean_interval(per_seed.to_numpy())
        rates = tests.robust_rate.to_numpy()
        p_base = stats.ttest_ind(rates, base, equal_var=False).pvalue
        p_coin = stats.ttest_ind(rates, coin, equal_var=False).pvalue
        print(f"| {name} | {mean:.3f} [{low:.3f}, {high:.3f}] | "
              f"{' / '.join(f'{v:.3f}' for v in per_seed)} | "
              f"{mean - base.mean():+.3f} ({p_base:.2g}) | {mean - coin.mean():+.3f} "
              f"({p_coin:.2g}) |")


if __name__ == "__main__":
    main()
