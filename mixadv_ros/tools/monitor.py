"""The one monitor of a running node graph, for the bringup and the graph benchmark.

It listens as any ROS tool would, on standard interfaces only:

- ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``): the newest key/values of every
  node's status, by status name (the node's fully qualified name). The per-cell episode
  counts come from here — the ``<cell>/sim_bridge`` status keys ``episodes``,
  ``grasp_failed``, ``withstood``, ``snatched``, ``aborted`` — not from log lines;
- ``<cell>/episode/learned`` (``std_msgs/Header``, contract C3): the learner's
  acknowledgement of each complete episode, ``frame_id`` ``"learned"`` or
  ``"dropped: <reason>"``, counted per cell;
- ``/weights``: the iteration of the newest weights (and each iteration's receive and
  source time);
- with ``timing=True`` also the receive times of ``episode/state``, ``grasp_command``,
  the terminal headers and ``grasp_planner/weights_iteration`` of every cell (the graph
  benchmark's latencies).

Receive times are the DDS reception timestamps (system clock, ns) of the messages.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from typing import NamedTuple

log = logging.getLogger(__name__)

LEARNER_NAME = "/learner"
EPISODE_LEARNED = "episode/learned"  # contract C3: the learner's per-episode acks
WEIGHTS_ITERATION = "grasp_planner/weights_iteration"  # relative to a cell
# The counts of a sim_bridge's diagnostics (its ``counters``), per cell.
CELL_COUNTS = ("episodes", "grasp_failed", "withstood", "snatched", "aborted")
# The learner's diagnostics keys whose sum is every complete episode it has taken in,
# learned from or dropped with a reason (issue 8: none is lost silently); the second set
# is that of a learner without ``episodes_learned`` / ``episodes_dropped``.
LEARNER_TAKEN_KEYS = ("episodes_learned", "episodes_dropped")
LEARNER_TAKEN_KEYS_BEFORE_C3 = ("observed", "assembler_dropped_incomplete",
                                "assembler_dropped_malformed")


class MonitorError(RuntimeError):
    """The graph did not do what the monitor waited for (nothing came, or a node died)."""


class Terminal(NamedTuple):
    """A terminal header of an episode as the monitor received it."""

    received_ns: int
    cell: str
    topic: str
    key: int


def received_ns(info: object) -> int:
    """The DDS reception time of a message (system clock, ns), or now."""
    stamp = info.get("received_timestamp") if isinstance(info, dict) else None
    return int(stamp) if stamp else time.time_ns()


def _as_int(value: str | None) -> int:
    try:
        return int(value or 0)
    except ValueError:
        return 0


class GraphMonitor:
    """A monitor node in an rclpy context of its own (``with GraphMonitor(...) as m``).

    Parameters
    ----------
    cells
        Namespaces of the cells, e.g. ``("/cell0",)``.
    domain_id
        ROS domain of the context; None: the environment's ``ROS_DOMAIN_ID``.
    timing
        Also record the receive times of the episode topics (graph benchmark).
    name
        Node name of the monitor.
    """

    def __init__(self, cells: Sequence[str], domain_id: int | None = None,
                 timing: bool = False, name: str = "graph_monitor") -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Image
        from std_msgs.msg import Header, UInt8MultiArray, UInt32

        from mixadv_ros.graph import contract
        from mixadv_ros.graph.transport import use_transport_profile

        self.cells = tuple(cells)
        self.diagnostics: dict[str, dict[str, str]] = {}
        self.learner_progress: list[tuple[int, int]] = []  # (received, episodes taken in)
        self.weights_rx: dict[int, tuple[int, int]] = {}  # iteration: (received, source)
        self.iteration: int | None = None
        self.acks: dict[str, dict[str, int]] = {c: {"learned": 0, "dropped": 0}
                                                for c in self.cells}
        self.drop_reasons: dict[str, int] = {}
        self.state_rx: dict[tuple[str, int], int] = {}
        self.grasp_rx: dict[tuple[str, int], int] = {}
        self.terminals: list[Terminal] = []
        self.swap_rx: dict[tuple[str, int], int] = {}  # (cell, iteration): received

        use_transport_profile()  # the graph's heartbeats (graph.transport), for its acks
        self.context = Context()
        if domain_id is None:
            rclpy.init(context=self.context)
        else:
            rclpy.init(context=self.context, domain_id=domain_id)
        try:
            self.node = rclpy.create_node(name, context=self.context)
            node, episode = self.node, contract.EPISODE_QOS
            acks_qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                                  history=HistoryPolicy.KEEP_LAST, depth=100,
                                  durability=DurabilityPolicy.VOLATILE)
            node.create_subscription(DiagnosticArray, contract.DIAGNOSTICS,
                                     self._on_diagnostics, 50)
            node.create_subscription(UInt8MultiArray, contract.WEIGHTS, self._on_weights,
                                     contract.LATCHED_QOS)
            for cell in self.cells:
                node.create_subscription(Header, f"{cell}/{EPISODE_LEARNED}",
                                         self._on_ack(cell), acks_qos)
                if not timing:
                    continue
                node.create_subscription(Image, f"{cell}/{contract.EPISODE_STATE}",
                                         self._stamped(self.state_rx, cell), episode)
                node.create_subscription(PoseStamped, f"{cell}/{contract.GRASP_COMMAND}",
                                         self._stamped(self.grasp_rx, cell), episode)
                for topic in contract.TERMINAL_TOPICS:
                    node.create_subscription(Header, f"{cell}/{topic}",
                                             self._terminal(cell, topic), episode)
                node.create_subscription(UInt32, f"{cell}/{WEIGHTS_ITERATION}",
                                         self._swapped(cell), contract.LATCHED_QOS)
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
        except BaseException:
            rclpy.try_shutdown(context=self.context)
            raise

    # ------------------------------------------------------------------ callbacks
    def _on_diagnostics(self, msg, info) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            self.diagnostics[status.name] = values
            if status.name == LEARNER_NAME:
                keys = (LEARNER_TAKEN_KEYS if LEARNER_TAKEN_KEYS[0] in values
                        else LEARNER_TAKEN_KEYS_BEFORE_C3)
                taken = sum(_as_int(values.get(k)) for k in keys)
                self.learner_progress.append((received_ns(info), taken))

    def _on_weights(self, msg, info) -> None:
        from mixadv_ros.learning.checkpoints import CheckpointError, blob_iteration

        try:
            iteration = blob_iteration(bytes(msg.data))
        except CheckpointError as error:
            log.warning("weights message refused: %s", error)
            return
        if iteration is None:
            return
        source = info.get("source_timestamp", 0) if isinstance(info, dict) else 0
        self.weights_rx.setdefault(iteration, (received_ns(info), int(source)))
        self.iteration = iteration

    def _on_ack(self, cell: str) -> Callable:
        def on_message(msg) -> None:
            verdict = msg.frame_id
            if verdict == "learned":
                self.acks[cell]["learned"] += 1
            else:
                self.acks[cell]["dropped"] += 1
                reason = verdict.removeprefix("dropped:").strip() or "unknown"
                self.drop_reasons[reason] = self.drop_reasons.get(reason, 0) + 1
        return on_message

    @staticmethod
    def _stamped(table: dict, cell: str) -> Callable:
        from mixadv_ros.graph.contract import episode_key

        def on_message(msg, info) -> None:
            table.setdefault((cell, episode_key(msg.header.stamp)), received_ns(info))
        return on_message

    def _terminal(self, cell: str, topic: str) -> Callable:
        from mixadv_ros.graph.contract import episode_key

        def on_message(msg, info) -> None:
            self.terminals.append(Terminal(received_ns(info), cell, topic,
                                           episode_key(msg.stamp)))
        return on_message

    def _swapped(self, cell: str) -> Callable:
        def on_message(msg, info) -> None:
            self.swap_rx.setdefault((cell, int(msg.data)), received_ns(info))
        return on_message

    # ------------------------------------------------------------------ what it knows
    def cell_counts(self, cell: str) -> dict[str, int]:
        """The episode counts of ``cell`` from its sim_bridge's newest diagnostics
        (zeros before the first)."""
        values = self.diagnostics.get(f"{cell.rstrip('/')}/sim_bridge", {})
        return {k: _as_int(values.get(k)) for k in CELL_COUNTS}

    def totals(self) -> dict[str, int]:
        """:meth:`cell_counts` summed over the cells."""
        total = dict.fromkeys(CELL_COUNTS, 0)
        for cell in self.cells:
            for k, v in self.cell_counts(cell).items():
                total[k] += v
        return total

    def learner_taken(self) -> int:
        """Complete episodes the learner has taken in (learned or dropped), by its
        diagnostics."""
        return self.learner_progress[-1][1] if self.learner_progress else 0

    def learned(self) -> int | None:
        """Episodes the learner acknowledged as learned (contract C3) over every cell;
        None while no acknowledgement has arrived (a learner without C3)."""
        if not any(sum(a.values()) for a in self.acks.values()):
            return None
        return sum(a["learned"] for a in self.acks.values())

    def summary(self) -> str:
        """One progress line: episodes, outcomes, the learner's progress."""
        t = self.totals()
        lifted = t["withstood"] + t["snatched"]
        played = t["episodes"]
        learned = self.learned()
        learner = self.diagnostics.get(LEARNER_NAME, {})
        if learned is not None:
            dropped = sum(a["dropped"] for a in self.acks.values())
            took = f"learner acks: {learned} learned, {dropped} dropped"
        else:
            took = f"{learner.get('observed', '0')} observed by the learner"
        return (f"{played} episodes ({', '.join(f'{k} {t[k]}' for k in CELL_COUNTS[1:])}): "
                f"pre-success {lifted / max(1, played):.2f}, robust rate "
                f"{t['withstood'] / max(1, lifted):.2f}; {took}; weights of iteration "
                f"{self.iteration}")

    # ------------------------------------------------------------------ spinning
    def spin(self, seconds: float) -> None:
        """Process messages for ``seconds``."""
        deadline = time.monotonic() + seconds
        while True:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline - time.monotonic())))
            if time.monotonic() >= deadline:
                return

    def spin_until(self, condition: Callable[[], bool], what: str, timeout: float,
                   group=None, progress: Callable[[], object] | None = None) -> None:
        """Spin until ``condition()``.

        Raises
        ------
        MonitorError
            After ``timeout`` s (without ``progress()`` changing, when given), or as soon
            as a node of ``group`` (a ``processes.NodeGroup``) has exited.
        """
        last = progress() if progress else None
        deadline = time.monotonic() + timeout
        while not condition():
            if progress is not None and (now := progress()) != last:
                last, deadline = now, time.monotonic() + timeout
            if time.monotonic() > deadline:
                raise MonitorError(f"no {what} within {timeout:g} s")
            dead = group.exited() if group is not None else []
            if dead:
                raise MonitorError("node(s) exited: " + ", ".join(
                    f"{n.name} (rc {n.process.returncode}, log {n.log_path})" for n in dead))
            self.executor.spin_once(timeout_sec=0.05)

    def set_parameter(self, node: str, name: str, value: bool | int | float | str,
                      timeout: float = 10.0) -> None:
        """Set one parameter of a running node (e.g. ``/cell0/sim_bridge`` autostart).

        Raises
        ------
        MonitorError
            If the node offers no parameter service or refuses the value.
        """
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        client = self.node.create_client(SetParameters, f"{node}/set_parameters")
        try:
            if not client.wait_for_service(timeout_sec=timeout):
                raise MonitorError(f"{node} offers no set_parameters service")
            future = client.call_async(SetParameters.Request(
                parameters=[Parameter(name, value=value).to_parameter_msg()]))
            self.executor.spin_until_future_complete(future, timeout_sec=timeout)
            if not future.done():
                raise MonitorError(f"{node} did not answer set_parameters within {timeout:g} s")
            result = future.result().results[0]
            if not result.successful:
                raise MonitorError(f"{node} refused {name}:={value!r}: {result.reason}")
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> GraphMonitor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
