"""The main job: the node graph trains a baseline and a mixed learner; tests compare them.

The paper's tests then compare them with the prior.

1. The R^R prior for the object (in-process, ``experiment.pretrain``; by default the
   T-shape, ``--object``, with a factored R, ``--reward-model``), unless given.
2. For each learner in turn (``--learners``, default ``baseline,mixed``): the graph — a
   learner, a recorder, and per cell a sim_bridge, a grasp_planner and a perturber with
   the person-like second agent (``--agent``; by default it helps the most fragile grasps
   nine times in ten, ``--help-cap 0.9``, with its second hand, ``--help-mode reseat``,
   the setting of ``docs/results/paper_person_reseat_factored_cap09/``) — each its own
   process with DDS on
   loopback, trains from the prior for ``--minutes``, with progress lines from the one
   monitor (``mixadv_ros.tools.monitor``: the nodes' ``/diagnostics`` and the learner's
   ``episode/learned`` acknowledgements). The two learners run one after the other, from
   the same prior and seeds, on the same cell, so the only difference between them is the
   force classification.
3. The paper's tests (greedy, no updates, random forces at the object's calibrated test
   scale, ``--test-force-scale``) of the prior and of each
   learner's weights, and a classification probe of the mixed learner: fresh held
   episodes against the same second agent, the trained learner's vote on every force the
   object survived, scored against the agent's intent (snatches reported apart). A table
   (``results.md``), a plot (``results.png``) and a bag per learner go to ``--out``.

Time budget of ``make run`` on 2 cores (the defaults, fixed before any outcome was
seen): the prior about 1.5 min (400 random grasps, 300 updates), two trainings of
2.5 min plus about 20 s of start-up and shut-down each, the tests of three weights
(3 x 2 x 49 episodes) and the probe (60 episodes) about 2 min: under 10 minutes.

There is no ``launch`` package on PyPI, so this module is the launch file, over the
process helpers of ``mixadv_ros.tools.processes``. ``python -m mixadv_ros.tools.bringup
--help``.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import logging
import math
import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from mixadv_ros.tools.monitor import GraphMonitor, MonitorError
from mixadv_ros.tools.processes import pick_domain_id, running_nodes

log = logging.getLogger("bringup")


#: The reward model of a prior that ``make run`` pretrains itself (``reward_model`` '').
PRETRAINED_REWARD_MODEL = "factored"


@dataclass(frozen=True)
class BringupConfig:
    """What ``make run`` runs; every field is a command-line option."""

    # The defaults are the setting where this cell shows the paper's premise (a kept help
    # misleads the baseline) with a vote that hears the helps: the T-shape against a person
    # who helps its fragile grasps nine times in ten, the factored R (chosen by the rule in
    # docs/results/make_run/README.md, fifteenth session; before: bar, help_cap 0.5, direct).
    object: str = field(default="t_shape", metadata={"help": "the object of the cell"})
    learners: str = field(default="baseline,mixed", metadata={
        "help": "learners trained one after the other, comma-separated: baseline, mixed"})
    minutes: float = field(default=2.5, metadata={
        "help": "minutes of training through the graph, per learner"})
    cells: int = field(default=1, metadata={
        "help": "namespaced cells (/cell0, /cell1, ...) feeding the one learner"})
    agent: str = field(default="person", metadata={
        "help": "the perturber's mode during training: the person-like mixed agent of the "
                "paper's user study (helps fragile grasps, challenges robust ones)"})
    p_help: float = field(default=0.5, metadata={"help": "mixed agent: P(help)"})
    help_cap: float = field(default=0.9, metadata={
        "help": "person agent: its largest probability of helping (0.9: even the most "
                "fragile grasp meets an attack one time in ten; 0.5: every grasp at least "
                "half the time; 1: it helps every fragile grasp)"})
    help_mode: str = field(default="reseat", metadata={
        "help": "how the helping agents help: reseat (the person's second hand slides the "
                "object towards its centre of mass) or push (at the centre of mass)"})
    attack_mode: str = field(default="twist", metadata={
        "help": "how the attacking agents attack: twist (a push beyond the centre of mass) "
                "or pull (the person's second hand pulls the object through the fingers, "
                "away from the grasp)"})
    episodes_per_iteration: int = field(default=10, metadata={
        "help": "M: episodes per update of W"})
    unclassified_iterations: int = field(default=5, metadata={
        "help": "the mixed learner's first iterations without force classification"})
    prior: str = field(default="", metadata={
        "help": "a prior checkpoint (safetensors); '' = pretrain one first"})
    prior_episodes: int = field(default=400, metadata={"help": "random grasps of the prior"})
    prior_updates: int = field(default=300, metadata={"help": "gradient steps of the prior"})
    patch_size: int = field(default=0, metadata={
        "help": "px: side of the CNN's grasp patch; 0 = the prior's (a pretrained one: 64); "
                "128 sees the bar's lever arm (docs/results/patch_probe/)"})
    input_pool: int = field(default=0, metadata={
        "help": "average the patch K x K before conv1; 0 = the prior's (a pretrained one: 1, "
                "none); --patch-size 128 --input-pool 2 sees 128 px at the 64 px net's cost"})
    reward_model: str = field(default="", metadata={
        "help": "how the CNN predicts R: '' = the prior's (a pretrained one: factored); "
                "factored = P(lift) x P(hold | lift), the mixed learner voting on P(hold | "
                "lift); direct = the paper's one output (GraspNetConfig.reward_model)"})
    tests: int = field(default=2, metadata={"help": "the paper's tests per weights"})
    test_force_scale: float = field(default=0.0, metadata={
        "help": "force scale of the tests' random forces; 0 = the object's calibrated test "
                "scale (config/experiment.yaml, as the protocol's --calibration: the prior's "
                "robust rate about 0.7, so the tests separate policies), or its own "
                "force_scale for an object that file does not list"})
    test_episodes: int = field(default=49, metadata={"help": "episodes per test"})
    probe_episodes: int = field(default=60, metadata={
        "help": "episodes of the mixed learner's classification probe (0 = none)"})
    seed: int = field(default=0, metadata={"help": "run seed"})
    out: Path = field(default_factory=lambda: Path("out/run"), metadata={
        "help": "output folder"})

    def __post_init__(self) -> None:
        from mixadv_ros.cell.objects import resolve_object
        from mixadv_ros.learning.agents import AGENT_KINDS
        from mixadv_ros.learning.algorithm import LEARNER_KINDS

        resolve_object(self.object)
        if self.agent not in (*AGENT_KINDS, "teleop"):
            raise ValueError(f"agent: unknown second agent {self.agent!r}, expected one of "
                             f"{(*AGENT_KINDS, 'teleop')}")
        kinds = self.learner_kinds
        if not kinds or any(k not in LEARNER_KINDS for k in kinds) or len(set(kinds)) < len(
                kinds):
            raise ValueError(f"learners: {self.learners!r}, expected distinct kinds of "
                             f"{LEARNER_KINDS}, comma-separated")
        if not (self.minutes > 0 and self.cells >= 1 and self.tests >= 1
                and self.test_episodes >= 1 and self.episodes_per_iteration >= 1):
            raise ValueError("minutes, cells, tests, test_episodes and episodes_per_iteration "
                             "must be positive")
        if not (math.isfinite(self.test_force_scale) and self.test_force_scale >= 0):
            raise ValueError(f"test_force_scale must be a finite scale >= 0 (0: the "
                             f"calibrated one), got {self.test_force_scale}")
        if self.unclassified_iterations < 0 or self.probe_episodes < 0:
            raise ValueError("unclassified_iterations and probe_episodes must be >= 0")
        if self.patch_size < 0 or self.input_pool < 0:
            raise ValueError("patch_size and input_pool must be >= 0 (0: the prior's)")
        from mixadv_ros.learning.grasp_net import GraspNetConfig

        GraspNetConfig().resized(self.patch_size, self.input_pool)  # refuses what it cannot take
        from mixadv_ros.learning.grasp_net import REWARD_MODELS

        if self.reward_model not in ("", *REWARD_MODELS):
            raise ValueError(f"reward_model must be '' (the prior's) or one of "
                             f"{REWARD_MODELS}, got {self.reward_model!r}")
        if not 0.0 <= self.p_help <= 1.0:
            raise ValueError(f"p_help must be in [0, 1], got {self.p_help}")
        from mixadv_ros.learning.agents import PersonAgent

        PersonAgent(help_cap=self.help_cap, help_mode=self.help_mode,
                    attack_mode=self.attack_mode)  # refuses bad values

    @functools.cached_property
    def test_scale(self) -> float:
        """The tests' force scale: ``test_force_scale``, or (0) the object's calibrated one
        from ``config/experiment.yaml`` (the source tree's, else the installed share's), or
        its own force_scale where none is listed (read once per config)."""
        if self.test_force_scale > 0:
            return self.test_force_scale
        from mixadv_ros.cell.objects import resolve_object
        from mixadv_ros.experiment.protocol import (
            installed_calibration_file,
            load_test_force_scales,
        )

        path = installed_calibration_file()
        calibrated = dict(load_test_force_scales(path)) if path is not None else {}
        if self.object not in calibrated:
            log.info("no calibrated test force scale for %s in %s: testing at its own "
                     "force_scale", self.object, path or "config/experiment.yaml (none found)")
        return calibrated.get(self.object, resolve_object(self.object).force_scale)

    @property
    def learner_kinds(self) -> tuple[str, ...]:
        return tuple(k.strip() for k in self.learners.split(",") if k.strip())


# ------------------------------------------------------------------------- evaluation
def evaluate_checkpoint(path: Path, config: BringupConfig, label: str):
    """The paper's tests on the weights in ``path`` (in-process, no updates)."""
    from mixadv_ros.cell.cell import RobotCell
    from mixadv_ros.experiment.protocol import ExperimentConfig, evaluate
    from mixadv_ros.learning.checkpoints import load_checkpoint

    net = load_checkpoint(path).build_net()
    cell = RobotCell(render=True)
    protocol = dataclasses.replace(ExperimentConfig(objects=(config.object,)),
                                   tests=config.tests, test_episodes=config.test_episodes)
    try:
        return evaluate(net, cell, config.object, protocol, config.test_scale, label,
                        config.seed + 1000)
    finally:
        cell.close()


