"""A lighter graph (issue 8 item 6): a node imports only what it uses, the node processes
run with lean glibc malloc options, and the learner's pending-file rewrite copies only
the records since the last update."""

import json
import subprocess
import sys

import numpy as np
import pytest

from mixadv_ros.tools.processes import MALLOC_ENV, node_env


@pytest.mark.parametrize("module", ["mixadv_ros.nodes.recorder", "mixadv_ros.graph.transitions"])
def test_recorder_and_the_topic_tables_do_not_load_torch(module):
    code = f"import sys, {module}; print('torch' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "False"


def test_node_processes_get_lean_malloc_options_unless_the_caller_set_its_own():
    env = node_env(42, {"PATH": "/usr/bin"})
    assert env["MALLOC_ARENA_MAX"] == "2"
    assert all(env[name] == value for name, value in MALLOC_ENV.items())
    assert node_env(42, {"MALLOC_ARENA_MAX": "8"})["MALLOC_ARENA_MAX"] == "8"


# One image every other freed, after a large block raised glibc's dynamic mmap threshold:
# without the learner's options the freed images stay in the heap; with them each image
# had its own mapping, and half of them go back to the system.
_FRAGMENT = """
import json, sys
import numpy as np
from mixadv_ros.nodes.learner import lean_malloc
lean = sys.argv[1] == "lean" and lean_malloc()
def rss():
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
big = np.ones(16_000_000, np.uint8); del big   # raises the dynamic threshold (default)
images = [np.ones((285, 285, 3), np.uint8) for _ in range(400)]
before = rss()
del images[::2]
print(json.dumps({"lean": lean, "released": before - rss()}))
"""


def _released(mode: str) -> dict:
    done = subprocess.run([sys.executable, "-c", _FRAGMENT, mode], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout)


def test_learner_malloc_options_return_freed_images_to_the_system():
    lean, default = _released("lean"), _released("default")
    assert lean["lean"] is True and default["lean"] is False
    half = 200 * 285 * 285 * 3
    assert lean["released"] > 0.8 * half
    assert default["released"] < 0.2 * half


def test_pending_file_holds_exactly_the_records_since_the_last_update(tmp_path):
    from mixadv_ros.learning.algorithm import Learner, LearnerConfig
    from mixadv_ros.learning.grasp_net import GraspNet
    from mixadv_ros.learning.run import LearnerStore

    net = GraspNet()
    learner = Learner(net, LearnerConfig())
    rng = np.random.default_rng(0)
    size = net.patch_size
    for k in range(70):  # past the first growth of the data set's arrays (64)
        learner.data.add(rng.integers(0, 256, (size, size, 3), dtype=np.uint8), k % 8,
                         float(k) / 70)
    store = LearnerStore(tmp_path / "learner.safetensors")
    store.save_pending(learner, 0, 61, 9)
    state = store._read(store.pending)
    patches, angles, targets = learner.data.arrays()
    assert np.array_equal(state.patches, patches[61:])
    assert np.array_equal(state.angles, angles[61:])
    assert np.array_equal(state.targets, targets[61:])
    assert state.observed_since_update == 9
