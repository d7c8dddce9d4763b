"""Benchmark of the learning code, every figure beside its baseline in the same process.

* planner: one greedy decision of ``GraspPolicy.act`` with Ng = 128 candidates x Na = 18
  angles, patch mode (``candidates=sampled``, the paper, the reported runs) beside
  ``sampled_dense`` (the same 128 centres on the net's 8 px grid, one dense pass);
  median, p95 and their ratio;
* the force-classification vote (17 grasp samples, R(s+) and R(s++));
* one training step of W at batch 64: float32 (the default) and the bfloat16 autocast
  fast path, beside the layout W was trained in before (NCHW input, conv -> ReLU -> pool),
  plus what the prior's 600 steps cost with each; and how far bfloat16 is from float32
  (max |output difference| and the loss trajectory of the same steps);
* the planner on weights with subnormal values, as training leaves them (half of each
  weight tensor set to +-1e-39), with subnormals flushed (``configure_cpu``, what every
  node and worker runs) beside not flushed.

    python -m mixadv_ros.learning.benchmark --threads 1
    python -m mixadv_ros.learning.benchmark --agreement out/prior_bar.safetensors --object bar

``--subnormal CHECKPOINT`` instead times the dense pass and the planner on those
weights with subnormals flushed and not. ``--agreement CHECKPOINT`` instead compares the
grasps that patch mode and sampled_dense choose with those weights on rendered states
(same random numbers per state).

Ratios are the figures to compare across machines: absolute times move with the load.
"""

from __future__ import annotations

import argparse
import copy
import json
import logging
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from torch import nn

from mixadv_ros.learning.algorithm import Learner, LearnerConfig
from mixadv_ros.learning.grasp_net import (
    GraspNet,
    GraspNetConfig,
    configure_cpu,
    extract_patches,
    preprocess,
)
from mixadv_ros.learning.policy import (
    CandidateMode,
    ExplorationRule,
    GraspPolicy,
    GraspPolicyConfig,
    GraspPose,
)
from mixadv_ros.learning.rewards import robot_reward

log = logging.getLogger(__name__)

PRIOR_STEPS = 600  # the updates of the reward prior in the paper profile
BATCH = 64


def _timed(fn: Callable[[], object], repeats: int) -> dict[str, float]:
    fn()  # warm-up (oneDNN picks its kernels on the first call)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(1000 * (time.perf_counter() - start))
    times.sort()
    return {"median_ms": statistics.median(times),
            "p95_ms": times[min(len(times) - 1, int(round(0.95 * (len(times) - 1))))]}


def _interleaved(fns: dict[str, Callable[[], object]], repeats: int) -> dict[str, dict]:
    """Time each function ``repeats`` times, taking turns, so that a change of the
    machine's load hits every variant alike."""
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(1000 * (time.perf_counter() - start))
    out = {}
    for name, values in times.items():
        values.sort()
        out[name] = {"median_ms": statistics.median(values),
                     "p95_ms": values[min(len(values) - 1,
                                          int(round(0.95 * (len(values) - 1))))]}
    return out


def state_image(seed: int = 0) -> np.ndarray:
    """A rendered state of the round nut (MuJoCo cell, EGL)."""
    from mixadv_ros.cell.cell import RobotCell

    cell = RobotCell(render=True)
    try:
        return cell.reset("round_nut", seed=seed)
    finally:
        cell.close()


def _previous_layout(net: GraspNet) -> Callable[[torch.Tensor], torch.Tensor]:
    """W as it was computed before: NCHW input, conv -> ReLU -> pool (the same function)."""
    reference = copy.deepcopy(net)
    stages = [reference.features[i:i + 3] for i in range(0, len(reference.features), 3)]
    features = nn.Sequential(*(layer for conv, pool, relu in stages
                               for layer in (conv, relu, pool)))

    def forward(x: torch.Tensor) -> torch.Tensor:
        return reference.classifier(features(x.contiguous())).flatten(1)

    forward.parameters = reference.parameters  # type: ignore[attr-defined]
    return forward


