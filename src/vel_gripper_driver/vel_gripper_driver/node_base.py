"""What the driver node's parts share: timeouts, the reasons a command is refused in each
lifecycle state, the start-up error, the transition codes, and the worker commands that
parameters and services send."""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any

from rclpy.lifecycle import TransitionCallbackReturn

from vel_gripper_driver.runtime import Command
from vel_gripper_driver.state import Result, SetpointSource, Snapshot

if TYPE_CHECKING:
    from rclpy.parameter import Parameter

    from vel_gripper_common.callbacks import GuardedNode
    from vel_gripper_driver.hal import Backend
    from vel_gripper_driver.runtime import HardwareWorker, StreamCoalescer, Ticket
    from vel_gripper_driver.state import Fault

COMMAND_TIMEOUT_S = 3.0  # recover, set_pressure (self-tests: a few serial round trips)
#: vent replies within this bound whatever the device does: a dead device
#: costs the worker at most one probe (one reply timeout) per step, and the vent runs
#: ahead of the queue; the reply says whether the device took it.
VENT_TIMEOUT_S = 1.0
STARTUP_TIMEOUT_S = 30.0  # connect, vent and home the lock
MOTION_PHASES = 3  # a mode switch waits for move, engage and the final status
DIAGNOSTICS_PERIOD_S = 0.5  # plus an immediate message on any state change
LOG_THROTTLE_S = 1.0
TWIN_POLL_S = 0.1  # how often the start-up looks for a running driver of the same name
FRAME_ID = "vel_gripper_regulator"
RUNTIME_CONFIG = ("tip_free_folds", "setpoint_timeout_s")  # applied by the controller

#: Why commands are refused in each state without an active controller.
INACTIVE_REASON = "the driver is inactive (lifecycle): activate it to accept commands"
UNCONFIGURED_REASON = (
    "the driver is unconfigured (lifecycle): configure and activate it; its backend is "
    "closed, vented at cleanup"
)
FINALIZED_REASON = "the driver is finalized (lifecycle shutdown): restart its process"


class DriverStartupError(RuntimeError):
    """The backend could not be brought up; the message says why."""


SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
ERROR = TransitionCallbackReturn.ERROR


def setpoint_command(value: object, source: SetpointSource) -> Command:
    return lambda c: c.set_setpoint(value, source)


def reconfigure_command(name: str, value: object) -> Command:
    return lambda c: c.reconfigure(**{name: value})


if TYPE_CHECKING:

    class DriverParts(GuardedNode):
        """What the node's parts (lifecycle, parameters, publishing, hardware) see of each
        other and of the node, for the type checker: the state DriverNode.__init__ sets and
        the methods one part calls on another. At run time the parts are plain mixins."""

        _worker: HardwareWorker | None
        _backend: Backend | None
        _stream: StreamCoalescer | None
        _refusal: str
        _last_error: str
        _declaring: bool
        _hardware_lock: threading.Lock
        _transition_lock: threading.Lock
        _state_machine: Any
        _param_ticket: Ticket | None
        _mirror: threading.local
        _sync_lock: threading.Lock
        _timer: Any
        _status_timer: Any
        _publish_lock: threading.Lock
        _published_mode: str
        _diag_key: tuple[object, ...]
        _diag_t: float
        _status_key: tuple[object, ...]
        _logged_faults: set[Fault]
        _pressure_subscribers_seen: int
        _frame_id: str
        _pressure_pub: Any
        _mode_pub: Any
        _status_pub: Any
        _diag_pub: Any

        @property
        def lifecycle_state(self) -> str: ...
        def _param(self, name: str) -> Any: ...
        def _publish(self, snap: Snapshot, status_due: bool = False) -> None: ...
        def _publish_lifecycle(self) -> None: ...
        def _write_mirrored(self, changes: list[Parameter]) -> None: ...
        def _sync_parameters(self) -> None: ...
        def _start_hardware(self) -> None: ...
        def _release(self, refusal: str) -> Result | None: ...

else:
    DriverParts = object
