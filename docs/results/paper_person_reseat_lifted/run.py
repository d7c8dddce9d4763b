"""The lifted-views run on this machine, with its s-only twin in the same run (shared
priors and tests): the reseat run's setting (docs/results/paper_person_reseat/) on the
bottle and the bar, seeds 0-2, CNN updates in float32, no ground-truth map.

    python docs/results/paper_person_reseat_lifted/run.py [--out DIR] [--objects ...]
    python docs/results/paper_person_reseat_lifted/run.py --report-only --out DIR [--objects ...]

``--report-only`` writes each setting's report again from the run's ``progress.json``
(the runs of 14:18 and 15:00 stopped at their first report, on a folder the protocol did
not create; fixed since).

Setting 1 (s only, Algorithm 1's data set): the mixed learner. Setting 2 (``_lifted``,
every recorded force also on s+): the mixed learner and the baseline. Both settings start
from the same prior of each (object, seed) and are tested on the same test streams.
"""

import argparse
import dataclasses
import logging
from pathlib import Path

from mixadv_ros.experiment.protocol import (
    CALIBRATION_FILE,
    PROFILES,
    default_settings,
    load_test_force_scales,
    read_progress,
    run_experiment,
    write_setting_report,
)

CONFIG = dataclasses.replace(
    PROFILES["paper"], seeds=(0, 1, 2), agent="person", help_cap=0.5, help_mode="reseat",
    shared_agent="random", label_trials=0, objects=("bottle", "bar"),
    test_force_scales=load_test_force_scales(CALIBRATION_FILE), update_precision="float32",
    learners=("mixed", "baseline"), map_trials=0)


def settings(config=CONFIG):
    (s_only,) = default_settings(dataclasses.replace(config, learners=("mixed",)))
    (lifted,) = default_settings(dataclasses.replace(config, lifted_views=True))
    return s_only, lifted


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/paper_person_reseat_lifted"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--objects", nargs="*", default=list(CONFIG.objects))
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    config = dataclasses.replace(CONFIG, objects=tuple(args.objects))
    if args.report_only:
        run = read_progress(args.out / "progress.json", config, settings(config))
        for setting in run.settings:
            write_setting_report(run, setting, args.out / setting.name)
        return 0
    run_experiment(config, args.out, args.workers, settings=settings(config))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
