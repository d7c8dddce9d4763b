"""Every console script of setup.py answers ``--help`` with exit 0 and its parameters,
without starting ROS (rclpy.init and Context.init are made to fail in the process)."""

from __future__ import annotations

import ast
import dataclasses
import subprocess
import sys

import pytest
from ros_harness import ROOT, node_env

# Fail loudly if --help reaches ROS: no context may be initialised.
RUN_HELP = """
import sys, rclpy, rclpy.context
def started(*args, **kwargs):
    raise SystemExit("--help started ROS")
rclpy.init = started
rclpy.context.Context.init = started
sys.argv = [{name!r}, "--help"]
from {module} import main
sys.exit(main())
"""


def console_scripts() -> dict[str, str]:
    """name -> module of every console script in setup.py (read, not imported)."""
    tree = ast.parse((ROOT / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    entries = [ast.literal_eval(item) for item in value.elts]
                    return {name.strip(): target.strip().split(":")[0]
                            for name, target in (entry.split("=") for entry in entries)}
    raise AssertionError("setup.py has no console_scripts")


SCRIPTS = console_scripts()


def test_setup_lists_the_five_nodes() -> None:
    nodes = {name for name, module in SCRIPTS.items() if module.startswith("mixadv_ros.nodes.")}
    assert nodes >= {"sim_bridge", "grasp_planner", "perturber", "learner", "recorder"}


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_help_prints_the_parameters_and_exits_0(name: str) -> None:
    module = SCRIPTS[name]
    result = subprocess.run([sys.executable, "-c", RUN_HELP.format(name=name, module=module)],
                            env=node_env(), cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert "Traceback" not in output and "started ROS" not in output, output
    assert "usage:" in output, output
    if module.startswith("mixadv_ros.nodes."):
        # A node lists each ROS parameter with its type, default and description.
        assert "parameters:" in output and "default" in output, output
    else:
        assert "options:" in output, output


def test_planner_help_lists_every_setting() -> None:
    from mixadv_ros.nodes.grasp_planner import PlannerConfig

    result = subprocess.run(
        [sys.executable, "-c", RUN_HELP.format(name="grasp_planner",
                                               module="mixadv_ros.nodes.grasp_planner")],
        env=node_env(), cwd=ROOT, capture_output=True, text=True, timeout=120)
    for field in dataclasses.fields(PlannerConfig):
        assert f"  {field.name} (" in result.stdout, (field.name, result.stdout)