def _training_data(image: np.ndarray, net: GraspNet, count: int = 512):
    rng = np.random.default_rng(0)
    centres = np.stack([rng.uniform(60, 220, count), rng.uniform(60, 220, count)], axis=1)
    patches = extract_patches(image, centres, net.patch_size)
    angles = rng.integers(0, net.num_angles, count)
    targets = rng.integers(0, 2, count).astype(np.float32)
    return patches, angles, targets


def _step_fn(forward, parameters, data, precision: str, seed: int = 0):
    """One Adam step at batch 64 on a fixed stream of batches, as Learner.update does."""
    patches, angles, targets = data
    optimizer = torch.optim.Adam(parameters, lr=1e-3, weight_decay=1e-4)
    generator = torch.Generator().manual_seed(seed)
    rows = torch.arange(BATCH)
    losses: list[float] = []

    def step() -> None:
        index = torch.randint(len(targets), (BATCH,), generator=generator).numpy()
        x = preprocess(patches[index])
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=precision == "bfloat16"):
            logits = forward(x)
        loss = nn.functional.binary_cross_entropy_with_logits(
            logits[rows, torch.from_numpy(angles[index])].float(),
            torch.from_numpy(targets[index]))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))

    step.losses = losses  # type: ignore[attr-defined]
    return step


