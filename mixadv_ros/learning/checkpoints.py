"""Safe storage of the grasp CNN's weights W and training metadata.

Checkpoints and weight messages are safetensors blobs; nothing is ever unpickled, so a
file or message from an untrusted source can only be refused, not executed. The blob
holds the net's tensors under ``net/<state-dict name>`` and, in a checkpoint, the
optimizer's tensors under ``optimizer/<param index>/<key>``. Its header's string
metadata holds the format tag, the :class:`GraspNetConfig` (JSON), and for a checkpoint
the iteration, learner kind, seed and the optimizer's non-tensor state (JSON).

Every load checks, and refuses with :class:`CheckpointError` naming the problem: a
truncated blob, bytes that are not safetensors (including pickles / ``torch.save``
archives), a foreign blob (no or another format tag, another architecture than
expected, tensors whose names, shapes or dtypes do not match the net), and NaN/Inf
values.

Files are written atomically: a temporary file in the same directory, fsync, then
``os.replace`` and an fsync of the directory, so a reader sees the old checkpoint or the
new one, never a partial file.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import struct
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load as safetensors_load
from safetensors.torch import save as safetensors_save

from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig

_LOG = logging.getLogger(__name__)

FORMAT = "mixadv_ros.grasp_net"
FORMAT_VERSION = "1"
_NET = "net/"
_OPTIMIZER = "optimizer/"
_HEADER_LENGTH_BYTES = 8
_MAX_HEADER_BYTES = 100 * 1024 * 1024  # safetensors' own limit
_PICKLE_PROTOCOL_OPCODE = 0x80
_ZIP_MAGIC = b"PK\x03\x04"  # torch.save archives are zip files holding a pickle
_CHECKPOINT_KEYS = ("iteration", "learner_kind", "seed")


class CheckpointError(ValueError):
    """A checkpoint or weights blob was refused; the message says why."""


@dataclass
class Checkpoint:
    """A loaded, validated checkpoint."""

    # Architecture of the stored net.
    config: GraspNetConfig
    # The net's state dict (float32 CPU tensors), ready for ``load_state_dict``.
    state_dict: dict[str, torch.Tensor]
    # Training iteration (batch of Algorithm 1) the weights belong to.
    iteration: int
    # Which learner produced them, e.g. "baseline" or "mixed".
    learner_kind: str
    # Seed of the run.
    seed: int
    # ``torch.optim.Optimizer.state_dict()`` when one was saved, else None.
    optimizer_state: dict[str, Any] | None

    def build_net(self) -> GraspNet:
        """A new :class:`GraspNet` with these weights."""
        net = GraspNet(self.config)
        net.load_state_dict(self.state_dict)
        return net

    def restore(self, net: GraspNet, optimizer: torch.optim.Optimizer | None = None) -> None:
        """Load the weights into ``net`` and, if given, the optimizer state into ``optimizer``."""
        if net.config != self.config:
            raise CheckpointError(
                f"checkpoint is for {self.config}, the net is {net.config}: foreign weights"
            )
        net.load_state_dict(self.state_dict)
        if optimizer is not None:
            if self.optimizer_state is None:
                raise CheckpointError("the checkpoint holds no optimizer state")
            optimizer.load_state_dict(self.optimizer_state)


def save_checkpoint(
    path: str | os.PathLike[str],
    net: GraspNet,
    *,
    iteration: int,
    learner_kind: str,
    seed: int,
    optimizer: torch.optim.Optimizer | None = None,
) -> Path:
    """Write a checkpoint atomically.

    Parameters
    ----------
    path
        Target file; its directory must exist. An existing file is replaced.
    net
        The grasp CNN; its weights must be finite.
    iteration
        Training iteration (>= 0).
    learner_kind
        Non-empty name of the learner, e.g. "baseline" or "mixed".
    seed
        Seed of the run.
    optimizer
        Optional optimizer whose state is stored too (its non-tensor state must be JSON
        values).

    Returns
    -------
    pathlib.Path
        The written path.
    """
    metadata = _run_metadata(iteration, learner_kind, seed)
    tensors = _net_tensors(net)
    if optimizer is not None:
        optimizer_tensors, optimizer_metadata = _encode_optimizer(optimizer)
        tensors.update(optimizer_tensors)
        metadata.update(optimizer_metadata)
    blob = _encode(net.config, tensors, metadata)
    target = Path(path)
    write_atomic(target, blob)
    _LOG.info("wrote checkpoint %s (iteration %d, %d bytes)", target, iteration, len(blob))
    return target


def load_checkpoint(
    path: str | os.PathLike[str], expected_config: GraspNetConfig | None = None
) -> Checkpoint:
    """Read and validate a checkpoint written by :func:`save_checkpoint`.

    Parameters
    ----------
    path
        Checkpoint file.
    expected_config
        When given, a checkpoint of another architecture is refused as foreign.

    Raises
    ------
    CheckpointError
        Truncated, not safetensors (e.g. a pickle, never unpickled), foreign, or
        non-finite; the message names the file and the problem.
    """
    target = Path(path)
    try:
        blob = target.read_bytes()
    except OSError as error:
        raise CheckpointError(f"{target}: cannot read checkpoint: {error}") from error
    config, net_state, optimizer_tensors, metadata = _decode(blob, str(target), expected_config)
    missing = [key for key in _CHECKPOINT_KEYS if key not in metadata]
    if missing:
        raise CheckpointError(f"{target}: not a checkpoint (a weights blob?): no {missing}")
    try:
        iteration, seed = int(metadata["iteration"]), int(metadata["seed"])
    except ValueError as error:
        raise CheckpointError(f"{target}: corrupt metadata: {error}") from error
    optimizer_state = None
    if "optimizer_param_groups" in metadata:
        optimizer_state = _decode_optimizer(optimizer_tensors, metadata, str(target))
    elif optimizer_tensors:
        raise CheckpointError(f"{target}: optimizer tensors without optimizer metadata")
    return Checkpoint(
        config=config,
        state_dict=net_state,
        iteration=iteration,
        learner_kind=metadata["learner_kind"],
        seed=seed,
        optimizer_state=optimizer_state,
    )


def _run_metadata(iteration: int, learner_kind: str, seed: int) -> dict[str, str]:
    if isinstance(iteration, bool) or not isinstance(iteration, int) or iteration < 0:
        raise ValueError(f"iteration must be an int >= 0, got {iteration!r}")
    if not isinstance(learner_kind, str) or not learner_kind.strip():
        raise ValueError(f"learner_kind must be a non-empty string, got {learner_kind!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"seed must be an int, got {seed!r}")
    return {"iteration": str(iteration), "learner_kind": learner_kind, "seed": str(seed)}


def weights_to_bytes(net: GraspNet, *, iteration: int | None = None, learner_kind: str = "",
                     seed: int = 0) -> bytes:
    """The net's weights and config as a safetensors blob, e.g. for a weights message.

    With ``iteration`` (and ``learner_kind``) the header also names the training
    iteration, learner and seed (see :func:`blob_iteration`).
    """
    metadata = {} if iteration is None else _run_metadata(iteration, learner_kind, seed)
    return _encode(net.config, _net_tensors(net), metadata)


def blob_iteration(blob: bytes) -> int | None:
    """The training iteration named in a validated blob's header, or ``None``."""
    header = _read_header(bytes(blob), "weights blob")
    value = (header.get("__metadata__") or {}).get("iteration")
    try:
        return int(value) if value is not None else None
    except ValueError:
        return None


