"""Benchmark of the node graph against the in-process runner, on this machine.

    python -m mixadv_ros.tools.graph_benchmark --episodes 80 --out out/bench

The measurements, written to ``<out>/graph_benchmark.json`` (and logged), with every
node's output under ``<out>/graph_logs/<configuration>/``:

a. **Episodes per second through the graph** — ``sim_bridge`` + ``grasp_planner`` +
   ``perturber`` + ``learner`` as separate processes on localhost — against the
   in-process runner doing the same work: ``experiment.protocol.train_iteration`` loops
   with the same object, net (one fresh ``GraspNet`` in a temporary checkpoint, or
   ``--initial-weights``), Ng, second agent, seeds, M, updates per iteration and
   classification schedule, without the sim-only ground-truth labels (the graph has no
   judge). By default the planners run with ``sync_weights``: episode e is planned with
   the weights of iteration floor(e / M), as in-process, so the graph does the same work
   in the same order and the cells cannot run away from the learner (without it, a cell
   faster than the learner overruns the 50-deep episode queues). The graph's timed
   window starts at the arrival of the ``warmup``-th terminal message at a monitor node
   in this process and ends when the learner's ``/diagnostics`` say that it has taken in
   every learnable episode of the next ``episodes`` (so the rate counts episodes played
   *and* learned from); ``cells_episodes_per_s`` is the rate of terminal messages alone.
   ``ratio_graph_to_in_process`` = graph / in-process, one cell (target >= 0.9).
b. **Camera-to-grasp latency**: the monitor's receive time of ``episode/state`` to its
   receive time of the ``grasp_command`` with the same stamp (DDS reception timestamps,
   one clock), median and p95 over the timed episodes whose grasp the CNN chose. The
   episodes right after a failed grasp (the paper's rule grasps at random there, no CNN
   pass) are reported apart, as ``camera_to_grasp_exploring``. Episodes whose state the planner
   held back for new weights (a swap at that cell between the two) are reported apart,
   as ``camera_to_grasp_held_for_weights``: that wait is the learner's update.
c. **Weights publish-to-swap latency** (``weights_to_swap``): the monitor's receive time
   of ``/weights`` of iteration i to its receive time of
   ``<cell>/grasp_planner/weights_iteration`` = i (``std_msgs/UInt32``, latched,
   published by the planner right after it swapped the weights in); median and p95 over
   the updates seen (iterations >= 1, every cell). ``weights_publish_to_swap`` measures
   from the ``/weights`` source timestamp (the learner's publish call) instead.
d. **Scale**: two cells (``/cell0``, ``/cell1``: a sim_bridge + grasp_planner + perturber
   each, seeds ``seed`` and ``seed + 1``) feeding one learner; total episodes/s, the gain
   over one cell, and each cell's counts from its bridge's ``/diagnostics`` and the
   learner's ``<cell>/episode/learned`` acknowledgements (contract C3).
e. **Free run** (``--free-seconds``): one cell at its full rate (no ``sync_weights``, no
   pacing), timed from its first complete episode (``first_episode_s`` after bring-up;
   the rate counts the episodes that ended in the window after it) — the episodes the
   learner learned from per complete episode the cell ran (from the acknowledgements, or
   the learner's diagnostics ``observed`` while a learner sends none), and the peak RSS
   (``VmHWM`` in ``/proc/<pid>/status``) of each of the 4 node processes and of all of
   them (target <= 1.2 GB).
f. **Paced run** (``--paced-seconds``): the same cell at full rate, but its bridge waits
   for the learner's acknowledgements (``pace_to_learner:=true``, contract C3): the
   episodes learned per episode run (from the acks; 1.00 when pacing works) and the
   cell's rate when the learner sets the pace.

All counts come from the one monitor, ``mixadv_ros.tools.monitor`` (``/diagnostics`` and
the acknowledgements), never from log lines. At the end the headline figures are printed,
each with the command line that reproduces them.

Timings depend on the machine and on what else runs on it: quote them from a quiet one.
Every process runs with DDS on loopback in a domain of its own (``--domain-id``, default
the environment's ``ROS_DOMAIN_ID`` or a random one in 5..95).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import signal
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mixadv_ros.tools.monitor import LEARNER_NAME, GraphMonitor, MonitorError

log = logging.getLogger(__name__)

TARGET_RATIO = 0.9  # graph episodes/s over in-process episodes/s


@dataclass(frozen=True)
class GraphBenchmarkConfig:
    """What the benchmark runs; every field is a command-line option."""

    episodes: int = field(default=80, metadata={
        "help": "timed episodes per configuration (in-process, 1 cell, 2 cells)"})
    warmup: int = field(default=10, metadata={
        "help": "episodes before the timing starts (process start, first calls)"})
    object: str = field(default="bar", metadata={"help": "the object of every cell"})
    agent: str = field(default="mixed", metadata={
        "help": "second agent: random, adversarial, collaborative or mixed"})
    p_help: float = field(default=0.5, metadata={"help": "mixed agent: P(help)"})
    num_patches: int = field(default=128, metadata={"help": "Ng: patches per grasp"})
    candidates: str = field(default="sampled_dense", metadata={
        "help": "the planners' candidates: sampled (the paper's Ng patches one by one), "
                "sampled_dense (the same Ng centres on the net's grid, one dense pass) or "
                "dense (the planner node's parameter of that name)"})
    episodes_per_iteration: int = field(default=10, metadata={
        "help": "M: transitions per update of W"})
    updates_per_iteration: int = field(default=12, metadata={
        "help": "gradient steps per update"})
    unclassified_iterations: int = field(default=0, metadata={
        "help": "first iterations without force classification (0: the vote runs "
                "from the start, as in the mixed learner's steady state)"})
    seed: int = field(default=0, metadata={"help": "run seed (cell k of the graph: seed + k)"})
    initial_weights: str = field(default="", metadata={
        "help": "checkpoint of W for every run, e.g. a prior from make pretrain (its lift "
                "rate sets the episode mix); '' = a fresh net of the experiment's "
                "architecture"})
    in_process: bool = field(default=True, metadata={
        "help": "also time the in-process runner (measurement a's ratio)"})
    free_seconds: float = field(default=60.0, metadata={
        "help": "s of the free run: one cell at full rate (no sync_weights, no pacing), "
                "for episodes learned per episode run and the peak RSS of the nodes; "
                "0 = skip"})
    paced_seconds: float = field(default=30.0, metadata={
        "help": "s of the paced run: one cell at full rate whose bridge waits for the "
                "learner's acknowledgements (pace_to_learner), for episodes learned per "
                "episode run and the cell's paced rate; 0 = skip"})
    scale: bool = field(default=True, metadata={"help": "also run two cells (measurement d)"})
    sync_weights: bool = field(default=True, metadata={
        "help": "planners wait for the learner's weights of each iteration (the graph then "
                "does the in-process runner's work in its order, and no cell can run "
                "away from the learner); --no-sync-weights lets the cells run free"})
    startup_timeout: float = field(default=120.0, metadata={
        "help": "s for the nodes to come up"})
    stall_timeout: float = field(default=60.0, metadata={
        "help": "s without progress after which a configuration fails"})
    domain_id: int = field(default=0, metadata={
        "help": "ROS_DOMAIN_ID of every process (0: the environment's, or random in 5..95)"})

    def __post_init__(self) -> None:
        from mixadv_ros.cell.objects import resolve_object
        from mixadv_ros.learning.agents import AGENT_KINDS

        for name, minimum in (("episodes", 1), ("warmup", 1), ("num_patches", 1),
                              ("episodes_per_iteration", 1), ("updates_per_iteration", 1),
                              ("unclassified_iterations", 0), ("seed", 0), ("domain_id", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"{name} must be an int >= {minimum}, got {value!r}")
        if self.candidates not in ("sampled", "sampled_dense", "dense"):
            raise ValueError(f"candidates must be sampled, sampled_dense or dense, got "
                             f"{self.candidates!r}")
        if self.agent not in AGENT_KINDS:
            raise ValueError(f"agent must be one of {AGENT_KINDS}, got {self.agent!r}")
        if not 0.0 <= self.p_help <= 1.0:
            raise ValueError(f"p_help must be in [0, 1], got {self.p_help}")
        if not (self.startup_timeout > 0 and self.stall_timeout > 0):
            raise ValueError("startup_timeout and stall_timeout must be > 0 s")
        for name in ("free_seconds", "paced_seconds"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.domain_id > 232:
            raise ValueError(f"domain_id must be in 1..232, got {self.domain_id}")
        resolve_object(self.object)


BenchmarkError = MonitorError  # a configuration did not come up or stopped making progress


def quantiles_ms(values_ns: list[int]) -> dict[str, float | int | None]:
    """Median and p95 (ms) of durations in ns, and how many there were."""
    if not values_ns:
        return {"median_ms": None, "p95_ms": None, "n": 0}
    ms = np.asarray(values_ns, dtype=float) / 1e6
    return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
            "n": len(ms)}


# ------------------------------------------------------------------------- the net
def write_initial_checkpoint(path: Path, seed: int) -> Path:
    """A fresh GraspNet of the experiment's architecture, as the common W of every run."""
    import torch

    from mixadv_ros.experiment.protocol import ExperimentConfig
    from mixadv_ros.learning.checkpoints import save_checkpoint
    from mixadv_ros.learning.grasp_net import GraspNet

    torch.manual_seed(seed)
    save_checkpoint(path, GraspNet(ExperimentConfig().net), iteration=0,
                    learner_kind="prior", seed=seed)
    return path


