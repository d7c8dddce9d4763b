"""The stopped run's finished branches (eighth session): robust rate per (object,
learner, seed), the mean of its 5 tests' post-successes among pre-successes.

    python docs/results/paper_person_cap/rest_seed1.py
"""

import gzip
import json
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
data = json.loads(gzip.decompress((HERE / "rows" / "rest_progress.json.gz").read_bytes()))
rows = {}
for job in [*data["priors"], *data["branches"]]:
    for t in job["tests"]:
        key = (t["object"], t["learner"], t["seed"])
        rows.setdefault(key, []).append(t["post_success"] / max(1, t["pre_success"]))
print("| object | learner | seed | tests | robust rate |\n|---|---|---|---|---|")
for (obj, learner, seed), rates in sorted(rows.items()):
    print(f"| {obj} | {learner} | {seed} | {len(rates)} | {np.mean(rates):.3f} |")
