"""A real arm driver can take the sim bridge's place: a stand-in driver written only
against msg_docs/topics.md (``standin_driver``: standard messages and the document's
literal topic names, nothing from ``mixadv_ros``) drives grasp_planner, perturber
(random) and learner, each in its own process. Every command carries its episode's stamp
and stays within the workspace and the force range, the learner publishes new latched
weights after every M transitions and the planner takes them and keeps answering, and
malformed episodes from the driver are refused by everyone without stopping anyone."""

import ast
import math
from pathlib import Path

import standin_driver
from diagnostic_msgs.msg import DiagnosticArray
from ros_harness import launch, spin_until, stop
from ros_harness import test_node as driver_node
from standin_driver import LATCHED_QOS, StandinArm, key
from std_msgs.msg import UInt8MultiArray

from mixadv_ros.learning.checkpoints import weights_from_bytes
from mixadv_ros.learning.run import weights_iteration

M = 3
SEED = 3
F_MIN, F_MAX = 3.5 * 1.0, 3.5 * 2.9  # force_base * force_scale * (force_low, force_high)
# Where faults are injected (episode index -> fault); the rest are well-formed.
FAULTS = {2: "bad_state", 5: "nan_held"}
VALID = 2 * M  # at least this many well-formed learnable episodes


def test_the_driver_is_written_against_the_document_only():
    imports = _driver_imports()
    assert imports and not any(name.split(".")[0] == "mixadv_ros" for name in imports)


def test_a_standin_driver_replaces_the_sim_bridge(tmp_path):
    logs = {name: tmp_path / f"{name}.log" for name in ("planner", "perturber", "learner")}
    processes = [
        launch("grasp_planner", "/cell0", {"seed": SEED, "num_patches": 32,
                                            "terminal_wait": 5.0}, logs["planner"]),
        launch("perturber", "/cell0", {"mode": "random", "seed": SEED, "force_base": 3.5,
                                        "force_low": 1.0, "force_high": 2.9,
                                        "force_scale": 1.0}, logs["perturber"]),
        launch("learner", "", {"cells": ["/cell0"], "kind": "mixed",
                               "episodes_per_iteration": M, "unclassified_iterations": 1,
                               "updates_per_iteration": 2, "seed": SEED,
                               "checkpoint": str(tmp_path / "learner.safetensors")},
               logs["learner"]),
    ]
    try:
        with driver_node("standin_arm") as (node, executor):
            arm = StandinArm(node, "/cell0", seed=11)
            status: dict[str, dict[str, str]] = {}

            def on_diagnostics(msg: DiagnosticArray) -> None:
                for s in msg.status:
                    status[s.name] = {kv.key: kv.value for kv in s.values}

            weights: list[int] = []

            def on_weights(msg: UInt8MultiArray) -> None:
                blob = bytes(msg.data)
                weights_from_bytes(blob)  # valid
                weights.append(weights_iteration(blob))

            node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 10)
            node.create_subscription(UInt8MultiArray, "/weights", on_weights, LATCHED_QOS)

            def learner() -> dict[str, str]:
                return status.get("/learner", {})

            def planner() -> dict[str, str]:
                return status.get("/cell0/grasp_planner", {})

            # Everyone is up: planner + learner on the state, perturber + learner on held,
            # the planner and the perturber matched as commanders.
            assert spin_until(executor, lambda: arm.subscribers("episode/state") >= 2
                              and arm.subscribers("episode/held") >= 2
                              and arm.subscribers("episode/withstood") >= 2
                              and arm.commanders("grasp_command") >= 1
                              and arm.commanders("wrench_command") >= 1
                              and weights == [0] and planner().get("weights_iteration") == "0",
                              60.0), (status, weights)

            # Episodes until at least 2 M well-formed ones (a whole number of iterations)
            # with both a failed grasp and a lift among them.
            index, valid, lifted, failed = 0, 0, 0, 0
            while valid < VALID or valid % M or not (lifted and failed):
                assert index < 30, [(r.outcome, r.lever) for r in arm.records]
                record = arm.run_episode(executor, FAULTS.get(index))
                index += 1
                if record.fault is None and record.outcome != "aborted":
                    valid += 1
                    failed += record.outcome == "grasp_failed"
                    lifted += record.outcome != "grasp_failed"
            iterations = valid // M
            assert spin_until(executor, lambda: weights[-1:] == [iterations]
                              and planner().get("weights_iteration") == str(iterations)
                              and learner().get("observed") == str(valid), 30.0), (
                status, weights)
            # The planner keeps answering with the new weights.
            after_swap = arm.run_episode(executor)
            assert after_swap.grasp is not None and after_swap.outcome != "aborted"
            assert spin_until(executor, lambda: learner().get("observed") == str(valid + 1),
                              15.0), status

            # A new latched W after every M transitions.
            assert weights == list(range(iterations + 1))
            records = arm.records
            assert arm.refused == [], arm.refused
            normal = [r for r in records if r.fault is None]
            assert all(r.outcome != "aborted" for r in normal)
            for r in normal:  # each grasp_command carries its state's stamp, in the workspace
                g = r.grasp
                assert key(g.header.stamp) == r.key and g.header.frame_id == "world"
                p, q = g.pose.position, g.pose.orientation
                u, v = arm.camera.pixel(p.x, p.y, p.z)
                assert arm.camera.inside(u, v) and math.isclose(p.z, 0.02)
                assert math.isclose(math.hypot(q.z, q.w), 1.0) and q.x == q.y == 0.0
            held = [r for r in records if r.wrench is not None]
            assert any(r.fault is None for r in held)
            for r in held:  # each wrench_command: the held episode's stamp, horizontal, in range
                w = r.wrench
                f, t = w.wrench.force, w.wrench.torque
                assert key(w.header.stamp) == r.key and w.header.frame_id == "world"
                assert f.z == 0.0 and t.x == t.y == t.z == 0.0
                assert F_MIN - 1e-9 <= math.hypot(f.x, f.y) <= F_MAX + 1e-9
                assert f.x == 0.0 or f.y == 0.0  # the random agent's four directions

            # The faults: the planner dropped the rgba8 state (no grasp for it), the
            # learner dropped both malformed episodes and learned only the valid ones.
            bad = next(r for r in records if r.fault == "bad_state")
            assert bad.grasp is None
            nan = next(r for r in records if r.fault == "nan_held")
            assert nan.grasp is not None
            final = learner()
            assert final["observed"] == str(valid + 1)
            assert final["iteration"] == str(iterations)
            assert int(final["assembler_dropped_malformed"]) >= 2, final
            assert int(planner()["states_dropped"]) >= 1
            answered = len([r for r in records if r.grasp])
            assert spin_until(executor, lambda: planner().get("planned") == str(answered), 5.0)
    finally:
        stop(*processes)
    planner_log = logs["planner"].read_text()
    learner_log = logs["learner"].read_text()
    assert f"took the weights of iteration {iterations}" in planner_log, planner_log
    assert "rgba8" in planner_log  # the reason it dropped the bad state
    assert "rgba8" in learner_log and "nan" in learner_log.lower(), learner_log
    assert "Traceback" not in planner_log + learner_log + logs["perturber"].read_text()


def _driver_imports() -> list[str]:
    """The modules the driver imports."""
    tree = ast.parse(Path(standin_driver.__file__).read_text())
    names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    return names + [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
