"""The cheaper training step: the replay arrays, determinism, and the bfloat16 fast path
against float32 (issue 8 item 2)."""

import numpy as np
import pytest
import torch

from mixadv_ros.learning.algorithm import Learner, LearnerConfig, ReplayData
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig
from mixadv_ros.learning.policy import GraspPose
from mixadv_ros.learning.rewards import robot_reward

SMALL = GraspNetConfig(patch_size=32, conv_channels=(8, 8, 16), fc_channels=(32,))


def _learner(seed: int = 3) -> Learner:
    torch.manual_seed(seed)
    learner = Learner(GraspNet(SMALL), LearnerConfig(batch_size=64, seed=seed))
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, (120, 120, 3), dtype=np.uint8)
    for k in range(150):
        pose = GraspPose(float(rng.uniform(10, 110)), float(rng.uniform(10, 110)), 0.37 * k)
        learner.record(image, pose, robot_reward(bool(k % 3), None))
    return learner


def test_replay_data_grows_and_keeps_every_triple() -> None:
    data = ReplayData(4)
    rng = np.random.default_rng(0)
    patches = rng.integers(0, 256, (200, 4, 4, 3), dtype=np.uint8)
    for k, patch in enumerate(patches):
        data.add(patch, k % 18, k / 200)
    stored, angles, targets = data.arrays()
    assert len(data) == 200
    np.testing.assert_array_equal(stored, patches)
    np.testing.assert_array_equal(angles, np.arange(200) % 18)
    np.testing.assert_allclose(targets, np.arange(200) / 200, rtol=1e-6)
    stored[0] = 0  # a copy: the recorded data stays as recorded
    np.testing.assert_array_equal(data.arrays()[0][0], patches[0])
    assert ReplayData(4).arrays()[0].shape == (0, 4, 4, 3)


@pytest.mark.parametrize("precision", ["float32", "bfloat16"])
def test_same_seed_gives_the_same_weights(precision: str) -> None:
    first, second = _learner(), _learner()
    losses = [learner.update(6, precision=precision) for learner in (first, second)]
    assert losses[0] == losses[1]
    for a, b in zip(first.net.state_dict().values(), second.net.state_dict().values(),
                    strict=True):
        assert torch.equal(a, b)


def test_bfloat16_stays_close_to_float32() -> None:
    exact, fast = _learner(), _learner()
    exact_losses = [exact.update(2) for _ in range(4)]
    fast_losses = [fast.update(2, precision="bfloat16") for _ in range(4)]
    np.testing.assert_allclose(fast_losses, exact_losses, atol=0.01)
    x = torch.randn(8, 3, 32, 32)
    with torch.no_grad():
        difference = (torch.sigmoid(exact.net(x)) - torch.sigmoid(fast.net(x))).abs().max()
    assert float(difference) < 0.02
    with pytest.raises(ValueError, match="precision must be one of"):
        exact.update(1, precision="float16")


def test_learning_imports_no_upper_layer() -> None:
    # Issue 9: learning/benchmark.py imported experiment.protocol. Every module of
    # learning/ must load without experiment, nodes, graph, tools or rclpy.
    import subprocess
    import sys
    from pathlib import Path

    import mixadv_ros.learning as learning

    modules = sorted(p.stem for p in Path(learning.__file__).parent.glob("*.py")
                     if p.stem != "__init__")
    assert "benchmark" in modules
    script = (
        "import importlib, sys\n"
        f"for name in {modules!r}:\n"
        "    importlib.import_module('mixadv_ros.learning.' + name)\n"
        "upper = ('mixadv_ros.experiment', 'mixadv_ros.nodes', 'mixadv_ros.graph',\n"
        "         'mixadv_ros.tools', 'rclpy')\n"
        "print(sorted(m for m in sys.modules if m.startswith(upper)))\n")
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]", result.stdout
