"""Benchmark of the node graph against the in-process runner, on this machine.

    python -m mixadv_ros.tools.graph_benchmark --episodes 80 --out out/bench

Four measurements, written to ``<out>/graph_benchmark.json`` (and logged), with every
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
   one clock), median and p95 over the timed episodes. Episodes whose state the planner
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
   over one cell, and the transitions the learner took from each cell (its log names
   the cell of every transition).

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
import re
import signal
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

log = logging.getLogger(__name__)

LEARNER_NAME = "/learner"
TARGET_RATIO = 0.9  # graph episodes/s over in-process episodes/s
_TRANSITION_LINE = re.compile(r"\]: (/\S+) episode \d+\.\d+ \(transition \d+\)")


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
        if self.agent not in AGENT_KINDS:
            raise ValueError(f"agent must be one of {AGENT_KINDS}, got {self.agent!r}")
        if not 0.0 <= self.p_help <= 1.0:
            raise ValueError(f"p_help must be in [0, 1], got {self.p_help}")
        if not (self.startup_timeout > 0 and self.stall_timeout > 0):
            raise ValueError("startup_timeout and stall_timeout must be > 0 s")
        if self.domain_id > 232:
            raise ValueError(f"domain_id must be in 1..232, got {self.domain_id}")
        resolve_object(self.object)
        if self.initial_weights and not Path(self.initial_weights).expanduser().is_file():
            raise ValueError(f"initial_weights {self.initial_weights!r} is not a file")


class BenchmarkError(RuntimeError):
    """A configuration did not come up or stopped making progress."""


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
    import torch

    from mixadv_ros.cell.cell import RobotCell
    from mixadv_ros.cell.objects import resolve_object
    from mixadv_ros.cell.settings import load_cell_settings
    from mixadv_ros.experiment.protocol import ExperimentConfig, train_iteration
    from mixadv_ros.learning.agents import make_agent
    from mixadv_ros.learning.algorithm import Learner
    from mixadv_ros.learning.checkpoints import load_checkpoint
    from mixadv_ros.learning.policy import GraspPolicy, GraspPolicyConfig
    from mixadv_ros.seeding import EpisodeStreams

    torch.set_num_threads(1)  # as every node does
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
class Terminal(NamedTuple):
    received_ns: int
    cell: str
    topic: str
    key: int


def _received_ns(info) -> int:
    """The DDS reception time of a message (system clock, ns), or now."""
    stamp = info.get("received_timestamp") if isinstance(info, dict) else None
    return int(stamp) if stamp else time.time_ns()


def _make_monitor(context, cells: tuple[str, ...]):
    """The monitor node (built here so that rclpy is imported only when a graph runs)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rclpy.node import Node
    from sensor_msgs.msg import Image
    from std_msgs.msg import Header, UInt8MultiArray, UInt32

    from mixadv_ros.graph import contract
    from mixadv_ros.nodes.grasp_planner import WEIGHTS_ITERATION
    from mixadv_ros.nodes.learner import weights_iteration

    iteration_topic = "grasp_planner/" + WEIGHTS_ITERATION.removeprefix("~/")

    class GraphMonitor(Node):
        """Receive times of the episode topics, weights and swaps of every cell."""

        def __init__(self) -> None:
            super().__init__("graph_benchmark_monitor", context=context)
            self.cells = cells
            self.state_rx: dict[tuple[str, int], int] = {}
            self.grasp_rx: dict[tuple[str, int], int] = {}
            self.terminals: list[Terminal] = []
            self.weights_rx: dict[int, tuple[int, int]] = {}  # iteration: received, source
            self.swap_rx: dict[tuple[str, int], int] = {}  # (cell, iteration): received
            self.learner_progress: list[tuple[int, int]] = []  # received, episodes taken in
            self.diagnostics: dict[str, dict[str, str]] = {}
            episode = contract.EPISODE_QOS
            for cell in cells:
                self.create_subscription(Image, f"{cell}/{contract.EPISODE_STATE}",
                                         self._stamped(self.state_rx, cell), episode)
                self.create_subscription(PoseStamped, f"{cell}/{contract.GRASP_COMMAND}",
                                         self._stamped(self.grasp_rx, cell), episode)
                for topic in contract.TERMINAL_TOPICS:
                    self.create_subscription(Header, f"{cell}/{topic}",
                                             self._terminal(cell, topic), episode)
                self.create_subscription(UInt32, f"{cell}/{iteration_topic}",
                                         self._swapped(cell), contract.LATCHED_QOS)
            self.create_subscription(UInt8MultiArray, contract.WEIGHTS, self._on_weights,
                                     contract.LATCHED_QOS)
            self.create_subscription(DiagnosticArray, contract.DIAGNOSTICS,
                                     self._on_diagnostics, 50)

        @staticmethod
        def _stamped(table: dict, cell: str) -> Callable:
            def on_message(msg, info) -> None:
                table.setdefault((cell, contract.episode_key(msg.header.stamp)),
                                 _received_ns(info))
            return on_message

        def _terminal(self, cell: str, topic: str) -> Callable:
            def on_message(msg, info) -> None:
                self.terminals.append(Terminal(_received_ns(info), cell, topic,
                                               contract.episode_key(msg.stamp)))
            return on_message

        def _swapped(self, cell: str) -> Callable:
            def on_message(msg, info) -> None:
                self.swap_rx.setdefault((cell, int(msg.data)), _received_ns(info))
            return on_message

        def _on_weights(self, msg, info) -> None:
            iteration = weights_iteration(bytes(msg.data))
            if iteration is not None:
                source = info.get("source_timestamp", 0) if isinstance(info, dict) else 0
                self.weights_rx.setdefault(iteration, (_received_ns(info), int(source)))

        def _on_diagnostics(self, msg, info) -> None:
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                self.diagnostics[status.name] = values
                if status.name == LEARNER_NAME:
                    taken = sum(int(values.get(k, "0") or 0) for k in (
                        "observed", "assembler_dropped_incomplete",
                        "assembler_dropped_malformed"))
                    self.learner_progress.append((_received_ns(info), taken))

        def learner_taken(self) -> int:
            return self.learner_progress[-1][1] if self.learner_progress else 0

        def enable_autostart(self, cell: str, executor, timeout: float) -> None:
            """Set the cell's ``autostart`` to true: its bridge starts episodes."""
            from rcl_interfaces.srv import SetParameters
            from rclpy.parameter import Parameter

            client = self.create_client(SetParameters, f"{cell}/sim_bridge/set_parameters")
            try:
                if not client.wait_for_service(timeout_sec=timeout):
                    raise BenchmarkError(f"{cell}/sim_bridge offers no set_parameters service")
                request = SetParameters.Request(parameters=[
                    Parameter("autostart", Parameter.Type.BOOL, True).to_parameter_msg()])
                future = client.call_async(request)
                executor.spin_until_future_complete(future, timeout_sec=timeout)
                if not future.done() or not future.result().results[0].successful:
                    raise BenchmarkError(f"{cell}/sim_bridge refused autostart:=true")
            finally:
                self.destroy_client(client)

    return GraphMonitor()