def learner_settings(config: GraphBenchmarkConfig, checkpoint: Path, state: Path,
                     cells: tuple[str, ...] = ("/cell0",)):
    """The learner node's settings; the in-process runner uses its ``learner_config()``
    so that both learn with the very same Algorithm 1 settings."""
    from mixadv_ros.nodes.learner import LearnerNodeConfig

    return LearnerNodeConfig(
        cells=cells, kind="mixed", episodes_per_iteration=config.episodes_per_iteration,
        unclassified_iterations=config.unclassified_iterations,
        updates_per_iteration=config.updates_per_iteration, seed=config.seed,
        initial_weights=str(checkpoint), checkpoint=str(state))


# ------------------------------------------------------------------------- in-process
def run_in_process(config: GraphBenchmarkConfig, checkpoint: Path, state: Path) -> dict:
    """Episodes/s of ``train_iteration`` loops in this process (one thread)."""
    from mixadv_ros.cell.cell import RobotCell
    from mixadv_ros.cell.objects import resolve_object
    from mixadv_ros.cell.settings import load_cell_settings
    from mixadv_ros.experiment.protocol import ExperimentConfig, train_iteration
    from mixadv_ros.learning.agents import make_agent
    from mixadv_ros.learning.algorithm import Learner
    from mixadv_ros.learning.checkpoints import load_checkpoint
    from mixadv_ros.learning.grasp_net import configure_cpu
    from mixadv_ros.learning.policy import GraspPolicy, GraspPolicyConfig
    from mixadv_ros.seeding import EpisodeStreams

    configure_cpu(1)  # as every node does
    cell_config, forces = load_cell_settings()
    cell = RobotCell(cell_config, render=True)
    net = load_checkpoint(checkpoint).build_net()
    learner = Learner(net, learner_settings(config, checkpoint, state).learner_config())
    policy = GraspPolicy(net, GraspPolicyConfig(num_patches=config.num_patches))
    act_ns: list[int] = []
    act = policy.act

    def timed_act(*args, **kwargs):
        start = time.perf_counter_ns()
        try:
            return act(*args, **kwargs)
        finally:
            act_ns.append(time.perf_counter_ns() - start)

    policy.act = timed_act
    agent = make_agent(config.agent, forces, config.p_help)
    streams = EpisodeStreams.from_seed(config.seed)
    protocol = ExperimentConfig(
        objects=(config.object,), iterations=max(100, config.unclassified_iterations),
        episodes_per_iteration=config.episodes_per_iteration,
        unclassified_iterations=config.unclassified_iterations,
        updates_per_iteration=config.updates_per_iteration, agent=config.agent,
        p_help=config.p_help, label_trials=0, num_patches=config.num_patches,
        seed=config.seed)
    scale = resolve_object(config.object).force_scale
    progress = {"episode": 0, "failed": False}

    def iteration() -> None:
        train_iteration(learner, cell, None, config.object, policy, agent, streams, protocol,
                        scale, [], progress)

    try:
        while progress["episode"] < config.warmup:
            iteration()
        first, updates, lifted = progress["episode"], learner.iteration, learner.stats.forces
        del act_ns[:]
        start = time.perf_counter()
        while progress["episode"] - first < config.episodes:
            iteration()
        seconds = time.perf_counter() - start
    finally:
        cell.close()
    episodes = progress["episode"] - first
    return {"episodes": episodes, "seconds": seconds, "episodes_per_s": episodes / seconds,
            "updates": learner.iteration - updates, "lifted": learner.stats.forces - lifted,
            "policy_act": quantiles_ms(act_ns)}


