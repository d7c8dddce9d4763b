"""ROS 2 node ``learner``: Algorithm 1 over the episode topics of one or more cells.

The node subscribes to every episode topic of every cell in ``cells``, assembles the
transitions (``graph.transitions.TransitionAssembler``), and runs the schedule of
``experiment.protocol.train_iteration``: ``Learner.observe`` for each transition and
``Learner.update`` after every ``episodes_per_iteration`` (M) observed transitions,
then it publishes ``/weights`` (latched) and writes its state atomically.

The schedule and the persistence are plain classes (:class:`LearningRun`,
:class:`LearnerStore`) that ``tools.offline`` uses too, so training from a bag gives the
weights the live learner gave.

Files, beside ``checkpoint`` (``~/.ros/mixadv_ros/learner.safetensors`` by default):

* ``<name>.safetensors``: the checkpoint (``learning.checkpoints``: W, Adam, iteration);
* ``<name>.data.safetensors``: the recorded data set (patches, angle bins, targets) and
  the learner's random states and counters as of the last update;
* ``<name>.pending.safetensors``: the records of the transitions observed since the last
  update, with the random states after the last one, rewritten after every transition.

An update writes the data file, then the checkpoint, then an empty pending file; a
transition is on disk before the update it completes. On start the node resumes from
these files when the checkpoint exists — iteration, optimizer, data set, pending
transitions and random states — so a learner killed at any point continues exactly as
if it had not stopped (a crash between the data file and the checkpoint is recognised and
the update redone).

Weights messages carry the blob of a weights-only checkpoint: W, its net config, and
the iteration, learner kind and seed in the safetensors header (``weights_iteration``
reads the iteration back; ``weights_from_bytes`` validates the blob).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from safetensors import SafetensorError, safe_open
from safetensors.torch import save as safetensors_save
from std_msgs.msg import UInt8MultiArray

from mixadv_ros.graph import contract
from mixadv_ros.graph.runtime import REFUSED, run_node
from mixadv_ros.graph.transitions import (
    ASSEMBLER_TOPICS,
    CAMERA_TYPES,
    AssembledTransition,
    TransitionAssembler,
    cell_topic,
    normalise_namespace,
)
from mixadv_ros.learning.algorithm import (
    LEARNER_KINDS,
    Decision,
    Learner,
    LearnerConfig,
    ReplayData,
    Transition,
)
from mixadv_ros.learning.checkpoints import (
    CheckpointError,
    blob_iteration,
    load_checkpoint,
    save_checkpoint,
    weights_to_bytes,
    write_atomic,
)
from mixadv_ros.learning.grasp_net import GraspNet

_LOG = logging.getLogger(__name__)

DEFAULT_CHECKPOINT = "~/.ros/mixadv_ros/learner.safetensors"
DIAGNOSTICS = "/diagnostics"
DATA_FORMAT = "mixadv_ros.learner_data"
DATA_FORMAT_VERSION = "1"
_STATS_COUNTERS = ("observed", "recorded", "ignored_collaborative", "forces",
                   "labelled_adversarial")


@dataclass(frozen=True)
class LearnerNodeConfig:
    """Settings of the learner node (its ROS parameters) and of offline training."""

    # Namespaces of the cells whose episodes are learned from.
    cells: tuple[str, ...] = ("/cell0",)
    # "mixed" (force classification, the paper) or "baseline" (every force adversarial).
    kind: str = "mixed"
    # M: observed transitions per iteration (one update of W after each M).
    episodes_per_iteration: int = 10
    # First iterations that treat every force as adversarial (the reward prior).
    unclassified_iterations: int = LearnerConfig.unclassified_iterations
    # Gradient steps of one update.
    updates_per_iteration: int = LearnerConfig.updates_per_iteration
    # Adam's learning rate.
    learning_rate: float = LearnerConfig.learning_rate
    # Seed of the learner (vote samples, augmentation, batches; a fresh net's weights).
    seed: int = 0
    # Checkpoint to start from (e.g. the R^R prior); '' = a fresh net from ``seed``.
    initial_weights: str = ""
    # Where the learner's state lives (see the module docstring); '~' is expanded.
    checkpoint: str = DEFAULT_CHECKPOINT
    # Stop learning after this many iterations; 0 = never.
    max_iterations: int = 0
    # Seconds an incomplete episode may wait for its missing parts.
    assembly_timeout: float = 60.0

    def __post_init__(self) -> None:
        cells = (self.cells,) if isinstance(self.cells, str) else tuple(self.cells)
        if not cells:
            raise ValueError("cells must name at least one cell namespace")
        object.__setattr__(self, "cells", tuple(normalise_namespace(c) for c in cells))
        if len(set(self.cells)) != len(self.cells):
            raise ValueError(f"cells has duplicates: {list(self.cells)}")
        if self.kind not in LEARNER_KINDS:
            raise ValueError(f"kind must be one of {LEARNER_KINDS}, got {self.kind!r}")
        for name, minimum in (("episodes_per_iteration", 1), ("unclassified_iterations", 0),
                              ("updates_per_iteration", 1), ("seed", 0),
                              ("max_iterations", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"{name} must be an int >= {minimum}, got {value!r}")
        if not (isinstance(self.learning_rate, (int, float)) and self.learning_rate > 0
                and math.isfinite(self.learning_rate)):
            raise ValueError(f"learning_rate must be > 0, got {self.learning_rate!r}")
        if not (isinstance(self.assembly_timeout, (int, float)) and self.assembly_timeout >= 0):
            raise ValueError(f"assembly_timeout must be >= 0 s, got {self.assembly_timeout!r}")
        if not isinstance(self.checkpoint, str) or not self.checkpoint.strip():
            raise ValueError("checkpoint must be a file path")
        if not isinstance(self.initial_weights, str):
            raise ValueError(f"initial_weights must be a path or '', got {self.initial_weights!r}")

    def learner_config(self) -> LearnerConfig:
        """The ``LearnerConfig`` of Algorithm 1 (other settings at their defaults)."""
        return LearnerConfig(kind=self.kind, unclassified_iterations=self.unclassified_iterations,
                             learning_rate=self.learning_rate,
                             updates_per_iteration=self.updates_per_iteration, seed=self.seed)

    @property
    def checkpoint_path(self) -> Path:
        return Path(self.checkpoint).expanduser()


def initial_net(initial_weights: str, seed: int) -> GraspNet:
    """W to start from: the checkpoint at ``initial_weights`` (weights only), or a fresh
    net initialised after ``torch.manual_seed(seed)``.

    Raises
    ------
    CheckpointError
        If the checkpoint is missing or refused.
    """
    if initial_weights:
        return load_checkpoint(Path(initial_weights).expanduser()).build_net()
    torch.manual_seed(seed)
    return GraspNet()


def weights_blob(net: GraspNet, iteration: int, kind: str, seed: int) -> bytes:
    """W as the blob of a weights message; its header holds the net config, iteration,
    learner kind and seed."""
    return weights_to_bytes(net, iteration=iteration, learner_kind=kind, seed=seed)


def weights_iteration(blob: bytes) -> int | None:
    """The iteration in a weights blob's header, or None if it carries none.
    Validate the blob with ``weights_from_bytes`` first."""
    try:
        iteration = blob_iteration(blob)
    except CheckpointError:
        return None
    return iteration if iteration is not None and iteration >= 0 else None


# ------------------------------------------------------------------------- persistence
class _StateFile(NamedTuple):
    iteration: int
    kind: str
    seed: int
    observed_since_update: int
    patches: np.ndarray
    angles: np.ndarray
    targets: np.ndarray
    losses: list[float]
    counters: dict[str, int]
    numpy_rng: dict
    torch_rng: torch.Tensor


class LearnerStore:
    """The learner's files: checkpoint, data set and pending transitions (see the module
    docstring for the write order and the recovery)."""

    def __init__(self, checkpoint: str | Path) -> None:
        self.checkpoint = Path(checkpoint).expanduser()
        stem, suffix = self.checkpoint.stem, self.checkpoint.suffix
        self.data = self.checkpoint.with_name(f"{stem}.data{suffix}")
        self.pending = self.checkpoint.with_name(f"{stem}.pending{suffix}")

    def exists(self) -> bool:
        return self.checkpoint.exists()

    def save_iteration(self, learner: Learner, seed: int) -> None:
        """After an update (or at the start): data set, checkpoint, empty pending file."""
        self.checkpoint.parent.mkdir(parents=True, exist_ok=True)
        self._write(self.data, learner, seed, 0, 0)
        save_checkpoint(self.checkpoint, learner.net, iteration=learner.iteration,
                        learner_kind=learner.config.kind, seed=seed, optimizer=learner.optimizer)
        self._write(self.pending, learner, seed, len(learner.data), 0)

    def save_pending(self, learner: Learner, seed: int, first_record: int, observed: int) -> None:
        """After an observed transition: the records since the last update."""
        self._write(self.pending, learner, seed, first_record, observed)

    def load(self, config: LearnerNodeConfig, log: logging.Logger | None = None
             ) -> tuple[Learner, int, int]:
        """Rebuild the learner from the files.

        Returns
        -------
        (learner, observed_since_update, first_pending_record)

        Raises
        ------
        CheckpointError
            If a file is refused or the files do not belong together.
        """
        log = log or _LOG
        checkpoint = load_checkpoint(self.checkpoint)
        learner = Learner(checkpoint.build_net(), config.learner_config())
        if checkpoint.optimizer_state is not None:
            checkpoint.restore(learner.net, learner.optimizer)
        else:
            log.warning(f"{self.checkpoint}: no optimizer state; Adam starts afresh")
        learner.iteration = checkpoint.iteration
        if checkpoint.learner_kind != config.kind:
            log.warning(f"{self.checkpoint}: written by a {checkpoint.learner_kind!r} learner, "
                        f"continuing as {config.kind!r}")
        c = checkpoint.iteration
        data = self._read(self.data) if self.data.exists() else None
        pending = self._read(self.pending) if self.pending.exists() else None
        if data is None:
            log.warning(f"{self.checkpoint}: no data set beside the checkpoint; resuming with "
                        "an empty one")
            data = _empty_state(learner, c, config.seed)
        if pending is not None and pending.iteration > max(c, data.iteration - 1):
            raise CheckpointError(f"{self.pending}: pending transitions of iteration "
                                  f"{pending.iteration}, the checkpoint is of {c}")
        if data.iteration == c:
            base = data
            if pending is not None and pending.iteration < c:
                pending = None  # stale: the update after it is in the data set already
        elif data.iteration == c + 1 and pending is not None and pending.iteration == c:
            # Stopped between the data file and the checkpoint of an update: the data set
            # is complete; the update is redone from the state before it.
            log.warning(f"{self.checkpoint}: the update to iteration {c + 1} was not "
                        "completed; redoing it")
            cut = len(data.targets) - len(pending.targets)
            base = data._replace(patches=data.patches[:cut], angles=data.angles[:cut],
                                 targets=data.targets[:cut])
        else:
            raise CheckpointError(f"{self.data}: data set of iteration {data.iteration} does "
                                  f"not belong to the checkpoint of iteration {c}")
        state = pending if pending is not None else base
        learner.data = ReplayData(learner.net.patch_size)
        for part in (base, pending) if pending is not None else (base,):
            if part.patches.shape[1:] != (learner.net.patch_size,) * 2 + (3,):
                raise CheckpointError(f"{self.data}: patches of {part.patches.shape[1:]}, "
                                      f"the net takes {learner.net.patch_size} px")
            for patch, angle, target in zip(part.patches, part.angles, part.targets,
                                            strict=True):
                learner.data.add(patch, int(angle), float(target))
        first_pending = len(learner.data) - (len(pending.targets) if pending is not None else 0)
        observed = state.observed_since_update
        learner.rng.bit_generator.state = state.numpy_rng
        learner.torch_generator.set_state(state.torch_rng)
        for name in _STATS_COUNTERS:
            setattr(learner.stats, name, state.counters[name])
        learner.stats.losses = list(state.losses)
        return learner, observed, first_pending

    # --------------------------------------------------------------- file format
    def _write(self, path: Path, learner: Learner, seed: int, first: int, observed: int) -> None:
        patches, angles, targets = learner.data.arrays()
        stats = learner.stats
        tensors = {
            "patches": torch.from_numpy(np.ascontiguousarray(patches[first:])),
            "angles": torch.from_numpy(np.ascontiguousarray(angles[first:])),
            "targets": torch.from_numpy(np.ascontiguousarray(targets[first:])),
            "losses": torch.tensor(stats.losses, dtype=torch.float64),
            "torch_rng": learner.torch_generator.get_state(),
        }
        metadata = {
            "format": DATA_FORMAT, "format_version": DATA_FORMAT_VERSION,
            "iteration": str(learner.iteration), "learner_kind": learner.config.kind,
            "seed": str(seed), "observed_since_update": str(observed),
            "numpy_rng": json.dumps(learner.rng.bit_generator.state),
            **{name: str(getattr(stats, name)) for name in _STATS_COUNTERS},
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, safetensors_save(tensors, metadata=metadata))

    @staticmethod
    def _read(path: Path) -> _StateFile:
        try:
            with safe_open(str(path), framework="pt") as f:
                meta = f.metadata() or {}
                tensors = {name: f.get_tensor(name) for name in f.keys()}  # noqa: SIM118
        except (SafetensorError, OSError) as error:
            raise CheckpointError(f"{path}: cannot read learner data: {error}") from error
        if meta.get("format") != DATA_FORMAT or meta.get("format_version") != DATA_FORMAT_VERSION:
            raise CheckpointError(f"{path}: not learner data (format {meta.get('format')!r}, "
                                  f"version {meta.get('format_version')!r})")
        try:
            state = _StateFile(
                iteration=int(meta["iteration"]), kind=meta["learner_kind"],
                seed=int(meta["seed"]), observed_since_update=int(meta["observed_since_update"]),
                patches=tensors["patches"].numpy(), angles=tensors["angles"].numpy(),
                targets=tensors["targets"].numpy(), losses=tensors["losses"].tolist(),
                counters={name: int(meta[name]) for name in _STATS_COUNTERS},
                numpy_rng=json.loads(meta["numpy_rng"]), torch_rng=tensors["torch_rng"])
        except (KeyError, ValueError, TypeError) as error:
            raise CheckpointError(f"{path}: corrupt learner data: {error}") from error
        if not len(state.patches) == len(state.angles) == len(state.targets):
            raise CheckpointError(f"{path}: corrupt learner data: {len(state.patches)} patches, "
                                  f"{len(state.angles)} angles, {len(state.targets)} targets")
        if not np.isfinite(state.targets).all():
            raise CheckpointError(f"{path}: non-finite training targets")
        return state


def _empty_state(learner: Learner, iteration: int, seed: int) -> _StateFile:
    size = learner.net.patch_size
    return _StateFile(iteration, learner.config.kind, seed, 0,
                      np.zeros((0, size, size, 3), np.uint8), np.zeros(0, np.int64),
                      np.zeros(0, np.float32), [],
                      {name: getattr(learner.stats, name) for name in _STATS_COUNTERS},
                      learner.rng.bit_generator.state, learner.torch_generator.get_state())


# ---------------------------------------------------------------------------- schedule
class Observation(NamedTuple):
    """What :meth:`LearningRun.observe` did with a transition."""

    decision: Decision
    updated: bool  # this transition completed an iteration: W was updated
    loss: float | None  # mean loss of that update


class LearningRun:
    """Algorithm 1's schedule around one ``Learner``: observe every transition, update
    after every M, persist (when given a store) so that a restart loses nothing.

    Parameters
    ----------
    config
        The learner's settings.
    store
        Where the state lives; with ``resume`` and an existing checkpoint the run
        continues from it, else it starts from ``config.initial_weights`` and writes the
        initial state at once. None: nothing is read or written.
    """

    def __init__(self, config: LearnerNodeConfig, store: LearnerStore | None = None,
                 resume: bool = True, log: logging.Logger | None = None) -> None:
        self.config = config
        self.store = store
        self.log = log or _LOG
        self.resumed = bool(store and resume and store.exists())
        if self.resumed:
            self.learner, self.pending, self._first_pending = store.load(config, self.log)
        else:
            net = initial_net(config.initial_weights, config.seed)
            self.learner = Learner(net, config.learner_config())
            self.pending, self._first_pending = 0, 0
            if store is not None:
                store.save_iteration(self.learner, config.seed)
        if self.pending >= config.episodes_per_iteration and not self.done:
            self._update()  # the update that a stop interrupted

    @property
    def iteration(self) -> int:
        return self.learner.iteration

    @property
    def done(self) -> bool:
        """``max_iterations`` reached: transitions are no longer learned from."""
        return 0 < self.config.max_iterations <= self.learner.iteration

    def observe(self, transition: Transition) -> Observation | None:
        """``Learner.observe``, and ``Learner.update`` when it completes an iteration;
        None (nothing learned) once ``done``."""
        if self.done:
            return None
        decision = self.learner.observe(transition)
        self.pending += 1
        if self.store is not None:  # on disk before the update it may complete
            self.store.save_pending(self.learner, self.config.seed, self._first_pending,
                                    self.pending)
        if self.pending < self.config.episodes_per_iteration:
            return Observation(decision, False, None)
        return Observation(decision, True, self._update())

    def weights_blob(self) -> bytes:
        """The current W for ``/weights``."""
        return weights_blob(self.learner.net, self.learner.iteration, self.config.kind,
                            self.config.seed)

    def save(self, store: LearnerStore | None = None) -> None:
        """Write the whole state to ``store`` (default: the run's own), e.g. the offline
        trainer's result, from which a learner node can continue."""
        store = store or self.store
        if store is None:
            raise ValueError("no store to save to")
        store.save_iteration(self.learner, self.config.seed)
        if self.pending:
            store.save_pending(self.learner, self.config.seed, self._first_pending, self.pending)

    def _update(self) -> float:
        loss = self.learner.update()
        self.pending, self._first_pending = 0, len(self.learner.data)
        if self.store is not None:
            self.store.save_iteration(self.learner, self.config.seed)
        self.log.info(f"iteration {self.learner.iteration}: updated W on "
                      f"{len(self.learner.data)} records, loss {loss:.4f}")
        return loss


# -------------------------------------------------------------------------------- node
_PARAMETERS: dict[str, str] = {
    "cells": "namespaces of the cells whose episodes are learned from",
    "kind": "mixed (force classification) or baseline (every force adversarial)",
    "episodes_per_iteration": "M: observed transitions per update of W",
    "unclassified_iterations": "first iterations that call every force adversarial",
    "updates_per_iteration": "gradient steps per update",
    "learning_rate": "Adam learning rate",
    "seed": "seed of the learner (and of a fresh net)",
    "initial_weights": "checkpoint to start from, e.g. the prior; '' = fresh net",
    "checkpoint": "the learner's checkpoint; its data set and pending files sit beside it",
    "max_iterations": "stop learning after this many iterations; 0 = never",
    "assembly_timeout": "s an incomplete episode may wait for its missing parts",
}


def _describe_outcome(t: Transition) -> str:
    if not t.pre_success:
        return "grasp failed"
    return "snatched" if t.snatched else "withstood"


class LearnerNode(Node):
    """The ``learner`` node; see the module docstring."""

    def __init__(self) -> None:
        super().__init__("learner")
        self.add_on_set_parameters_callback(self._check_parameters)
        defaults = LearnerNodeConfig()
        for name, description in _PARAMETERS.items():
            default = getattr(defaults, name)
            self.declare_parameter(name, list(default) if isinstance(default, tuple) else default,
                                   ParameterDescriptor(description=description, read_only=True))
        self.settings = LearnerNodeConfig(**{
            name: self.get_parameter(name).value for name in _PARAMETERS})
        self.run = LearningRun(self.settings, LearnerStore(self.settings.checkpoint_path),
                               log=self.get_logger())
        state = "resumed" if self.run.resumed else "started"
        self.get_logger().info(
            f"{state} a {self.settings.kind} learner at iteration {self.run.iteration} with "
            f"{len(self.run.learner.data)} records ({self.run.pending} transitions pending), "
            f"checkpoint {self.settings.checkpoint_path}")
        self.assembler = TransitionAssembler(self.settings.assembly_timeout,
                                             logger=self.get_logger())
        self._weights_pub = self.create_publisher(UInt8MultiArray, contract.WEIGHTS,
                                                  contract.LATCHED_QOS)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self._episode_subscriptions = []
        for cell in self.settings.cells:
            for topic, msg_type in ASSEMBLER_TOPICS.items():
                qos = contract.LATCHED_QOS if topic in CAMERA_TYPES else contract.EPISODE_QOS
                self._episode_subscriptions.append(self.create_subscription(
                    msg_type, cell_topic(cell, topic),
                    lambda msg, c=cell, t=topic: self._on_message(t, msg, c), qos))
        self._done_logged = False
        self._last_loss: float | None = None
        self.create_timer(1.0, self._on_timer)
        self._publish_weights()
        self._publish_diagnostics()

    def _check_parameters(self, parameters) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name not in _PARAMETERS:
                continue
            value = parameter.value
            value = tuple(value) if isinstance(value, list) else value
            try:
                dataclasses.replace(LearnerNodeConfig(), **{parameter.name: value})
            except (ValueError, TypeError) as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _on_message(self, topic: str, msg, cell: str) -> None:
        for assembled in self.assembler.add(topic, msg, cell, now=time.monotonic()):
            self._learn(assembled)

    def _on_timer(self) -> None:
        for assembled in self.assembler.expire(time.monotonic()):
            self._learn(assembled)
        self._publish_diagnostics()

    def _learn(self, assembled: AssembledTransition) -> None:
        t = assembled.transition
        observation = self.run.observe(t)
        stamp = contract.stamp_from_key(assembled.key)
        if observation is None:
            if not self._done_logged:
                self.get_logger().info(f"max_iterations {self.settings.max_iterations} reached: "
                                       "no longer learning")
                self._done_logged = True
            return
        decision = observation.decision
        label = decision.label.value if decision.label is not None else "no force"
        self.get_logger().info(
            f"{assembled.cell} episode {stamp.sec}.{stamp.nanosec:09d} "
            f"(transition {self.run.learner.stats.observed}): "
            f"{_describe_outcome(t)}, {label}, "
            f"{'recorded' if decision.recorded else 'ignored'}")
        if observation.updated:
            self._last_loss = observation.loss
            self._publish_weights()
        self._publish_diagnostics()

    def _publish_weights(self) -> None:
        self._weights_pub.publish(contract.weights_to_msg(self.run.weights_blob()))
        self.get_logger().info(f"published the weights of iteration {self.run.iteration}")

    def _publish_diagnostics(self) -> None:
        stats, drops = self.run.learner.stats, self.assembler.stats
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=self.get_fully_qualified_name(),
                                  message=f"iteration {self.run.iteration}")
        values = {
            "iteration": self.run.iteration, "pending": self.run.pending,
            "records": len(self.run.learner.data), "observed": stats.observed,
            "forces": stats.forces, "ignored_collaborative": stats.ignored_collaborative,
            "labelled_adversarial": stats.labelled_adversarial,
            "last_loss": "" if self._last_loss is None else f"{self._last_loss:.6f}",
            "done": self.run.done, "open_episodes": self.assembler.open_episodes,
            **{f"assembler_{k}": v for k, v in dataclasses.asdict(drops).items()},
        }
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(array)


def main(args: list[str] | None = None) -> int:
    """``ros2 run mixadv_ros learner``."""
    torch.set_num_threads(1)  # several nodes share a few cores
    return run_node("learner", LearnerNode, args, (*REFUSED, CheckpointError))


if __name__ == "__main__":
    raise SystemExit(main())
