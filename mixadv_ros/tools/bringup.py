"""The main job: the whole node graph as separate processes on localhost.

1. The R^R prior for the object (in-process, ``experiment.pretrain``), unless given.
2. The graph: a learner, a recorder, and per cell a sim_bridge, a grasp_planner and a
   perturber (mixed adversarial/collaborative by default), each its own process with
   DDS on loopback; mixed training for ``--minutes``, with progress lines.
3. An evaluation of the prior and of the trained weights with the paper's tests
   (greedy, no updates, random forces), printed as a table and written with plots and
   the bag into the output folder.

There is no ``launch`` package on PyPI, so this module is the launch file, over the
process helpers of ``mixadv_ros.tools.processes``. ``python -m mixadv_ros.tools.bringup
--help``.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from mixadv_ros.tools.processes import pick_domain_id, running_nodes

log = logging.getLogger("bringup")


@dataclass(frozen=True)
class BringupConfig:
    """What ``make run`` runs; every field is a command-line option."""

    object: str = "bar"
    minutes: float = 3.0  # of training through the graph
    cells: int = 1  # namespaced cells (/cell0, /cell1, ...) feeding the one learner
    agent: str = "mixed"  # the perturber's mode during training
    p_help: float = 0.5
    kind: str = "mixed"  # the learner: mixed (force classification) or baseline
    episodes_per_iteration: int = 10
    unclassified_iterations: int = 10
    prior: str = ""  # a prior checkpoint; "" = pretrain one first
    prior_episodes: int = 400
    prior_updates: int = 300
    tests: int = 2
    test_episodes: int = 49
    seed: int = 0
    out: Path = field(default_factory=lambda: Path("out/run"))

    def __post_init__(self) -> None:
        from mixadv_ros.cell.objects import resolve_object
        from mixadv_ros.learning.agents import AGENT_KINDS
        from mixadv_ros.learning.algorithm import LEARNER_KINDS

        resolve_object(self.object)
        if self.agent not in (*AGENT_KINDS, "teleop"):
            raise ValueError(f"unknown agent {self.agent!r}")
        if self.kind not in LEARNER_KINDS:
            raise ValueError(f"unknown learner kind {self.kind!r}")
        if not (self.minutes > 0 and self.cells >= 1 and self.tests >= 1):
            raise ValueError("minutes, cells and tests must be positive")


class Monitor:
    """Counts the episodes' terminal messages of every cell and the weights iterations."""

    def __init__(self, cells: list[str]) -> None:
        import rclpy
        from rclpy.context import Context
        from std_msgs.msg import Header, UInt8MultiArray

        from mixadv_ros.graph import contract

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("bringup_monitor", context=self.context)
        self.counts = {t: 0 for t in contract.TERMINAL_TOPICS}
        self.outcomes: list[str] = []
        self.iteration: int | None = None
        for cell in cells:
            for topic in contract.TERMINAL_TOPICS:
                self.node.create_subscription(
                    Header, f"{cell}/{topic}", lambda _m, t=topic: self._terminal(t),
                    contract.EPISODE_QOS)
        self.node.create_subscription(UInt8MultiArray, contract.WEIGHTS, self._weights,
                                      contract.LATCHED_QOS)
        from rclpy.executors import SingleThreadedExecutor

        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _terminal(self, topic: str) -> None:
        self.counts[topic] += 1
        self.outcomes.append(topic.rsplit("/", 1)[-1])

    def _weights(self, msg) -> None:
        from mixadv_ros.learning.checkpoints import CheckpointError, blob_iteration

        try:
            self.iteration = blob_iteration(bytes(msg.data))
        except CheckpointError as exc:
            log.warning("weights message refused: %s", exc)

    def spin(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.1)

    def summary(self, last: int = 100) -> str:
        recent = self.outcomes[-last:]
        lifted = sum(o in ("withstood", "snatched") for o in recent)
        held = sum(o == "withstood" for o in recent)
        return (f"{len(self.outcomes)} episodes, weights of iteration {self.iteration}; last "
                f"{len(recent)}: pre-success {lifted / max(1, len(recent)):.2f}, robust rate "
                f"{held / max(1, lifted):.2f}, aborted {recent.count('aborted')}")

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def evaluate_checkpoint(path: Path, config: BringupConfig, label: str):
    """The paper's tests on the weights in ``path`` (in-process, no updates)."""
    from mixadv_ros.cell.cell import RobotCell
    from mixadv_ros.cell.objects import resolve_object
    from mixadv_ros.experiment.protocol import ExperimentConfig, evaluate
    from mixadv_ros.learning.checkpoints import load_checkpoint

    net = load_checkpoint(path).build_net()
    cell = RobotCell(render=True)
    protocol = dataclasses.replace(ExperimentConfig(objects=(config.object,)),
                                   tests=config.tests, test_episodes=config.test_episodes)
    results = evaluate(net, cell, config.object, protocol,
                       resolve_object(config.object).force_scale, label, config.seed + 1000)
    cell.close()
    return results


def write_results(config: BringupConfig, before, after, monitor_line: str) -> str:
    """The results table (markdown), also written to ``results.md`` with a plot."""
    rows = ["| weights | test | pre-success | post-success | robust rate |",
            "|---|---|---|---|---|"]
    for label, results in (("prior (R^R only)", before), (f"trained ({config.kind})", after)):
        for r in results:
            rows.append(f"| {label} | {r.test} | {r.pre_success}/{r.episodes} | "
                        f"{r.post_success}/{r.episodes} | {r.robust_rate:.3f} |")
    table = "\n".join(rows)
    text = (f"# mixadv_ros run: {config.object}, {config.cells} cell(s), agent {config.agent}, "
            f"learner {config.kind}, {config.minutes:g} min\n\n{monitor_line}\n\n{table}\n")
    (config.out / "results.md").write_text(text)
    _plot(config, before, after)
    return table


