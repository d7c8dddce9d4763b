"""Start and stop the project's nodes as separate processes on this machine, without
ros2 launch (which is not on PyPI): ``python -m mixadv_ros.nodes.<node> --ros-args ...``.

Every process gets the environment the project requires (``DESIGN.md``): DDS on
loopback (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) in a ``ROS_DOMAIN_ID`` that is
never 0, headless MuJoCo (``MUJOCO_GL=egl``) and unbuffered output. Each node runs in a
process group of its own: stopping it sends SIGINT (rclpy shuts down cleanly), and a
node that is still running after the grace period is SIGKILLed with anything it started,
and nothing else.
"""

from __future__ import annotations

import importlib.util
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import mixadv_ros
from mixadv_ros.graph.transport import use_transport_profile

PACKAGE_ROOT = Path(mixadv_ros.__file__).resolve().parents[1]  # holds mixadv_ros/
MIN_DOMAIN_ID, MAX_DOMAIN_ID = 5, 95  # a domain of our own: never 0, the default
#: glibc malloc options of every node process (the peak RSS of the graph; issue 8).
MALLOC_ENV = {"MALLOC_ARENA_MAX": "2", "MALLOC_MMAP_THRESHOLD_": str(128 * 1024),
              "MALLOC_TRIM_THRESHOLD_": str(1024 * 1024)}


def pick_domain_id() -> int:
    """``ROS_DOMAIN_ID`` of the environment if it is set (and not 0), else a random one
    in [5, 95].

    Raises
    ------
    ValueError
        If ``ROS_DOMAIN_ID`` is set to something that is not a domain id, or to 0.
    """
    value = os.environ.get("ROS_DOMAIN_ID", "")
    if not value:
        return random.SystemRandom().randint(MIN_DOMAIN_ID, MAX_DOMAIN_ID)
    if not value.isdigit() or not 1 <= int(value) <= 232:
        raise ValueError(f"ROS_DOMAIN_ID={value!r}: use a domain id in 1..232 of your own")
    return int(value)


def peak_rss_bytes(pid: int) -> int | None:
    """Peak resident set size (``VmHWM`` of ``/proc/<pid>/status``) of a live process,
    in bytes; None if the process is gone or the kernel does not report it."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024  # the kernel writes kB
    return None


def node_env(domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of a node process: ``base`` (default: this process's) with DDS on
    loopback in ``domain_id``, headless MuJoCo, this package importable and lean glibc
    malloc options (``MALLOC_ENV``, unless ``base`` sets them)."""
    if not 1 <= domain_id <= 232:
        raise ValueError(f"domain_id must be in 1..232 (never 0, the shared default), "
                         f"got {domain_id}")
    env = dict(os.environ if base is None else base)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("MUJOCO_GL", "egl")
    env["PYTHONUNBUFFERED"] = "1"
    use_transport_profile(env)  # heartbeats every 0.1 s (graph.transport)
    # glibc malloc: at most 2 heap arenas per process (the executor's and the DDS threads
    # would get one each, every one keeping its freed images), big blocks mapped apart
    # and returned when freed; a setting of the caller's own is kept.
    for name, value in MALLOC_ENV.items():
        env.setdefault(name, value)
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]
    if str(PACKAGE_ROOT) not in paths:
        env["PYTHONPATH"] = os.pathsep.join([str(PACKAGE_ROOT), *paths])
    return env


