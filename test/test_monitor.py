"""The one monitor (tools/monitor.py): per-cell counts from the bridges' /diagnostics, the
learner's progress from its diagnostics, the C3 acknowledgements per cell, the weights
iteration, and parameter setting — over real DDS, against a stand-in publisher."""

import threading
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from ros_harness import test_node as stand_in_node
from std_msgs.msg import Header

from mixadv_ros.graph import contract
from mixadv_ros.learning.checkpoints import save_checkpoint
from mixadv_ros.learning.grasp_net import GraspNet, GraspNetConfig
from mixadv_ros.tools.monitor import GraphMonitor, MonitorError

CELLS = ("/cell0", "/cell1")


def _status(name: str, **values) -> DiagnosticStatus:
    status = DiagnosticStatus(name=name, level=DiagnosticStatus.OK)
    status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    return status


def test_monitor_counts_cells_from_diagnostics_and_acks(tmp_path):
    with GraphMonitor(CELLS, name="monitor_under_test") as monitor, \
            stand_in_node("stand_in_graph") as (node, executor):
        diagnostics = node.create_publisher(DiagnosticArray, contract.DIAGNOSTICS, 10)
        acks_qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                              history=HistoryPolicy.KEEP_LAST, depth=100,
                              durability=DurabilityPolicy.VOLATILE)
        acks = {c: node.create_publisher(Header, f"{c}/episode/learned", acks_qos)
                for c in CELLS}
        weights = node.create_publisher(type(contract.weights_to_msg(b"")), contract.WEIGHTS,
                                        contract.LATCHED_QOS)
        blob = save_checkpoint(tmp_path / "w.safetensors", GraspNet(GraspNetConfig()),
                               iteration=7, learner_kind="mixed", seed=0).read_bytes()
        assert monitor.learned() is None and monitor.totals()["episodes"] == 0

        def spin_both(condition, timeout=20.0):
            deadline = time.monotonic() + timeout
            while not condition() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
                monitor.spin(0.05)
            return condition()

        # Wait for discovery, then publish (reliable, volatile: sent after matching).
        assert spin_both(lambda: all(p.get_subscription_count() >= 1
                                     for p in (diagnostics, weights, *acks.values())))
        diagnostics.publish(DiagnosticArray(status=[
            _status("/cell0/sim_bridge", episodes=12, grasp_failed=3, withstood=5,
                    snatched=2, aborted=1, phase="idle"),
            _status("/cell1/sim_bridge", episodes=4, grasp_failed=1, withstood=2, snatched=1,
                    aborted=0),
            _status("/learner", observed=20, assembler_dropped_incomplete=1,
                    assembler_dropped_malformed=0, iteration=7)]))
        for cell, verdicts in (("/cell0", ["learned", "learned", "dropped: stale"]),
                               ("/cell1", ["learned"])):
            for verdict in verdicts:
                acks[cell].publish(Header(frame_id=verdict))
        weights.publish(contract.weights_to_msg(blob))
        assert spin_both(lambda: monitor.learner_taken() == 21 and monitor.iteration == 7
                         and monitor.learned() == 3)

        assert monitor.cell_counts("/cell0") == {"episodes": 12, "grasp_failed": 3,
                                                 "withstood": 5, "snatched": 2, "aborted": 1}
        assert monitor.cell_counts("/cell1")["withstood"] == 2
        assert monitor.totals() == {"episodes": 16, "grasp_failed": 4, "withstood": 7,
                                    "snatched": 3, "aborted": 1}
        assert monitor.acks == {"/cell0": {"learned": 2, "dropped": 1},
                                "/cell1": {"learned": 1, "dropped": 0}}
        assert monitor.drop_reasons == {"stale": 1}
        line = monitor.summary()
        assert line.startswith("16 episodes (grasp_failed 4, withstood 7, snatched 3, "
                               "aborted 1): pre-success 0.62, robust rate 0.70")
        assert "learner acks: 3 learned, 1 dropped" in line and "iteration 7" in line

        # A newer status of one cell replaces its counts, the other cell's stay.
        diagnostics.publish(DiagnosticArray(status=[
            _status("/cell1/sim_bridge", episodes=5, grasp_failed=1, withstood=3, snatched=1,
                    aborted=0)]))
        assert spin_both(lambda: monitor.cell_counts("/cell1")["withstood"] == 3)
        assert monitor.totals()["episodes"] == 17

        # A learner with the C3 counters: learned + dropped is what it has taken in.
        diagnostics.publish(DiagnosticArray(status=[
            _status("/learner", observed=30, episodes_learned=30, episodes_dropped=4,
                    assembler_dropped_incomplete=2)]))
        assert spin_both(lambda: monitor.learner_taken() == 34)


def test_monitor_sets_parameters_and_reports_refusals():
    with GraphMonitor(CELLS, name="monitor_params") as monitor, \
            stand_in_node("parameter_owner") as (node, executor):
        node.declare_parameter("autostart", False)
        node.add_on_set_parameters_callback(lambda params: SetParametersResult(
            successful=all(p.value is True for p in params), reason="only true is accepted"))
        stop = threading.Event()
        spinner = threading.Thread(target=lambda: [executor.spin_once(timeout_sec=0.02)
                                                   for _ in iter(stop.is_set, True)])
        spinner.start()
        try:
            monitor.set_parameter("/parameter_owner", "autostart", True)
            assert node.get_parameter("autostart").value is True
            with pytest.raises(MonitorError, match="refused autostart:=False: only true"):
                monitor.set_parameter("/parameter_owner", "autostart", False)
            with pytest.raises(MonitorError, match="offers no set_parameters service"):
                monitor.set_parameter("/nobody", "autostart", True, timeout=0.5)
        finally:
            stop.set()
            spinner.join()


def test_spin_until_fails_when_nothing_comes():
    with GraphMonitor(CELLS, name="monitor_timeout") as monitor:
        with pytest.raises(MonitorError, match="no weights within 0.3 s"):
            monitor.spin_until(lambda: monitor.iteration is not None, "weights", 0.3)
