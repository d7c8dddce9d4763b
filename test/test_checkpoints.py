"""Checkpoints and weight blobs: bit-exact round trip, safe refusals, atomic writes."""

import json
import os
import pickle
from pathlib import Path

import pytest
import torch
from safetensors.torch import save as safetensors_save

from mixadv_ros.learning import checkpoints
from mixadv_ros.learning.checkpoints import (
    CheckpointError,
    load_checkpoint,
    save_checkpoint,
    weights_from_bytes,
    weights_to_bytes,
)
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig

SMALL = GraspNetConfig(conv_channels=(4, 8, 8), fc_channels=(16,))


def _trained_net_and_optimizer() -> tuple[GraspNet, torch.optim.Optimizer]:
    torch.manual_seed(0)
    net = GraspNet(SMALL)
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-3)
    loss = net(torch.randn(4, 3, net.patch_size, net.patch_size)).sum()
    loss.backward()
    optimizer.step()
    return net, optimizer


def _save(path: Path, net: GraspNet, **kwargs) -> Path:
    return save_checkpoint(path, net, iteration=7, learner_kind="mixed", seed=3, **kwargs)


def _tagged_blob(net_tensors: dict[str, torch.Tensor]) -> bytes:
    """A blob with our format tag and the SMALL config but arbitrary net tensors."""
    header = {
        "format": checkpoints.FORMAT,
        "format_version": checkpoints.FORMAT_VERSION,
        "config": json.dumps(SMALL.to_dict()),
    }
    return safetensors_save({f"net/{k}": v for k, v in net_tensors.items()}, metadata=header)


def _assert_same_tensors(first: dict, second: dict) -> None:
    assert first.keys() == second.keys()
    for name in first:
        assert first[name].dtype == second[name].dtype
        assert torch.equal(first[name], second[name]), name


def test_checkpoint_round_trip_is_bit_exact(tmp_path: Path) -> None:
    net, optimizer = _trained_net_and_optimizer()
    path = _save(tmp_path / "w.safetensors", net, optimizer=optimizer)
    checkpoint = load_checkpoint(path, expected_config=SMALL)
    assert (checkpoint.iteration, checkpoint.learner_kind, checkpoint.seed) == (7, "mixed", 3)
    assert checkpoint.config == SMALL
    _assert_same_tensors(checkpoint.state_dict, net.state_dict())

    restored = GraspNet(SMALL)
    restored_optimizer = torch.optim.Adam(restored.parameters(), lr=0.5)
    checkpoint.restore(restored, restored_optimizer)
    _assert_same_tensors(restored.state_dict(), net.state_dict())
    original_state = optimizer.state_dict()["state"]
    for index, values in restored_optimizer.state_dict()["state"].items():
        _assert_same_tensors(values, original_state[index])
    assert restored_optimizer.param_groups[0]["lr"] == 1e-3
    restored_optimizer.step()  # the restored state is usable
    assert os.listdir(tmp_path) == ["w.safetensors"]


def test_checkpoint_without_optimizer_and_build_net(tmp_path: Path) -> None:
    net, _ = _trained_net_and_optimizer()
    checkpoint = load_checkpoint(_save(tmp_path / "w.safetensors", net))
    assert checkpoint.optimizer_state is None
    _assert_same_tensors(checkpoint.build_net().state_dict(), net.state_dict())
    with pytest.raises(CheckpointError, match="no optimizer state"):
        checkpoint.restore(GraspNet(SMALL), torch.optim.SGD(net.parameters(), lr=0.1))


def test_weights_blob_round_trip_is_bit_exact() -> None:
    net, _ = _trained_net_and_optimizer()
    blob = weights_to_bytes(net)
    _assert_same_tensors(weights_from_bytes(blob, expected_config=SMALL), net.state_dict())


def test_refuses_truncated_file(tmp_path: Path) -> None:
    net, _ = _trained_net_and_optimizer()
    path = _save(tmp_path / "w.safetensors", net)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 100])
    with pytest.raises(CheckpointError, match="truncated: the header declares"):
        load_checkpoint(path)
    with pytest.raises(CheckpointError, match="truncated"):
        weights_from_bytes(data[:40])
    with pytest.raises(CheckpointError, match="truncated or empty"):
        weights_from_bytes(b"")


def test_refuses_random_bytes(tmp_path: Path) -> None:
    path = tmp_path / "random.safetensors"
    path.write_bytes(os.urandom(4096))
    with pytest.raises(CheckpointError, match="not a safetensors file"):
        load_checkpoint(path)