def weights_from_bytes(
    blob: bytes | bytearray | memoryview, expected_config: GraspNetConfig | None = None
) -> dict[str, torch.Tensor]:
    """Validate a blob from :func:`weights_to_bytes` (or a checkpoint) and return its
    state dict.

    Parameters
    ----------
    blob
        Untrusted bytes.
    expected_config
        The receiving net's config; a blob of another architecture is refused.

    Raises
    ------
    CheckpointError
        As :func:`load_checkpoint`.
    """
    if not isinstance(blob, (bytes, bytearray, memoryview)):
        raise TypeError(f"blob must be bytes, got {type(blob).__name__}")
    _, net_state, _, _ = _decode(bytes(blob), "weights blob", expected_config)
    return net_state


def _net_tensors(net: GraspNet) -> dict[str, torch.Tensor]:
    if not isinstance(net, GraspNet):
        raise TypeError(f"net must be a GraspNet, got {type(net).__name__}")
    tensors = {}
    for name, tensor in net.state_dict().items():
        if not torch.isfinite(tensor).all():
            raise ValueError(f"refusing to store non-finite (NaN/Inf) weights in {name!r}")
        tensors[_NET + name] = tensor.detach().to("cpu").contiguous().clone()
    return tensors


def _encode(
    config: GraspNetConfig, tensors: dict[str, torch.Tensor], metadata: dict[str, str]
) -> bytes:
    header = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "config": json.dumps(config.to_dict(), sort_keys=True),
        **metadata,
    }
    return safetensors_save(tensors, metadata=header)


