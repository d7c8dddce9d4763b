"""Issue 9 defect 4: ``bringup --prior`` and ``graph_benchmark --initial-weights`` answer
bad weights with one line naming the file and the problem, and exit 1 (no traceback),
before any node starts."""

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from mixadv_ros.learning.checkpoints import save_checkpoint
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig
from mixadv_ros.tools import bringup, graph_benchmark

ROOT = Path(__file__).resolve().parents[1]


def _bad_weights(tmp_path: Path) -> dict[str, Path]:
    good = save_checkpoint(tmp_path / "good.safetensors", GraspNet(GraspNetConfig()),
                           iteration=0, learner_kind="prior", seed=0)
    blob = good.read_bytes()
    truncated = tmp_path / "truncated.safetensors"
    truncated.write_bytes(blob[: len(blob) // 2])
    random_bytes = tmp_path / "random.safetensors"
    random_bytes.write_bytes(np.random.default_rng(0).integers(0, 256, 4096, np.uint8).tobytes())
    pickled = tmp_path / "weights.pt"
    torch.save(GraspNet(GraspNetConfig()).state_dict(), pickled)
    plain_pickle = tmp_path / "plain.pkl"
    plain_pickle.write_bytes(pickle.dumps({"conv1.weight": [1.0, 2.0]}))
    return {"truncated": truncated, "random bytes": random_bytes, "torch pickle": pickled,
            "plain pickle": plain_pickle, "missing": tmp_path / "missing.safetensors"}


TOOLS = {
    "bringup": (bringup.main, "--prior"),
    "graph_benchmark": (graph_benchmark.main, "--initial-weights"),
}


@pytest.mark.parametrize("tool", sorted(TOOLS))
def test_bad_weights_get_one_line_and_exit_1(tool, tmp_path, capsys):
    main, option = TOOLS[tool]
    for what, path in _bad_weights(tmp_path).items():
        assert main([option, str(path), "--out", str(tmp_path / "out")]) == 1, what
        err = capsys.readouterr().err
        lines = [line for line in err.splitlines() if "error" in line]
        assert len(lines) == 1, (what, err)
        assert "Traceback" not in err and str(path) in lines[0], (what, err)
        assert lines[0].startswith(f"{tool}: error: {option}: "), (what, err)
    assert not (tmp_path / "out" / "prior.safetensors").exists()  # nothing started


@pytest.mark.parametrize("tool", sorted(TOOLS))
def test_bad_weights_from_the_command_line_print_exactly_one_line(tool, tmp_path):
    _, option = TOOLS[tool]
    bad = _bad_weights(tmp_path)["random bytes"]
    done = subprocess.run(
        [sys.executable, "-m", f"mixadv_ros.tools.{tool}", option, str(bad), "--out",
         str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 1, done
    assert done.stdout == "", done.stdout
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "not a safetensors file" in lines[0], done.stderr