def test_refuses_pickle_without_unpickling(tmp_path: Path, monkeypatch) -> None:
    net, _ = _trained_net_and_optimizer()

    def forbidden(*args, **kwargs):
        raise AssertionError("a checkpoint must never be unpickled")

    monkeypatch.setattr(pickle, "loads", forbidden)
    monkeypatch.setattr(pickle, "load", forbidden)
    monkeypatch.setattr(torch, "load", forbidden)
    path = tmp_path / "w.pkl"
    path.write_bytes(pickle.dumps({"state": net.state_dict()}))
    with pytest.raises(CheckpointError, match="is a pickle"):
        load_checkpoint(path)
    archive = tmp_path / "w.pt"
    torch.save(net.state_dict(), archive)
    with pytest.raises(CheckpointError, match=r"zip archive .*refusing to unpickle"):
        load_checkpoint(archive)


def test_refuses_foreign_weights(tmp_path: Path) -> None:
    net, _ = _trained_net_and_optimizer()
    # Another architecture than the receiver expects.
    with pytest.raises(CheckpointError, match="foreign weights: stored architecture"):
        weights_from_bytes(weights_to_bytes(net), expected_config=GraspNetConfig())
    # Right metadata, wrong tensor shapes (someone else's tensors under our tag).
    wider = GraspNet(GraspNetConfig(conv_channels=(6, 8, 8), fc_channels=(16,))).state_dict()
    with pytest.raises(CheckpointError, match=r"foreign weights: 'features\.conv1\.weight' is"):
        weights_from_bytes(_tagged_blob(wider))
    # A plain safetensors file from elsewhere, without our format tag.
    path = tmp_path / "other.safetensors"
    path.write_bytes(safetensors_save({"weight": torch.zeros(3, 3)}))
    with pytest.raises(CheckpointError, match="foreign weights: format tag is None"):
        load_checkpoint(path)
    # Missing tensors.
    partial = {k: v for k, v in net.state_dict().items() if "fc6" not in k}
    with pytest.raises(CheckpointError, match="tensor names do not match the net"):
        weights_from_bytes(_tagged_blob(partial))


@pytest.mark.parametrize("bad_value", [float("nan"), float("inf")])
def test_refuses_non_finite_weights(tmp_path: Path, bad_value: float) -> None:
    net, _ = _trained_net_and_optimizer()
    poisoned = GraspNet(SMALL)
    poisoned.load_state_dict(net.state_dict())
    with torch.no_grad():
        poisoned.classifier.fc6.weight[0, 0, 0, 0] = bad_value
    with pytest.raises(ValueError, match="non-finite"):
        weights_to_bytes(poisoned)  # refused on the way out...
    state = {k: v.clone() for k, v in net.state_dict().items()}
    state["classifier.fc6.weight"][0, 0, 0, 0] = bad_value
    tampered = _tagged_blob(state)
    path = tmp_path / "nan.safetensors"
    path.write_bytes(tampered)
    with pytest.raises(CheckpointError, match="non-finite \\(NaN/Inf\\) weights in 'classifier"):
        load_checkpoint(path)  # ...and on the way in
    with pytest.raises(CheckpointError, match="non-finite"):
        weights_from_bytes(tampered)


def test_weights_blob_is_not_a_checkpoint(tmp_path: Path) -> None:
    net, _ = _trained_net_and_optimizer()
    path = tmp_path / "blob.safetensors"
    path.write_bytes(weights_to_bytes(net))
    with pytest.raises(CheckpointError, match="not a checkpoint"):
        load_checkpoint(path)


def test_failed_write_leaves_no_partial_file(tmp_path: Path, monkeypatch) -> None:
    net, _ = _trained_net_and_optimizer()
    path = _save(tmp_path / "w.safetensors", net)
    previous = path.read_bytes()
    other = GraspNet(SMALL)
    real_write = os.write

    def write_half_then_fail(fd: int, data) -> int:
        real_write(fd, bytes(data[: len(data) // 2]))
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "write", write_half_then_fail)
    with pytest.raises(OSError, match="No space left"):
        _save(path, other)
    with pytest.raises(OSError, match="No space left"):
        _save(tmp_path / "new.safetensors", other)
    monkeypatch.undo()
    assert sorted(os.listdir(tmp_path)) == ["w.safetensors"]  # no temp file, no new file
    assert path.read_bytes() == previous  # the old checkpoint is intact


def test_failed_fsync_leaves_no_partial_file(tmp_path: Path, monkeypatch) -> None:
    net, _ = _trained_net_and_optimizer()

    def fail(fd: int) -> None:
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "fsync", fail)
    with pytest.raises(OSError, match="Input/output error"):
        _save(tmp_path / "w.safetensors", net)
    monkeypatch.undo()
    assert os.listdir(tmp_path) == []


def test_save_refuses_bad_metadata(tmp_path: Path) -> None:
    net, _ = _trained_net_and_optimizer()
    with pytest.raises(ValueError, match="iteration"):
        save_checkpoint(tmp_path / "w", net, iteration=-1, learner_kind="mixed", seed=0)
    with pytest.raises(ValueError, match="learner_kind"):
        save_checkpoint(tmp_path / "w", net, iteration=0, learner_kind=" ", seed=0)
    assert os.listdir(tmp_path) == []
