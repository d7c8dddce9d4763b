"""ROS 2 node ``recorder``: writes every contract topic of the given cells, and
``/weights``, to a rosbag2 (``rosbags``; ``ros2 bag play``/``info`` read it).

Messages are taken as the raw CDR bytes the middleware delivered (``raw=True``
subscriptions) and written unchanged, stamped with their receive time (strictly
increasing, so the bag's order is the order of arrival). Each topic's QoS, as the
contract defines it, is stored as its offered QoS profile, so a replay republishes
latched topics latched. ``cmd_vel`` (``Twist`` or ``TwistStamped``) is recorded with
the type its publisher offers, once one is discovered.

The bag is closed (its ``metadata.yaml`` written) when the node shuts down; a recorder
killed with SIGKILL leaves the messages but no metadata (``ros2 bag reindex`` restores
it).

``python -m mixadv_ros.nodes.recorder --offline BAG --out CKPT [options]`` trains a
learner from a bag instead (see ``mixadv_ros.tools.offline``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosbags.interfaces import (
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
from mixadv_ros.graph.runtime import run_node
from mixadv_ros.graph.transitions import (
    ASSEMBLER_TOPICS,
    CAMERA_TYPES,
    cell_topic,
    normalise_namespace,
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

_PARAMETERS: dict[str, tuple[object, str]] = {
    "cells": (["/cell0"], "namespaces of the cells to record"),
    "output": ("", "bag directory to create; '' = ./rosbag2_<date>-<time>"),
    "storage": ("sqlite3", "sqlite3 or mcap"),
    "camera_stream": (True, "also record camera/image_raw (every rendered frame)"),
}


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


def check_parameter(name: str, value: object) -> str | None:
    """Why ``value`` is not a valid ``name``, or None."""
    if name == "cells":
        if not value:
            return "cells must name at least one cell namespace"
        for cell in value:
            try:
                normalise_namespace(cell)
            except ValueError as error:
                return str(error)
    if name == "storage" and value not in STORAGES:
        return f"storage must be one of {sorted(STORAGES)}, got {value!r}"
    if name == "output" and value and Path(value).expanduser().exists():
        return f"output {value!r} exists; rosbag2 bags are never overwritten"
    return None


class RecorderNode(Node):
    """The ``recorder`` node; see the module docstring."""

    def __init__(self) -> None:
        super().__init__("recorder")
        self.add_on_set_parameters_callback(self._on_set_parameters)
        for name, (default, description) in _PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=description,
                                                                      read_only=True))
        p = {name: self.get_parameter(name).value for name in _PARAMETERS}
        self.cells = [normalise_namespace(c) for c in p["cells"]]
        self.path = Path(p["output"]).expanduser() if p["output"] else Path(
            time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[p["storage"]])
        self._writer.open()
        self._last_stamp = 0
        self.counts: dict[str, int] = {}
        topics = {cell_topic(cell, relative): spec for cell in self.cells
                  for relative, spec in CELL_TOPICS.items()
                  if p["camera_stream"] or relative != contract.CAMERA_IMAGE}
        topics.update(GLOBAL_TOPICS)
        for topic, (msg_type, qos) in topics.items():
            self._record(topic, msg_type, qos)
        self._cmd_vel = {cell_topic(cell, contract.CMD_VEL) for cell in self.cells}
        self.create_timer(0.5, self._discover)
        self.get_logger().info(f"recording {len(topics)} topics of {self.cells} to {self.path}")

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        for parameter in parameters:
            reason = check_parameter(parameter.name, parameter.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _record(self, topic: str, msg_type: type, qos: QoSProfile) -> None:
        connection = self._writer.add_connection(
            topic, type_name(msg_type), typestore=self._typestore,
            offered_qos_profiles=[bag_qos(qos)])
        self.counts[topic] = 0

        def write(data: bytes) -> None:
            # Receive time, strictly increasing: the bag's order is the arrival order.
            stamp = max(self.get_clock().now().nanoseconds, self._last_stamp + 1)
            self._last_stamp = stamp
            self._writer.write(connection, stamp, data)
            self.counts[topic] += 1

        self.create_subscription(msg_type, topic, write, qos, raw=True)

    def _discover(self) -> None:
        if not self._cmd_vel:
            return
        for name, types in self.get_topic_names_and_types():
            if name in self._cmd_vel:
                known = [t for t in types if t in CMD_VEL_TYPES]
                if known:
                    self._cmd_vel.discard(name)
                    self._record(name, CMD_VEL_TYPES[known[0]], contract.EPISODE_QOS)
                    self.get_logger().info(f"recording {name} as {known[0]}")

    def close(self) -> None:
        """Close the bag (writes its metadata)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            total = sum(self.counts.values())
            self.get_logger().info(f"wrote {total} messages on "
                                   f"{sum(1 for c in self.counts.values() if c)} topics to "
                                   f"{self.path}")


def main(args: list[str] | None = None) -> int:
    """``ros2 run mixadv_ros recorder`` (or ``--offline BAG ...``: train from a bag)."""
    argv = sys.argv[1:] if args is None else list(args)
    if "--offline" in argv:
        from mixadv_ros.tools.offline import main as offline_main

        return offline_main([a for a in argv if a != "--offline"])
    return run_node("recorder", RecorderNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
