"""Train the learner offline from a rosbag2 (e.g. written by the ``recorder`` node).

The bag's messages are read in their recorded order, deserialised into the rclpy
message classes, and fed to the same ``TransitionAssembler`` and the same
``LearningRun`` schedule (``Learner.observe`` per transition, ``Learner.update`` after
every M) as the live ``learner`` node, with the bag's receive times as the assembly
clock. With the same settings and initial weights the result equals the live
learner's weights on the same episodes.

    python -m mixadv_ros.tools.offline BAG --out CKPT [--params-file config/learner.yaml]
        [--kind mixed] [--episodes-per-iteration 10] [--seed 0] ...

(``python -m mixadv_ros.nodes.recorder --offline BAG --out CKPT ...`` is the same.)
The checkpoint is written with its data-set and pending files beside it, so a learner
node started with ``checkpoint:=CKPT`` continues from it. Stamps are checked against the
bag's receive times (``max_clock_skew``, as the live node checks them against its clock).

Bad input — initial weights that do not load, a bag that cannot be read, a bad setting —
ends with one line on stderr saying what is wrong and exit code 1.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from pathlib import Path

import yaml
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader, ReaderError

from mixadv_ros.graph.transitions import ASSEMBLER_TOPICS, split_topic
from mixadv_ros.learning.checkpoints import CheckpointError
from mixadv_ros.learning.grasp_net import configure_cpu
from mixadv_ros.learning.run import LearnerStore, LearningRun
from mixadv_ros.nodes.learner import LearnerNodeConfig
from mixadv_ros.nodes.recorder import type_name

_LOG = logging.getLogger(__name__)


def train_from_bag(bag: str | Path, config: LearnerNodeConfig,
                   cells: list[str] | None = None, out: str | Path | None = None,
                   log: logging.Logger | None = None) -> LearningRun:
    """Learn from every complete episode in ``bag``.

    Parameters
    ----------
    bag
        The rosbag2 directory.
    config
        The learner's settings (``config.checkpoint`` is not read: training starts from
        ``config.initial_weights``).
    cells
        Cell namespaces to learn from; None = every cell in the bag.
    out
        Checkpoint to write at the end (with its data-set and pending files); None = none.

    Returns
    -------
    LearningRun
        The trained run (``run.learner``, ``run.iteration``).
    """
    log = log or _LOG
    run = LearningRun(config.run_config(), store=None, log=log)
    assembler = config.assembler(log)
    with Reader(Path(bag)) as reader:
        wanted = []
        for connection in reader.connections:
            split = split_topic(connection.topic, cells)
            if split is None:
                continue
            expected = type_name(ASSEMBLER_TOPICS[split[1]])
            if connection.msgtype != expected:
                log.warning(f"{connection.topic}: skipped, recorded as {connection.msgtype}, "
                            f"the contract has {expected}")
                continue
            wanted.append(connection)
        for connection, timestamp, raw in reader.messages(connections=wanted):
            cell, relative = split_topic(connection.topic, cells)
            try:
                msg = deserialize_message(bytes(raw), ASSEMBLER_TOPICS[relative])
            except Exception as error:  # rclpy raises several kinds for bad CDR bytes
                raise ReaderError(f"{connection.topic}: a message at {timestamp} ns does "
                                  f"not deserialise: {error}") from error
            for assembled in assembler.add(relative, msg, cell, now=timestamp * 1e-9,
                                           clock_ns=timestamp):
                run.observe(assembled.transition)
    stats = assembler.stats
    log.info(f"{bag}: {stats.emitted} transitions ({stats.aborted} aborted, "
             f"{stats.dropped_incomplete} incomplete, {stats.dropped_malformed} malformed "
             f"dropped) -> iteration {run.iteration}, {run.pending} pending")
    if out is not None:
        run.save(LearnerStore(out))
        log.info(f"wrote {out}")
    return run


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m mixadv_ros.tools.offline",
        description="Train the learner from a rosbag2 of the episode topics.")
    parser.add_argument("bag", type=Path, help="rosbag2 directory")
    parser.add_argument("--out", type=Path, required=True, help="checkpoint to write")
    parser.add_argument("--params-file", type=Path,
                        help="the learner node's YAML (/learner: ros__parameters:)")
    parser.add_argument("--cells", nargs="+", help="cells to learn from (default: all)")
    for field in dataclasses.fields(LearnerNodeConfig):
        if field.name in ("cells", "checkpoint"):
            continue
        kind = {bool: _boolean, int: int, float: float}.get(type(field.default), str)
        parser.add_argument("--" + field.name.replace("_", "-"), type=kind, default=None,
                            help=f"{field.metadata.get('description', '')} "
                                 f"(default {field.default!r})")
    return parser


def _boolean(text: str) -> bool:
    if text.lower() in ("true", "1", "yes"):
        return True
    if text.lower() in ("false", "0", "no"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def _file_parameters(path: Path) -> dict:
    document = yaml.safe_load(path.read_text()) or {}
    section = document.get("/learner", document.get("learner", {})) or {}
    return dict(section.get("ros__parameters", {}) or {})


def config_from_args(args: argparse.Namespace) -> LearnerNodeConfig:
    """Defaults, then the params file, then the command line."""
    values = _file_parameters(args.params_file) if args.params_file else {}
    for field in dataclasses.fields(LearnerNodeConfig):
        value = getattr(args, field.name, None)
        if value is not None and field.name != "cells":
            values[field.name] = value
    values.pop("checkpoint", None)
    if "cells" in values:
        values["cells"] = tuple(values["cells"])
    return LearnerNodeConfig(**values)


def main(argv: list[str] | None = None) -> int:
    """``offline_learner``: 0 on success; 1, with one line on stderr, on bad input."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    configure_cpu(1)
    args = _parser().parse_args(argv)
    try:
        config = config_from_args(args)
        from_file = bool(args.params_file) and "cells" in _file_parameters(args.params_file)
        cells = args.cells or (list(config.cells) if from_file else None)
        if not args.bag.is_dir():
            raise ReaderError(f"{args.bag}: not a rosbag2 directory")
        train_from_bag(args.bag, config, cells, args.out)
    except CheckpointError as error:
        print(f"offline_learner: initial weights refused: {error}", file=sys.stderr)
        return 1
    except ReaderError as error:
        print(f"offline_learner: cannot read the bag: {error}", file=sys.stderr)
        return 1
    except (ValueError, TypeError, OSError, yaml.YAMLError) as error:
        print(f"offline_learner: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