def _encode_optimizer(
    optimizer: torch.optim.Optimizer,
) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    state = optimizer.state_dict()
    tensors: dict[str, torch.Tensor] = {}
    scalars: dict[str, dict[str, Any]] = {}
    for index, parameter_state in state["state"].items():
        for key, value in parameter_state.items():
            if "/" in key:
                raise ValueError(f"optimizer state key {key!r} contains '/'")
            if torch.is_tensor(value):
                if value.is_floating_point() and not torch.isfinite(value).all():
                    raise ValueError(f"refusing to store non-finite optimizer state {key!r}")
                tensors[f"{_OPTIMIZER}{index}/{key}"] = value.detach().to("cpu").contiguous()
            else:
                scalars.setdefault(str(index), {})[key] = value
    try:
        metadata = {
            "optimizer_param_groups": json.dumps(state["param_groups"]),
            "optimizer_scalars": json.dumps(scalars),
        }
    except TypeError as error:
        raise ValueError(f"optimizer state is not JSON-serialisable: {error}") from error
    return tensors, metadata


def _decode_optimizer(
    tensors: dict[str, torch.Tensor], metadata: dict[str, str], source: str
) -> dict[str, Any]:
    try:
        param_groups = json.loads(metadata["optimizer_param_groups"])
        scalars = json.loads(metadata.get("optimizer_scalars", "{}"))
        state: dict[int, dict[str, Any]] = {}
        for index, values in scalars.items():
            state.setdefault(int(index), {}).update(values)
        for name, tensor in tensors.items():
            index, key = name[len(_OPTIMIZER) :].split("/", 1)
            state.setdefault(int(index), {})[key] = tensor
    except (ValueError, TypeError, AttributeError) as error:
        raise CheckpointError(f"{source}: corrupt optimizer state: {error}") from error
    if not isinstance(param_groups, list):
        raise CheckpointError(f"{source}: corrupt optimizer state: param_groups is not a list")
    return {"state": dict(sorted(state.items())), "param_groups": param_groups}


def _decode(
    blob: bytes, source: str, expected_config: GraspNetConfig | None
) -> tuple[GraspNetConfig, dict[str, torch.Tensor], dict[str, torch.Tensor], dict[str, str]]:
    header = _read_header(blob, source)
    metadata = header.pop("__metadata__", None) or {}
    if metadata.get("format") != FORMAT:
        raise CheckpointError(
            f"{source}: foreign weights: format tag is {metadata.get('format')!r}, "
            f"expected {FORMAT!r}"
        )
    if metadata.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"{source}: unsupported format_version {metadata.get('format_version')!r}"
        )
    try:
        config = GraspNetConfig.from_dict(json.loads(metadata["config"]))
    except (KeyError, ValueError, TypeError) as error:
        raise CheckpointError(f"{source}: corrupt or missing net config: {error}") from error
    if expected_config is not None and config != expected_config:
        raise CheckpointError(
            f"{source}: foreign weights: stored architecture {config} differs from the "
            f"expected {expected_config}"
        )
    try:
        tensors = safetensors_load(blob)
    except SafetensorError as error:
        raise CheckpointError(f"{source}: corrupt safetensors data: {error}") from error
    net_state = {name[len(_NET) :]: t for name, t in tensors.items() if name.startswith(_NET)}
    optimizer = {name: t for name, t in tensors.items() if name.startswith(_OPTIMIZER)}
    stray = sorted(set(tensors) - {_NET + name for name in net_state} - set(optimizer))
    if stray:
        raise CheckpointError(f"{source}: foreign weights: unexpected tensors {stray[:5]}")
    _check_net_state(net_state, config, source)
    for name, tensor in optimizer.items():
        if tensor.is_floating_point() and not torch.isfinite(tensor).all():
            raise CheckpointError(f"{source}: non-finite (NaN/Inf) values in {name!r}")
    return config, net_state, optimizer, metadata


