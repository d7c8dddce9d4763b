"""The probe's vote variants on the trained vote learners' hold output (issue 7).

    python docs/results/vote_evidence/probe_variants.py

Reads ``probes/<set>/<object>_seed<k>/forces.csv`` (``python -m mixadv_ros.experiment.probe
--vote-head hold``, commands in this folder's README): the final weights of the vote
learner ("mixed") of the full 128 px patch at help_cap 0.9, 240 episodes each, the
collaborative agent (second hand) and the adversarial agent in turn. ``screen`` holds
seeds 0-2, ``confirm`` seeds 3-5. For every vote variant of the probe, on the forces the
object survived and against intent: the variant's own labels (attacks / helps right),
the AUC of its mean change R(s++) - R(s+) (helps against attacks), and the best cut's
accuracy on the weaker class (cut chosen on the same rows: optimistic).
"""

import sys
from functools import cache
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parents[2]))
from vote_evidence import auc, best_cut  # noqa: E402

from mixadv_ros.experiment.probe import VARIANTS  # noqa: E402

SETS = {"screen": (0, 1, 2), "confirm": (3, 4, 5)}


@cache
def load(set_name: str) -> pd.DataFrame:
    """Held forces of every probe of ``set_name``, with object and seed columns (read
    once; callers do not change it)."""
    parts = []
    for path in sorted((HERE / "probes" / set_name).glob("*_seed*/forces.csv")):
        obj, seed = path.parent.name.rsplit("_seed", 1)
        if int(seed) not in SETS[set_name]:
            raise SystemExit(f"{path}: seed {seed} is not in the {set_name} set")
        rows = pd.read_csv(path)
        parts.append(rows[~rows.snatched.astype(bool)].assign(object=obj, seed=int(seed)))
    if not parts:
        raise SystemExit(f"no probes under {HERE / 'probes' / set_name}")
    return pd.concat(parts)


def table(set_name: str) -> list[str]:
    held = load(set_name)
    lines = [f"### {set_name} (weights of seeds {', '.join(map(str, SETS[set_name]))})", "",
             "| object | seeds | variant | n (attacks / helps) | labels: attacks / helps "
             "| AUC of mean change | best cut: attacks / helps |",
             "|---|---|---|---|---|---|---|"]
    for obj, g in held.groupby("object"):
        seeds = ",".join(map(str, sorted(g.seed.unique())))
        attacks, helps = g[g.intent == "adversarial"], g[g.intent == "collaborative"]
        for i, variant in enumerate(VARIANTS):
            right = [(c[f"v{i}_label"] == c.intent).mean() for c in (attacks, helps)]
            h = helps[f"v{i}_delta"].to_numpy(float)
            a = attacks[f"v{i}_delta"].to_numpy(float)
            _, h_cut, a_cut, _ = best_cut(h, a)
            lines.append(f"| {obj} | {seeds} | {variant.name} | {len(attacks)} / {len(helps)} "
                         f"| {right[0]:.2f} / {right[1]:.2f} | {auc(h, a):.3f} "
                         f"| {a_cut:.2f} / {h_cut:.2f} |")
    return lines + [""]


def aucs(set_name: str) -> dict[tuple[str, int], float]:
    """(object, variant index) -> AUC of the variant's mean change over the set's seeds."""
    held, out = load(set_name), {}
    for obj, g in held.groupby("object"):
        attacks, helps = g[g.intent == "adversarial"], g[g.intent == "collaborative"]
        for i in range(len(VARIANTS)):
            out[obj, i] = auc(helps[f"v{i}_delta"].to_numpy(float),
                              attacks[f"v{i}_delta"].to_numpy(float))
    return out


def labels_meet(set_name: str, obj: str, i: int) -> bool:
    held = load(set_name)
    g = held[held.object == obj]
    return all((c[f"v{i}_label"] == c.intent).mean() >= 0.80
               for c in (g[g.intent == "adversarial"], g[g.intent == "collaborative"]))


def verdicts() -> list[str]:
    """The README's rule: a candidate on the screen set (bottle and T-shape: own labels
    >= 0.80 on both classes, or AUC >= the printed variant's + 0.05), confirmed on the
    confirm set (the same on the bottle and T-shape, and the half nut's AUC not below the
    printed variant's)."""
    def passes(set_name, found, obj, i):
        margin = found[obj, i] - found[obj, 0]
        return labels_meet(set_name, obj, i) or margin >= 0.05, margin

    screen, confirm = aucs("screen"), aucs("confirm")
    lines = ["### The rule's verdicts (AUC margins over the printed variant, 4 decimals)", "",
             "| variant | screen: bottle, T-shape | candidate | confirm: bottle, T-shape, "
             "half nut | confirmed |", "|---|---|---|---|---|"]
    for i, variant in enumerate(VARIANTS[1:], start=1):
        s = [passes("screen", screen, o, i) for o in ("bottle", "t_shape")]
        c = [passes("confirm", confirm, o, i) for o in ("bottle", "t_shape")]
        half = confirm["half_nut", i] - confirm["half_nut", 0]
        candidate = all(ok for ok, _ in s)
        confirmed = candidate and all(ok for ok, _ in c) and half >= 0
        lines.append(f"| {variant.name} | {s[0][1]:+.4f}, {s[1][1]:+.4f} | "
                     f"{'yes' if candidate else 'no'} | {c[0][1]:+.4f}, {c[1][1]:+.4f}, "
                     f"{half:+.4f} | {'yes' if confirmed else 'no'} |")
    return lines + [""]


def motion() -> list[str]:
    """What the held forces did in the hand and to the hold output, both sets pooled."""
    held = pd.concat([load(name) for name in SETS])
    held = held.assign(lever_change_cm=100 * (held.lever_after_m - held.lever_arm_m),
                       turn_deg=held.rotation_rad.abs() * 180 / np.pi)
    lines = ["### What the held forces did (seeds 0-5 pooled)", "",
             "| object | intent | n | lever arm change cm | turn deg | displacement px | "
             f"mean change: {VARIANTS[0].name} | {VARIANTS[1].name} |",
             "|---|---|---|---|---|---|---|---|"]
    for (obj, intent), g in held.groupby(["object", "intent"]):
        lines.append(f"| {obj} | {intent} | {len(g)} | {g.lever_change_cm.mean():+.2f} | "
                     f"{g.turn_deg.mean():.1f} | {g.displacement_px.mean():.1f} | "
                     f"{g.v0_delta.mean():+.3f} | {g.v1_delta.mean():+.3f} |")
    return lines + [""]


def main() -> None:
    for set_name in SETS:
        if (HERE / "probes" / set_name).is_dir():
            print("\n".join(table(set_name)))
    if all((HERE / "probes" / name).is_dir() for name in SETS):
        print("\n".join(verdicts()))
        print("\n".join(motion()))


if __name__ == "__main__":
    main()
