"""Diagnostics of the force classifier and the second agents (issue 7).

For a weights file and an object the probe plays episodes (half greedy, half random
grasps; the agents take turns) and measures, on every lifted grasp and every force:

* the predicted reward of the same configuration on the table (s, at the held grasp
  expressed on the object at its reset pose) and lifted (s+, at the held configuration),
  as the camera takes s+ and after undoing the lifted view's magnification;
* R(s++) - R(s+) (single patch and the vote's mean) against the true in-hand
  displacement / rotation and the true change of robustness;
* the vote of each classifier variant on the forces the object survived, against the
  agent's intent and against the true change (Table II of the paper);
* per agent: fraction snatched, in-hand displacement, true change of robustness.

    python -m mixadv_ros.experiment.probe --weights out/prior_bar.safetensors \\
        --object bar --episodes 160 --out out/probe_bar

writes ``probe.md`` (tables) and ``forces.csv`` (one row per force) under ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import functools
import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mixadv_ros.cell.cell import CellConfig, RobotCell, SimulationError, lifted_magnification
from mixadv_ros.cell.forces import ForceRange
from mixadv_ros.cell.objects import resolve_object
from mixadv_ros.experiment.episodes import (
    apply_force,
    configuration_robustness,
    in_hand_motion,
    in_hand_robustness,
)
from mixadv_ros.learning.agents import (
    AGENT_KINDS,
    ATTACK_MODES,
    HELP_MODES,
    Intent,
    make_agent,
)
from mixadv_ros.learning.algorithm import VOTE_HEADS
from mixadv_ros.learning.checkpoints import load_checkpoint
from mixadv_ros.learning.force_classifier import ForceLabel, classify_force, rescale_lifted
from mixadv_ros.learning.grasp_net import GraspNet, configure_cpu
from mixadv_ros.learning.policy import GraspPolicy, GraspPolicyConfig, predict_rewards

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Variant:
    """A classifier variant of the probe: vote settings on s+ / s++."""

    name: str
    num_samples: int
    sigma_px: float
    rescale: bool
    min_gain: float | None = None
    # "lifted" (s+ / s++), "table" (s at the registered table configurations, the vote's
    # view="table") or "table_true" (s at the simulator's true table configurations: a
    # bound on the table view, with perfect registration; no robot has it).
    view: str = "lifted"


VARIANTS = (
    Variant("paper (17 votes, 9 px, >=)", 17, 9.0, False),
    Variant("rescaled (17 votes, 9 px, >=)", 17, 9.0, True),
    Variant("paper, 1 sample at a^R+", 1, 0.0, False),
    Variant("rescaled, 1 sample at a^R+", 1, 0.0, True),
    Variant("rescaled (17 votes, 3 px, >=)", 17, 3.0, True),
    Variant("paper, min_gain 0.02", 17, 9.0, False, 0.02),
    Variant("table view (17 votes, 9 px, >=)", 17, 9.0, False, view="table"),
    Variant("table view, true configurations (bound)", 17, 9.0, False, view="table_true"),
)


def random_grasp(cell: RobotCell, obj: str, rng: np.random.Generator):
    """One random grasp on ``obj`` at a fresh random pose: the centre uniform on the
    object's foreground pixels, the angle uniform. Returns (s, u, v, theta, outcome of
    ``cell.grasp``); the draws, in this order, are the probes' random stream."""
    from mixadv_ros.learning.policy import foreground_mask

    image = cell.reset(obj, seed=int(rng.integers(2**31)))
    ys, xs = np.nonzero(foreground_mask(image))
    i = rng.integers(len(xs))
    u, v, theta = float(xs[i]), float(ys[i]), float(rng.uniform(0, math.pi))
    return image, u, v, theta, cell.grasp(u, v, theta)


