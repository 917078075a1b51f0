"""The driver node's outputs: the pressure stream, the latched mode and status, and
``/diagnostics``, on change and when due. A mixin of
:class:`~vel_gripper_driver.node.DriverNode`."""

from __future__ import annotations

import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import String

from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_driver.diagnostics import BackendInfo, Consumers, build_statuses, lifecycle_status
from vel_gripper_driver.node_base import (
    DIAGNOSTICS_PERIOD_S,
    DriverParts,
)
from vel_gripper_driver.state import WARNING_FAULTS, Snapshot
from vel_gripper_driver.status import build_status, status_key


class DriverPublishing(DriverParts):
    """Timers and publishers' callbacks."""

    def _on_timer(self) -> None:
        worker, backend = self._worker, self._backend
        if worker is None or backend is None:
            return
        snap = worker.snapshot
        msg = FluidPressure(
            fluid_pressure=snap.pressure_kpa * PA_PER_KPA,
            variance=backend.pressure_variance_pa2(),
        )
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self._frame_id
        self._pressure_pub.publish(msg)
        self._publish(snap)
        # The stream, a vent or a fault moved the setpoint: the parameter follows.
        self._sync_parameters()

    def _on_status_timer(self) -> None:
        worker = self._worker
        if worker is not None:
            self._publish(worker.snapshot, status_due=True)
        elif time.monotonic() - self._diag_t >= DIAGNOSTICS_PERIOD_S:
            self._publish_lifecycle()

    def _publish_lifecycle(self) -> None:
        """Diagnostics without a backend (unconfigured, finalized): the lifecycle only."""
        with self._publish_lock:
            self._diag_key, self._diag_t = (), time.monotonic()
            arr = DiagnosticArray(status=[self._lifecycle_diagnostic("none")])
            arr.header.stamp = self.get_clock().now().to_msg()
            self._diag_pub.publish(arr)

    def _lifecycle_diagnostic(self, hardware_id: str) -> Any:
        state = self.lifecycle_state if hasattr(self, "_state_machine") else "unconfigured"
        return lifecycle_status(
            state, self._last_error, self.get_fully_qualified_name(), hardware_id
        )

    def _publish(self, snap: Snapshot, status_due: bool = False) -> None:
        """Publish mode and status when they change (status also when due), diagnostics
        when due or changed."""
        with self._publish_lock:
            worker = self._worker
            if worker is not None:
                snap = worker.snapshot  # the newest, read under the lock: never go back in time
            status = build_status(snap, self.get_clock().now().to_msg())
            key = status_key(status)
            if status_due or key != self._status_key:
                self._status_key = key
                self._status_pub.publish(status)
            if snap.mode.value != self._published_mode:
                self._mode_pub.publish(String(data=snap.mode.value))
                self._published_mode = snap.mode.value
                self.get_logger().info(f"mode: {snap.mode.value} ({snap.lock.describe()})")
            for fault in snap.faults:
                if fault not in self._logged_faults:
                    log = self.get_logger()
                    (log.warning if fault.code in WARNING_FAULTS else log.error)(
                        f"fault {fault.code.value}: {fault.cause}"
                    )
            self._logged_faults = set(snap.faults)
            key = (
                snap.faults,
                snap.mode,
                snap.activity,
                snap.watchdog_armed,
                snap.last_rejection,
                snap.disabled_reason,
            )
            now = time.monotonic()
            if key != self._diag_key or now - self._diag_t >= DIAGNOSTICS_PERIOD_S:
                self._diag_key, self._diag_t = key, now
                self._diag_pub.publish(self._diagnostics(snap, now))

    def _consumers(self) -> Consumers:
        """Who subscribes to ``pressure`` (the sim, controllers), by node name."""
        infos = self.get_subscriptions_info_by_topic(self._pressure_pub.topic_name)
        nodes = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos})
        self._pressure_subscribers_seen = max(self._pressure_subscribers_seen, len(nodes))
        return Consumers(nodes, self._pressure_subscribers_seen)

    def _diagnostics(self, snap: Snapshot, now: float) -> DiagnosticArray:
        backend = self._backend
        info = (
            BackendInfo(backend.hardware_id(), backend.link_stats())
            if backend
            else BackendInfo("none")
        )
        arr = DiagnosticArray(
            status=[
                self._lifecycle_diagnostic(info.hardware_id),
                *build_statuses(
                    snap, info, self._consumers(), now, self.get_fully_qualified_name()
                ),
            ]
        )
        arr.header.stamp = self.get_clock().now().to_msg()
        return arr
