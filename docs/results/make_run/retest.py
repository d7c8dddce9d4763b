"""The paper's tests of a finished ``make run`` (bringup) folder's three weights — the
prior, the baseline and the mixed learner — again, at another force scale, with the run's
own test seeds (1000 + run seed), so the numbers are those ``make run`` prints when run
with that ``--test-force-scale`` (0: the object's calibrated one).

    python docs/results/make_run/retest.py OBJECT SEED:DIR [SEED:DIR ...] [--test-force-scale S]

Prints one table row per run and the mean over runs.
"""

import argparse
from pathlib import Path

from mixadv_ros.tools.bringup import BringupConfig, evaluate_checkpoint

WEIGHTS = (("prior", "prior.safetensors"), ("baseline", "learner_baseline.safetensors"),
           ("mixed", "learner_mixed.safetensors"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("object")
    parser.add_argument("runs", nargs="+", metavar="SEED:DIR")
    parser.add_argument("--test-force-scale", type=float, default=0.0)
    parser.add_argument("--tests", type=int, default=2)
    parser.add_argument("--test-episodes", type=int, default=49)
    args = parser.parse_args()
    rates: dict[str, list[float]] = {name: [] for name, _ in WEIGHTS}
    scale = None
    print("| run seed | " + " | ".join(f"{name} (tests)" for name, _ in WEIGHTS) + " |")
    print("|---|" + "---|" * len(WEIGHTS))
    for item in args.runs:
        seed, folder = item.split(":", 1)
        config = BringupConfig(object=args.object, seed=int(seed), tests=args.tests,
                               test_episodes=args.test_episodes,
                               test_force_scale=args.test_force_scale)
        scale = config.test_scale
        cells = []
        for name, file in WEIGHTS:
            results = evaluate_checkpoint(Path(folder) / file, config, name)
            mean = sum(r.robust_rate for r in results) / len(results)
            rates[name].append(mean)
            cells.append(f"{mean:.3f} ({', '.join(f'{r.robust_rate:.3f}' for r in results)})")
        print(f"| {seed} | " + " | ".join(cells) + " |")
    print("| mean | " + " | ".join(f"{sum(v) / len(v):.3f}" for v in rates.values()) + " |")
    print(f"\n(robust rate, mean of {args.tests} tests of {args.test_episodes} episodes; test "
          f"force scale {scale:g})")


if __name__ == "__main__":
    main()
