"""Record the gripper's streams as a rosbag2 bag: ``metadata.yaml`` plus one ``.mcap``.

The layout and the MCAP profile are rosbag2's own (storage ``mcap``, bag format version 9),
written by ``rosbags``, so ``ros2 bag info``, ``ros2 bag play`` and Foxglove open the bag.
Each message is stored as the CDR bytes that arrived (a raw subscription: nothing is
decoded or re-encoded), stamped with its receive time on the system clock, as
``ros2 bag record`` stamps it. The offered QoS of each topic is stored with it, so
``ros2 bag play`` republishes ``status`` latched and the streams best effort.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any, Final

from geometry_msgs.msg import PoseStamped, WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.errors import WriterError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from sensor_msgs.msg import FluidPressure, JointState

from vel_gripper_bringup.launcher import package_share
from vel_gripper_common import names, qos
from vel_gripper_interfaces.msg import GripperStatus

#: rosbag2's bag format version that ``rosbags`` writes (Jazzy's ``ros2 bag`` reads 1-9).
BAG_VERSION: Final = 9
#: An unset QoS duration (deadline, lifespan, lease): rmw's "unspecified", 0 s.
UNSET = QosTime(sec=0, nsec=0)


class BagError(RuntimeError):
    """The bag cannot be written (its folder exists, or a type is unknown)."""


@dataclass(frozen=True)
class Stream:
    """One recorded topic: its name relative to the gripper's namespace, type and QoS."""

    topic: str
    msg_class: Any
    type_name: str
    qos: QoSProfile


#: What a recording holds: the sim's joint states, object pose and wrench, the
#: driver's pressure and status.
RECORDED: tuple[Stream, ...] = (
    Stream(names.JOINT_STATES_TOPIC, JointState, "sensor_msgs/msg/JointState", qos.SENSOR_STREAM),
    Stream(names.PRESSURE_TOPIC, FluidPressure, "sensor_msgs/msg/FluidPressure", qos.SENSOR_STREAM),
    Stream(
        names.STATUS_TOPIC,
        GripperStatus,
        "vel_gripper_interfaces/msg/GripperStatus",
        qos.LATCHED_STATE,
    ),
    Stream(
        names.OBJECT_POSE_TOPIC, PoseStamped, "geometry_msgs/msg/PoseStamped", qos.SENSOR_STREAM
    ),
    Stream(
        names.GRASP_WRENCH_TOPIC,
        WrenchStamped,
        "geometry_msgs/msg/WrenchStamped",
        qos.SENSOR_STREAM,
    ),
)


def typestore() -> Any:
    """Jazzy's standard types plus this project's (read from the installed ``.msg`` files)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    msg_dir = package_share("vel_gripper_interfaces") / "msg"
    types: dict[str, Any] = {}
    for path in sorted(msg_dir.glob("*.msg")):
        types.update(
            get_types_from_msg(path.read_text(), f"vel_gripper_interfaces/msg/{path.stem}")
        )
    if not types:
        raise BagError(f"no vel_gripper_interfaces .msg files in {msg_dir}")
    store.register(types)
    return store


def bag_qos(profile: QoSProfile) -> Qos:
    """An rclpy profile as rosbag2 stores it (``offered_qos_profiles``)."""
    reliable = profile.reliability == ReliabilityPolicy.RELIABLE
    latched = profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=profile.depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        deadline=UNSET,
        lifespan=UNSET,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=UNSET,
        avoid_ros_namespace_conventions=False,
    )


class BagRecorder:
    """Subscribes ``node`` to :data:`RECORDED` under ``namespace`` and writes a bag at
    ``path`` (a new folder) until :meth:`close`. ``counts`` holds messages per topic.
    ``paused`` holds the thread that spins ``node`` while the subscriptions are destroyed
    (``SpinThread.paused`` says why); the default is for a node that no thread spins."""

    def __init__(
        self,
        node: Node,
        namespace: str,
        path: Path,
        streams: tuple[Stream, ...] = RECORDED,
        paused: Callable[[], AbstractContextManager[object]] = nullcontext,
    ) -> None:
        self.path = Path(path)
        self.counts: Counter[str] = Counter()
        self._lock = threading.Lock()
        self._node = node
        self._paused = paused
        try:
            self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except WriterError as exc:  # the folder exists: a bag is never overwritten
            raise BagError(f"bag {self.path}: {exc}") from None
        store = typestore()
        # Open before the first subscription: its first message may come at once.
        self._open = True
        self._subscriptions = []
        self.topics: list[str] = []
        for stream in streams:
            topic = names.service_path(namespace or "/", stream.topic)
            connection = self._writer.add_connection(
                topic,
                stream.type_name,
                typestore=store,
                offered_qos_profiles=[bag_qos(stream.qos)],
            )
            self.topics.append(topic)
            self._subscriptions.append(
                node.create_subscription(
                    stream.msg_class,
                    topic,
                    partial(self._on_message, connection),
                    stream.qos,
                    raw=True,
                )
            )

    def _on_message(self, connection: Any, data: bytes) -> None:
        with self._lock:
            if self._open:
                self._writer.write(connection, time.time_ns(), data)
                self.counts[connection.topic] += 1

    def close(self) -> None:
        """Stop recording and finish the bag (its metadata.yaml); idempotent."""
        with self._lock:
            if not self._open:
                return
            self._open = False
        with self._paused():
            for subscription in self._subscriptions:
                self._node.destroy_subscription(subscription)
        self._writer.close()

    def __enter__(self) -> BagRecorder:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def summary(self) -> str:
        """One line: messages per topic."""
        parts = [f"{topic} {self.counts[topic]}" for topic in self.topics]
        return f"bag {self.path}: " + ", ".join(parts)