def _node_names(cells: tuple[str, ...]) -> list[str]:
    names = [LEARNER_NAME]
    for cell in cells:
        names += [f"{cell}/{node}" for node in ("sim_bridge", "grasp_planner", "perturber")]
    return names


def _spin_until(executor, condition: Callable[[], bool], group, what: str, timeout: float,
                progress: Callable[[], object] | None = None) -> None:
    """Spin until ``condition()``; fail after ``timeout`` s (without ``progress()``
    changing, when given), or as soon as a node has exited."""
    last = progress() if progress else None
    deadline = time.monotonic() + timeout
    while not condition():
        if progress is not None and (now := progress()) != last:
            last, deadline = now, time.monotonic() + timeout
        if time.monotonic() > deadline:
            raise BenchmarkError(f"no {what} within {timeout:g} s")
        dead = group.exited()
        if dead:
            raise BenchmarkError(
                "node(s) exited: " + ", ".join(
                    f"{n.name} (rc {n.process.returncode}, log {n.log_path})" for n in dead))
        executor.spin_once(timeout_sec=0.05)


def _learner_transitions_per_cell(log_path: Path | None) -> dict[str, int]:
    counts: dict[str, int] = {}
    if log_path is None or not log_path.exists():
        return counts
    for line in log_path.read_text(errors="replace").splitlines():
        match = _TRANSITION_LINE.search(line)
        if match:
            counts[match.group(1)] = counts.get(match.group(1), 0) + 1
    return counts