def format_parameter(value: object) -> str:
    """A parameter value as ``-p name:=<value>`` reads it (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):  # quoted: YAML would read e.g. off, 1e3 or '' otherwise
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(format_parameter(v) for v in value) + "]"
    if isinstance(value, (int, float)):
        return repr(value)
    raise ValueError(f"cannot pass a {type(value).__name__} as a ROS parameter: {value!r}")


def node_command(node: str, namespace: str = "",
                 parameters: Mapping[str, object] | None = None) -> list[str]:
    """The command line that runs ``mixadv_ros.nodes.<node>`` with this interpreter."""
    if not node.isidentifier() or importlib.util.find_spec(f"mixadv_ros.nodes.{node}") is None:
        raise ValueError(f"unknown node {node!r}: no module mixadv_ros.nodes.{node}")
    args = [sys.executable, "-m", f"mixadv_ros.nodes.{node}", "--ros-args"]
    if namespace:
        args += ["-r", f"__ns:={namespace}"]
    for name, value in (parameters or {}).items():
        args += ["-p", f"{name}:={format_parameter(value)}"]
    return args


@dataclass
class NodeProcess:
    """A node running in a process group of its own, its output going to ``log_path``."""

    node: str
    namespace: str
    process: subprocess.Popen
    log_path: Path | None = None
    started: float = field(default_factory=time.monotonic)

    @property
    def name(self) -> str:
        return f"{self.namespace.rstrip('/')}/{self.node}"

    def running(self) -> bool:
        return self.process.poll() is None

    def signal_group(self, signum: int) -> None:
        """Signal the node's process group, while its pid is still ours (not reaped)."""
        if self.process.returncode is not None:
            return
        try:
            os.killpg(self.process.pid, signum)
        except ProcessLookupError:
            pass  # already gone


def start_node(node: str, namespace: str = "", parameters: Mapping[str, object] | None = None,
               domain_id: int | None = None, log_path: Path | None = None) -> NodeProcess:
    """Start one node in the current directory; its stdout and stderr go to ``log_path``
    (or nowhere). ``domain_id`` None: :func:`pick_domain_id` (the environment's)."""
    env = node_env(pick_domain_id() if domain_id is None else domain_id)
    command = node_command(node, namespace, parameters)
    if log_path is not None:
        log_path.parent.mkdir(parents=True, exist_ok=True)
        out = open(log_path, "w")  # noqa: SIM115 - the child owns it; closed below
    else:
        out = subprocess.DEVNULL
    try:
        process = subprocess.Popen(command, env=env, stdout=out, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, start_new_session=True)
    finally:
        if log_path is not None:
            out.close()
    return NodeProcess(node, namespace, process, log_path)


def stop_nodes(nodes: Sequence[NodeProcess], timeout: float = 10.0) -> dict[str, int]:
    """SIGINT every node's process group (rclpy shuts down cleanly), wait up to
    ``timeout`` s in all, then SIGKILL the groups that are left; returns the exit codes
    by node name."""
    for n in nodes:
        if n.running():
            n.signal_group(signal.SIGINT)
    deadline = time.monotonic() + timeout
    codes = {}
    for n in nodes:
        try:
            n.process.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            n.signal_group(signal.SIGKILL)
            n.process.wait()
        codes[n.name] = n.process.returncode
    return codes


class NodeGroup:
    """Nodes started together and stopped together (see :func:`running_nodes`)."""

    def __init__(self, domain_id: int, log_dir: Path | None = None) -> None:
        self.domain_id = domain_id
        self.log_dir = log_dir
        self.nodes: list[NodeProcess] = []

    def start(self, node: str, namespace: str = "",
              parameters: Mapping[str, object] | None = None) -> NodeProcess:
        log_path = None
        if self.log_dir is not None:
            stem = (namespace.strip("/").replace("/", "_") + "_" if namespace else "") + node
            log_path = self.log_dir / f"{stem}.log"
        started = start_node(node, namespace, parameters, self.domain_id, log_path)
        self.nodes.append(started)
        return started

    def exited(self) -> list[NodeProcess]:
        """The nodes that are no longer running."""
        return [n for n in self.nodes if not n.running()]

    def stop(self, nodes: Sequence[NodeProcess] | None = None,
             timeout: float = 10.0) -> dict[str, int]:
        chosen = list(self.nodes if nodes is None else nodes)
        codes = stop_nodes(chosen, timeout)
        self.nodes = [n for n in self.nodes if n not in chosen]
        return codes


@contextmanager
def running_nodes(domain_id: int, log_dir: Path | None = None) -> Iterator[NodeGroup]:
    """A :class:`NodeGroup` whose nodes are stopped on the way out, whatever happens."""
    group = NodeGroup(domain_id, log_dir)
    try:
        yield group
    finally:
        group.stop()
