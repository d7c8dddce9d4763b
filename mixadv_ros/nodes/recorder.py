"""ROS 2 node ``recorder``: writes every contract topic of the given cells, and
``/weights``, to a rosbag2 (``rosbags``; ``ros2 bag play``/``info`` read it).

Messages are taken as the raw CDR bytes the middleware delivered (``raw=True``
subscriptions) and written unchanged, stamped with their receive time (strictly
increasing, so the bag's order is the order of arrival). Each topic's QoS, as the
contract defines it, is stored as its offered QoS profile, so a replay republishes
latched topics latched. ``cmd_vel`` (``Twist`` or ``TwistStamped``) is recorded with
the type its publisher offers, once one is discovered. A latched topic (``/weights``,
depth 1) keeps only its newest message in the writer: weights published faster than
they reach the recorder are recorded as the newest only.

What survives a stop:

- SIGINT or SIGTERM: the node first takes and writes every message the middleware had
  received before the signal (each reader queue is taken until it is empty or reaches a
  message received after the signal, in the order of arrival; at most ``DRAIN_LIMIT`` s,
  and a second signal cuts it short), then closes the bag, which writes its
  ``metadata.yaml``. Topics that go on publishing do not hold the stop up.
- SIGKILL (or a crash of the process): every ``flush_period`` s the storage is made
  whole on disk — sqlite3 commits its transaction, mcap closes its chunk (with its
  message indexes) and flushes the file. A killed bag therefore keeps everything
  received up to about ``flush_period`` s before the kill, but has no
  ``metadata.yaml`` (and an mcap file has no summary). ``reindex BAG``
  (``mixadv_ros.tools.reindex``, no ros2cli needed) rebuilds both; the ``rosbags``
  reader then opens the bag, and so can ``ros2 bag`` (the metadata is the one
  ``rosbags``' writer writes on close). Plain ``sqlite3`` reads a killed ``.db3`` as it
  is (it rolls back the unfinished transaction).

``python -m mixadv_ros.nodes.recorder --offline BAG --out CKPT [options]`` trains a
learner from a bag instead (see ``mixadv_ros.tools.offline``).
"""

from __future__ import annotations

import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.subscription import Subscription
from rosbags.interfaces import (
    Connection,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Image
from std_msgs.msg import UInt8MultiArray

from mixadv_ros.graph import contract
from mixadv_ros.graph.params import check_finite, declare_settings, setting
from mixadv_ros.graph.runtime import run_node
from mixadv_ros.graph.transitions import (
    ASSEMBLER_TOPICS,
    CAMERA_TYPES,
    cell_namespaces,
    cell_topic,
)

#: Topics of a cell that are recorded, with type and QoS (cmd_vel is discovered).
CELL_TOPICS: dict[str, tuple[type, QoSProfile]] = {
    contract.CAMERA_IMAGE: (Image, contract.CAMERA_QOS),
    **{topic: (t, contract.LATCHED_QOS if topic in CAMERA_TYPES else contract.EPISODE_QOS)
       for topic, t in ASSEMBLER_TOPICS.items()},
    contract.GRASP_COMMAND: (PoseStamped, contract.EPISODE_QOS),
    contract.WRENCH_COMMAND: (WrenchStamped, contract.EPISODE_QOS),
    contract.TELEOP_WRENCH: (WrenchStamped, contract.EPISODE_QOS),
}
GLOBAL_TOPICS: dict[str, tuple[type, QoSProfile]] = {
    contract.WEIGHTS: (UInt8MultiArray, contract.LATCHED_QOS),
}
CMD_VEL_TYPES = {"geometry_msgs/msg/Twist": Twist, "geometry_msgs/msg/TwistStamped": TwistStamped}
STORAGES = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}

#: The recorder's own reader history for reliable KEEP_LAST topics: deeper than the
#: contract's, so a burst that arrives while the node is writing (or draining after a
#: signal) is held, not overwritten, in the reader queue. The bag still stores the
#: contract's QoS as the offered profile.
RECORD_DEPTH = 1000
#: After SIGINT/SIGTERM: the longest the node takes to write what it had received (s).
DRAIN_LIMIT = 10.0


