"""The state a protocol stage hands to its children, and its files on disk.

A :class:`StageState` is what the shared iterations of one (object, seed, second agent)
leave for the learner branches that fork from it: the learner (W, Adam, data set,
random states, counters), the episode streams and the episode counter. The protocol
keeps one on disk while any of its branches is left to run (:func:`save_stage`), so
that ``--resume`` forks the branches left from it instead of playing the prior and the
shared iterations again (at the paper's sizes and a 128 px patch, about 26 minutes of
one core per seed).

A learner branch keeps its own state the same way every few minutes while it trains
(with the force records it has written since the fork), so that a resume continues it
from there instead of from the fork; a prior keeps its learner between chunks of its
updates the same way.

A stage's files, beside one another under ``<out>/stages/``:

* ``<name>.safetensors``, ``<name>.data.safetensors``, ``<name>.pending.safetensors``:
  the learner, as the learner node keeps its own (``learning.run.LearnerStore``);
* ``<name>.json``: the episode streams' states, the episode counter, the seconds the
  stage took, the learner's config and (a branch's) force records. It is written last,
  so a stage is on disk whole or not at all.

Every file is read as untrusted input (safetensors and JSON, no pickle); a stage that
is missing a file, is corrupt or was written with another learner config is refused
with a :class:`StageError` naming the file and what is wrong, and the protocol plays the
stage again.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mixadv_ros.learning.algorithm import Learner, LearnerConfig
from mixadv_ros.learning.checkpoints import CheckpointError, load_checkpoint, write_atomic
from mixadv_ros.learning.grasp_net import GraspNetConfig
from mixadv_ros.learning.run import LearnerStore, RunConfig
from mixadv_ros.seeding import EpisodeStreams

STAGE_FORMAT = "mixadv_ros.protocol_stage"
STAGE_FORMAT_VERSION = 1


@dataclass
class StageState:
    """What a stage hands to its children: the learner, the streams, the episode counter
    and the exploration rule's state (pickled between processes); a branch's kept state
    also holds the force records (plain dicts) it has written since the fork."""

    object: str
    seed: int
    learner: Learner
    streams: EpisodeStreams
    state: dict
    forces: list[dict] = field(default_factory=list)


class StageError(ValueError):
    """A stage's files are missing, unreadable or not the stage asked for."""


def stage_paths(path: Path) -> tuple[Path, ...]:
    """Every file of the stage whose learner checkpoint is ``path``."""
    store = LearnerStore(path)
    return store.checkpoint, store.data, store.pending, path.with_suffix(".json")


def save_stage(path: Path, stage: StageState, seconds: dict[str, float]) -> None:
    """Write ``stage`` (and the ``seconds`` its iterations took) to ``path`` and the
    files beside it; the JSON file last."""
    LearnerStore(path).save_iteration(stage.learner, stage.seed)
    streams = {role: getattr(stage.streams, role).bit_generator.state
               for role in EpisodeStreams.ROLES}
    record = {"format": STAGE_FORMAT, "format_version": STAGE_FORMAT_VERSION,
              "object": stage.object, "seed": stage.seed,
              "iteration": stage.learner.iteration, "state": stage.state,
              "streams": streams, "seconds": seconds,
              "learner_config": _config_json(stage.learner.config),
              "forces": list(stage.forces)}
    write_atomic(path.with_suffix(".json"), json.dumps(record).encode())


def load_stage(path: Path, obj: str, seed: int, config: LearnerConfig, iteration: int | range,
               net: GraspNetConfig, vote_net: Path | None = None
               ) -> tuple[StageState, dict[str, float]]:
    """The stage of (``obj``, ``seed``) at ``iteration`` (or at one of a range of
    iterations: a branch's kept state) that ``save_stage`` wrote to
    ``path``, with its learner built on ``config`` (which must be the one it was written
    with) around a net of ``net``'s architecture and, given ``vote_net`` (a checkpoint:
    the prior), voting with that net.

    Raises
    ------
    StageError
        Naming the file and what is missing, corrupt or different.
    """
    sidecar = path.with_suffix(".json")
    try:
        record = json.loads(sidecar.read_text())
    except FileNotFoundError as error:
        raise StageError(f"{sidecar}: no such file (the stage was not written whole)") \
            from error
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise StageError(f"{sidecar}: not readable JSON ({error})") from error
    if not isinstance(record, dict) or record.get("format") != STAGE_FORMAT \
            or record.get("format_version") != STAGE_FORMAT_VERSION:
        raise StageError(f"{sidecar}: not a protocol stage of format version "
                         f"{STAGE_FORMAT_VERSION}")
    iterations = iteration if isinstance(iteration, range) else range(iteration, iteration + 1)
    found = (record.get("object"), record.get("seed"), record.get("iteration"))
    if found[:2] != (obj, seed) or not isinstance(found[2], int) or found[2] not in iterations:
        wanted = (f"iteration {iteration}" if not isinstance(iteration, range) else
                  f"an iteration in {iterations.start}..{iterations.stop - 1}")
        raise StageError(f"{sidecar}: the stage of {found[0]!r} seed {found[1]!r} at iteration "
                         f"{found[2]!r}, not of {obj!r} seed {seed} at {wanted}")
    if record.get("learner_config") != _config_json(config):
        raise StageError(f"{sidecar}: written with another learner config (was "
                         f"{record.get('learner_config')!r}, now {_config_json(config)!r})")
    try:
        learner, observed, _ = LearnerStore(path).load(RunConfig(learner=config))
        if vote_net is not None:
            learner.vote_with(load_checkpoint(vote_net).build_net())
    except (CheckpointError, ValueError, RuntimeError) as error:
        raise StageError(f"{path}: {error}") from error
    if learner.net.config != net:
        raise StageError(f"{path}: a net of {learner.net.config}, the run's is {net}")
    if learner.iteration != found[2] or observed:
        raise StageError(f"{path}: a learner at iteration {learner.iteration} with "
                         f"{observed} transitions since its update, not one just updated "
                         f"to iteration {found[2]}")
    try:
        streams = EpisodeStreams(*(_generator(record["streams"][role])
                                   for role in EpisodeStreams.ROLES))
        state = {"episode": int(record["state"]["episode"]),
                 "failed": bool(record["state"]["failed"])}
        state |= {str(k): int(v) for k, v in record["state"].items() if k not in state}
        seconds = {str(k): float(v) for k, v in record["seconds"].items()}
        forces = record.get("forces", [])
        if not isinstance(forces, list) or not all(isinstance(f, dict) for f in forces):
            raise TypeError("forces: not a list of records")
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        raise StageError(f"{sidecar}: a malformed entry ({error!r})") from error
    return StageState(obj, seed, learner, streams, state, forces), seconds


def remove_stage(path: Path) -> None:
    """Delete a stage's files (its branches have all finished); the JSON file first, so
    that a stop half-way leaves no stage that looks whole."""
    for file in reversed(stage_paths(path)):
        file.unlink(missing_ok=True)


def _generator(state: dict) -> np.random.Generator:
    """A numpy generator (PCG64, what ``np.random.default_rng`` makes) in ``state``."""
    if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
        raise ValueError(f"not a PCG64 state: {state!r:.80}")
    generator = np.random.Generator(np.random.PCG64())
    generator.bit_generator.state = state
    return generator


def _config_json(config: LearnerConfig) -> dict:
    return json.loads(json.dumps(dataclasses.asdict(config), default=str))