@dataclass
class ProbeResult:
    """The classification probe: forces the object survived, by the agent's intent."""

    episodes: int = 0
    lifted: int = 0
    snatched: dict[str, int] = field(default_factory=dict)  # intent: snatched forces
    held: dict[str, int] = field(default_factory=dict)  # intent: forces the object survived
    correct: dict[str, int] = field(default_factory=dict)  # intent: vote == intent

    def accuracy(self, intent: str) -> float | None:
        n = self.held.get(intent, 0)
        return self.correct.get(intent, 0) / n if n else None


def classification_probe(path: Path, config: BringupConfig) -> ProbeResult:
    """The trained mixed learner's vote (the learner node's classifier settings) on the
    held forces of ``probe_episodes`` fresh episodes against the training agent.

    The grasps are the planner's (the trained weights, the exploration rule of
    training); a force the object survived is scored against the agent's intent, and a
    snatched force is counted apart (adversarial by rule, Algorithm 1 lines 16-17).
    """
    from mixadv_ros.cell.cell import RobotCell
    from mixadv_ros.cell.objects import resolve_object
    from mixadv_ros.cell.settings import load_cell_settings
    from mixadv_ros.experiment.episodes import safe_episode
    from mixadv_ros.learning.agents import make_agent
    from mixadv_ros.learning.algorithm import Learner
    from mixadv_ros.learning.checkpoints import load_checkpoint
    from mixadv_ros.learning.force_classifier import ForceLabel
    from mixadv_ros.learning.policy import GraspPolicy, GraspPolicyConfig
    from mixadv_ros.nodes.learner import LearnerNodeConfig
    from mixadv_ros.seeding import EpisodeStreams

    net = load_checkpoint(path).build_net()
    # The node's rule, classifying from the first force (the probe has no prior phase).
    rule = dataclasses.replace(
        LearnerNodeConfig(kind="mixed", seed=config.seed).learner_config(),
        unclassified_iterations=0)
    learner = Learner(net, rule)
    cell_config, forces = load_cell_settings()
    cell = RobotCell(cell_config, render=True)
    policy = GraspPolicy(net, GraspPolicyConfig(num_patches=128))
    agent = make_agent(config.agent, forces, config.p_help, help_cap=config.help_cap,
                       help_mode=config.help_mode, attack_mode=config.attack_mode)
    streams = EpisodeStreams.from_seed([config.seed, 2000])
    scale = resolve_object(config.object).force_scale
    probe, failed, k = ProbeResult(), True, 0
    try:
        while probe.episodes < config.probe_episodes:
            result = safe_episode(cell, config.object, policy, agent, streams, k,
                                  previous_failed=failed, scale=scale, forces=forces)
            k += 1
            if result is None:
                continue  # MuJoCo went unstable
            probe.episodes += 1
            t = result.transition
            failed = not t.pre_success
            if not t.force_applied or result.force is None:
                continue
            probe.lifted += 1
            intent = result.force.intent.value
            if t.snatched:
                probe.snatched[intent] = probe.snatched.get(intent, 0) + 1
                continue
            probe.held[intent] = probe.held.get(intent, 0) + 1
            label = learner.classify(t).label
            wanted = (ForceLabel.COLLABORATIVE if intent == "collaborative"
                      else ForceLabel.ADVERSARIAL)
            probe.correct[intent] = probe.correct.get(intent, 0) + (label is wanted)
    finally:
        cell.close()
    return probe


