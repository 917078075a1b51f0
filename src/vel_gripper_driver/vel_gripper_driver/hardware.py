"""The driver node's hardware: start the backend and the worker (vent, home), refuse to run
beside a twin of the same name, and release it all, vented, for a transition or for good.
A mixin of :class:`~vel_gripper_driver.node.DriverNode`."""

from __future__ import annotations

import time

from rclpy.parameter import Parameter

from vel_gripper_common import graph
from vel_gripper_common.fields import config_from
from vel_gripper_common.process import stop_requested
from vel_gripper_common.waits import wait_until
from vel_gripper_driver import params
from vel_gripper_driver.backends import make_backend
from vel_gripper_driver.controller import Controller
from vel_gripper_driver.hal import HalError
from vel_gripper_driver.node_base import (
    COMMAND_TIMEOUT_S,
    INACTIVE_REASON,
    STARTUP_TIMEOUT_S,
    TWIN_POLL_S,
    DriverParts,
    DriverStartupError,
)
from vel_gripper_driver.runtime import SHUTTING_DOWN, HardwareWorker, StreamCoalescer
from vel_gripper_driver.state import ControllerConfig, Result, SetpointSource


class DriverHardware(DriverParts):
    """Backend start-up, the one-driver-per-name check, and release."""

    def _start_hardware(self) -> None:
        kind = self._param("backend")
        cap = self._param("max_pressure_kpa")
        try:
            backend = make_backend(kind, cap, **params.backend_options(kind, self._param))
            self._backend = backend
            backend.set_faults(self._param("mock_faults"))
        except (HalError, ValueError, TypeError) as exc:
            raise DriverStartupError(f"backend {kind!r} failed to start: {exc}") from None
        config = config_from(ControllerConfig, self._param, max_pressure_kpa=cap)
        controller = Controller(backend, config, disabled_reason=INACTIVE_REASON)
        self._worker = HardwareWorker(controller, 1.0 / self._param("control_rate_hz"))
        self._worker.start()
        self._stream = StreamCoalescer(
            self._worker, lambda c, v: c.set_setpoint(v, SetpointSource.STREAM)
        )
        if self._param("pressure_kpa") != 0.0:
            self.get_logger().warning("pressure_kpa from start-up ignored: starting vented")
            self.set_parameters([Parameter("pressure_kpa", value=0.0)])
        self._worker.call(lambda c: c.vent("start-up"), COMMAND_TIMEOUT_S)
        result = self._worker.call(lambda c: c.home(allow_disabled=True), STARTUP_TIMEOUT_S)
        if not result.ok:
            raise DriverStartupError(
                f"backend {kind!r}: homing the tendon lock failed: {result.message}"
            )

    def _refuse_a_running_twin(self, deadline_s: float) -> None:
        """DriverStartupError if a live node of this name is on the graph by ``deadline_s``
        (monotonic): two drivers in one namespace mixed two devices on one topic.
        A SIGKILLed driver's node stays on the graph for its DDS lease; its process is
        gone, so it does not count (:mod:`vel_gripper_common.graph`)."""
        name = self.get_fully_qualified_name()

        found: list[int | None] = []

        def twins() -> list[int | None]:
            found[:] = [p for p in graph.node_processes(self, name) if graph.alive(p)]
            return found

        # Polled: the graph has no event to wait on without spinning this node. A stop
        # signal ends the wait (the process rule: exit within 2 s).
        wait_until(
            lambda: twins() or stop_requested(),
            max(0.0, deadline_s - time.monotonic()),
            TWIN_POLL_S,
        )
        if found:
            pids = ", ".join("?" if p is None else str(p) for p in found)
            raise DriverStartupError(
                f"another {name} is already running (pid {pids}): one driver per namespace; "
                "stop it, or start this one in another namespace: `vel-gripper launch "
                "--namespace /other`, `ros2 launch ... namespace:=/other`, or "
                "`ros2 run ... --ros-args -r __ns:=/other`"
            )

    def shutdown_hardware(self) -> Result | None:
        """Vent, stop the worker and release the backend, for good: the process stops
        (idempotent)."""
        return self._release(SHUTTING_DOWN)

    def _release(self, refusal: str) -> Result | None:
        """Vent, stop the worker and close the backend (idempotent); from now on commands
        are refused with ``refusal``. Returns the vent's result (None if nothing ran)."""
        with self._hardware_lock:
            self._refusal = refusal
            worker, self._worker = self._worker, None
            backend, self._backend = self._backend, None
        result = worker.stop(final=lambda c: c.vent("shutdown")) if worker else None
        if backend is not None:
            backend.close()
        if result is not None and refusal != SHUTTING_DOWN:
            self.get_logger().info(f"backend closed: {result.message}")
        if worker is not None and refusal != SHUTTING_DOWN:
            # The parameter shows the setpoint in force: none, vented.
            self._write_mirrored(
                [Parameter("pressure_kpa", value=0.0)] if self._param("pressure_kpa") else []
            )
        return result
