"""A sampler of the gripper's streams for pictures: the demo's and ``vel-gripper grasp
--plot``'s. One thread of its own, whatever arrives; object poses waited on in sim time."""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

from geometry_msgs.msg import PoseStamped
from visualization_msgs.msg import Marker, MarkerArray

from vel_gripper_bringup.client import GripperClient, GripperState
from vel_gripper_common import names, qos
from vel_gripper_common.names import service_path

SAMPLE_PERIOD_S = 0.05


@dataclass(frozen=True)
class Sample:
    """One sample: wall time since the start (s), measured pressure and setpoint (kPa; the
    setpoint None before the driver's status), both tip angles (rad), the force on the
    object (N, from ``grasp_wrench``) and the force between the fingers (N, from the sim's
    1 Hz physics diagnostic), each None until reported."""

    t_s: float
    pressure_kpa: float
    setpoint_kpa: float | None
    left_rad: float
    right_rad: float
    object_force_n: float | None = None
    finger_force_n: float | None = None

    @classmethod
    def of(cls, t_s: float, state: GripperState) -> Sample | None:
        """The sample of ``state``, or None before a pressure and both tip angles came."""
        left, right = state.finger_angle_rad("left"), state.finger_angle_rad("right")
        if state.pressure_kpa is None or left is None or right is None:
            return None
        status, wrench = state.status, state.wrench
        return cls(
            t_s,
            state.pressure_kpa,
            None if status is None else status.setpoint_kpa,
            left,
            right,
            None if wrench is None else math.hypot(wrench[0], wrench[1]),
            state.contacts().finger_force_n,
        )


class Recorder:
    """Samples pressure, setpoint, tip angles and contact forces every
    :data:`SAMPLE_PERIOD_S` on one thread of its own (started here, stopped by
    :meth:`stop`), and keeps the latest object pose, with its sim-time stamp, and the
    latest markers."""

    def __init__(self, client: GripperClient) -> None:
        self.client = client
        self.t0 = time.monotonic()
        self.samples: list[Sample] = []
        self.events: list[tuple[float, str]] = []
        self.pose: tuple[float, float] | None = None
        self.pose_stamp_s: float | None = None  # sim time of ``pose``
        self.markers: list[Marker] = []
        self._lock = threading.Lock()
        self._pose_changed = threading.Condition(self._lock)
        ns = client.namespace or "/"
        client.node.create_subscription(
            PoseStamped,
            service_path(ns, names.OBJECT_POSE_TOPIC),
            self._on_pose,
            qos.SENSOR_STREAM,
        )
        client.node.create_subscription(
            MarkerArray, service_path(ns, names.MARKERS_TOPIC), self._on_markers, 10
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, name="demo_recorder", daemon=True)
        self._thread.start()

    def _on_pose(self, msg: PoseStamped) -> None:
        with self._pose_changed:
            self.pose = (msg.pose.position.x, msg.pose.position.y)
            self.pose_stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self._pose_changed.notify_all()

    def _on_markers(self, msg: MarkerArray) -> None:
        with self._lock:
            self.markers = list(msg.markers)

    def _sample(self) -> None:
        while not self._stop.wait(SAMPLE_PERIOD_S):
            sample = Sample.of(time.monotonic() - self.t0, self.client.snapshot())
            if sample is not None:
                self.samples.append(sample)

    def pose_at(self, sim_time_s: float, timeout_s: float) -> tuple[float, float] | None:
        """The first object pose stamped at or after ``sim_time_s``; None after ``timeout_s``.

        Waiting on the sim's own stamps keeps a sim-time criterion (HOLD_S, HELD_SPEED_M_S)
        in sim time even when the sim runs behind the wall clock.
        """
        deadline = time.monotonic() + timeout_s
        with self._pose_changed:
            while self.pose_stamp_s is None or self.pose_stamp_s < sim_time_s:
                left = deadline - time.monotonic()
                if left <= 0.0:
                    return None
                self._pose_changed.wait(left)
            return self.pose

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)

    def mark(self, label: str) -> None:
        self.events.append((time.monotonic() - self.t0, label))