# ------------------------------------------------------------------------- the graph
def _node_names(cells: tuple[str, ...]) -> list[str]:
    names = [LEARNER_NAME]
    for cell in cells:
        names += [f"{cell}/{node}" for node in ("sim_bridge", "grasp_planner", "perturber")]
    return names


def _start_graph(group, config: GraphBenchmarkConfig, checkpoint: Path, state: Path,
                 namespaces: tuple[str, ...], sync_weights: bool, paced: bool = False):
    """Start the learner and every cell's nodes (bridges with autostart off; ``paced``:
    bridges with ``pace_to_learner``)."""
    learner = learner_settings(config, checkpoint, state, namespaces)
    learner_node = group.start("learner", "", {
        "cells": list(learner.cells), "kind": learner.kind,
        "episodes_per_iteration": learner.episodes_per_iteration,
        "unclassified_iterations": learner.unclassified_iterations,
        "updates_per_iteration": learner.updates_per_iteration,
        "seed": learner.seed, "initial_weights": learner.initial_weights,
        "checkpoint": learner.checkpoint})
    for k, cell in enumerate(namespaces):
        seed = config.seed + k
        group.start("grasp_planner", cell, {
            "seed": seed, "num_patches": config.num_patches, "candidates": config.candidates,
            "initial_weights": str(checkpoint), "sync_weights": sync_weights,
            # Each cell's share of M, rounded up: the cells together never wait
            # for more than the learner's next iteration (no deadlock).
            "episodes_per_iteration": -(-config.episodes_per_iteration // len(namespaces))})
        group.start("perturber", cell, {
            "mode": config.agent, "p_help": config.p_help, "seed": seed,
            "object": config.object})
        group.start("sim_bridge", cell, {
            "object": config.object, "seed": seed, "autostart": False,
            "pace_to_learner": paced})
    return learner_node


def _bring_up(monitor: GraphMonitor, group, config: GraphBenchmarkConfig,
              namespaces: tuple[str, ...]) -> float:
    """Wait for every node's diagnostics and the initial weights, then start the cells;
    returns the start-up time (s)."""
    started = time.monotonic()
    names = _node_names(namespaces)
    monitor.spin_until(lambda: all(n in monitor.diagnostics for n in names)
                       and 0 in monitor.weights_rx,
                       "diagnostics from every node and the initial /weights",
                       config.startup_timeout, group)
    monitor.spin(1.0)  # let the bridges match their readers
    startup = time.monotonic() - started
    for cell in namespaces:
        monitor.set_parameter(f"{cell}/sim_bridge", "autostart", True)
    return startup


def exploring_episodes(terminals) -> set[tuple[str, int]]:
    """(cell, key) of the episodes that follow a failed grasp of their cell: under the
    paper's exploration rule (``after_failure``) the planner grasps at random there, with
    no CNN pass, so their camera-to-grasp time is reported apart."""
    previous: dict[str, str] = {}
    found = set()
    for t in sorted(terminals, key=lambda t: (t.cell, t.key)):
        if previous.get(t.cell) == "episode/grasp_failed":
            found.add((t.cell, t.key))
        previous[t.cell] = t.topic
    return found


def peak_rss(group) -> dict[str, int | None]:
    """VmHWM (bytes) of every running node process of ``group``, by node name."""
    from mixadv_ros.tools.processes import peak_rss_bytes

    return {n.name: peak_rss_bytes(n.process.pid) for n in group.nodes if n.running()}


def run_graph(config: GraphBenchmarkConfig, checkpoint: Path, state: Path, cells: int,
              domain_id: int, log_dir: Path) -> dict:
    """Episodes/s, camera-to-grasp and weight-swap latencies of the graph with ``cells``
    cells feeding one learner."""
    from mixadv_ros.graph import contract
    from mixadv_ros.tools.processes import running_nodes

    namespaces = tuple(f"/cell{k}" for k in range(cells))
    with GraphMonitor(namespaces, domain_id, timing=True,
                      name="graph_benchmark_monitor") as monitor, \
            running_nodes(domain_id, log_dir) as group:
        _start_graph(group, config, checkpoint, state, namespaces, config.sync_weights)
        startup = _bring_up(monitor, group, config, namespaces)
        total = config.warmup + config.episodes
        monitor.spin_until(lambda: len(monitor.terminals) >= total, "terminal message",
                           config.stall_timeout, group, progress=lambda: len(monitor.terminals))
        arrived = sorted(monitor.terminals)  # by receive time, across the cells
        timed = arrived[config.warmup:total]
        learnable = sum(t.topic != contract.EPISODE_ABORTED for t in arrived[:total])
        monitor.spin_until(lambda: monitor.learner_taken() >= learnable, "learner progress",
                           config.stall_timeout, group, progress=monitor.learner_taken)
        monitor.spin(0.5)  # let the planners report their last swaps
        rss = peak_rss(group)
        codes = group.stop()

    start_ns = arrived[config.warmup - 1].received_ns
    cells_end_ns = timed[-1].received_ns
    end_ns = next(t for t, taken in monitor.learner_progress if taken >= learnable)
    seconds = (end_ns - start_ns) / 1e9
    timed_keys = {(t.cell, t.key) for t in timed}
    explored = exploring_episodes(monitor.terminals)
    latencies, held_back, exploring = [], [], []
    for k in timed_keys:
        if k in monitor.grasp_rx and k in monitor.state_rx:
            state_ns, grasp_ns = monitor.state_rx[k], monitor.grasp_rx[k]
            # A swap at this cell between s and its grasp: the planner held s back for
            # the new weights (sync_weights), which is the learner's time, not its own.
            waited = any(cell == k[0] and state_ns < t < grasp_ns
                         for (cell, _), t in monitor.swap_rx.items())
            # After a failed grasp the paper's rule grasps at random: no CNN pass.
            chosen = held_back if waited else exploring if k in explored else latencies
            chosen.append(grasp_ns - state_ns)
    swaps, from_publish = [], []
    for (_, iteration), swapped in monitor.swap_rx.items():
        if iteration >= 1 and iteration in monitor.weights_rx:
            received, source = monitor.weights_rx[iteration]
            swaps.append(swapped - received)
            if source:
                from_publish.append(swapped - source)
    per_cell = {cell: {"terminals": sum(t.cell == cell for t in monitor.terminals),
                       "learnable": sum(t.cell == cell and t.topic != contract.EPISODE_ABORTED
                                        for t in monitor.terminals),
                       "timed": sum(t.cell == cell for t in timed),
                       "bridge_diagnostics": monitor.cell_counts(cell),
                       "learner_acks": monitor.acks[cell]} for cell in namespaces}
    outcomes: dict[str, int] = {}
    for t in timed:
        name = t.topic.rsplit("/", 1)[-1]
        outcomes[name] = outcomes.get(name, 0) + 1
    diagnostics = monitor.diagnostics.get(LEARNER_NAME, {})
    return {
        "cells": list(namespaces), "episodes": len(timed), "seconds": seconds,
        "episodes_per_s": len(timed) / seconds,
        "cells_episodes_per_s": len(timed) / ((cells_end_ns - start_ns) / 1e9),
        "outcomes": outcomes,
        "lifted": outcomes.get("withstood", 0) + outcomes.get("snatched", 0),
        "per_cell": per_cell,
        "camera_to_grasp": quantiles_ms(latencies),
        "camera_to_grasp_held_for_weights": quantiles_ms(held_back),
        "camera_to_grasp_exploring": quantiles_ms(exploring),
        "weights_to_swap": quantiles_ms(swaps),
        "weights_publish_to_swap": quantiles_ms(from_publish),
        "weights_iterations_seen": sorted(i for i in monitor.weights_rx if i >= 1),
        "learner": {"observed": diagnostics.get("observed"),
                    "iteration": diagnostics.get("iteration")},
        "peak_rss_bytes": rss, "peak_rss_total_bytes": sum(v or 0 for v in rss.values()),
        "startup_s": startup, "exit_codes": codes, "logs": str(log_dir),
    }


def learned_per_episode_run(terminals: dict[str, int], acks: dict[str, int],
                            observed: str | None = None) -> dict:
    """Episodes learned per complete episode run, from the learner's acknowledgements.

    Parameters
    ----------
    terminals
        Terminal messages the cell sent, by topic's last part (``grasp_failed``,
        ``withstood``, ``snatched``, ``aborted``); the first three are complete episodes.
    acks
        The learner's ``episode/learned`` acknowledgements of that cell: ``learned`` and
        ``dropped`` counts.
    observed
        The learner's diagnostics ``observed``, used only while it sends no acks.
    """
    learnable = sum(terminals.get(name, 0) for name in ("grasp_failed", "withstood", "snatched"))
    from_acks = sum(acks.values()) > 0
    learned = acks.get("learned", 0) if from_acks else _as_int(observed)
    return {"learnable": learnable, "learned": learned,
            "learned_source": "episode/learned acks" if from_acks
            else "learner diagnostics 'observed'",
            "learned_per_episode_run": learned / max(1, learnable)}


def run_free(config: GraphBenchmarkConfig, checkpoint: Path, state: Path, domain_id: int,
             log_dir: Path, paced: bool = False) -> dict:
    """One cell at its full rate (no ``sync_weights``) for ``free_seconds``, or with its
    bridge paced to the learner (``pace_to_learner``) for ``paced_seconds``: how many of
    the episodes the cell ran the learner learned from, and the peak RSS of every node
    process."""
    from mixadv_ros.graph import contract
    from mixadv_ros.tools.processes import running_nodes

    namespaces = ("/cell0",)
    seconds = config.paced_seconds if paced else config.free_seconds
    with GraphMonitor(namespaces, domain_id, timing=True,
                      name="graph_benchmark_paced" if paced else "graph_benchmark_free"
                      ) as monitor, running_nodes(domain_id, log_dir) as group:
        _start_graph(group, config, checkpoint, state, namespaces, sync_weights=False,
                     paced=paced)
        startup = _bring_up(monitor, group, config, namespaces)
        # The window opens at the cell's first complete episode: its first grasp, render
        # and CNN pass warm up, and on a loaded machine that alone can take a short
        # window's length, so a fixed clock from bring-up could see no episode at all.
        opened = time.monotonic()
        monitor.spin_until(lambda: any(t.topic != contract.EPISODE_ABORTED
                                       for t in monitor.terminals),
                           "first complete episode of the "
                           f"{'paced' if paced else 'free'} run", config.stall_timeout, group)
        first_episode_s = time.monotonic() - opened
        before = len(monitor.terminals)
        deadline = time.monotonic() + seconds
        monitor.spin_until(lambda: time.monotonic() >= deadline,
                           f"end of the {'paced' if paced else 'free'} run",
                           seconds + 10.0, group)
        bridges = [n for n in group.nodes if n.node == "sim_bridge"]
        rss = peak_rss(group)  # the bridge's too, before it stops
        group.stop(bridges)  # no new episodes; the learner works off what it has
        monitor.spin(1.0)  # the last terminals on their way
        # What the cell ran: every terminal message received (the bridge's 1 Hz
        # diagnostics lag behind, and it ran on until it was stopped).
        ran = {"episodes": len(monitor.terminals), **{
            topic.rsplit("/", 1)[-1]: sum(t.topic == topic for t in monitor.terminals)
            for topic in contract.TERMINAL_TOPICS}}
        bridge = monitor.cell_counts("/cell0")
        last, settle = monitor.learner_taken(), time.monotonic() + config.stall_timeout
        while time.monotonic() < settle:
            monitor.spin(3.0)
            if monitor.learner_taken() == last:
                break
            last = monitor.learner_taken()
        # VmHWM only grows: the later reading of the nodes still running is their peak.
        rss.update({k: v for k, v in peak_rss(group).items() if v is not None})
        learner = dict(monitor.diagnostics.get(LEARNER_NAME, {}))
        acks = dict(monitor.acks["/cell0"])
        reasons = dict(monitor.drop_reasons)
        codes = group.stop()
    return {
        "seconds": seconds, "paced": paced, "episodes_run": ran["episodes"], "terminals": ran,
        "bridge_diagnostics": bridge,
        **learned_per_episode_run(ran, acks, learner.get("observed")),
        "cell_episodes_per_s": (ran["episodes"] - before) / seconds,
        "first_episode_s": first_episode_s,
        "learner_diagnostics": learner, "acks": acks, "drop_reasons": reasons,
        "peak_rss_bytes": rss, "peak_rss_total_bytes": sum(v or 0 for v in rss.values()),
        "startup_s": startup, "exit_codes": codes, "logs": str(log_dir),
    }


def _as_int(value: str | None) -> int:
    try:
        return int(value or 0)
    except ValueError:
        return 0


# ------------------------------------------------------------------------- command
def run(config: GraphBenchmarkConfig, out: Path, command: str = "") -> dict:
    """All measurements; writes ``<out>/graph_benchmark.json`` and returns its content.
    ``command``: the command line that reproduces them (printed beside each figure)."""
    from mixadv_ros.tools.processes import pick_domain_id

    domain_id = config.domain_id or pick_domain_id()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ.setdefault("MUJOCO_GL", "egl")  # for the node processes (and mujoco here,
    out.mkdir(parents=True, exist_ok=True)      # if not imported yet)
    results: dict = {"config": dataclasses.asdict(config), "cpu_cores": os.cpu_count(),
                     "domain_id": domain_id, "command": command,
                     "load_average_at_start": list(os.getloadavg())}
    with tempfile.TemporaryDirectory(prefix="graph_benchmark_") as tmp:
        tmp_dir = Path(tmp)
        if config.initial_weights:
            checkpoint = Path(config.initial_weights).expanduser().resolve()
        else:
            checkpoint = write_initial_checkpoint(tmp_dir / "initial.safetensors", config.seed)

        if config.in_process:
            log.info("in-process: %d warm-up + %d timed episodes of train_iteration",
                     config.warmup, config.episodes)
            r = results["in_process"] = run_in_process(
                config, checkpoint, tmp_dir / "in_process" / "learner.safetensors")
            log.info("in-process: %.2f episodes/s (%d episodes, %d lifted, in %.1f s, %d "
                     "updates; policy.act median %.1f ms)", r["episodes_per_s"],
                     r["episodes"], r["lifted"], r["seconds"], r["updates"],
                     r["policy_act"]["median_ms"])

        configurations = [(1, "graph_1cell")] + ([(2, "graph_2cells")] if config.scale else [])
        for cells, name in configurations:
            log.info("%s: starting %d node processes (domain %d)", name, 1 + 3 * cells,
                     domain_id)
            r = results[name] = run_graph(config, checkpoint,
                                          tmp_dir / name / "learner.safetensors", cells,
                                          domain_id, out / "graph_logs" / name)
            log.info("%s: %.2f episodes/s through the graph (cells alone %.2f/s; %d episodes, "
                     "%d lifted, in %.1f s; nodes up in %.1f s)", name, r["episodes_per_s"],
                     r["cells_episodes_per_s"], r["episodes"], r["lifted"], r["seconds"],
                     r["startup_s"])
            c, w = r["camera_to_grasp"], r["weights_to_swap"]
            log.info("%s: camera-to-grasp median %.1f ms, p95 %.1f ms (n %d); /weights-to-swap "
                     "median %s ms (n %d); learner acks per cell %s", name,
                     c["median_ms"] or float("nan"), c["p95_ms"] or float("nan"), c["n"],
                     "n/a" if w["median_ms"] is None else f"{w['median_ms']:.1f}", w["n"],
                     {k: v["learner_acks"] for k, v in r["per_cell"].items()})
        if config.free_seconds > 0:
            log.info("free run: one cell at full rate for %g s", config.free_seconds)
            r = results["graph_free"] = run_free(config, checkpoint,
                                                 tmp_dir / "free" / "learner.safetensors",
                                                 domain_id, out / "graph_logs" / "graph_free")
            log.info("free run: %d episodes run (%.2f/s), %d learned (%s): %.2f learned per "
                     "episode run", r["episodes_run"], r["cell_episodes_per_s"], r["learned"],
                     r["learned_source"], r["learned_per_episode_run"])
        if config.paced_seconds > 0:
            log.info("paced run: one cell paced to the learner for %g s", config.paced_seconds)
            r = results["graph_paced"] = run_free(
                config, checkpoint, tmp_dir / "paced" / "learner.safetensors", domain_id,
                out / "graph_logs" / "graph_paced", paced=True)
            log.info("paced run: %d episodes run (%.2f/s), %d learned (%s): %.2f learned per "
                     "episode run", r["episodes_run"], r["cell_episodes_per_s"], r["learned"],
                     r["learned_source"], r["learned_per_episode_run"])

    if config.in_process:
        ratio = (results["graph_1cell"]["episodes_per_s"]
                 / results["in_process"]["episodes_per_s"])
        results["ratio_graph_to_in_process"] = ratio
        results["target_ratio"] = TARGET_RATIO
        results["target_met"] = ratio >= TARGET_RATIO
        log.info("graph / in-process: %.2f (target >= %.2f)", ratio, TARGET_RATIO)
    if config.scale:
        two = results["graph_2cells"]
        gain = two["episodes_per_s"] / results["graph_1cell"]["episodes_per_s"]
        results["scale_gain_2_vs_1"] = gain
        results["learner_fed_by_both_cells"] = all(
            int(two["learner"]["iteration"] or 0) * config.episodes_per_iteration
            > c["learnable"] for c in two["per_cell"].values())
        log.info("2 cells / 1 cell: %.2f x", gain)
    results["load_average_at_end"] = list(os.getloadavg())
    results["figures"] = figures(results)
    (out / "graph_benchmark.json").write_text(json.dumps(results, indent=2))
    return results


RSS_TARGET_BYTES = 1.2e9  # issue 8: the 4 node processes of one cell's graph


def figures(results: dict) -> list[tuple[str, str]]:
    """The benchmark's headline figures as (name, value) lines."""
    lines = []
    one = results.get("graph_1cell")
    if one:
        c = one["camera_to_grasp"]
        if c["n"]:
            lines.append((f"graph camera-to-grasp, 1 cell, CNN, {results['config']['candidates']}"
                          " (median / p95)",
                          f"{c['median_ms']:.1f} ms / {c['p95_ms']:.1f} ms (n {c['n']})"))
        e = one.get("camera_to_grasp_exploring", {"n": 0})
        if e["n"]:
            lines.append(("graph camera-to-grasp, 1 cell, random after a failure",
                          f"{e['median_ms']:.1f} ms / {e['p95_ms']:.1f} ms (n {e['n']})"))
        lines.append(("graph episodes/s, 1 cell, sync_weights (played and learned)",
                      f"{one['episodes_per_s']:.2f}"))
    if "in_process" in results and one:
        lines.append(("graph / in-process episodes/s",
                      f"{results['ratio_graph_to_in_process']:.2f}"))
    if "scale_gain_2_vs_1" in results:
        lines.append(("2 cells / 1 cell episodes/s", f"{results['scale_gain_2_vs_1']:.2f}"))
    free = results.get("graph_free")
    if free:
        lines.append((f"episodes learned per episode run, 1 cell at full rate "
                      f"({free['seconds']:g} s)",
                      f"{free['learned_per_episode_run']:.2f} ({free['learned']} of "
                      f"{free['learnable']} complete episodes; {free['cell_episodes_per_s']:.2f}"
                      f" episodes/s; {free['learned_source']})"))
    paced = results.get("graph_paced")
    if paced:
        lines.append((f"episodes learned per episode run, 1 cell paced to the learner "
                      f"({paced['seconds']:g} s)",
                      f"{paced['learned_per_episode_run']:.2f} ({paced['learned']} of "
                      f"{paced['learnable']} complete episodes; {paced['learned_source']})"))
        lines.append(("cell episodes/s, 1 cell paced to the learner (pace_to_learner)",
                      f"{paced['cell_episodes_per_s']:.2f}"))
    rss_run = free or paced or one
    if rss_run:
        for name, value in sorted(rss_run["peak_rss_bytes"].items()):
            lines.append((f"peak RSS {name}",
                          "n/a" if value is None else f"{value / 1e9:.2f} GB"))
        total = rss_run["peak_rss_total_bytes"]
        lines.append((f"peak RSS of the {len(rss_run['peak_rss_bytes'])} node processes",
                      f"{total / 1e9:.2f} GB (target <= {RSS_TARGET_BYTES / 1e9:.1f} GB: "
                      f"{'met' if total <= RSS_TARGET_BYTES else 'missed'})"))
    return lines


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    for f in dataclasses.fields(GraphBenchmarkConfig):
        option = "--" + f.name.replace("_", "-")
        if f.type in (bool, "bool"):
            parser.add_argument(option, action=argparse.BooleanOptionalAction, default=f.default,
                                help=f.metadata["help"])
        else:
            kind = {"int": int, "float": float, "str": str}.get(f.type, f.type)
            parser.add_argument(option, type=kind, default=f.default, help=f.metadata["help"])
    parser.add_argument("--out", type=Path, default=Path("out/bench"),
                        help="folder of graph_benchmark.json and graph_logs/")
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco
    args = _parser().parse_args(argv)
    out = args.out
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(GraphBenchmarkConfig)}
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    logging.getLogger("OpenGL").setLevel(logging.WARNING)  # its import notes are noise
    try:
        config = GraphBenchmarkConfig(**values)
    except ValueError as error:
        log.error("graph_benchmark: %s", error)
        return 2
    if config.initial_weights:
        from mixadv_ros.learning.checkpoints import CheckpointError, load_checkpoint

        try:
            # refused before anything starts
            load_checkpoint(Path(config.initial_weights).expanduser())
        except CheckpointError as error:
            # One line, as the nodes answer bad weights; never a traceback.
            print(f"graph_benchmark: error: --initial-weights: {error}",  # noqa: T201
                  file=sys.stderr)
            return 1
    out.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(out / "graph_benchmark.log", mode="w")
    handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
    logging.getLogger().addHandler(handler)
    # SIGTERM unwinds like Ctrl-C, so that every node process is stopped on the way out.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    command = " ".join(["python -m mixadv_ros.tools.graph_benchmark",
                        *(sys.argv[1:] if argv is None else argv)])
    try:
        results = run(config, out, command)
    except BenchmarkError as error:
        log.error("benchmark failed: %s (node logs under %s)", error, out / "graph_logs")
        return 1
    width = max(len(name) for name, _ in results["figures"])
    print(f"\nGraph benchmark (reproduce: {command}; "  # noqa: T201 - the result
          f"load average {results['load_average_at_start'][0]:.1f} at start):")
    for name, value in results["figures"]:
        print(f"  {name:<{width}}  {value}")  # noqa: T201
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
