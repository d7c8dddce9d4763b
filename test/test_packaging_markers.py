"""The test suite's own packaging: conftest.py marks what starts ROS 2 (``ros``) or
processes (``slow``) from what a test uses, and a fast run (``make test-fast``) fails a
test that the analysis missed instead of letting it start DDS or a process."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from contextlib import contextmanager
from pathlib import Path

import conftest
from ros_harness import launch

ROOT = Path(__file__).resolve().parents[1]


def _starts_a_node():
    return launch("learner")


def _inits_rclpy_locally():
    import rclpy

    rclpy.init()


def _calls_a_helper():
    return [_inits_rclpy_locally() for _ in range(1)]


def _pure():
    return math.sqrt(2.0)


@contextmanager
def _runs_a_command():
    yield subprocess.run(["true"], check=False)


class _Pool:
    def start(self):
        from multiprocessing import Pool

        return Pool(1)


def _uses(function) -> set[str]:
    return conftest._Usage().of_object(function, set(), 0)


def test_usage_follows_helpers_local_imports_decorators_and_classes():
    assert _uses(_starts_a_node) == {"ros", "slow"}
    assert _uses(_inits_rclpy_locally) == {"ros"}
    assert _uses(_calls_a_helper) == {"ros"}  # through a comprehension and a helper
    assert _uses(_pure) == set()
    assert _uses(_runs_a_command) == {"slow"}
    assert _uses(_Pool) == {"slow"}
    from mixadv_ros.tools.processes import running_nodes
    from mixadv_ros.tools.reindex import reindex

    assert "slow" in _uses(running_nodes)
    assert _uses(reindex) == set()


SAMPLE = '''
import subprocess


def test_pure():
    assert 1 + 1 == 2


def test_sneaky_process():
    __import__("subprocess").run(["true"])


def test_sneaky_ros():
    __import__("rclpy").init()


def test_detected():
    subprocess.run(["true"])
'''


def test_a_fast_run_fails_what_the_analysis_missed(tmp_path):
    tests = tmp_path / "test"
    tests.mkdir()
    shutil.copy(ROOT / "test" / "conftest.py", tests / "conftest.py")
    (tests / "test_sample.py").write_text(SAMPLE)
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m",
         "not ros and not slow", "test"], cwd=tmp_path, capture_output=True, text=True,
        timeout=120)
    out = run.stdout
    assert "2 failed, 1 passed, 1 deselected" in out, out
    assert "test_sneaky_process starts a process but is not marked: add @pytest.mark.slow" in out
    assert "test_sneaky_ros starts ROS 2 but is not marked: add @pytest.mark.ros" in out
    full = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "slow",
         "--co", "test"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert "test_sample.py::test_detected" in full.stdout and "sneaky" not in full.stdout
