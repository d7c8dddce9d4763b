"""A node refuses a bad setting at start with a fatal line naming it, and exits 1."""

import subprocess
import sys

import pytest
from ros_harness import ROOT, node_env

CASES = [
    ("sim_bridge", "grasp_timeout:=-1.0", "grasp_timeout"),
    ("sim_bridge", "object:=teapot", "unknown object 'teapot'"),
    ("perturber", "mode:=friendly", "mode"),
    ("grasp_planner", "initial_weights:=/etc/hostname", "not a safetensors file"),
    ("learner", "kind:=greedy", "kind must be one of"),
]


@pytest.mark.parametrize("node, setting, reason", CASES)
def test_bad_setting_is_refused_with_its_reason(node, setting, reason):
    result = subprocess.run(
        [sys.executable, "-m", f"mixadv_ros.nodes.{node}", "--ros-args", "-p", setting],
        env=node_env(), cwd=ROOT, capture_output=True, text=True, timeout=60,
    )
    output = result.stdout + result.stderr
    assert result.returncode == 1, output
    assert "FATAL" in output and reason in output, output