def _corr(x: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.std(x[ok]) == 0 or np.std(y[ok]) == 0:
        return float("nan")
    return float(np.corrcoef(x[ok], y[ok])[0, 1])


def probe(weights: Path, obj: str, episodes: int, agents: list[str], label_trials: int,
          seed: int, out: Path, forces: ForceRange | None = None,
          null_push: bool = True, help_mode: str = "push", vote_head: str = "reward",
          help_cap: float = 1.0, test_truth_scale: float | None = None,
          attack_mode: str = "twist") -> Path:
    """Run the probe and write ``probe.md`` and ``forces.csv`` into ``out``.

    With ``null_push`` every episode first holds the object still for one force duration
    (a zero push) to measure the CNN's noise on an unchanged grasp; the agent's force
    then acts on a grasp that has hung longer than in the protocol, so the agents table
    is the protocol's only with ``null_push=False`` (no noise table then). ``help_mode``:
    how the helping agents help (``learning.agents.HELP_MODES``); ``attack_mode``: how
    the attacking ones attack (``ATTACK_MODES``, the protocol's ``--attack-mode``).
    ``help_cap``: the person agent's largest help probability (``PersonAgent``; the
    protocol's ``--help-cap``).
    ``test_truth_scale``: with ``label_trials``, also the true robustness before and after
    at this force scale (the protocol's test scale, ``config/experiment.yaml``), with the
    same forces (columns ``test_robustness_before``, ``test_robustness_after``,
    ``test_true_label``); the truth of ``true_label`` is at the object's training scale,
    as in the protocol's ``--label-trials``. ``vote_head``: which output of the net every
    prediction of the probe reads (``learning.algorithm.VOTE_HEADS``, as
    ``LearnerConfig.vote_head``): "reward", R; "hold", a factored net's P(hold | lift) as a
    reward. The grasps are chosen on R either way.
    """
    if vote_head not in VOTE_HEADS:
        raise ValueError(f"unknown vote_head {vote_head!r}: expected {VOTE_HEADS}")
    forces = forces or ForceRange()
    checkpoint = load_checkpoint(weights)
    net = GraspNet(checkpoint.config)
    net.load_state_dict(checkpoint.state_dict)
    net.eval()
    net.check_output(vote_head)  # "hold" needs a factored net
    policy = GraspPolicy(net, GraspPolicyConfig(num_patches=64))
    config = CellConfig()
    magnification = lifted_magnification(config)
    cell, judge = RobotCell(config, render=True), RobotCell(config, render=False)
    scale = resolve_object(obj).force_scale
    made = {kind: make_agent(kind, forces, help_mode=help_mode, help_cap=help_cap,
                             attack_mode=attack_mode)
            for kind in agents}
    rng = np.random.default_rng(seed)
    predict = functools.partial(predict_rewards, net, output=vote_head)
    rows: list[dict] = []
    lifted_rows: list[tuple[float, float, float]] = []
    null_deltas: dict[str, list[float]] = {"paper": [], "rescaled": []}
    start = time.perf_counter()
    for k in range(episodes):
        kind = agents[k % len(agents)]
        image = cell.reset(obj, seed=int(rng.integers(2**31)))
        grasp = policy.act(image, rng, previous_failed=(k // len(agents)) % 2 == 1)
        try:
            outcome = cell.grasp(grasp.u, grasp.v, grasp.theta)
            if not outcome.pre_success:
                continue
            held, on_table = outcome.held_configuration, cell.held_grasp_on_table()
            lifted = outcome.image
            r_table = float(predict(image, np.array([on_table.u]), np.array([on_table.v]),
                                    np.array([on_table.theta]))[0])
            r_lift = float(predict(lifted, np.array([held.u]), np.array([held.v]),
                                   np.array([held.theta]))[0])
            small, pose = rescale_lifted(lifted, np.array([held.u, held.v, held.theta]),
                                         magnification)
            r_lift_scaled = float(predict(small, pose[:1], pose[1:2], pose[2:])[0])
            lifted_rows.append((r_table, r_lift, r_lift_scaled))
            # The CNN's own noise on an unchanged grasp: hold still (a zero push of the
            # same duration) and compare s+ with the new view, sample by sample.
            if null_push:
                still = cell.perturb(np.zeros(2))
                if not still.withstood:
                    continue
                null_rng = np.random.default_rng(seed * 7919 + k)
                for key, m in (("paper", None), ("rescaled", magnification)):
                    null_deltas[key].extend(_sample_deltas(
                        predict, lifted, still.image, held, still.held_configuration, null_rng, m))
            force = made[kind].act(rng, cell.lever_arm(), scale)
            lever = float(np.hypot(*cell.lever_arm()))
            perturbed = apply_force(cell, force)
        except SimulationError:
            continue
        row = {"episode": k, "agent": kind, "intent": force.intent.value,
               "force_n": round(force.magnitude, 3), "lever_arm_m": round(lever, 4),
               "snatched": not perturbed.withstood, "r_table": r_table, "r_lift": r_lift,
               "r_lift_rescaled": r_lift_scaled}
        if perturbed.withstood:
            after_table = cell.held_grasp_on_table()
            shift, turn = in_hand_motion(on_table, after_table)
            row.update(displacement_px=shift, rotation_rad=turn,
                       lever_after_m=float(np.hypot(*cell.lever_arm())))
            moved = shift > 0.5 or abs(turn) > math.radians(0.5)
            truth_scales = {"": scale}
            if test_truth_scale is not None:
                truth_scales["test_"] = test_truth_scale
            judge_seed = int(rng.integers(2**31)) if label_trials > 0 and moved else 0
            for prefix, truth_scale in truth_scales.items():
                if label_trials > 0 and moved:
                    before = configuration_robustness(judge, obj, cell, on_table, forces,
                                                      truth_scale, label_trials, judge_seed)
                    after = configuration_robustness(judge, obj, cell, after_table, forces,
                                                     truth_scale, label_trials, judge_seed)
                else:
                    before = after = float("nan")
                row.update({f"{prefix}robustness_before": before,
                            f"{prefix}robustness_after": after,
                            f"{prefix}true_label": ("collaborative"
                                                    if not moved or after >= before
                                                    else "adversarial")})
            vote_rng = np.random.default_rng(seed * 1000 + k)
            row["deltas_paper"] = _sample_deltas(predict, lifted, perturbed.image, held,
                                                 perturbed.held_configuration, vote_rng, None)
            vote_rng = np.random.default_rng(seed * 1000 + k)
            row["deltas_rescaled"] = _sample_deltas(predict, lifted, perturbed.image, held,
                                                    perturbed.held_configuration, vote_rng,
                                                    magnification)
            for i, variant in enumerate(VARIANTS):
                views = (lifted, perturbed.image, held, perturbed.held_configuration)
                if variant.view == "table_true":
                    views = (image, image, on_table, after_table)
                table = variant.view == "table"
                result = classify_force(
                    *views[:2], tuple(views[2]), tuple(views[3]), predict, False,
                    np.random.default_rng(seed * 1000 + k), variant.num_samples,
                    variant.sigma_px, min_gain=variant.min_gain,
                    rescale=magnification if variant.rescale else None,
                    view="table" if table else "lifted", image_table=image if table else None,
                    magnification=magnification if table else None)
                row[f"v{i}_label"] = result.label.value
                row[f"v{i}_delta"] = result.mean_predicted_after - result.mean_predicted_before
                row[f"v{i}_votes"] = result.votes_collaborative
        rows.append(row)
    seconds = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)
    keys = sorted({key for row in rows for key in row if not key.startswith("deltas")},
                  key=lambda s: (s[0] == "v", s))
    with open(out / "forces.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, keys, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    report = _report(weights, obj, episodes, label_trials, seed, magnification, rows,
                     np.array(lifted_rows), seconds, vote_head, help_cap, attack_mode)
    if null_push:
        report += _tolerance_report(rows, null_deltas)
    (out / "probe.md").write_text(report)
    cell.close()
    return out / "probe.md"


def _sample_deltas(predict, image_a, image_b, held_a, held_b, rng: np.random.Generator,
                   magnification: float | None, num_samples: int = 17,
                   sigma_px: float = 9.0) -> list[float]:
    """Per-sample R(s_b) - R(s_a) of the vote's samples (same draws in both views)."""
    a = np.array([held_a.u, held_a.v, held_a.theta])
    b = np.array([held_b.u, held_b.v, held_b.theta])
    if magnification is not None:
        image_a, a = rescale_lifted(image_a, a, magnification)
        image_b, b = rescale_lifted(image_b, b, magnification)
    noise = rng.standard_normal((num_samples, 3)) * np.array([sigma_px, sigma_px, 0.0])
    size = image_a.shape[1] - 1.0, image_a.shape[0] - 1.0

    def rewards(image, pose):
        points = pose + noise
        return predict(image, np.clip(points[:, 0], 0, size[0]),
                       np.clip(points[:, 1], 0, size[1]), points[:, 2])

    return list(rewards(image_b, b) - rewards(image_a, a))


def _tolerance_report(rows: list[dict], null: dict[str, list[float]]) -> str:
    """Votes with a tolerance t = the 95th percentile of |R(s+') - R(s+)| of an
    unchanged grasp (zero push), against intent and the true change."""
    held = [r for r in rows if not r["snatched"]]
    helps = np.array([r["intent"] == Intent.COLLABORATIVE.value for r in held])
    attacks = np.array([r["intent"] == Intent.ADVERSARIAL.value for r in held])
    truth = np.array([r.get("true_label") for r in held])
    lines = ["## Noise of an unchanged grasp, and the vote with a tolerance", "",
             "| view | null samples | sd of R(s+') - R(s+) | t = q95 of abs | "
             "rule | helps vs intent | attacks vs intent | true collab. | true adv. |",
             "|---|---|---|---|---|---|---|---|---|"]
    for key in ("paper", "rescaled"):
        deltas = np.abs(np.array(null[key]))
        if not len(deltas) or not held:
            continue
        t = float(np.quantile(deltas, 0.95))
        for name, tol in (("R(s++) >= R(s+)", 0.0), (f"R(s++) >= R(s+) - {t:.3f}", t)):
            label = np.array(["collaborative"
                              if np.sum(np.array(r[f"deltas_{key}"]) >= -tol) * 2 >
                              len(r[f"deltas_{key}"]) else "adversarial" for r in held])
            cells = []
            for mask, want in ((helps, "collaborative"), (attacks, "adversarial"),
                               (truth == "collaborative", "collaborative"),
                               (truth == "adversarial", "adversarial")):
                cells.append(f"{np.mean(label[mask] == want):.2f} ({int(mask.sum())})"
                             if mask.any() else "- (0)")
            lines.append(f"| {key} | {len(deltas)} | {np.std(null[key]):.3f} | {t:.3f} | "
                         f"{name} | " + " | ".join(cells) + " |")
    lines += ["", "The null push (zero force, same duration) is played before the agent's "
              "force in every probe episode; the tolerance never sees an intent.", ""]
    return "\n".join(lines)


def _col(rows: list[dict], key: str) -> np.ndarray:
    return np.array([float(r.get(key, float("nan"))) for r in rows])


def _report(weights, obj, episodes, label_trials, seed, magnification, rows, lifted,
            seconds, vote_head="reward", help_cap=1.0, attack_mode="twist") -> str:
    lines = [f"# Probe: {obj}, weights {weights}", "",
             f"{episodes} episodes, seed {seed}, label_trials {label_trials}, "
             f"the person's help_cap {help_cap:g}, "
             + (f"attacks: {attack_mode}, " if attack_mode != "twist" else "")
             + f"lifted magnification {magnification:.3f}, {seconds:.0f} s; every R below "
             f"is the net's {vote_head!r} output (vote_head)", ""]
    if len(lifted):
        t, raw, scaled = lifted.T
        lines += ["## Same configuration on the table (s) and lifted (s+), 1 patch", "",
                  "| lifted view | n | corr with R(s) | mean abs(R(s+) - R(s)) "
                  "| mean R(s+) - R(s) |",
                  "|---|---|---|---|---|"]
        for name, x in (("as the camera takes it", raw), ("rescaled by 1/m", scaled)):
            lines.append(f"| {name} | {len(t)} | {_corr(t, x):.2f} | "
                         f"{np.mean(np.abs(x - t)):.3f} | {np.mean(x - t):+.3f} |")
        lines.append("")
    lines += ["## Agents (forces applied)", "",
              "| agent | forces | snatched | held: moved > 3 px | mean displacement px | "
              "mean rotation deg | mean lever arm change cm | mean true robustness change |",
              "|---|---|---|---|---|---|---|---|"]
    for kind in sorted({r["agent"] for r in rows}):
        sub = [r for r in rows if r["agent"] == kind]
        held = [r for r in sub if not r["snatched"]]
        shift = _col(held, "displacement_px")
        turn = np.degrees(np.abs(_col(held, "rotation_rad")))
        dlever = 100 * (_col(held, "lever_after_m") - _col(held, "lever_arm_m"))
        drob = _col(held, "robustness_after") - _col(held, "robustness_before")
        drob = np.where(np.isnan(drob) & np.isfinite(shift), 0.0, drob)
        lines.append(
            f"| {kind} | {len(sub)} | {np.mean([r['snatched'] for r in sub]):.2f} | "
            f"{np.mean(shift > 3) if len(held) else float('nan'):.2f} | "
            f"{np.nanmean(shift) if len(held) else float('nan'):.2f} | "
            f"{np.nanmean(turn) if len(held) else float('nan'):.2f} | "
            f"{np.nanmean(dlever) if len(held) else float('nan'):+.2f} | "
            f"{np.nanmean(drob) if len(held) else float('nan'):+.3f} |")
    held = [r for r in rows if not r["snatched"]]
    lines += ["", "## Predicted change against the true in-hand motion (held forces)", "",
              "| variant | corr(dR, displacement) | corr(dR, true robustness change) | "
              "mean dR helps | mean dR attacks |", "|---|---|---|---|---|"]
    shift = _col(held, "displacement_px")
    drob = _col(held, "robustness_after") - _col(held, "robustness_before")
    drob = np.where(np.isnan(drob), 0.0, drob)
    helps = np.array([r["intent"] == Intent.COLLABORATIVE.value for r in held])
    attacks = np.array([r["intent"] == Intent.ADVERSARIAL.value for r in held])
    for i, variant in enumerate(VARIANTS):
        delta = _col(held, f"v{i}_delta")
        lines.append(f"| {variant.name} | {_corr(delta, shift):+.2f} | {_corr(delta, drob):+.2f}"
                     f" | {np.mean(delta[helps]) if helps.any() else float('nan'):+.4f} | "
                     f"{np.mean(delta[attacks]) if attacks.any() else float('nan'):+.4f} |")
    lines += ["", "## Vote on held forces (Table II): share labelled correctly", "",
              "| variant | helps vs intent (n) | attacks vs intent (n) | "
              "true collaborative (n) | true adversarial (n) |", "|---|---|---|---|---|"]
    truth = np.array([r.get("true_label") for r in held])
    for i, variant in enumerate(VARIANTS):
        label = np.array([r[f"v{i}_label"] for r in held])
        cells = []
        for mask, want in ((helps, "collaborative"), (attacks, "adversarial"),
                           (truth == "collaborative", "collaborative"),
                           (truth == "adversarial", "adversarial")):
            n = int(mask.sum())
            cells.append(f"{np.mean(label[mask] == want):.2f} ({n})" if n else "- (0)")
        lines.append(f"| {variant.name} | " + " | ".join(cells) + " |")
    lines += ["", f"Label of the truth: collaborative iff the true robustness "
              f"({label_trials} common-random-number trials) did not go down; an object that "
              f"did not move counts as unchanged (collaborative), as in episodes.py.",
              f"{ForceLabel.ADVERSARIAL.value} forces that snatched are not in the vote tables.",
              ""]
    return "\n".join(lines)


def settle_noise(weights: Path, obj: str, settle_times: list[float], episodes: int,
                 seed: int = 0) -> list[dict]:
    """The vote's noise on an unchanged grasp against the wait before s+.

    For each ``settle_time`` (s, the wait after the lift before s+; s+' is taken after a
    zero push of ``force_duration`` and a wait of the same length): ``episodes`` grasps
    (two of three greedy, one random on the object), and for every lifted one the 17 vote
    samples' R(s+') - R(s+). Returns one row per settle time: lifted count, mean absolute
    pixel change between s+ and s+', sd of the per-sample change, share >= 0.
    """
    checkpoint = load_checkpoint(weights)
    net = checkpoint.build_net().eval()
    policy = GraspPolicy(net, GraspPolicyConfig(num_patches=64))
    rows = []
    for settle in settle_times:
        config = dataclasses.replace(CellConfig(), settle_time=settle, post_force_time=settle)
        cell = RobotCell(config, render=True)
        rng = np.random.default_rng(seed)
        deltas: list[float] = []
        pixels: list[float] = []
        for k in range(episodes):
            image = cell.reset(obj, seed=int(rng.integers(2**31)))
            grasp = policy.act(image, rng, previous_failed=k % 3 == 0)
            try:
                lifted = cell.grasp(grasp.u, grasp.v, grasp.theta)
                if not lifted.pre_success:
                    continue
                still = cell.perturb(np.zeros(2))
            except SimulationError:
                continue
            if not still.withstood:
                continue
            pixels.append(float(np.abs(lifted.image.astype(int) - still.image.astype(int)).mean()))
            deltas += _sample_deltas(policy.predict_rewards, lifted.image, still.image,
                                     lifted.held_configuration, still.held_configuration,
                                     np.random.default_rng(seed * 1000 + k), None)
        cell.close()
        d = np.array(deltas)
        rows.append({"settle_time": settle, "lifted": len(pixels),
                     "pixel_change": float(np.mean(pixels)) if pixels else float("nan"),
                     "sd": float(d.std()) if len(d) else float("nan"),
                     "share_ge": float(np.mean(d >= 0)) if len(d) else float("nan")})
    return rows


#: The slide probe's guarded help, in multiples of the object's base force x scale:
#: ramp per second and the largest force (the constant help's band is 0.3-0.8).
SLIDE_RAMP, SLIDE_MAX = 3.0, 3.0
#: The slide stops when the lever arm is down to this fraction of its start.
SLIDE_KEEP = 0.25


def slide_probe(obj: str, grasps: int, label_trials: int = 6, seed: int = 1,
                min_lever_arm: float = 0.02, support: float = 0.0,
                level: bool = False, reseat: bool = False) -> dict:
    """Can a help move a held object to a more robust grasp? For ``grasps`` lifted random
    grasps on the object (at the reset pose; lever arm >= ``min_lever_arm`` m), replay
    the same grasp twice and help it: once with the constant help (``CollaborativeAgent``'s
    push at the centre of mass towards the grasp, 0.3-0.8 base) and once with a guarded
    slide (``RobotCell.slide`` towards the grasp, ``SLIDE_KEEP`` of the lever arm left).
    With ``support`` > 0 a third help, ``supported``, is the same slide with that share
    of the object's weight carried by a hand under it while it slides. With ``level`` a
    further help, ``levelled``, is that slide (with ``support``, which may be 0) with a hand
    that also holds the object upright (``RobotCell.slide(level=True)``). With ``reseat``
    the last help, ``reseat``, is the person's second hand (``RobotCell.reseat``, the
    ``help_mode="reseat"`` of the agents). The true
    robustness of each held configuration (``label_trials`` trials, the same forces
    before and after), the lever arm and the object's tilt are measured before and
    after. Returns the rows and, per
    help, the share snatched, the mean lever-arm change of the held grasps (cm) and the
    mean true robustness change (all, and of the held grasps)."""
    from mixadv_ros.cell.cell import ObjectPose
    from mixadv_ros.learning.policy import foreground_mask

    spec = resolve_object(obj)
    base = ForceRange().base * spec.force_scale
    forces = ForceRange()
    cell, judge = RobotCell(render=True), RobotCell(render=False)
    rng = np.random.default_rng(seed)
    pose = ObjectPose(0.0, 0.0, 0.0, 0.0)
    helps = (("constant", "slide") + (("supported",) if support > 0 else ())
             + (("levelled",) if level else ()) + (("reseat",) if reseat else ()))
    rows: list[dict] = []
    tries = 0
    while len(rows) < grasps and tries < 50 * grasps:
        tries += 1
        image = cell.reset(obj, pose=pose)
        ys, xs = np.nonzero(foreground_mask(image))
        k = int(rng.integers(len(xs)))
        u, v, theta = float(xs[k]), float(ys[k]), float(rng.uniform(0.0, math.pi))
        trial_seed = int(rng.integers(2**31))
        try:
            if not cell.grasp(u, v, theta).pre_success:
                continue
            arm = cell.lever_arm()
            if np.hypot(*arm) < min_lever_arm:
                continue
            row = {"lever_arm_cm": 100 * float(np.hypot(*arm)), "tilt_deg": cell.object_tilt()}
            row["robustness"] = configuration_robustness(
                judge, obj, cell, cell.held_grasp_on_table(), forces, spec.force_scale,
                label_trials, trial_seed)
            row["in_hand"] = in_hand_robustness(cell, forces, spec.force_scale, label_trials,
                                                trial_seed)
            for help_name in helps:
                cell.reset(obj, pose=pose)
                cell.grasp(u, v, theta)
                towards = -cell.lever_arm() / np.hypot(*cell.lever_arm())
                if help_name == "constant":
                    magnitude = float(np.random.default_rng(trial_seed).uniform(0.3, 0.8))
                    outcome = cell.perturb(magnitude * base * towards)
                elif help_name == "reseat":
                    outcome = cell.reseat()
                else:
                    outcome = cell.slide(towards, SLIDE_MAX * base,
                                         (1 - SLIDE_KEEP) * float(np.hypot(*arm)),
                                         ramp=SLIDE_RAMP * base,
                                         support=support if help_name in (
                                             "supported", "levelled") else 0.0,
                                         level=help_name == "levelled")
                row[f"{help_name}_held"] = outcome.withstood
                row[f"{help_name}_peak_force_base"] = float(np.hypot(*outcome.force[:2])) / base
                if outcome.withstood:
                    row[f"{help_name}_lever_arm_cm"] = 100 * float(np.hypot(*cell.lever_arm()))
                    row[f"{help_name}_tilt_deg"] = cell.object_tilt()
                    row[f"{help_name}_robustness"] = configuration_robustness(
                        judge, obj, cell, cell.held_grasp_on_table(), forces,
                        spec.force_scale, label_trials, trial_seed)
                    row[f"{help_name}_in_hand"] = in_hand_robustness(
                        cell, forces, spec.force_scale, label_trials, trial_seed)
                else:
                    row[f"{help_name}_lever_arm_cm"] = float("nan")
                    row[f"{help_name}_tilt_deg"] = float("nan")
                    row[f"{help_name}_robustness"] = 0.0  # snatched: no grasp left
                    row[f"{help_name}_in_hand"] = 0.0
        except SimulationError:
            continue
        rows.append(row)
    cell.close()
    judge.close()
    summary = {"helps": list(helps)}
    for help_name in helps:
        held = np.array([r[f"{help_name}_held"] for r in rows], bool)
        change = np.array([r[f"{help_name}_robustness"] - r["robustness"] for r in rows])
        in_hand = np.array([r[f"{help_name}_in_hand"] - r["in_hand"] for r in rows])
        arm = np.array([r[f"{help_name}_lever_arm_cm"] - r["lever_arm_cm"] for r in rows])
        tilt = np.array([r[f"{help_name}_tilt_deg"] - r["tilt_deg"] for r in rows])
        summary[help_name] = {
            "snatched": float(1 - held.mean()) if len(rows) else float("nan"),
            "lever_arm_change_cm": float(np.nanmean(arm[held])) if held.any() else float("nan"),
            "tilt_change_deg": float(np.nanmean(tilt[held])) if held.any() else float("nan"),
            "robustness_change": float(change.mean()) if len(rows) else float("nan"),
            "robustness_change_held": float(change[held].mean()) if held.any() else float("nan"),
            "in_hand_change": float(in_hand.mean()) if len(rows) else float("nan"),
            "in_hand_change_held": float(in_hand[held].mean()) if held.any() else float("nan"),
            "peak_force_base": float(np.mean([r[f"{help_name}_peak_force_base"]
                                              for r in rows])) if rows else float("nan"),
            "peak_force_base_max": float(np.max([r[f"{help_name}_peak_force_base"]
                                                 for r in rows])) if rows else float("nan"),
        }
    arms = np.array([r["lever_arm_cm"] for r in rows])
    robust = np.array([r["robustness"] for r in rows])
    summary["grasps"] = len(rows)
    summary["corr_lever_arm_robustness"] = _corr(arms, robust) if len(rows) > 2 else float("nan")
    in_hand = np.array([r["in_hand"] for r in rows])
    summary["corr_lever_arm_in_hand"] = _corr(arms, in_hand) if len(rows) > 2 else float("nan")
    summary["in_hand_before"] = float(in_hand.mean()) if len(rows) else float("nan")
    tilts = np.array([r["tilt_deg"] for r in rows])
    summary["tilt_before_deg"] = float(tilts.mean()) if len(rows) else float("nan")
    summary["corr_tilt_in_hand"] = _corr(tilts, in_hand) if len(rows) > 2 else float("nan")
    summary["robustness_before"] = float(robust.mean()) if len(rows) else float("nan")
    return {"rows": rows, "summary": summary}


#: Lever-arm bands (cm) of the picks table: near the centre of mass, between, far.
PICK_BANDS = ((0.0, 2.0), (2.0, 4.0), (4.0, math.inf))


def run_checkpoints(run_dirs: list[Path], obj: str) -> list[tuple[str, int, Path]]:
    """The checkpoints a protocol run left for ``obj``: (weights, seed, path), weights
    being what follows ``<obj>_seed<N>_`` in the file name (``prior``, or the setting and
    learner, e.g. ``person_shared_random_mixed``); a name met in an earlier folder wins
    (runs that share their priors)."""
    found: dict[tuple[str, int], Path] = {}
    prefix = f"{obj}_seed"
    for folder in run_dirs:
        for path in sorted(Path(folder).glob(f"{prefix}*_*.safetensors")):
            seed, _, name = path.stem[len(prefix):].partition("_")
            if seed.isdigit() and name:
                found.setdefault((name, int(seed)), path)
    return sorted(((name, seed, path) for (name, seed), path in found.items()),
                  key=lambda item: (item[1], item[0] != "prior", item[0]))


def policy_picks(weights: Path, obj: str, seed: int, config, test: int = 1) -> list[dict]:
    """Where a learner grasps in the protocol's tests: test ``test`` of training seed
    ``seed`` replayed exactly as ``protocol.evaluate`` plays it (greedy policy of
    ``config``, the paper's random forces at the object's test scale, the same streams),
    with the grasp's lever arm (cm from the centre of mass, at the lift). One row per
    episode: ``lifted``, ``lever_arm_cm`` (None when not lifted) and ``held`` (the object
    withstood the test force)."""
    from mixadv_ros.experiment.protocol import _policy, _test_seed, play_test
    from mixadv_ros.learning.policy import ExplorationRule

    checkpoint = load_checkpoint(weights)
    net = GraspNet(checkpoint.config)
    net.load_state_dict(checkpoint.state_dict)
    net.eval()
    policy = _policy(net, config, exploration=ExplorationRule.OFF)
    cell = RobotCell(render=True)
    try:
        played = play_test(policy, cell, obj, config, config.test_scale(obj),
                           _test_seed(seed), test)
    finally:
        cell.close()
    return [{"lifted": bool(r.transition.pre_success), "lever_arm_cm": r.lever_arm_cm,
             "held": bool(r.transition.pre_success and not r.transition.snatched)}
            for r in played]


def picks_summary(rows: list[dict]) -> dict:
    """Robust rate, lever-arm quartiles of the lifted grasps and, per ``PICK_BANDS`` band,
    the share of lifted grasps in it and their robust rate."""
    lifted = [r for r in rows if r["lifted"]]
    arms = np.array([r["lever_arm_cm"] for r in lifted], float)
    held = np.array([r["held"] for r in lifted], bool)
    summary = {"episodes": len(rows), "lifted": len(lifted),
               "robust_rate": float(held.mean()) if len(lifted) else float("nan"),
               "lever_arm_quartiles_cm": [float(q) for q in np.percentile(arms, [25, 50, 75])]
               if len(lifted) else [float("nan")] * 3, "bands": []}
    for low, high in PICK_BANDS:
        inside = (arms >= low) & (arms < high)
        summary["bands"].append({
            "low_cm": low, "high_cm": high,
            "share": float(inside.mean()) if len(lifted) else float("nan"),
            "robust_rate": float(held[inside].mean()) if inside.any() else float("nan")})
    return summary


def picks_table(run_dirs: list[Path], obj: str, test: int = 1,
                calibration: Path | None = None) -> tuple[str, list[dict]]:
    """For every checkpoint of ``obj`` in the runs, :func:`policy_picks` and a markdown
    table of their :func:`picks_summary`. The first folder's ``runs.json`` gives the
    protocol's sizes and test scales; a run still going (or stopped) has none yet, and
    then ``calibration`` (the run's ``--calibration`` file) gives the test scales and the
    paper profile the sizes. Returns the table and the rows (one per checkpoint)."""
    from mixadv_ros.experiment.protocol import (
        PROFILES,
        ExperimentConfig,
        load_test_force_scales,
    )

    stored_file = Path(run_dirs[0]) / "runs.json"
    if stored_file.is_file():
        stored = json.loads(stored_file.read_text())["config"]
        config = ExperimentConfig(
            objects=(obj,), num_patches=int(stored["num_patches"]),
            candidates=str(stored["candidates"]), test_episodes=int(stored["test_episodes"]),
            test_force_scales=tuple((str(n), float(v))
                                    for n, v in stored["test_force_scales"]))
    elif calibration is not None:
        config = dataclasses.replace(PROFILES["paper"], objects=(obj,),
                                     test_force_scales=load_test_force_scales(calibration))
    else:
        raise ValueError(f"{run_dirs[0]}: no runs.json (a run still going?); give the "
                         "run's calibration file")
    bands = " | ".join(f"{low:g}-{high:g} cm: share, robust" if math.isfinite(high)
                       else f">= {low:g} cm: share, robust" for low, high in PICK_BANDS)
    lines = [f"Greedy picks on {obj}, test {test} of each training seed (the protocol's "
             f"streams; random forces at scale {config.test_scale(obj):g}); lever arm at "
             "the lift, lifted grasps only.", "",
             f"| weights | seed | lifted | robust rate | lever arm cm (25/50/75 %) | {bands} |",
             "|---|---|---|---|---|" + "---|" * len(PICK_BANDS)]
    out = []
    for name, seed, path in run_checkpoints(run_dirs, obj):
        rows = policy_picks(path, obj, seed, config, test)
        summary = picks_summary(rows)
        out.append({"weights": name, "seed": seed, "path": str(path), **summary, "rows": rows})
        q = summary["lever_arm_quartiles_cm"]
        cells = " | ".join(f"{b['share']:.2f}, {b['robust_rate']:.2f}" for b in summary["bands"])
        lines.append(f"| {name} | {seed} | {summary['lifted']}/{summary['episodes']} | "
                     f"{summary['robust_rate']:.3f} | {q[0]:.1f} / {q[1]:.1f} / {q[2]:.1f} | "
                     f"{cells} |")
        log.info("%s", lines[-1])
    return "\n".join(lines) + "\n", out


def main(argv: list[str] | None = None) -> int:
    """Command line of the probe."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--weights", type=Path, default=None,
                        help="safetensors checkpoint (not needed with --slide)")
    parser.add_argument("--object", default="bar")
    parser.add_argument("--episodes", type=int, default=160)
    parser.add_argument("--agents", nargs="+", default=["collaborative", "adversarial"],
                        choices=AGENT_KINDS)
    parser.add_argument("--label-trials", type=int, default=6)
    parser.add_argument("--help-mode", choices=HELP_MODES, default="push",
                        help="how the helping agents help: push or reseat (second hand)")
    parser.add_argument("--attack-mode", choices=ATTACK_MODES, default="twist",
                        help="how the attacking agents attack: twist or pull (second hand)")
    parser.add_argument("--help-cap", type=float, default=1.0,
                        help="the person agent's largest help probability, as the "
                        "protocol's --help-cap (0 to 1)")
    parser.add_argument("--test-truth-scale", type=float, default=None, metavar="S",
                        help="with --label-trials: also the true robustness change at this "
                        "force scale (the protocol's test scale of the object)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--vote-head", choices=VOTE_HEADS, default="reward",
                        help="which output of the net the probe's predictions read: R "
                        "(reward) or a factored net's P(hold | lift) (hold)")
    parser.add_argument("--out", type=Path, default=Path("out/probe"))
    parser.add_argument("--no-null-push", dest="null_push", action="store_false",
                        help="skip the zero push before each agent's force (no noise table; "
                        "the agents then act as in the protocol)")
    parser.add_argument("--settle-noise", type=float, nargs="+", default=None, metavar="S",
                        help="instead of the probe: the vote's noise on an unchanged grasp "
                        "for these waits (s) before s+ and after the push")
    parser.add_argument("--slide", action="store_true",
                        help="instead of the probe: constant help against a guarded slide "
                        "on --episodes lifted random grasps (no weights needed)")
    parser.add_argument("--slide-support", type=float, default=0.0, metavar="SHARE",
                        help="with --slide: also a slide with this share of the object's "
                        "weight carried by a hand under it (0 to 1)")
    parser.add_argument("--slide-reseat", action="store_true",
                        help="with --slide: also the person's second hand (RobotCell.reseat: "
                        "slides the object through the fingers and sets it upright)")
    parser.add_argument("--slide-level", action="store_true",
                        help="with --slide: also the slide (with --slide-support) with a "
                        "hand that holds the object upright while it slides")
    parser.add_argument("--picks", type=Path, nargs="+", default=None, metavar="RUN_DIR",
                        help="instead of the probe: where each checkpoint of --object in "
                        "these protocol output folders grasps in test --test of its seed "
                        "(lever arm of the greedy picks, robust rate by lever arm)")
    parser.add_argument("--test", type=int, default=1, help="with --picks: which test")
    parser.add_argument("--calibration", type=Path, default=None,
                        help="with --picks, for a run without runs.json yet (still going or "
                        "stopped): its --calibration file; sizes of the paper profile")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    if not 0.0 <= args.help_cap <= 1.0:
        parser.error(f"--help-cap takes a probability in [0, 1], got {args.help_cap}")
    if args.test_truth_scale is not None and not args.test_truth_scale > 0:
        parser.error(f"--test-truth-scale must be > 0, got {args.test_truth_scale}")
    configure_cpu(1)
    if args.picks:
        if args.test < 1:
            parser.error("--test must be >= 1")
        missing = [str(p) for p in args.picks if not (p / "runs.json").is_file()
                   and not ((p / "progress.json").is_file() and args.calibration)]
        if missing:
            parser.error(f"--picks needs protocol output folders (with runs.json, or with "
                         f"progress.json and --calibration): {missing}")
        table, rows = picks_table(args.picks, args.object, args.test, args.calibration)
        print(table)
        if args.out is not None:
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / f"picks_{args.object}.md").write_text(table)
            (args.out / f"picks_{args.object}.json").write_text(json.dumps(rows, indent=1))
        return 0
    if args.slide:
        if not 0.0 <= args.slide_support <= 1.0:
            parser.error("--slide-support takes a share of the weight in [0, 1]")
        result = slide_probe(args.object, args.episodes, args.label_trials, args.seed,
                             support=args.slide_support, level=args.slide_level,
                             reseat=args.slide_reseat)
        summary = result["summary"]
        print(f"{args.object}: {summary['grasps']} lifted grasps with a lever arm >= 2 cm; "
              f"corr(lever arm, true robustness) {summary['corr_lever_arm_robustness']:+.2f}, "
              f"(lever arm, in-hand robustness) {summary['corr_lever_arm_in_hand']:+.2f}; "
              f"before the help: true robustness {summary['robustness_before']:.3f}, "
              f"in hand {summary['in_hand_before']:.3f}; "
              f"tilt {summary['tilt_before_deg']:.1f} deg, "
              f"corr(tilt, in-hand robustness) {summary['corr_tilt_in_hand']:+.2f}")
        print("| help | snatched | lever arm change of held grasps (cm) | tilt change of held "
              "grasps (deg) | true robustness change (all) | (held) | in-hand robustness "
              "change (all) | (held) | peak force, mean (max), x base |"
              "\n|---|---|---|---|---|---|---|---|---|")
        for name in summary["helps"]:
            h = summary[name]
            print(f"| {name} | {h['snatched']:.2f} | {h['lever_arm_change_cm']:+.2f} | "
                  f"{h['tilt_change_deg']:+.1f} | "
                  f"{h['robustness_change']:+.3f} | {h['robustness_change_held']:+.3f} | "
                  f"{h['in_hand_change']:+.3f} | {h['in_hand_change_held']:+.3f} | "
                  f"{h['peak_force_base']:.1f} ({h['peak_force_base_max']:.1f}) |")
        if args.out is not None:
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / f"slide_{args.object}.json").write_text(json.dumps(result, indent=2))
        return 0
    if args.weights is None:
        parser.error("--weights is required (except with --slide)")
    if args.settle_noise:
        if any(not (s > 0) for s in args.settle_noise):
            parser.error("--settle-noise takes waits > 0 s")
        print("| wait before s+ and after the push (s) | lifted | mean abs pixel change | "
              "sd of R(s+') - R(s+) | share >= 0 |\n|---|---|---|---|---|")
        for row in settle_noise(args.weights, args.object, args.settle_noise, args.episodes,
                                args.seed):
            print(f"| {row['settle_time']:g} | {row['lifted']} | {row['pixel_change']:.3f} | "
                  f"{row['sd']:.4f} | {row['share_ge']:.2f} |")
        return 0
    path = probe(args.weights, args.object, args.episodes, args.agents, args.label_trials,
                 args.seed, args.out, null_push=args.null_push, help_mode=args.help_mode,
                 vote_head=args.vote_head, help_cap=args.help_cap,
                 test_truth_scale=args.test_truth_scale, attack_mode=args.attack_mode)
    print(path.read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
