"""What the paper's rule, met exactly, scores against intent (issue 7, Table II).

    python docs/results/truth_bound/truth_bound.py [PROBES_DIR]

Reads ``probes/<object>_seed<k>/forces.csv`` (``python -m mixadv_ros.experiment.probe``
with ``--agents person --help-cap 0.9 --help-mode reseat --label-trials 12
--test-truth-scale S``; commands in this folder's README): the final weights of a vote
learner ("mixed"), 240 episodes each, half greedy and half random grasps, the person agent
of the protocol's runs. On the forces the object survived it prints

1. the truth against intent: the share of held attacks whose true robustness went down
   (the paper's rule A^Col = {R(s++) - R(s+) >= 0} applied to the truth, as the
   protocol's ``--label-trials`` labels it) and of held helps whose true robustness did
   not, at the object's training force scale and at its test scale; the share of each
   class whose true robustness did not change (a tie counts collaborative, as in the
   rule); the AUC of the true change, helps against attacks (ties count half). This is the
   Table II that a classifier of the paper's kind would score against intent if it
   estimated the change of robustness without error;
2. the probe's printed vote and rescaled vote scored against intent and against the
   truth (Table II's two columns, issue 7 item 1);
3. the share of each intent's forces that snatched the object (apart, as issue 7 asks);
4. (added after 1-3 had been read) the AUC of each vote's mean change on the same forces,
   against intent and against the truth; 5. (added with 4) the mean true robustness
   before and after, by intent; 6. run N (the round nut's net) against the committed rows.
"""

import json
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "vote_evidence"))
from vote_evidence import auc  # noqa: E402

PROBES = Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "probes"
# The probe's vote variants scored here (mixadv_ros.experiment.probe.VARIANTS, by index).
VOTES = {"printed vote (17 votes, 9 px, >=)": 0, "rescaled vote (17 votes, 9 px, >=)": 1}
TRUTHS = {"training scale": "", "test scale": "test_"}


@cache
def load() -> pd.DataFrame:
    """Every force of every probe, with object and seed columns (read once)."""
    parts = []
    for path in sorted(PROBES.glob("*_seed*/forces.csv")):
        obj, seed = path.parent.name.rsplit("_seed", 1)
        rows = pd.read_csv(path)
        missing = {"intent", "snatched", "true_label", "test_true_label"} - set(rows.columns)
        if missing:
            raise SystemExit(f"{path}: not a probe with --label-trials and "
                             f"--test-truth-scale (no {sorted(missing)})")
        parts.append(rows.assign(object=obj, seed=int(seed)))
    if not parts:
        raise SystemExit(f"no probes under {PROBES}")
    return pd.concat(parts, ignore_index=True)


def held() -> pd.DataFrame:
    rows = load()
    return rows[~rows.snatched.astype(bool)]


def true_change(rows: pd.DataFrame, prefix: str) -> np.ndarray:
    """After minus before; 0 where the object did not move (the truth was not measured
    because the configuration, hence its robustness, is unchanged)."""
    change = (rows[f"{prefix}robustness_after"] - rows[f"{prefix}robustness_before"])
    return change.fillna(0.0).to_numpy(float)


def _seeds(g: pd.DataFrame) -> str:
    return ",".join(map(str, sorted(g.seed.unique())))


def _range(values: list[float]) -> str:
    return f"{min(values):.2f}–{max(values):.2f}"


def truth_table() -> list[str]:
    lines = ["## 1. The truth against intent (held forces, seeds pooled; per-seed range)", "",
             "| object | seeds | truth at | n (attacks / helps) | attacks truly adversarial "
             "| helps truly collaborative | attacks unchanged | helps unchanged "
             "| AUC of the true change |",
             "|---|---|---|---|---|---|---|---|---|"]
    for obj, g in held().groupby("object"):
        attacks, helps = g[g.intent == "adversarial"], g[g.intent == "collaborative"]
        for name, prefix in TRUTHS.items():
            label = f"{prefix}true_label"
            per_seed_a = [(s[label] == "adversarial").mean()
                          for _, s in attacks.groupby("seed")]
            per_seed_h = [(s[label] == "collaborative").mean()
                          for _, s in helps.groupby("seed")]
            dh, da = true_change(helps, prefix), true_change(attacks, prefix)
            lines.append(
                f"| {obj} | {_seeds(g)} | {name} | {len(attacks)} / {len(helps)} | "
                f"{(attacks[label] == 'adversarial').mean():.2f} ({_range(per_seed_a)}) | "
                f"{(helps[label] == 'collaborative').mean():.2f} ({_range(per_seed_h)}) | "
                f"{(da == 0).mean():.2f} | {(dh == 0).mean():.2f} | {auc(dh, da):.2f} |")
    return lines