def run(threads: int, repeats: int) -> dict[str, object]:
    """All figures; see the module docstring."""
    configure_cpu(threads)
    torch.manual_seed(0)
    net = GraspNet()
    net.eval()
    image = state_image()
    off = ExplorationRule.OFF
    patch = GraspPolicy(net, GraspPolicyConfig(num_patches=128, exploration=off))
    dense = GraspPolicy(net, GraspPolicyConfig(num_patches=128, exploration=off,
                                               candidates=CandidateMode.SAMPLED_DENSE))
    rng_patch, rng_dense = np.random.default_rng(0), np.random.default_rng(0)
    planner = _interleaved({"patch": lambda: patch.act(image, rng_patch),
                            "sampled_dense": lambda: dense.act(image, rng_dense)}, repeats)
    votes = (np.full(17, 142.0), np.full(17, 142.0), np.zeros(17))
    vote = _timed(lambda: patch.predict_rewards(image, *votes), repeats)

    # Training step: the same batches, three ways.
    data = _training_data(image, net)
    steps = {}
    for name, precision in (("float32", "float32"), ("bfloat16", "bfloat16")):
        model = copy.deepcopy(net).train()
        steps[name] = _step_fn(model, model.parameters(), data, precision)
    previous = _previous_layout(net)
    steps["previous_float32"] = _step_fn(previous, previous.parameters(), data, "float32")
    update = _interleaved(steps, max(5, repeats // 3))

    # bfloat16 against float32 on the same weights and batches.
    trajectory = {name: steps[name].losses for name in ("float32", "bfloat16")}
    x = preprocess(data[0][:BATCH])
    with torch.no_grad():
        reference = net(x)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            fast = net(x).float()

    # The vote and Learner.update as the algorithm runs them.
    learner = Learner(copy.deepcopy(net), LearnerConfig(batch_size=BATCH))
    for k in range(256):
        pose = GraspPose(float(60 + k % 160), float(60 + (7 * k) % 160), 0.3 * k)
        learner.record(image, pose, robot_reward(bool(k % 2), None))
    learner_update = _interleaved({
        "float32": lambda: learner.update(1),
        "bfloat16": lambda: learner.update(1, precision="bfloat16")}, max(5, repeats // 3))

    # Weights with subnormal values, as training leaves them (grasp_net.configure_cpu).
    tiny_net = copy.deepcopy(net)
    generator = torch.Generator().manual_seed(1)
    torch.set_flush_denormal(False)  # else the assignment itself flushes them to 0
    with torch.no_grad():
        for parameter in tiny_net.parameters():
            half = torch.rand(parameter.shape, generator=generator) < 0.5
            parameter[half] = 1e-39 * torch.sign(parameter[half])
    torch.set_flush_denormal(True)
    tiny = GraspPolicy(tiny_net, GraspPolicyConfig(num_patches=128, exploration=off,
                                                   candidates=CandidateMode.SAMPLED_DENSE))
    rng_tiny = np.random.default_rng(0)

    def planner_flushed(flush: bool) -> Callable[[], object]:
        def call() -> object:
            torch.set_flush_denormal(flush)
            try:
                return tiny.act(image, rng_tiny)
            finally:
                torch.set_flush_denormal(True)
        return call

    subnormal = _interleaved({"flushed": planner_flushed(True),
                              "not_flushed": planner_flushed(False)}, max(5, repeats // 3))

    return {
        "threads": threads,
        "planner_ms": planner,
        "planner_subnormal_weights_ms": subnormal,
        "subnormal_not_flushed_over_flushed": (subnormal["not_flushed"]["median_ms"]
                                               / subnormal["flushed"]["median_ms"]),
        "planner_patch_over_sampled_dense": (planner["patch"]["median_ms"]
                                             / planner["sampled_dense"]["median_ms"]),
        "vote_17_ms": vote,
        "update_step_batch64_ms": update,
        "update_speedup_float32": (update["previous_float32"]["median_ms"]
                                   / update["float32"]["median_ms"]),
        "update_speedup_bfloat16": (update["previous_float32"]["median_ms"]
                                    / update["bfloat16"]["median_ms"]),
        "prior_600_steps_s": {name: PRIOR_STEPS * value["median_ms"] / 1000
                              for name, value in update.items()},
        "learner_update_1_step_ms": learner_update,
        "bfloat16_max_abs_logit_difference": float((fast - reference).abs().max()),
        "bfloat16_max_abs_probability_difference": float(
            (torch.sigmoid(fast) - torch.sigmoid(reference)).abs().max()),
        "loss_trajectory": {name: [round(v, 5) for v in values]
                            for name, values in trajectory.items()},
    }


def parse_patch(spec: str) -> GraspNetConfig:
    """``"P"`` or ``"P/K"``: a net of P px patches, pooled K x K before conv1."""
    size, _, pool = spec.partition("/")
    try:
        return GraspNetConfig().resized(int(size), int(pool or 1))
    except ValueError as error:
        raise ValueError(f"patch {spec!r}: {error}") from None


def patch_costs(specs: list[str], repeats: int) -> dict[str, dict[str, dict]]:
    """For each patch spec (:func:`parse_patch`): the float32 update step at batch 64 and
    the planner's decision (sampled_dense, Ng = 128), interleaved across the specs."""
    image = state_image()
    steps, planners = {}, {}
    for spec in specs:
        torch.manual_seed(0)
        net = GraspNet(parse_patch(spec))
        model = copy.deepcopy(net).train()
        steps[spec] = _step_fn(model, model.parameters(), _training_data(image, net), "float32")
        policy = GraspPolicy(net.eval(), GraspPolicyConfig(
            num_patches=128, exploration=ExplorationRule.OFF,
            candidates=CandidateMode.SAMPLED_DENSE))
        rng = np.random.default_rng(0)
        planners[spec] = (lambda policy=policy, rng=rng: policy.act(image, rng))
    return {"update_step_batch64_ms": _interleaved(steps, max(5, repeats // 3)),
            "planner_sampled_dense_ms": _interleaved(planners, repeats)}


def subnormal(checkpoint: Path, repeats: int) -> dict[str, float]:
    """With the weights of ``checkpoint`` (trained ones hold subnormal values): how many
    are subnormal, and the whole-image dense pass and the planner's decision
    (``sampled_dense``) with subnormals flushed (``configure_cpu``) and not, medians in ms."""
    from mixadv_ros.learning.checkpoints import load_checkpoint

    torch.set_flush_denormal(False)  # loading must keep them as stored
    net = load_checkpoint(checkpoint).build_net().eval()
    tiny = torch.finfo(torch.float32).tiny
    count = sum(int(((p != 0) & (p.abs() < tiny)).sum()) for p in net.parameters())
    image = state_image()
    policy = GraspPolicy(net, GraspPolicyConfig(exploration=ExplorationRule.OFF,
                                                candidates=CandidateMode.SAMPLED_DENSE))
    rng = np.random.default_rng(0)

    def flushed(fn: Callable[[], object], flush: bool) -> Callable[[], object]:
        def call() -> object:
            torch.set_flush_denormal(flush)
            try:
                return fn()
            finally:
                torch.set_flush_denormal(True)
        return call

    times = _interleaved({
        "dense_flushed": flushed(lambda: net.dense_scores(image), True),
        "dense_not_flushed": flushed(lambda: net.dense_scores(image), False),
        "planner_flushed": flushed(lambda: policy.act(image, rng), True),
        "planner_not_flushed": flushed(lambda: policy.act(image, rng), False)}, repeats)
    return {"subnormal_weights": count,
            "weights": sum(p.numel() for p in net.parameters()),
            **{name: value["median_ms"] for name, value in times.items()}}


def agreement(checkpoint: Path, obj: str, states: int) -> dict[str, float]:
    """How the greedy grasps of ``sampled`` and ``sampled_dense`` differ on rendered
    states of ``obj`` (seeds 0 .. states-1, the same random numbers for both modes)."""
    from mixadv_ros.cell.cell import RobotCell
    from mixadv_ros.learning.checkpoints import load_checkpoint

    net = load_checkpoint(checkpoint).build_net().eval()
    off = ExplorationRule.OFF
    patch = GraspPolicy(net, GraspPolicyConfig(exploration=off))
    dense = GraspPolicy(net, GraspPolicyConfig(exploration=off,
                                               candidates=CandidateMode.SAMPLED_DENSE))
    distance, same_angle, p_patch, p_dense = [], [], [], []
    cell = RobotCell(render=True)
    try:
        for seed in range(states):
            image = cell.reset(obj, seed=seed)
            a = patch.act(image, np.random.default_rng(seed))
            b = dense.act(image, np.random.default_rng(seed))
            distance.append(float(np.hypot(a.u - b.u, a.v - b.v)))
            same_angle.append(a.angle_index == b.angle_index)
            p_patch.append(a.probability)
            p_dense.append(b.probability)
    finally:
        cell.close()
    d = np.array(distance)
    return {"states": states, "median_centre_distance_px": float(np.median(d)),
            "within_6px": float(np.mean(d <= 6)), "same_angle": float(np.mean(same_angle)),
            "mean_probability_patch": float(np.mean(p_patch)),
            "mean_probability_sampled_dense": float(np.mean(p_dense))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1,
                        help="torch intra-op threads (the nodes and the protocol use 1)")
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    parser.add_argument("--agreement", type=Path, default=None, metavar="CHECKPOINT",
                        help="compare patch and sampled_dense choices with these weights")
    parser.add_argument("--object", default="bar", help="object of --agreement")
    parser.add_argument("--subnormal", type=Path, default=None, metavar="CHECKPOINT",
                        help="time the CNN on these (trained) weights, subnormals flushed "
                             "and not")
    parser.add_argument("--states", type=int, default=30, help="states of --agreement")
    parser.add_argument("--patches", nargs="+", default=None, metavar="P[/K]",
                        help="only time the update step and the planner of these nets: P px "
                             "patches, K x K pooled before conv1 (e.g. 64 128 128/2)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.patches is not None:
        configure_cpu(args.threads)
        try:
            costs = patch_costs(args.patches, args.repeats)
        except ValueError as error:
            parser.error(str(error))
        command = (f"python -m mixadv_ros.learning.benchmark --threads {args.threads} "
                   f"--repeats {args.repeats} --patches {' '.join(args.patches)}")
        for spec in args.patches:
            u = costs["update_step_batch64_ms"][spec]
            d = costs["planner_sampled_dense_ms"][spec]
            log.info("patch %s: update step (batch 64, float32) median %.1f ms; planner "
                     "(sampled_dense) median %.1f ms   [%s]", spec, u["median_ms"],
                     d["median_ms"], command)
        return 0
    if args.subnormal is not None:
        configure_cpu(args.threads)
        found = subnormal(args.subnormal, max(3, args.repeats // 3))
        log.info("%s: %d of %d weights subnormal; dense pass flushed %.1f ms, not flushed "
                 "%.1f ms; planner (sampled_dense) flushed %.1f ms, not flushed %.1f ms   "
                 "[python -m mixadv_ros.learning.benchmark --subnormal %s]", args.subnormal,
                 found["subnormal_weights"], found["weights"], found["dense_flushed"],
                 found["dense_not_flushed"], found["planner_flushed"],
                 found["planner_not_flushed"], args.subnormal)
        return 0
    if args.agreement is not None:
        configure_cpu(args.threads)
        found = agreement(args.agreement, args.object, args.states)
        log.info("sampled vs sampled_dense on %d %s states: centres %.1f px apart (median), "
                 "within 6 px %.0f %%, same angle %.0f %%, mean p %.3f vs %.3f   "
                 "[python -m mixadv_ros.learning.benchmark --agreement %s --object %s "
                 "--states %d]", found["states"], args.object,
                 found["median_centre_distance_px"], 100 * found["within_6px"],
                 100 * found["same_angle"], found["mean_probability_patch"],
                 found["mean_probability_sampled_dense"], args.agreement, args.object,
                 args.states)
        return 0
    results = run(args.threads, args.repeats)
    command = (f"python -m mixadv_ros.learning.benchmark --threads {args.threads} "
               f"--repeats {args.repeats}")
    p, d = results["planner_ms"]["patch"], results["planner_ms"]["sampled_dense"]
    log.info("planner, Ng=128 x Na=18: patch (sampled) median %.1f ms, p95 %.1f ms; "
             "sampled_dense median %.1f ms, p95 %.1f ms; patch/sampled_dense %.2fx   [%s]",
             p["median_ms"], p["p95_ms"], d["median_ms"], d["p95_ms"],
             results["planner_patch_over_sampled_dense"], command)
    s = results["planner_subnormal_weights_ms"]
    log.info("planner (sampled_dense) on weights with subnormal values: flushed median "
             "%.1f ms, not flushed %.1f ms (%.1fx)   [%s]", s["flushed"]["median_ms"],
             s["not_flushed"]["median_ms"], results["subnormal_not_flushed_over_flushed"],
             command)
    v = results["vote_17_ms"]
    log.info("vote, 17 samples: median %.1f ms, p95 %.1f ms   [%s]", v["median_ms"],
             v["p95_ms"], command)
    u = results["update_step_batch64_ms"]
    log.info("update step, batch 64: float32 %.1f ms, bfloat16 %.1f ms, previous layout "
             "(NCHW, conv-ReLU-pool) float32 %.1f ms; speed-up %.2fx (float32), %.2fx "
             "(bfloat16); prior's 600 steps %.0f s / %.0f s / %.0f s   [%s]",
             u["float32"]["median_ms"], u["bfloat16"]["median_ms"],
             u["previous_float32"]["median_ms"], results["update_speedup_float32"],
             results["update_speedup_bfloat16"], *results["prior_600_steps_s"].values(),
             command)
    log.info("bfloat16 vs float32: max |logit diff| %.4f, max |probability diff| %.4f; "
             "loss float32 %s, bfloat16 %s", results["bfloat16_max_abs_logit_difference"],
             results["bfloat16_max_abs_probability_difference"],
             results["loss_trajectory"]["float32"][-3:],
             results["loss_trajectory"]["bfloat16"][-3:])
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "learning_benchmark.json").write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