def _plot(config: BringupConfig, before, after) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 3.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    names = ["pre-success rate", "post-success rate", "robust rate"]

    def means(results):
        return [sum(r.pre_success for r in results) / sum(r.episodes for r in results),
                sum(r.post_success for r in results) / sum(r.episodes for r in results),
                sum(r.robust_rate for r in results) / len(results)]

    xs = range(len(names))
    ax.bar([x - 0.2 for x in xs], means(before), 0.4, label="prior", color="0.6")
    ax.bar([x + 0.2 for x in xs], means(after), 0.4, label=f"trained ({config.kind})",
           color="tab:blue")
    ax.set_xticks(list(xs), names)
    ax.set_ylim(0, 1)
    ax.legend()
    ax.set_title(f"{config.object}: prior vs trained through the graph")
    fig.tight_layout()
    fig.savefig(config.out / "results.png", dpi=120)


def run(config: BringupConfig) -> int:
    from mixadv_ros.experiment.pretrain import pretrain

    out = config.out
    out.mkdir(parents=True, exist_ok=True)
    log_dir = out / "logs"
    log_dir.mkdir(exist_ok=True)
    domain_id = pick_domain_id()
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id))
    prior = Path(config.prior) if config.prior else out / "prior.safetensors"
    if not config.prior:
        log.info("1/3 the R^R prior: %d random grasps, %d updates", config.prior_episodes,
                 config.prior_updates)
        pretrain(config.object, config.prior_episodes, config.prior_updates, config.seed, prior)
    before = evaluate_checkpoint(prior, config, config.kind)

    checkpoint = out / "learner.safetensors"
    for stale in out.glob("learner.*"):
        stale.unlink()
    bag = out / "bag"
    if bag.exists():
        import shutil

        shutil.rmtree(bag)
    cells = [f"/cell{i}" for i in range(config.cells)]
    log.info("2/3 the graph (ROS_DOMAIN_ID=%s, localhost): learner, recorder, and %s; "
             "logs in %s", domain_id, ", ".join(cells), log_dir)
    monitor = Monitor(cells)
    try:
        with running_nodes(domain_id, log_dir) as group:
            learning = [
                group.start("learner", parameters={
                    "cells": cells, "kind": config.kind, "initial_weights": str(prior),
                    "checkpoint": str(checkpoint), "seed": config.seed,
                    "episodes_per_iteration": config.episodes_per_iteration,
                    "unclassified_iterations": config.unclassified_iterations,
                    # an episode that lost a message must not hold up the next for long
                    "assembly_timeout": 5.0}),
                group.start("recorder", parameters={
                    "cells": cells, "output": str(bag), "camera_stream": False}),
            ]
            # The learner subscribes before the cells start, so that it misses no episode.
            deadline = time.monotonic() + 60.0
            while monitor.iteration is None and time.monotonic() < deadline:
                monitor.spin(0.5)
            if monitor.iteration is None:
                raise RuntimeError(f"the learner published no weights within 60 s; see "
                                   f"{log_dir}")
            monitor.spin(2.0)
            for i, cell in enumerate(cells):
                # the planner, the learner and the recorder must all hear episode 0
                group.start("sim_bridge", cell, {
                    "object": config.object, "seed": config.seed + i, "min_subscribers": 3})
                # sync_weights: plan episode e with the weights of iteration e // M, as
                # Algorithm 1 does; it also keeps the cells from outrunning the learner.
                group.start("grasp_planner", cell, {
                    "initial_weights": str(prior), "seed": config.seed + i,
                    "sync_weights": True,
                    "episodes_per_iteration": config.episodes_per_iteration})
                group.start("perturber", cell, {
                    "mode": config.agent, "p_help": config.p_help, "object": config.object,
                    "seed": config.seed + i})
            deadline = time.monotonic() + 60.0 * config.minutes
            while time.monotonic() < deadline:
                monitor.spin(min(15.0, max(0.0, deadline - time.monotonic())))
                dead = [n.name for n in group.exited()]
                if dead:
                    raise RuntimeError(f"node(s) {dead} exited; see their logs in {log_dir}")
                log.info("training: %s", monitor.summary())
            line = monitor.summary(len(monitor.outcomes))
            # The cells first (no new episodes), then the learner and the recorder.
            group.stop([n for n in group.nodes if n not in learning])
            monitor.spin(1.0)
    finally:
        monitor.close()
    log.info("3/3 evaluation of the learner's weights (%d tests x %d episodes)", config.tests,
             config.test_episodes)
    after = evaluate_checkpoint(checkpoint, config, config.kind)
    table = write_results(config, before, after, line)
    print(f"\nTraining through the graph: {line}\n\n{table}\n\n"  # noqa: T201 - the result
          f"results: {out / 'results.md'}, {out / 'results.png'}; bag: {bag}; "
          f"checkpoint: {checkpoint}")
    return 0


def main(argv: list[str] | None = None) -> int:
    defaults = BringupConfig()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for f in dataclasses.fields(BringupConfig):
        value = getattr(defaults, f.name)
        parser.add_argument(f"--{f.name.replace('_', '-')}", default=value,
                            type=Path if f.name == "out" else type(value))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    config = BringupConfig(**{f.name: getattr(args, f.name) for f in dataclasses.fields(
        BringupConfig)})
    return run(config)


if __name__ == "__main__":
    raise SystemExit(main())
