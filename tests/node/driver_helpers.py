"""Shared harness for driver node tests: a private context, the driver, a client node."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from harness import WAIT_S, call_client, wait_until
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool, Trigger

from vel_gripper_common.names import (
    DEFAULT_NAMESPACE,
    DRIVER_NODE,
    SET_EFFECTIVE_LENGTH_SERVICE,
    SET_PRESSURE_SERVICE,
    STATUS_TOPIC,
)
from vel_gripper_common.qos import DIAGNOSTICS, LATCHED_STATE, SENSOR_STREAM
from vel_gripper_common.spin import SpinThread
from vel_gripper_driver.executor import DriverExecutor
from vel_gripper_driver.mock import MockDevice
from vel_gripper_driver.node import DriverNode
from vel_gripper_driver.state import Snapshot
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_interfaces.srv import SetEffectiveLength, SetPressure

NS = DEFAULT_NAMESPACE
NODE = f"{NS}/{DRIVER_NODE}"

# A fast mock so that motions and lags take tens of milliseconds.
FAST = {
    "mock.tau_s": 0.02,
    "mock.speed_mm_per_s": 800.0,
    "mock.homing_speed_mm_per_s": 800.0,
    "mock.engage_time_s": 0.02,
    "tracking_timeout_s": 0.3,
    "setpoint_timeout_s": 0.3,
    "motion_timeout_s": 1.0,
    "duplicate_check_s": 0.0,  # each test's driver is alone in its private context
}

LATCHED = LATCHED_STATE


class Harness:
    """The driver and a client node spinning on one executor thread, in a private context."""

    def __init__(self, **overrides: Any) -> None:
        params = {**FAST, **overrides}
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        try:
            self.node = DriverNode(
                context=self.context,
                parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
            )
        except BaseException:
            rclpy.try_shutdown(context=self.context)
            raise
        self.client = rclpy.create_node("driver_test_client", context=self.context)
        # The driver runs on its own executor as in main(); the client gets a separate one.
        self.executor = DriverExecutor(self.node.service_group, context=self.context)
        self.executor.add_node(self.node)
        self.client_executor = SingleThreadedExecutor(context=self.context)
        self.client_executor.add_node(self.client)
        self._cond = threading.Condition()
        self.pressure: list[FluidPressure] = []
        self.modes: list[str] = []
        self.diagnostics: DiagnosticArray | None = None
        self.statuses: list[GripperStatus] = []
        self.client.create_subscription(
            FluidPressure, f"{NS}/pressure", self._store("pressure"), SENSOR_STREAM
        )
        self.client.create_subscription(String, f"{NS}/mode", self._store("modes"), LATCHED)
        self.client.create_subscription(
            GripperStatus, f"{NS}/{STATUS_TOPIC}", self._store("statuses"), LATCHED
        )
        self.client.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, DIAGNOSTICS)
        self.setpoint_pub = self.client.create_publisher(Float64, f"{NS}/pressure_setpoint", 10)
        self._clients: dict[str, Any] = {}
        self._spins = [SpinThread(executor=ex) for ex in (self.executor, self.client_executor)]

    # -- plumbing ----------------------------------------------------------------------
    def _store(self, attr: str) -> Callable[[Any], None]:
        def callback(msg: Any) -> None:
            with self._cond:
                getattr(self, attr).append(msg.data if isinstance(msg, String) else msg)
                self._cond.notify_all()

        return callback

    def _on_diag(self, msg: DiagnosticArray) -> None:
        with self._cond:
            self.diagnostics = msg
            self._cond.notify_all()

    def wait_for(self, predicate: Callable[[], Any], what: str, timeout_s: float = WAIT_S) -> Any:
        """Wait (woken by every message) until ``predicate()`` is truthy; return its value.

        The predicate runs without the lock held, so it may call services.
        """
        return wait_until(predicate, timeout_s, what, condition=self._cond)

    def discovered(self, lookup: Callable[[], list[Any]], names: set[str]) -> dict[str, Any]:
        """``dict(lookup())`` (a graph-wide ``get_*_names_and_types`` call) once it lists
        every one of ``names``: discovery is asynchronous even in one process. Graph-wide,
        not by node: the earlier tests' drivers share the name ``driver``, and a lookup by
        name found a departing one's entry with no services (10 s, in 1 of 3 runs)."""

        def listed() -> dict[str, Any] | None:
            found = dict(lookup())
            return found if found.keys() >= names else None

        return wait_until(listed, what=f"the graph to list {sorted(names)}")

    def call(self, srv_type: Any, name: str, request: Any, timeout_s: float = WAIT_S) -> Any:
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.client.create_client(srv_type, name)
        return call_client(client, request, timeout_s)

    def trigger(self, name: str) -> Trigger.Response:
        return self.call(Trigger, f"{NS}/{name}", Trigger.Request())

    def set_tip_mode(self, tip: bool) -> SetBool.Response:
        return self.call(SetBool, f"{NS}/set_tip_mode", SetBool.Request(data=tip))

    def set_pressure(
        self, pressure_kpa: float, settle_timeout_s: float = 0.0, timeout_s: float = WAIT_S
    ) -> SetPressure.Response:
        request = SetPressure.Request(pressure_kpa=pressure_kpa, settle_timeout_s=settle_timeout_s)
        return self.call(SetPressure, f"{NS}/{SET_PRESSURE_SERVICE}", request, timeout_s)

    def set_effective_length(self, free_folds: int) -> SetEffectiveLength.Response:
        request = SetEffectiveLength.Request(free_folds=free_folds)
        return self.call(SetEffectiveLength, f"{NS}/{SET_EFFECTIVE_LENGTH_SERVICE}", request)

    def status(self) -> GripperStatus | None:
        """The latest status message received, or None."""
        with self._cond:
            return self.statuses[-1] if self.statuses else None

    def wait_status(self, predicate: Callable[[GripperStatus], bool], what: str) -> GripperStatus:
        """Wait until the latest status message satisfies ``predicate``; return it."""
        return self.wait_for(
            lambda: (s := self.status()) is not None and predicate(s) and s, f"status: {what}"
        )

    def set_params(self, **values: Any) -> list[Any]:
        """Set parameters through the node's SetParameters service (like `ros2 param set`)."""
        request = SetParameters.Request(
            parameters=[Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        )
        return list(self.call(SetParameters, f"{NODE}/set_parameters", request).results)

    def set_param(self, name: str, value: Any) -> Any:
        (result,) = self.set_params(**{name: value})
        return result

    def get_param(self, name: str) -> Any:
        reply = self.call(
            GetParameters, f"{NODE}/get_parameters", GetParameters.Request(names=[name])
        )
        (value,) = reply.values
        return parameter_value_to_python(value)

    # -- state ---------------------------------------------------------------------------
    @property
    def snapshot(self) -> Snapshot:
        return self.node.snapshot

    def publish_setpoint(self, value: float, timeout_s: float = WAIT_S) -> Snapshot:
        """Publish ``value`` on ``pressure_setpoint``; return the first snapshot the worker
        took after it applied the value (accepted or rejected).

        A newer stamp alone is not enough: the worker also takes snapshots on its own
        steps, so one could predate the message.
        """
        stream = self.node._stream
        assert stream is not None, "the driver is not configured"
        offered = stream.offered
        self.setpoint_pub.publish(Float64(data=value))
        # ``offered`` and ``queued`` change under one lock, so once the count has moved
        # and nothing is queued, a run that took this value has started.
        self.wait_for(
            lambda: stream.offered > offered and not stream.queued,
            f"the worker to take pressure_setpoint {value!r}",
            timeout_s,
        )
        # The worker is one thread: a snapshot stamped after now follows that run.
        started_s = time.monotonic()
        return self.wait_for(
            lambda: (snap := self.snapshot).stamp_s > started_s and snap,
            f"a snapshot after pressure_setpoint {value!r} ran",
            timeout_s,
        )

    @property
    def device(self) -> MockDevice:
        device = getattr(self.node.backend, "device", None)
        assert isinstance(device, MockDevice), "this test needs backend mock"
        return device

    def latest_pressure_kpa(self) -> float | None:
        return self.pressure[-1].fluid_pressure / 1000.0 if self.pressure else None

    def wait_pressure(self, target_kpa: float, tol_kpa: float = 1.0) -> float:
        def near():
            p = self.latest_pressure_kpa()
            return p is not None and abs(p - target_kpa) <= tol_kpa

        self.wait_for(near, f"pressure {target_kpa} ± {tol_kpa} kPa")
        return self.latest_pressure_kpa()

    def diag_status(self, suffix: str) -> DiagnosticStatus | None:
        if self.diagnostics is None:
            return None
        for status in self.diagnostics.status:
            if status.name.endswith(suffix):
                return status
        return None

    def diag_level(self) -> int | None:
        """The worst level in the latest /diagnostics message (0 OK, 1 WARN, 2 ERROR)."""
        if self.diagnostics is None:
            return None
        return max(level_of(s) for s in self.diagnostics.status)

    def wait_diag_level(self, level: int, what: str) -> None:
        self.wait_for(lambda: self.diag_level() == level, what)

    def close(self) -> None:
        for spin in self._spins:
            spin.stop()  # the nodes are destroyed here, once no thread spins them
        self.node.destroy_node()
        self.client.destroy_node()
        rclpy.try_shutdown(context=self.context)


def level_of(status: DiagnosticStatus) -> int:
    """DiagnosticStatus.level is a one-byte ``bytes`` in rclpy."""
    return status.level[0]
