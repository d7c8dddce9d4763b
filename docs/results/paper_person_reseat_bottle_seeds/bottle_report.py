"""The bottle's report over seeds 0-5: the rows of the runs that hold its seeds 0-2 and
this run's seeds 3-5, the bottle's rows only (the earlier runs also hold the T-shape and
the bar), combined by ``mixadv_ros.experiment.report``, and prints the robust rate per training
seed (mean over the seed's 5 tests) of each learner and the prior.

    python docs/results/paper_person_reseat_bottle_seeds/bottle_report.py
"""

import shutil
import sys
import tempfile
from pathlib import Path

import pandas as pd

from mixadv_ros.experiment.report import main as report

RESULTS = Path(__file__).resolve().parents[1]
RUNS = [RESULTS / "paper_person_reseat_lifted/rows/s_only",  # mixed, seeds 0-2
        RESULTS / "paper_person_reseat_table_vote/rows_baseline",  # baseline, seeds 0-2
        RESULTS / "paper_person_reseat_table_vote/coin_rows",  # the coin, seeds 0-2
        RESULTS / "paper_person_reseat_bottle_seeds/rows"]  # all three, seeds 3-5


def bottle_only(run: Path, out: Path) -> Path:
    out.mkdir(parents=True)
    for name in ("results.csv", "classification.csv.gz"):
        frame = pd.read_csv(run / name)
        frame[frame["object"] == "bottle"].to_csv(out / name, index=False)
    return out


def per_seed() -> pd.DataFrame:
    """Robust rate per (seed, learner), mean over tests; a test two runs both hold (the
    prior, re-tested by each run of a seed) counted once."""
    tests = pd.concat([pd.read_csv(run / "results.csv") for run in RUNS])
    tests = tests[tests["object"] == "bottle"].drop_duplicates(["learner", "seed", "test"])
    return tests.groupby(["seed", "learner"])["robust_rate"].mean().unstack().round(3)


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        runs = [bottle_only(run, Path(tmp) / f"run{i}") for i, run in enumerate(RUNS)]
        out = RESULTS / "paper_person_reseat_bottle_seeds" / "report_seeds0-5"
        code = report([*map(str, runs), "--out", str(out)])
        # The report names the folders it read: name the runs, not their temporary copies.
        text = (out / "report.md").read_text()
        for copy, run in zip(runs, RUNS, strict=True):
            text = text.replace(str(copy), f"{run.relative_to(RESULTS.parents[1])} (bottle)")
        (out / "report.md").write_text(text)
        shutil.rmtree(tmp, ignore_errors=True)
    print(per_seed().to_string())  # noqa: T201
    sys.exit(code)