def run_graph(config: GraphBenchmarkConfig, checkpoint: Path, state: Path, cells: int,
              domain_id: int, log_dir: Path) -> dict:
    """Episodes/s, camera-to-grasp and weight-swap latencies of the graph with ``cells``
    cells feeding one learner."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from mixadv_ros.graph import contract
    from mixadv_ros.tools.processes import running_nodes

    namespaces = tuple(f"/cell{k}" for k in range(cells))
    learner = learner_settings(config, checkpoint, state, namespaces)
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    monitor = None
    try:
        monitor = _make_monitor(context, namespaces)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(monitor)
        with running_nodes(domain_id, log_dir) as group:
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
                    "seed": seed, "num_patches": config.num_patches,
                    "initial_weights": str(checkpoint), "sync_weights": config.sync_weights,
                    # Each cell's share of M, rounded up: the cells together never wait
                    # for more than the learner's next iteration (no deadlock).
                    "episodes_per_iteration": -(-config.episodes_per_iteration // cells)})
                group.start("perturber", cell, {
                    "mode": config.agent, "p_help": config.p_help, "seed": seed,
                    "object": config.object})
                group.start("sim_bridge", cell, {
                    "object": config.object, "seed": seed, "autostart": False})
            started = time.monotonic()
            names = _node_names(namespaces)
            _spin_until(executor, lambda: all(n in monitor.diagnostics for n in names)
                        and 0 in monitor.weights_rx, group,
                        "diagnostics from every node and the initial /weights",
                        config.startup_timeout)
            settle = time.monotonic() + 1.0  # let the bridges match their readers
            while time.monotonic() < settle:
                executor.spin_once(timeout_sec=0.05)
            startup = time.monotonic() - started
            for cell in namespaces:
                monitor.enable_autostart(cell, executor, 10.0)

            total = config.warmup + config.episodes
            _spin_until(executor, lambda: len(monitor.terminals) >= total, group,
                        "terminal message", config.stall_timeout,
                        progress=lambda: len(monitor.terminals))
            arrived = sorted(monitor.terminals)  # by receive time, across the cells
            timed = arrived[config.warmup:total]
            learnable = sum(t.topic != contract.EPISODE_ABORTED for t in arrived[:total])
            _spin_until(executor, lambda: monitor.learner_taken() >= learnable, group,
                        "learner progress", config.stall_timeout,
                        progress=monitor.learner_taken)
            # Let the planners report their last swaps before everything stops.
            settle = time.monotonic() + 0.5
            while time.monotonic() < settle:
                executor.spin_once(timeout_sec=0.05)
            codes = group.stop()
            learner_log = learner_node.log_path
    finally:
        if monitor is not None:
            monitor.destroy_node()
        rclpy.try_shutdown(context=context)

    start_ns = arrived[config.warmup - 1].received_ns
    cells_end_ns = timed[-1].received_ns
    end_ns = next(t for t, taken in monitor.learner_progress if taken >= learnable)
    seconds = (end_ns - start_ns) / 1e9
    timed_keys = {(t.cell, t.key) for t in timed}
    latencies, held_back = [], []
    for k in timed_keys:
        if k in monitor.grasp_rx and k in monitor.state_rx:
            state_ns, grasp_ns = monitor.state_rx[k], monitor.grasp_rx[k]
            # A swap at this cell between s and its grasp: the planner held s back for
            # the new weights (sync_weights), which is the learner's time, not its own.
            waited = any(cell == k[0] and state_ns < t < grasp_ns
                         for (cell, _), t in monitor.swap_rx.items())
            (held_back if waited else latencies).append(grasp_ns - state_ns)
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
                       "timed": sum(t.cell == cell for t in timed)} for cell in namespaces}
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
        "weights_to_swap": quantiles_ms(swaps),
        "weights_publish_to_swap": quantiles_ms(from_publish),
        "weights_iterations_seen": sorted(i for i in monitor.weights_rx if i >= 1),
        "learner": {"observed": diagnostics.get("observed"),
                    "iteration": diagnostics.get("iteration"),
                    "transitions_per_cell": _learner_transitions_per_cell(learner_log)},
        "startup_s": startup, "exit_codes": codes, "logs": str(log_dir),
    }


# ------------------------------------------------------------------------- command
def run(config: GraphBenchmarkConfig, out: Path) -> dict:
    """All measurements; writes ``<out>/graph_benchmark.json`` and returns its content."""
    from mixadv_ros.tools.processes import pick_domain_id

    domain_id = config.domain_id or pick_domain_id()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    os.environ.setdefault("MUJOCO_GL", "egl")  # for the node processes (and mujoco here,
    out.mkdir(parents=True, exist_ok=True)      # if not imported yet)
    results: dict = {"config": dataclasses.asdict(config), "cpu_cores": os.cpu_count(),
                     "domain_id": domain_id,
                     "load_average_at_start": list(os.getloadavg())}
    with tempfile.TemporaryDirectory(prefix="graph_benchmark_") as tmp:
        tmp_dir = Path(tmp)
        if config.initial_weights:
            checkpoint = Path(config.initial_weights).expanduser().resolve()
        else:
            checkpoint = write_initial_checkpoint(tmp_dir / "initial.safetensors", config.seed)

        log.info("in-process: %d warm-up + %d timed episodes of train_iteration",
                 config.warmup, config.episodes)
        r = results["in_process"] = run_in_process(config, checkpoint,
                                                   tmp_dir / "in_process" / "learner.safetensors")
        log.info("in-process: %.2f episodes/s (%d episodes, %d lifted, in %.1f s, %d updates; "
                 "policy.act median %.1f ms)", r["episodes_per_s"], r["episodes"], r["lifted"],
                 r["seconds"], r["updates"], r["policy_act"]["median_ms"])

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
                     "median %s ms (n %d); learner transitions per cell %s", name,
                     c["median_ms"] or float("nan"), c["p95_ms"] or float("nan"), c["n"],
                     "n/a" if w["median_ms"] is None else f"{w['median_ms']:.1f}", w["n"],
                     r["learner"]["transitions_per_cell"])

    ratio = results["graph_1cell"]["episodes_per_s"] / results["in_process"]["episodes_per_s"]
    results["ratio_graph_to_in_process"] = ratio
    results["target_ratio"] = TARGET_RATIO
    results["target_met"] = ratio >= TARGET_RATIO
    log.info("graph / in-process: %.2f (target >= %.2f)", ratio, TARGET_RATIO)
    if config.scale:
        two = results["graph_2cells"]
        gain = two["episodes_per_s"] / results["graph_1cell"]["episodes_per_s"]
        transitions = two["learner"]["transitions_per_cell"]
        results["scale_gain_2_vs_1"] = gain
        results["learner_fed_by_both_cells"] = all(
            transitions.get(cell, 0) > 0 for cell in two["cells"])
        log.info("2 cells / 1 cell: %.2f x; the learner took transitions from %s", gain,
                 transitions)
    results["load_average_at_end"] = list(os.getloadavg())
    (out / "graph_benchmark.json").write_text(json.dumps(results, indent=2))
    return results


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
    try:
        config = GraphBenchmarkConfig(**values)
    except ValueError as error:
        log.error("%s", error)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    handler = logging.FileHandler(out / "graph_benchmark.log", mode="w")
    handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
    logging.getLogger().addHandler(handler)
    # SIGTERM unwinds like Ctrl-C, so that every node process is stopped on the way out.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(128 + signal.SIGTERM))
    try:
        run(config, out)
    except BenchmarkError as error:
        log.error("benchmark failed: %s (node logs under %s)", error, out / "graph_logs")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