# ------------------------------------------------------------------------- results
def _rates(results) -> tuple[float, float, float]:
    episodes = sum(r.episodes for r in results)
    return (sum(r.pre_success for r in results) / episodes,
            sum(r.post_success for r in results) / episodes,
            sum(r.robust_rate for r in results) / len(results))


def _probe_lines(probe: ProbeResult | None) -> list[str]:
    if probe is None:
        return []
    lines = ["", f"Classification probe of the mixed learner: {probe.episodes} fresh episodes, "
             f"{probe.lifted} held when the force came; the trained learner's vote on each "
             "force the object survived, against the agent's intent:", "",
             "| intent | forces survived | vote agrees | accuracy | snatched (apart) |",
             "|---|---|---|---|---|"]
    for intent in ("adversarial", "collaborative"):
        accuracy = probe.accuracy(intent)
        lines.append(f"| {intent} | {probe.held.get(intent, 0)} | "
                     f"{probe.correct.get(intent, 0)} | "
                     f"{'n/a' if accuracy is None else f'{accuracy:.2f}'} | "
                     f"{probe.snatched.get(intent, 0)} |")
    return lines


def write_results(config: BringupConfig, evaluations: dict, training: dict[str, str],
                  probe: ProbeResult | None) -> str:
    """The results table (markdown), also written to ``results.md`` with a plot.
    ``evaluations``: label -> the tests' results, the prior first."""
    rows = ["| weights | test | pre-success | post-success | robust rate |",
            "|---|---|---|---|---|"]
    for label, results in evaluations.items():
        for r in results:
            rows.append(f"| {label} | {r.test} | {r.pre_success}/{r.episodes} | "
                        f"{r.post_success}/{r.episodes} | {r.robust_rate:.3f} |")
    rows += ["", "| weights | pre-success rate | post-success rate | mean robust rate |",
             "|---|---|---|---|"]
    for label, results in evaluations.items():
        pre, post, robust = _rates(results)
        rows.append(f"| {label} | {pre:.3f} | {post:.3f} | {robust:.3f} |")
    table = "\n".join(rows + _probe_lines(probe))
    trained = "\n".join(f"- {kind}: {line}" for kind, line in training.items())
    agent = config.agent + (f" (help_cap {config.help_cap:g})" if config.help_cap < 1 else "") \
        + (f" (helps: {config.help_mode})" if config.help_mode != "push" else "") \
        + (f" (attacks: {config.attack_mode})" if config.attack_mode != "twist" else "")
    text = (f"# mixadv_ros run: {config.object}, {config.cells} cell(s), agent {agent}, "
            f"learners {', '.join(config.learner_kinds)}, {config.minutes:g} min each\n\n"
            f"Training through the graph:\n{trained}\n\n"
            f"The paper's tests ({config.tests} x {config.test_episodes} episodes, greedy, "
            f"random forces at force scale {config.test_scale:g}, no updates):\n\n"
            f"{table}\n")
    (config.out / "results.md").write_text(text)
    _plot(config, evaluations)
    return table


