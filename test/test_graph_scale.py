"""Scale over real DDS: two namespaced cells (sim_bridge + grasp_planner + perturber each,
seeds differing) feed ONE learner, all separate processes started by
``mixadv_ros.tools.processes``. Each cell plays a few episodes; the learner must take in
every learnable one from both cells and publish weights whose iteration no single cell
could have produced, and both planners must report swapping them in on
``grasp_planner/weights_iteration``."""

import re

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from ros_harness import spin_until
from ros_harness import test_node as driver_node
from std_msgs.msg import Header, UInt8MultiArray, UInt32

from mixadv_ros.graph import contract
from mixadv_ros.graph.contract import episode_key
from mixadv_ros.learning.run import weights_iteration
from mixadv_ros.tools.processes import pick_domain_id, running_nodes

CELLS = ("/cell0", "/cell1")
M = 3  # episodes per iteration of the learner
EPISODES_PER_CELL = 4  # < 2 * M: two iterations need transitions of both cells
PATCHES = 32


def _enable_autostart(node, executor, cell: str) -> None:
    client = node.create_client(SetParameters, f"{cell}/sim_bridge/set_parameters")
    assert client.wait_for_service(timeout_sec=30.0), f"{cell}/sim_bridge has no parameters"
    future = client.call_async(SetParameters.Request(parameters=[
        Parameter("autostart", Parameter.Type.BOOL, True).to_parameter_msg()]))
    assert spin_until(executor, future.done, 10.0)
    assert future.result().results[0].successful, future.result().results[0].reason


def test_two_cells_feed_one_learner_that_publishes_weights_learned_from_both(tmp_path):
    with driver_node("scale_test") as (node, executor), \
            running_nodes(pick_domain_id(), tmp_path) as group:
        terminals: dict[str, dict[int, str]] = {cell: {} for cell in CELLS}
        swapped: dict[str, list[int]] = {cell: [] for cell in CELLS}
        weights: list[int] = []
        diagnostics: dict[str, dict[str, str]] = {}
        for cell in CELLS:
            for topic in contract.TERMINAL_TOPICS:
                node.create_subscription(
                    Header, f"{cell}/{topic}",
                    lambda m, c=cell, t=topic: terminals[c].setdefault(episode_key(m.stamp), t),
                    contract.EPISODE_QOS)
            node.create_subscription(UInt32, f"{cell}/grasp_planner/weights_iteration",
                                     lambda m, c=cell: swapped[c].append(m.data),
                                     contract.LATCHED_QOS)
        node.create_subscription(
            UInt8MultiArray, contract.WEIGHTS,
            lambda m: weights.append(weights_iteration(contract.weights_from_msg(m))),
            contract.LATCHED_QOS)

        def on_diagnostics(msg: DiagnosticArray) -> None:
            for status in msg.status:
                diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

        node.create_subscription(DiagnosticArray, contract.DIAGNOSTICS, on_diagnostics, 50)

        group.start("learner", "", {
            "cells": list(CELLS), "kind": "mixed", "seed": 3, "episodes_per_iteration": M,
            "unclassified_iterations": 1000, "updates_per_iteration": 2,
            "checkpoint": str(tmp_path / "learner.safetensors")})
        for k, cell in enumerate(CELLS):
            group.start("grasp_planner", cell, {"seed": 10 + k, "num_patches": PATCHES})
            group.start("perturber", cell, {"mode": "random", "seed": 10 + k})
            group.start("sim_bridge", cell, {"seed": 10 + k, "autostart": False,
                                             "max_episodes": EPISODES_PER_CELL})
        names = ["/learner"] + [f"{c}/{n}" for c in CELLS
                                for n in ("sim_bridge", "grasp_planner", "perturber")]
        assert spin_until(executor, lambda: all(n in diagnostics for n in names)
                          and 0 in weights or bool(group.exited()), 90.0), \
            f"nodes up: {sorted(diagnostics)}, weights {weights}"
        assert not group.exited(), [(n.name, n.process.returncode) for n in group.exited()]
        spin_until(executor, lambda: False, 1.0)  # let the bridges match their readers
        for cell in CELLS:
            _enable_autostart(node, executor, cell)

        assert spin_until(executor, lambda: all(
            len(terminals[c]) == EPISODES_PER_CELL for c in CELLS), 60.0), terminals
        learnable = {c: sum(t != contract.EPISODE_ABORTED for t in terminals[c].values())
                     for c in CELLS}
        total = sum(learnable.values())
        assert all(n > 0 for n in learnable.values()), terminals
        iteration = total // M
        assert iteration >= 2, f"too many aborted episodes to learn from: {terminals}"

        # Every learnable episode of both cells reached the learner...
        assert spin_until(executor, lambda: diagnostics["/learner"].get("observed")
                          == str(total), 30.0), (diagnostics["/learner"], learnable)
        # ...which published W of an iteration that needs more transitions than one cell
        # played, and both planners swapped it in.
        assert spin_until(executor, lambda: iteration in weights and all(
            swapped[c] and swapped[c][-1] == iteration for c in CELLS), 20.0), \
            (weights, swapped)
        assert max(learnable.values()) < M * iteration <= total
        assert diagnostics["/learner"]["iteration"] == str(iteration)

    # The learner's log names the cell of every transition it took in.
    log = (tmp_path / "learner.log").read_text()
    per_cell = {c: len(re.findall(rf"\]: {c} episode \d+\.\d+ \(transition", log)) for c in CELLS}
    assert per_cell == learnable, (per_cell, learnable)