@dataclass(frozen=True)
class RecorderConfig:
    """The recorder's parameters (``--help`` prints them)."""

    cells: tuple[str, ...] = setting(("/cell0",), "namespaces of the cells to record")
    output: str = setting("", "bag directory to create (never overwritten); "
                              "'' = ./rosbag2_<date>-<time>")
    storage: str = setting("sqlite3", "sqlite3 or mcap")
    camera_stream: bool = setting(True, "also record camera/image_raw (every rendered frame)")
    flush_period: float = setting(
        0.25, "s between sqlite3 commits / closed mcap chunks: at most about this much "
             "is lost when the recorder is killed with SIGKILL")

    def __post_init__(self) -> None:
        object.__setattr__(self, "cells", cell_namespaces(self.cells))
        if self.storage not in STORAGES:
            raise ValueError(f"storage must be one of {sorted(STORAGES)}, got {self.storage!r}")
        if self.output and Path(self.output).expanduser().exists():
            raise ValueError(f"output {self.output!r} exists; rosbag2 bags are never "
                             f"overwritten")
        check_finite("flush_period", self.flush_period, minimum=0.05, maximum=60.0)


class DurableBagWriter:
    """A ``rosbags`` rosbag2 writer whose storage file is made whole every
    ``flush_period`` s, so that a killed process loses at most that much.

    ``rosbags``' own writer keeps the whole sqlite3 bag in one open transaction and an
    mcap bag's current chunk in memory until ``close``. This class commits the sqlite3
    transaction, or closes the mcap chunk (writing its message indexes) and flushes the
    file, whenever ``flush_period`` s have passed since the last time (checked on every
    write and by :meth:`flush_due`, which the node calls from a timer). ``close``
    writes the summary and ``metadata.yaml`` as ``rosbags`` does; after a kill,
    ``mixadv_ros.tools.reindex`` writes them.

    Parameters
    ----------
    path : the bag directory to create (must not exist)
    storage : ``"sqlite3"`` or ``"mcap"``
    flush_period : s between commits / closed chunks
    """

    def __init__(self, path: Path, storage: str, flush_period: float) -> None:
        if storage not in STORAGES:
            raise ValueError(f"storage must be one of {sorted(STORAGES)}, got {storage!r}")
        self.path = Path(path)
        self.storage = storage
        self.flush_period = float(flush_period)
        self._writer: Writer | None = Writer(self.path, version=Writer.VERSION_LATEST,
                                             storage_plugin=STORAGES[storage])
        self._writer.open()
        self._unflushed = 0
        self._last_flush = time.monotonic()
        self.flushes = 0

    @property
    def closed(self) -> bool:
        return self._writer is None

    def add_connection(self, topic: str, msgtype: str, typestore, qos: Qos) -> Connection:
        """Add a topic; its schema and channel reach the disk with the next flush."""
        return self._require().add_connection(topic, msgtype, typestore=typestore,
                                              offered_qos_profiles=[qos])

    def write(self, connection: Connection, timestamp: int, data: bytes) -> None:
        """Write one message (CDR bytes) received at ``timestamp`` ns."""
        self._require().write(connection, timestamp, data)
        self._unflushed += 1
        self.flush_due()

    def flush_due(self) -> None:
        """Flush if ``flush_period`` s have passed since the last flush."""
        if time.monotonic() - self._last_flush >= self.flush_period:
            self.flush()

    def flush(self) -> None:
        """Make everything written so far whole on disk (a no-op if nothing is new)."""
        self._last_flush = time.monotonic()
        if not self._unflushed:
            return
        storage = self._require().storage
        # rosbags' storage writers (pinned in requirements/base.txt) keep these handles;
        # test_recorder_durability checks a killed bag of each storage.
        if self.storage == "sqlite3":
            storage.conn.commit()
        else:
            storage.close_chunk()
            storage.bio.flush()
        self._unflushed = 0
        self.flushes += 1

    def close(self) -> None:
        """Close the bag: the storage's summary and ``metadata.yaml``."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()

    def _require(self) -> Writer:
        if self._writer is None:
            raise RuntimeError(f"bag {self.path} is closed")
        return self._writer


def type_name(msg_type: type) -> str:
    """``sensor_msgs.msg.Image`` -> ``"sensor_msgs/msg/Image"``."""
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def bag_qos(profile: QoSProfile) -> Qos:
    """An rclpy QoS profile as rosbag2's offered QoS metadata."""

    def duration(value) -> QosTime:
        sec, nsec = divmod(int(value.nanoseconds), 1_000_000_000)
        return QosTime(sec, nsec)

    return Qos(
        history=QosHistory[HistoryPolicy(profile.history).name],
        depth=int(profile.depth),
        reliability=QosReliability[ReliabilityPolicy(profile.reliability).name],
        durability=QosDurability[DurabilityPolicy(profile.durability).name],
        deadline=duration(profile.deadline),
        lifespan=duration(profile.lifespan),
        liveliness=QosLiveliness[LivelinessPolicy(profile.liveliness).name],
        liveliness_lease_duration=duration(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def record_qos(profile: QoSProfile) -> QoSProfile:
    """The recorder's subscription QoS for a contract topic: the same policies, with a
    reader history of at least ``RECORD_DEPTH`` for reliable KEEP_LAST topics."""
    if (profile.reliability != ReliabilityPolicy.RELIABLE
            or profile.history != HistoryPolicy.KEEP_LAST or profile.depth >= RECORD_DEPTH):
        return profile
    return QoSProfile(reliability=profile.reliability, history=profile.history,
                      depth=RECORD_DEPTH, durability=profile.durability)


class RecorderNode(Node):
    """The ``recorder`` node; see the module docstring."""

    def __init__(self) -> None:
        super().__init__("recorder")
        self.settings: RecorderConfig = declare_settings(self, RecorderConfig)
        s = self.settings
        self.cells = list(s.cells)
        self.path = Path(s.output).expanduser() if s.output else Path(
            time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._bag = DurableBagWriter(self.path, s.storage, s.flush_period)
        self._last_stamp = 0
        self.counts: dict[str, int] = {}
        self._matched: dict[str, tuple[Subscription, int]] = {}  # topic -> (sub, count)
        self._recorded: list[tuple[Subscription, Callable[[bytes], None]]] = []
        topics = {cell_topic(cell, relative): spec for cell in self.cells
                  for relative, spec in CELL_TOPICS.items()
                  if s.camera_stream or relative != contract.CAMERA_IMAGE}
        topics.update(GLOBAL_TOPICS)
        for topic, (msg_type, qos) in topics.items():
            self._record(topic, msg_type, qos)
        self._cmd_vel = {cell_topic(cell, contract.CMD_VEL) for cell in self.cells}
        self.create_timer(0.5, self._discover)
        # Flushes also happen on writes; the timer covers a quiet bag.
        self.create_timer(min(0.25, s.flush_period / 2), self._bag.flush_due)
        self._stopping = False
        self._stop_ns: int | None = None
        self._cut_drain_short = False
        self._stop = self.create_guard_condition(self._on_stop)
        if threading.current_thread() is threading.main_thread():
            # Replaces rclpy's handlers, which shut the context down at once and so
            # lose what the middleware has received but the node not yet taken.
            for signum in (signal.SIGINT, signal.SIGTERM):
                signal.signal(signum, self._on_signal)
        self.get_logger().info(
            f"recording {len(topics)} topics of {self.cells} to {self.path} "
            f"({s.storage}, flushed every {s.flush_period:g} s)")

    def _record(self, topic: str, msg_type: type, qos: QoSProfile) -> None:
        connection = self._bag.add_connection(topic, type_name(msg_type), self._typestore,
                                              bag_qos(qos))
        self.counts[topic] = 0

        def write(data: bytes) -> None:
            # Receive time, strictly increasing: the bag's order is the arrival order.
            stamp = max(self.get_clock().now().nanoseconds, self._last_stamp + 1)
            self._last_stamp = stamp
            self._bag.write(connection, stamp, data)
            self.counts[topic] += 1

        subscription = self.create_subscription(msg_type, topic, write, record_qos(qos),
                                                raw=True)
        self._recorded.append((subscription, write))
        self._matched[topic] = (subscription, 0)

    def _discover(self) -> None:
        # A subscription receives only from publishers it has matched (DDS discovery):
        # each change in a topic's count is logged, so a user (or a test) sees when the
        # recorder is ready for a publisher.
        for topic, (subscription, known) in list(self._matched.items()):
            count = subscription.get_publisher_count()
            if count != known:
                self._matched[topic] = (subscription, count)
                self.get_logger().info(f"{topic}: {count} publisher(s) matched")
        if not self._cmd_vel:
            return
        for name, types in self.get_topic_names_and_types():
            if name in self._cmd_vel:
                known = [t for t in types if t in CMD_VEL_TYPES]
                if known:
                    self._cmd_vel.discard(name)
                    self._record(name, CMD_VEL_TYPES[known[0]], contract.EPISODE_QOS)
                    self.get_logger().info(f"recording {name} as {known[0]}")

    def _on_signal(self, signum: int, _frame) -> None:
        # A Python signal handler runs between two bytecodes, maybe inside a write: it
        # only wakes the executor, whose guard-condition callback then ends the spin.
        if self._stopping:
            self._cut_drain_short = True
            return
        self._stopping = True
        self._stop_ns = time.time_ns()  # the middleware's receive stamps are system time
        self.get_logger().info(f"{signal.Signals(signum).name}: draining, then closing "
                               f"{self.path}")
        self._stop.trigger()

    def _on_stop(self) -> None:
        if self._stopping:
            # run_node treats it as Ctrl-C and calls close(), which drains.
            raise KeyboardInterrupt

    def drain(self, limit: float = DRAIN_LIMIT) -> int:
        """Take and write every message the middleware received before the stop signal
        (before now, without one): each subscription's reader queue is taken until it is
        empty or yields a message received after the signal; the messages are written
        in the order they were received. At most ``limit`` s. Returns how many."""
        if not self.context.ok():
            return 0
        since = self._stop_ns or time.time_ns()
        deadline = time.monotonic() + limit
        pending: list[tuple[int, int, bytes, Callable[[bytes], None]]] = []
        for order, (subscription, write) in enumerate(self._recorded):
            while not self._cut_drain_short and time.monotonic() < deadline:
                # What the executor does to take one message (rclpy has no public take).
                with subscription.handle:
                    taken = subscription.handle.take_message(subscription.msg_type, True)
                if taken is None:
                    break
                data, info = taken
                received = int(info.get("received_timestamp", 0) or 0)
                pending.append((received, order, data, write))
                if received > since:  # the queue has caught up with the signal
                    break
        pending.sort(key=lambda item: (item[0], item[1]))
        for _, _, data, write in pending:
            write(data)
        return len(pending)

    def close(self) -> None:
        """Drain what was received, then close the bag (writes its metadata)."""
        if self._bag.closed:
            return
        drained = self.drain()
        self._bag.close()
        total = sum(self.counts.values())
        self.get_logger().info(
            f"wrote {total} messages ({drained} drained after the stop) on "
            f"{sum(1 for c in self.counts.values() if c)} topics to {self.path}")


SUMMARY = ("Records every contract topic of the cells, and /weights, to a rosbag2. Killed "
           "with SIGKILL, the bag keeps what was received up to flush_period s before; "
           "`reindex BAG` then writes its metadata.yaml.")


def main(args: list[str] | None = None) -> int:
    """``ros2 run mixadv_ros recorder`` (or ``--offline BAG ...``: train from a bag)."""
    argv = sys.argv[1:] if args is None else list(args)
    if "--offline" in argv:
        from mixadv_ros.tools.offline import main as offline_main

        return offline_main([a for a in argv if a != "--offline"])
    return run_node("recorder", RecorderNode, args, settings=RecorderConfig, summary=SUMMARY)


if __name__ == "__main__":
    raise SystemExit(main())
