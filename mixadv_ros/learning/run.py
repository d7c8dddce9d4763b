"""Algorithm 1's schedule and the learner's persistence, shared by every runner.

:class:`LearningRun` is the one training loop: ``Learner.observe`` for each transition
and ``Learner.update`` after every ``episodes_per_iteration`` (M) observed transitions.
The in-process protocol (``experiment.protocol.train_iteration``), the ``learner`` node
and the offline trainer (``tools.offline``) all run it, so they learn the same from the
same transitions. No ROS here.

:class:`LearnerStore` keeps a run's state on disk, beside ``checkpoint``:

* ``<name>.safetensors``: the checkpoint (``learning.checkpoints``: W, Adam, iteration);
* ``<name>.data.safetensors``: the recorded data set (patches, angle bins, targets) and
  the learner's random states and counters as of the last update;
* ``<name>.pending.safetensors``: the records of the transitions observed since the last
  update, with the random states after the last one, rewritten after every transition.

An update writes the data file, then the checkpoint, then an empty pending file; a
transition is on disk before the update it completes. A run built with a store resumes
from these files when the checkpoint exists — iteration, optimizer, data set, pending
transitions and random states — so a learner killed at any point continues exactly as
if it had not stopped (a stop between the data file and the checkpoint is recognised
and the update redone).

Weights messages carry the blob of a weights-only checkpoint: W, its net config, and
the iteration, learner kind and seed in the safetensors header (:func:`weights_iteration`
reads the iteration back; ``checkpoints.weights_from_bytes`` validates the blob).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import save as safetensors_save

from mixadv_ros.learning.algorithm import Decision, Learner, LearnerConfig, ReplayData, Transition
from mixadv_ros.learning.checkpoints import (
    CheckpointError,
    blob_iteration,
    load_checkpoint,
    save_checkpoint,
    weights_to_bytes,
    write_atomic,
)
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig

_LOG = logging.getLogger(__name__)

DATA_FORMAT = "mixadv_ros.learner_data"
DATA_FORMAT_VERSION = "1"
_STATS_COUNTERS = ("observed", "recorded", "ignored_collaborative", "forces",
                   "labelled_adversarial", "recorded_lifted", "recorded_lift_only")
#: Counters that stores written before them lack (read as 0).
_LATER_COUNTERS = frozenset({"recorded_lifted", "recorded_lift_only"})


@dataclass(frozen=True)
class RunConfig:
    """What a :class:`LearningRun` needs besides its store: Algorithm 1's settings, M,
    where W starts, and when to stop (the learner node's parameters of the same names
    describe each)."""

    learner: LearnerConfig = field(default_factory=LearnerConfig)
    episodes_per_iteration: int = 10
    initial_weights: str = ""
    max_iterations: int = 0
    patch_size: int = 0

    def __post_init__(self) -> None:
        for name, minimum in (("episodes_per_iteration", 1), ("max_iterations", 0),
                              ("patch_size", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
                raise ValueError(f"{name} must be an int >= {minimum}, got {value!r}")
        if not isinstance(self.initial_weights, str):
            raise ValueError(f"initial_weights must be a path or '', got {self.initial_weights!r}")

    @property
    def kind(self) -> str:
        return self.learner.kind

    @property
    def seed(self) -> int:
        return self.learner.seed


def check_net_view(source: str, found: GraspNetConfig, patch_size: int,
                   input_pool: int = 0, reward_model: str = "") -> None:
    """Refuse a net whose patch side, input pool or reward model is not the one asked
    for (0 or "": any).

    Raises
    ------
    CheckpointError
        Naming ``source`` (the checkpoint), the setting and both values.
    """
    for name, asked in (("patch_size", patch_size), ("input_pool", input_pool),
                        ("reward_model", reward_model)):
        have = getattr(found, name)
        if asked and have != asked:
            what = {"patch_size": f"{have} px patches", "input_pool": f"input_pool {have}",
                    "reward_model": f"reward_model {have!r}"}[name]
            raise CheckpointError(f"{source}: a net of {what}, but {name} is {asked!r}; set "
                                  f"{name} {type(asked)()!r} to take the checkpoint's")


def initial_net(initial_weights: str, seed: int, patch_size: int = 0) -> GraspNet:
    """W to start from: the checkpoint at ``initial_weights`` (weights only), or a fresh
    net initialised after ``torch.manual_seed(seed)``.

    ``patch_size``: the side of the CNN's grasp patch in px. 0 takes the checkpoint's (a
    fresh net: 64 px); any other value builds a fresh net of that size, or checks that
    the checkpoint has it.

    Raises
    ------
    CheckpointError
        If the checkpoint is missing or refused, or its patch is not ``patch_size``.
    ValueError
        If ``patch_size`` does not fit the net.
    """
    if isinstance(patch_size, bool) or not isinstance(patch_size, int) or patch_size < 0:
        raise ValueError(f"patch_size must be an int >= 0 (0: the checkpoint's), got "
                         f"{patch_size!r}")
    if initial_weights:
        checkpoint = load_checkpoint(Path(initial_weights).expanduser())
        check_net_view(initial_weights, checkpoint.config, patch_size)
        return checkpoint.build_net()
    torch.manual_seed(seed)
    return GraspNet(GraspNetConfig(patch_size=patch_size) if patch_size else None)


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

    def load(self, config: RunConfig, log: logging.Logger | None = None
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
        learner = Learner(checkpoint.build_net(), config.learner)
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
        patches, angles, targets = _records(learner.data, first)
        stats = learner.stats
        tensors = {
            "patches": torch.from_numpy(patches),
            "angles": torch.from_numpy(angles),
            "targets": torch.from_numpy(targets),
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
                counters={name: int(meta[name] if name not in _LATER_COUNTERS
                                    else meta.get(name, "0")) for name in _STATS_COUNTERS},
                numpy_rng=json.loads(meta["numpy_rng"]), torch_rng=tensors["torch_rng"])
        except (KeyError, ValueError, TypeError) as error:
            raise CheckpointError(f"{path}: corrupt learner data: {error}") from error
        if not len(state.patches) == len(state.angles) == len(state.targets):
            raise CheckpointError(f"{path}: corrupt learner data: {len(state.patches)} patches, "
                                  f"{len(state.angles)} angles, {len(state.targets)} targets")
        if not np.isfinite(state.targets).all():
            raise CheckpointError(f"{path}: non-finite training targets")
        return state


def _records(data: ReplayData, first: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Copies of records ``first:`` of the data set. The pending file is rewritten after
    every transition and holds only the records since the last update: copying just
    those (not the whole data set, as ``ReplayData.arrays()`` does) keeps that write's
    memory and time independent of how much has been learned."""
    n = len(data)
    # ReplayData keeps its records in the first len(data) rows of these growing arrays.
    return (data._patches[first:n].copy(), data._angles[first:n].copy(),
            data._targets[first:n].copy())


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
    learner
        Continue this learner (e.g. the protocol's, already initialised on the prior)
        instead of building one; ``config.learner`` must be its config, and the run
        starts at an iteration boundary. Not with ``resume``.
    label
        Prefix of the run's log lines (e.g. the object and learner kind).
    """

    def __init__(self, config: RunConfig, store: LearnerStore | None = None,
                 resume: bool = True, log: logging.Logger | None = None,
                 learner: Learner | None = None, label: str = "") -> None:
        self.config = config
        self.store = store
        self.log = log or _LOG
        self.label = f"{label} " if label else ""
        self.resumed = bool(learner is None and store and resume and store.exists())
        if self.resumed:
            self.learner, self.pending, self._first_pending = store.load(config, self.log)
            check_net_view(f"{store.checkpoint} (the run to resume)",
                           self.learner.net.config, config.patch_size)
        else:
            if learner is None:
                learner = Learner(initial_net(config.initial_weights, config.seed,
                                              config.patch_size),
                                  config.learner)
            elif learner.config != config.learner:
                raise ValueError("config.learner is not the config of the learner given")
            self.learner = learner
            self.pending, self._first_pending = 0, len(learner.data)
        if config.learner.vote_weights == "prior" and self.learner.vote_net is None:
            # Resumed or new: the vote compares the prior's predicted reward.
            if not config.initial_weights:
                raise ValueError("vote_weights 'prior' votes with the initial weights: give "
                                 "initial_weights (the R^R prior)")
            self.learner.vote_with(initial_net(config.initial_weights, config.seed,
                                               config.patch_size))
        if not self.resumed and store is not None:
            store.save_iteration(self.learner, config.seed)
        if self.pending >= config.episodes_per_iteration and not self.done:
            self._update()  # the update that a stop interrupted

    @classmethod
    def around(cls, learner: Learner, episodes_per_iteration: int, label: str = "",
               log: logging.Logger | None = None) -> LearningRun:
        """The schedule for a learner held in memory only (the in-process protocol)."""
        return cls(RunConfig(learner.config, episodes_per_iteration), learner=learner,
                   label=label, log=log)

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
        s = self.learner.stats
        self.log.info(f"{self.label}iteration {self.learner.iteration}: updated W on "
                      f"{len(self.learner.data)} records, loss {loss:.4f} ({s.forces} forces, "
                      f"{s.ignored_collaborative} ignored as collaborative)")
        return loss