def _read_header(blob: bytes, source: str) -> dict[str, Any]:
    """Parse the safetensors header ourselves, for precise refusals."""
    if len(blob) < _HEADER_LENGTH_BYTES:
        raise CheckpointError(
            f"{source}: truncated or empty: {len(blob)} bytes, not a safetensors file"
        )
    (header_length,) = struct.unpack("<Q", blob[:_HEADER_LENGTH_BYTES])
    available = len(blob) - _HEADER_LENGTH_BYTES
    header: object = None
    if header_length <= min(available, _MAX_HEADER_BYTES):
        raw = blob[_HEADER_LENGTH_BYTES : _HEADER_LENGTH_BYTES + header_length]
        try:
            header = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            header = None
    if not isinstance(header, dict):
        raise CheckpointError(f"{source}: {_describe_non_safetensors(blob, header_length)}")
    data_length = available - header_length
    try:
        ends = [
            int(entry["data_offsets"][1]) for key, entry in header.items() if key != "__metadata__"
        ]
        end = max(ends, default=0)
    except (KeyError, TypeError, ValueError, IndexError) as error:
        raise CheckpointError(f"{source}: corrupt safetensors header: {error}") from error
    if end > data_length:
        raise CheckpointError(
            f"{source}: truncated: the header declares {end} bytes of tensor data but "
            f"only {data_length} follow it"
        )
    if end < data_length:
        raise CheckpointError(
            f"{source}: corrupt: {data_length - end} stray bytes after the tensor data"
        )
    return header


def _describe_non_safetensors(blob: bytes, header_length: int) -> str:
    if blob[0] == _PICKLE_PROTOCOL_OPCODE and 2 <= blob[1] <= 5:
        return "is a pickle, not safetensors; refusing to unpickle untrusted data"
    if blob.startswith(_ZIP_MAGIC):
        return (
            "is a zip archive (torch.save pickle format), not safetensors; refusing to "
            "unpickle untrusted data"
        )
    return (
        f"not a safetensors file, or truncated in its header (declared header length "
        f"{header_length}, {len(blob) - _HEADER_LENGTH_BYTES} bytes follow)"
    )


def _check_net_state(state: dict[str, torch.Tensor], config: GraspNetConfig, source: str) -> None:
    with torch.device("meta"):  # shapes only, no allocation
        expected = GraspNet(config).state_dict()
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    if missing or unexpected:
        raise CheckpointError(
            f"{source}: foreign weights: tensor names do not match the net "
            f"(missing {missing[:5]}, unexpected {unexpected[:5]})"
        )
    for name, reference in expected.items():
        tensor = state[name]
        if tensor.shape != reference.shape or tensor.dtype != reference.dtype:
            raise CheckpointError(
                f"{source}: foreign weights: {name!r} is {tensor.dtype} "
                f"{tuple(tensor.shape)}, the net needs {reference.dtype} {tuple(reference.shape)}"
            )
        if not torch.isfinite(tensor).all():
            raise CheckpointError(f"{source}: non-finite (NaN/Inf) weights in {name!r}")


def write_atomic(path: Path, blob: bytes) -> None:
    """Write ``blob`` to ``path`` through a temporary file in the same directory, fsync
    and rename, so that a reader sees the old file or the new one, never a part."""
    directory = path.parent if str(path.parent) else Path(".")
    fd, temp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    try:
        try:
            view = memoryview(blob)
            while view:
                view = view[os.write(fd, view) :]
            os.fchmod(fd, 0o644)
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(temp_name, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temp_name)
        raise
    _fsync_directory(directory)


def _fsync_directory(directory: Path) -> None:
    # Makes the rename durable; not every platform/file system can open a directory.
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
