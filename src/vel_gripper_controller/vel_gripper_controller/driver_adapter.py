"""Every call the controller makes to the driver, in one class (rclpy; used by the node only).

Today's driver API (src/vel_gripper_driver/README.md):

- pressure while a goal runs: the ``pressure_setpoint`` stream (Float64, kPa). The
  driver's watchdog vents if the stream stops for ``setpoint_timeout_s`` while > 0, so a
  controller that dies mid-goal leaves the gripper vented;
- the hold after a goal: one ``pressure_kpa`` parameter set, which the driver keeps
  without a stream (and which disarms the watchdog), so the controller owns the setpoint
  only while a goal runs and anyone may command the driver between goals;
- the lock: ``set_tip_mode`` (SetBool). It reaches full mode (every fold free) or the
  driver's ``tip_free_folds``, which must equal the controller's (as the sim's must);
- ``vent`` (Trigger).

TODO(driver set_effective_length / set_pressure, issue 10 item 4): once the driver serves
``set_effective_length`` (vel_gripper_interfaces/srv/SetEffectiveLength) and
``set_pressure`` (vel_gripper_interfaces/srv/SetPressure), :meth:`set_free_folds` becomes
one SetEffectiveLength call (any lock position, not only full/tip) and :meth:`hold` one
SetPressure call with ``settle_timeout_s = 0``; nothing outside this class changes.

No call blocks: each returns at once, and :meth:`poll` (called from the controller's
control tick) hands each reply, or a timeout naming the service, to its ``on_done``.
"""

from __future__ import annotations

import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

from vel_gripper_common import names, qos

#: on_done(success, message): the driver's reply, or why there was none.
Done = Callable[[bool, str], None]
_FREE_FOLDS = re.compile(r"\((\d+) free folds\)")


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
        driver_node: str,
        n_folds: int,
        tip_free_folds: int,
        reply_timeout_s: float,
        callback_group: Any = None,
    ) -> None:
        self._node = node
        self.n_folds = n_folds
        self.tip_free_folds = tip_free_folds
        self.reply_timeout_s = reply_timeout_s
        self._setpoint = node.create_publisher(
            Float64, names.PRESSURE_SETPOINT_TOPIC, qos.COMMAND_STREAM
        )
        kw = {"callback_group": callback_group}
        self._tip = node.create_client(SetBool, names.SET_TIP_MODE_SERVICE, **kw)
        self._vent = node.create_client(Trigger, names.VENT_SERVICE, **kw)
        self._params = node.create_client(SetParameters, f"{driver_node}/set_parameters", **kw)
        self._pending: list[_Pending] = []

    # -- commands ---------------------------------------------------------------------
    def stream(self, pressure_kpa: float) -> None:
        """One message of the setpoint stream (kPa); keep calling it while a goal runs."""
        self._setpoint.publish(Float64(data=float(pressure_kpa)))

    def hold(self, pressure_kpa: float, on_done: Done) -> None:
        """Hand the setpoint to the driver: it keeps ``pressure_kpa`` without a stream.

        TODO(set_pressure): SetPressure(pressure_kpa, settle_timeout_s=0).
        """
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=pressure_kpa)
        request = SetParameters.Request(parameters=[ParameterMsg(name="pressure_kpa", value=value)])

        def parse(response: Any) -> tuple[bool, str]:
            result = response.results[0]
            return bool(result.successful), str(result.reason)

        self._call(f"pressure_kpa = {pressure_kpa:.2f}", self._params, request, on_done, parse)

    def vent(self, on_done: Done) -> None:
        self._call("vent", self._vent, Trigger.Request(), on_done, _reply)

    def set_free_folds(self, free_folds: int, on_done: Done) -> None:
        """Lock the tendon so that ``free_folds`` folds per finger bend.

        TODO(set_effective_length): SetEffectiveLength(free_folds) reaches every lock
        position; with set_tip_mode only ``n_folds`` (full) and ``tip_free_folds`` (tip).
        """
        if free_folds not in (self.n_folds, self.tip_free_folds):
            on_done(
                False,
                f"{free_folds} free folds needs the driver's set_effective_length; "
                f"set_tip_mode reaches {self.n_folds} (full) or {self.tip_free_folds} (tip)",
            )
            return
        tip = free_folds != self.n_folds

        def parse(response: Any) -> tuple[bool, str]:
            ok, message = bool(response.success), str(response.message)
            found = _FREE_FOLDS.search(message)
            if ok and tip and found and int(found[1]) != free_folds:
                return False, (
                    f"the driver's tip mode has {found[1]} free folds, the controller's "
                    f"tip_free_folds is {free_folds}: set both (and the sim's) alike"
                )
            return ok, message

        self._call("set_tip_mode", self._tip, SetBool.Request(data=tip), on_done, parse)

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