def _plot(config: BringupConfig, evaluations: dict) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 3.8))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    names = ["pre-success rate", "post-success rate", "robust rate"]
    colours = {"prior": "0.6", "baseline": "tab:orange", "mixed": "tab:blue"}
    width = 0.8 / len(evaluations)
    for i, (label, results) in enumerate(evaluations.items()):
        offset = (i - (len(evaluations) - 1) / 2) * width
        ax.bar([x + offset for x in range(len(names))], _rates(results), width, label=label,
               color=colours.get(label.split()[0], None))
    ax.set_xticks(list(range(len(names))), names)
    ax.set_ylim(0, 1)
    ax.legend(fontsize="small")
    ax.set_title(f"{config.object}: the prior and the learners trained through the graph")
    fig.tight_layout()
    fig.savefig(config.out / "results.png", dpi=120)


# ------------------------------------------------------------------------- training
def train_through_graph(config: BringupConfig, kind: str, prior: Path, domain_id: int,
                        factored: bool = False) -> str:
    """One learner of ``kind`` trained from ``prior`` by the node graph for ``minutes``;
    writes ``learner_<kind>.safetensors`` and ``bag_<kind>``; returns the monitor's last
    summary line. ``factored``: the prior's R is factored (its learner votes on the hold)."""
    out = config.out
    checkpoint = out / f"learner_{kind}.safetensors"
    for stale in out.glob(f"learner_{kind}.*"):
        stale.unlink()
    bag = out / f"bag_{kind}"
    if bag.exists():
        shutil.rmtree(bag)
    log_dir = out / "logs" / kind
    log_dir.mkdir(parents=True, exist_ok=True)
    cells = [f"/cell{i}" for i in range(config.cells)]
    log.info("%s learner: the graph (ROS_DOMAIN_ID=%s, localhost): learner, recorder, and %s; "
             "logs in %s", kind, domain_id, ", ".join(cells), log_dir)
    with GraphMonitor(cells, domain_id, name=f"bringup_monitor_{kind}") as monitor, \
            running_nodes(domain_id, log_dir) as group:
        learning = [
            group.start("learner", parameters={
                "cells": cells, "kind": kind, "initial_weights": str(prior),
                "checkpoint": str(checkpoint), "seed": config.seed,
                # A factored prior: the vote asks its P(hold | lift).
                "vote_head": "hold" if factored else "reward",
                "episodes_per_iteration": config.episodes_per_iteration,
                "unclassified_iterations": config.unclassified_iterations,
                # Longer than a state may wait at the planner for its weights (below):
                # an episode held back for an update is not incomplete.
                "assembly_timeout": 60.0}),
            group.start("recorder", parameters={
                "cells": cells, "output": str(bag), "camera_stream": False}),
        ]
        # The learner subscribes before the cells start, so that it misses no episode.
        monitor.spin_until(lambda: monitor.iteration is not None,
                           "weights from the learner", 60.0, group)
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
                # On a loaded machine an update can take longer than the default 5 s:
                # wait for it rather than plan with the previous iteration's weights.
                "sync_timeout": 20.0,
                "episodes_per_iteration": -(-config.episodes_per_iteration // config.cells)})
            group.start("perturber", cell, {
                "mode": config.agent, "p_help": config.p_help, "object": config.object,
                "help_cap": config.help_cap, "help_mode": config.help_mode,
                "attack_mode": config.attack_mode, "seed": config.seed + i})
        deadline = time.monotonic() + 60.0 * config.minutes
        while time.monotonic() < deadline:
            _spin_watching(monitor, group, deadline, log_dir)
            log.info("%s training: %s", kind, monitor.summary())
        # The cells first (no new episodes), then the learner and the recorder.
        group.stop([n for n in group.nodes if n not in learning])
        monitor.spin(1.5)
        line = monitor.summary()
    return line


def _spin_watching(monitor: GraphMonitor, group, deadline: float, log_dir: Path) -> None:
    """Spin up to 15 s (or to ``deadline``); fail as soon as a node has exited."""
    until = min(deadline, time.monotonic() + 15.0)
    while time.monotonic() < until:
        monitor.spin(min(0.5, max(0.0, until - time.monotonic())))
        dead = [n.name for n in group.exited()]
        if dead:
            raise MonitorError(f"node(s) {dead} exited; see their logs in {log_dir}")


def run(config: BringupConfig) -> int:
    from mixadv_ros.experiment.pretrain import pretrain
    from mixadv_ros.learning.checkpoints import load_checkpoint

    out = config.out
    out.mkdir(parents=True, exist_ok=True)
    domain_id = pick_domain_id()
    os.environ.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id))
    started = time.monotonic()
    prior = Path(config.prior).expanduser() if config.prior else out / "prior.safetensors"
    if not config.prior:
        log.info("the R^R prior: %d random grasps, %d updates", config.prior_episodes,
                 config.prior_updates)
        pretrain(config.object, config.prior_episodes, config.prior_updates, config.seed, prior,
                 patch_size=config.patch_size, input_pool=config.input_pool,
                 reward_model=config.reward_model or PRETRAINED_REWARD_MODEL)
    factored = load_checkpoint(prior).config.factored  # a given prior: refused before here
    training = {}
    for kind in config.learner_kinds:
        training[kind] = train_through_graph(config, kind, prior, domain_id, factored)
    log.info("the paper's tests (%d x %d episodes) of the prior and of %s", config.tests,
             config.test_episodes, ", ".join(config.learner_kinds))
    evaluations = {"prior (R^R only)": evaluate_checkpoint(prior, config, "prior")}
    for kind in config.learner_kinds:
        evaluations[f"{kind} (trained)"] = evaluate_checkpoint(
            out / f"learner_{kind}.safetensors", config, kind)
    probe = None
    if "mixed" in config.learner_kinds and config.probe_episodes:
        log.info("classification probe: %d episodes against the %s agent",
                 config.probe_episodes, config.agent)
        probe = classification_probe(out / "learner_mixed.safetensors", config)
    table = write_results(config, evaluations, training, probe)
    minutes = (time.monotonic() - started) / 60.0
    trained = "\n".join(f"  {kind}: {line}" for kind, line in training.items())
    print(f"\nTraining through the graph:\n{trained}\n\n{table}\n\n"  # noqa: T201 - result
          f"results: {out / 'results.md'}, {out / 'results.png'}; bags and checkpoints: "
          f"{out}/bag_<learner>, {out}/learner_<learner>.safetensors; {minutes:.1f} min")
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m mixadv_ros.tools.bringup", description=__doc__.splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    for f in dataclasses.fields(BringupConfig):
        value = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        kind = Path if f.name == "out" else type(value)
        parser.add_argument(f"--{f.name.replace('_', '-')}", default=value, type=kind,
                            help=f.metadata.get("help", ""))
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    from mixadv_ros.learning.checkpoints import CheckpointError, load_checkpoint
    from mixadv_ros.learning.run import check_net_view

    try:
        config = BringupConfig(**{f.name: getattr(args, f.name)
                                  for f in dataclasses.fields(BringupConfig)})
        if config.prior:
            # refused before anything starts
            given = load_checkpoint(Path(config.prior).expanduser())
            check_net_view(config.prior, given.config, config.patch_size, config.input_pool,
                           config.reward_model)
    except CheckpointError as error:
        # One line, as the nodes answer bad weights; never a traceback.
        print(f"bringup: error: --prior: {error}", file=sys.stderr)  # noqa: T201
        return 1
    except ValueError as error:
        print(f"bringup: error: {error}", file=sys.stderr)  # noqa: T201
        return 1
    try:
        return run(config)
    except MonitorError as error:
        print(f"bringup: error: {error}", file=sys.stderr)  # noqa: T201
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
