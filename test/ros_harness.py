"""Helpers for node tests over real DDS on localhost: nodes run as separate processes
(``python -m mixadv_ros.nodes.<node>``), the test talks to them from an rclpy node in a
context of its own. Every process inherits ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and
this test run's ROS_DOMAIN_ID (see conftest.py)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

ROOT = Path(__file__).resolve().parents[1]


def node_env() -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("MUJOCO_GL", "egl")
    env["PYTHONUNBUFFERED"] = "1"
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def launch(node: str, namespace: str = "", params: dict | None = None,
           log_path: Path | None = None) -> subprocess.Popen:
    """Start ``mixadv_ros.nodes.<node>`` as its own process."""
    args = [sys.executable, "-m", f"mixadv_ros.nodes.{node}", "--ros-args"]
    if namespace:
        args += ["-r", f"__ns:={namespace}"]
    for key, value in (params or {}).items():
        if isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, (list, tuple)):
            value = "[" + ",".join(f"'{v}'" if isinstance(v, str) else str(v)
                                   for v in value) + "]"
        args += ["-p", f"{key}:={value}"]
    out = open(log_path, "w") if log_path else subprocess.DEVNULL  # noqa: SIM115
    return subprocess.Popen(args, env=node_env(), stdout=out, stderr=subprocess.STDOUT,
                            cwd=ROOT)


def stop(*processes: subprocess.Popen, timeout: float = 10.0) -> None:
    """SIGINT each process (rclpy shuts down cleanly), then kill what is left."""
    for p in processes:
        if p.poll() is None:
            p.send_signal(2)
    deadline = time.monotonic() + timeout
    for p in processes:
        try:
            p.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


@contextmanager
def test_node(name: str = "test_driver") -> Iterator[tuple[Node, SingleThreadedExecutor]]:
    """An rclpy node in a context of its own, shut down in ``finally``."""
    context = Context()
    rclpy.init(context=context)
    node = executor = None
    try:
        node = rclpy.create_node(name, context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        yield node, executor
    finally:
        if executor is not None:  # it lets go of the node's entities before they go
            executor.remove_node(node)
            executor.shutdown(timeout_sec=5.0)
        if node is not None:
            node.destroy_node()
        rclpy.shutdown(context=context)


def kill_peer(process: subprocess.Popen, executor: SingleThreadedExecutor,
              settle: float = 2.0) -> None:
    """SIGKILL a node process that this test's node publishes to, then keep spinning for
    ``settle`` s before anything is destroyed: the reliable writers still hold samples
    for the dead reader, and a writer destroyed while Fast DDS is still resending to it
    (or dropping its shared-memory port) crashed the test process once, in
    ``destroy_node``, under load."""
    process.send_signal(signal.SIGKILL)
    process.wait(10)
    spin_until(executor, lambda: False, settle)


def spin_until(executor: SingleThreadedExecutor, condition: Callable[[], bool],
               timeout: float) -> bool:
    """Spin until ``condition()`` holds or ``timeout`` s pass; returns the condition."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.05)
    return condition()