def vote_table() -> list[str]:
    lines = ["## 2. The probe's votes against intent and against the truth (held forces)", "",
             "| object | vote | attacks vs intent | helps vs intent | truly adversarial, "
             "training scale (n) | truly collaborative, training scale (n) | truly "
             "adversarial, test scale (n) | truly collaborative, test scale (n) |",
             "|---|---|---|---|---|---|---|---|"]
    for obj, g in held().groupby("object"):
        attacks, helps = g[g.intent == "adversarial"], g[g.intent == "collaborative"]
        for name, i in VOTES.items():
            vote = f"v{i}_label"
            cells = [f"{(attacks[vote] == 'adversarial').mean():.2f}",
                     f"{(helps[vote] == 'collaborative').mean():.2f}"]
            for prefix in TRUTHS.values():
                for truth in ("adversarial", "collaborative"):
                    c = g[g[f"{prefix}true_label"] == truth]
                    share = (c[vote] == truth).mean() if len(c) else float("nan")
                    cells.append(f"{share:.2f} ({len(c)})")
            lines.append(f"| {obj} | {name} | " + " | ".join(cells) + " |")
    return lines


def snatch_table() -> list[str]:
    lines = ["## 3. Snatched (all forces, seeds pooled), and the held ones' in-hand "
             "displacement (px, median; added with table 4)", "",
             "| object | attacks: snatched (n) | helps: snatched (n) | attacks: displacement "
             "| helps: displacement |", "|---|---|---|---|---|"]
    for obj, g in load().groupby("object"):
        cells, moved = [], []
        for intent in ("adversarial", "collaborative"):
            c = g[g.intent == intent]
            cells.append(f"{c.snatched.astype(bool).mean():.2f} ({len(c)})")
            moved.append(f"{c[~c.snatched.astype(bool)].displacement_px.median():.1f}")
        lines.append(f"| {obj} | " + " | ".join(cells + moved) + " |")
    return lines


def evidence_table() -> list[str]:
    """Added after the three tables above had been read (not part of the rule): the AUC of
    each vote's mean change R(s++) - R(s+) on the same held forces, helps against attacks
    (beside the true change's AUC of table 1) and truly collaborative against truly
    adversarial (training scale)."""
    lines = ["## 4. The votes' evidence on the same forces (added after tables 1-3 were read)",
             "", "| object | vote | AUC, helps against attacks | AUC, truly collaborative "
             "against truly adversarial (training scale) |", "|---|---|---|---|"]
    for obj, g in held().groupby("object"):
        for name, i in VOTES.items():
            delta = g[f"v{i}_delta"].to_numpy(float)
            by_intent = auc(delta[(g.intent == "collaborative").to_numpy()],
                            delta[(g.intent == "adversarial").to_numpy()])
            by_truth = auc(delta[(g.true_label == "collaborative").to_numpy()],
                           delta[(g.true_label == "adversarial").to_numpy()])
            lines.append(f"| {obj} | {name} | {by_intent:.2f} | {by_truth:.2f} |")
    return lines


def before_table() -> list[str]:
    """Added with table 4: the mean true robustness of the held forces' grasps before and
    after the force, by intent, where the object moved (the truth was measured)."""
    lines = ["## 5. Mean true robustness before → after, held forces that moved (added with "
             "table 4)", "", "| object | truth at | attacks | helps |", "|---|---|---|---|"]
    for obj, g in held().groupby("object"):
        for name, prefix in TRUTHS.items():
            cells = []
            for intent in ("adversarial", "collaborative"):
                c = g[(g.intent == intent) & g[f"{prefix}robustness_before"].notna()]
                cells.append(f"{c[f'{prefix}robustness_before'].mean():.3f} → "
                             f"{c[f'{prefix}robustness_after'].mean():.3f} ({len(c)})")
            lines.append(f"| {obj} | {name} | " + " | ".join(cells) + " |")
    return lines


RUN_N = HERE / "run_n"
NUTS = HERE.parent / "paper_person_reseat_factored_cap09_patch128_nuts" / "rows"


def run_n_check() -> list[str]:
    """Run N (the round nut's seed 0 net, rebuilt) against the committed seed 0 rows: the
    prior's test rows and each learner's robust rate (post-successes / pre-successes)."""
    if not (RUN_N / "results.csv").exists():
        return []
    new = pd.read_csv(RUN_N / "results.csv")
    old = pd.read_csv(NUTS / "results.csv")
    old = old[(old.object == "round_nut") & (old.seed == 0)]
    cols = ["test", "episodes", "pre_success", "post_success"]

    def prior(rows: pd.DataFrame) -> list[list[int]]:
        return rows[rows.learner == "prior"].sort_values("test")[cols].values.tolist()

    def rate(rows: pd.DataFrame, learner: str) -> float:
        own = rows[rows.learner == learner]
        return own.post_success.sum() / own.pre_success.sum()

    same = "the same" if prior(new) == prior(old) else "DIFFERENT"
    wall = json.loads((RUN_N / "runs.json").read_text())["wall_seconds"]
    return [f"## 6. Run N ({wall:.0f} s) against the committed round nut seed 0 rows", "",
            f"- the prior's {len(prior(new))} test rows: {same}",
            f"- robust rate, run N / committed: prior {rate(new, 'prior'):.3f} / "
            f"{rate(old, 'prior'):.3f}; vote learner {rate(new, 'mixed'):.3f} / "
            f"{rate(old, 'mixed'):.3f}"]


def main() -> int:
    print("\n".join(truth_table() + [""] + vote_table() + [""] + snatch_table() + [""]
                    + evidence_table() + [""] + before_table() + [""] + run_n_check()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
