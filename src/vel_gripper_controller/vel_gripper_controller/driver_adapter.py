"""Every call the controller makes to the driver, in one class (rclpy; used by the node only).

The driver's API (src/vel_gripper_driver/README.md):

- pressure while a goal runs: the ``pressure_setpoint`` stream (Float64, kPa). The
  driver's watchdog vents if the stream stops for ``setpoint_timeout_s`` while > 0, so a
  controller that dies mid-goal leaves the gripper vented;
- the hold after a goal: one ``set_pressure`` call (SetPressure, no settle wait), which
  the driver keeps without a stream (and which disarms the watchdog), so the controller
  owns the setpoint only while a goal runs and anyone may command the driver between
  goals;
- the lock: ``set_effective_length`` (SetEffectiveLength): any number of free folds,
  ``n_folds`` (full) down to 1;
- ``vent`` (Trigger).

No call blocks: each returns at once, and :meth:`poll` (called from the controller's
control tick) hands each reply, or a timeout naming the service, to its ``on_done``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from vel_gripper_common import names, qos
from vel_gripper_interfaces.srv import SetEffectiveLength, SetPressure

#: on_done(success, message): the driver's reply, or why there was none.
Done = Callable[[bool, str], None]


@dataclass
class _Pending:
    what: str
    client: Any
    future: Any
    deadline: float
    on_done: Done
    parse: Callable[[Any], tuple[bool, str]]


class DriverAdapter:
    """The driver calls of the controller node ``node`` (names relative to its namespace)."""

    def __init__(
        self,
        node: Node,
        reply_timeout_s: float,
        callback_group: Any = None,
    ) -> None:
        self._node = node
        self.reply_timeout_s = reply_timeout_s
        self._setpoint = node.create_publisher(
            Float64, names.PRESSURE_SETPOINT_TOPIC, qos.COMMAND_STREAM
        )
        kw = {"callback_group": callback_group}
        self._lock = node.create_client(
            SetEffectiveLength, names.SET_EFFECTIVE_LENGTH_SERVICE, **kw
        )
        self._pressure = node.create_client(SetPressure, names.SET_PRESSURE_SERVICE, **kw)
        self._vent = node.create_client(Trigger, names.VENT_SERVICE, **kw)
        self._pending: list[_Pending] = []

    # -- commands ---------------------------------------------------------------------
    def stream(self, pressure_kpa: float) -> None:
        """One message of the setpoint stream (kPa); keep calling it while a goal runs."""
        self._setpoint.publish(Float64(data=float(pressure_kpa)))

    def hold(self, pressure_kpa: float, on_done: Done) -> None:
        """Hand the setpoint to the driver: it keeps ``pressure_kpa`` without a stream."""
        request = SetPressure.Request(pressure_kpa=float(pressure_kpa), settle_timeout_s=0.0)
        self._call(f"set_pressure {pressure_kpa:.2f} kPa", self._pressure, request, on_done, _reply)

    def vent(self, on_done: Done) -> None:
        self._call("vent", self._vent, Trigger.Request(), on_done, _reply)

    def set_free_folds(self, free_folds: int, on_done: Done) -> None:
        """Lock the tendon so that ``free_folds`` folds per finger bend."""

        def parse(response: Any) -> tuple[bool, str]:
            ok, message = bool(response.success), str(response.message)
            if ok and int(response.free_folds) != free_folds:
                return False, (
                    f"set_effective_length({free_folds}) left {response.free_folds} free "
                    f"folds: {message}"
                )
            return ok, message

        request = SetEffectiveLength.Request(free_folds=free_folds)
        self._call(f"set_effective_length {free_folds}", self._lock, request, on_done, parse)

    # -- replies ----------------------------------------------------------------------
    def _call(
        self,
        what: str,
        client: Any,
        request: Any,
        on_done: Done,
        parse: Callable[[Any], tuple[bool, str]],
    ) -> None:
        if not client.service_is_ready():
            on_done(False, f"service {client.srv_name} is not available (is the driver up?)")
            return
        future = client.call_async(request)
        deadline = time.monotonic() + self.reply_timeout_s
        self._pending.append(_Pending(what, client, future, deadline, on_done, parse))

    def poll(self, now: float | None = None) -> None:
        """Deliver the replies that came, and time out the calls past their deadline."""
        t = time.monotonic() if now is None else now
        still: list[_Pending] = []
        pending, self._pending = self._pending, []  # an on_done may make a new call
        for p in pending:
            if p.future.done():
                response = p.future.result()
                if response is None:
                    p.on_done(False, f"{p.what}: no response")
                else:
                    p.on_done(*p.parse(response))
            elif t > p.deadline:
                p.client.remove_pending_request(p.future)
                p.on_done(
                    False,
                    f"{p.what}: no reply from {p.client.srv_name} within "
                    f"{self.reply_timeout_s:g} s",
                )
            else:
                still.append(p)
        self._pending = still + self._pending

    @property
    def busy(self) -> bool:
        """A call is waiting for its reply."""
        return bool(self._pending)


def _reply(response: Any) -> tuple[bool, str]:
    return bool(response.success), str(response.message)
