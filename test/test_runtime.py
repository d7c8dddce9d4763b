"""graph.runtime.run_node as a process: SIGINT or SIGTERM while a callback is publishing
ends the node with exit 0 and no traceback; a fault while ROS runs is still raised."""

import signal
import subprocess
import sys
import time

import pytest
from ros_harness import ROOT, node_env

# A node whose timer callback publishes without pause, so the signal lands inside it:
# its next publish meets the invalid context ("publisher's context is invalid").
BUSY_NODE = """
import sys, time
from rclpy.node import Node
from std_msgs.msg import UInt32
from mixadv_ros.graph.runtime import run_node

class Busy(Node):
    def __init__(self):
        super().__init__("busy")
        self.pub = self.create_publisher(UInt32, "busy", 10)
        self.create_timer(0.01, self.work)

    def work(self):
        print("working", flush=True)
        end = time.monotonic() + 30.0
        while time.monotonic() < end:
            self.pub.publish(UInt32(data=1))

    def close(self):
        print("closed", flush=True)

raise SystemExit(run_node("busy", Busy, sys.argv[1:]))
"""

FAULTY_NODE = """
import sys
from rclpy.node import Node
from mixadv_ros.graph.runtime import run_node

class Faulty(Node):
    def __init__(self):
        super().__init__("faulty")
        self.create_timer(0.01, self.work)

    def work(self):
        raise RuntimeError("a real bug")

raise SystemExit(run_node("faulty", Faulty, sys.argv[1:]))
"""


def _start(source: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", source], env=node_env(), cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_during_a_callback_ends_cleanly(signum: int) -> None:
    process = _start(BUSY_NODE)
    try:
        assert process.stdout.readline().strip() == "working"
        time.sleep(1.0)  # well inside the 30 s callback
        process.send_signal(signum)
        output, _ = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, output
    assert "Traceback" not in output and "closed" in output, output
    assert "RCLError" not in output, output  # an expected shutdown error is not shown
    if signum == signal.SIGTERM:  # SIGINT may also arrive as a KeyboardInterrupt
        assert "stopped by the shutdown request while ROS was busy" in output, output


def test_a_fault_while_running_is_raised() -> None:
    process = _start(FAULTY_NODE)
    output, _ = process.communicate(timeout=30)
    assert process.returncode == 1 and "RuntimeError: a real bug" in output, output
