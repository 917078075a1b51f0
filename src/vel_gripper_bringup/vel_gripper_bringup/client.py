"""A blocking rclpy client for the gripper: what the CLI, the demo and the tests use.

It owns a private context, one node and an executor on a background thread, so
calls from the caller's thread never spin and never block a callback. Every
call waits with a timeout and raises :class:`GripperUnavailableError` naming what
did not answer, instead of hanging.

Service calls use ``call_async`` plus a threading.Event: the reply wakes the
caller directly, which is several times faster here than
``spin_until_future_complete`` (see ``benchmarks/driver.py``).
"""

from __future__ import annotations

import itertools
import os
import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from typing import Any

import rclpy
from action_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from vel_gripper_common import graph, names, qos
from vel_gripper_common.action_client import LockedActionClient
from vel_gripper_common.names import DEFAULT_NAMESPACE, parse_joint_name
from vel_gripper_common.spin import SpinThread, action_ready
from vel_gripper_common.units import PA_PER_KPA

#: How long a call waits for a service to appear, then for its reply.
SERVICE_TIMEOUT_S = 5.0
#: How long a read waits for the first message of a stream.
TOPIC_TIMEOUT_S = 5.0
#: How long a lifecycle transition may take: configure connects, vents and homes the lock
#: (the driver's own start-up bound is 30 s).
TRANSITION_TIMEOUT_S = 35.0
#: After a failed transition, how long to wait for the driver's lifecycle diagnostic
#: that gives the reason (it is published with the failure).
REASON_TIMEOUT_S = 1.0
#: The transitions :meth:`GripperClient.change_state` takes, by their lifecycle labels
#: (rcl labels each state's shutdown transition ``shutdown``).
TRANSITIONS = ("configure", "activate", "deactivate", "cleanup", "shutdown")
_IDEMPOTENT_TRIGGERS = frozenset({names.VENT_SERVICE, names.RECOVER_SERVICE})
#: The streams a client can follow.
ALL_STREAMS = frozenset({"pressure", "mode", "joint_states", "diagnostics"})
#: Numbers the default node names of this process's clients.
_CLIENT_SEQUENCE = itertools.count(1)
_HINT = "is the gripper running (`vel-gripper launch`)?"


class GripperUnavailableError(RuntimeError):
    """A node, service or topic did not answer within its timeout."""


class GripperTimeoutError(GripperUnavailableError):
    """The gripper answers, but a state it was waited for did not come in time."""


@dataclass(frozen=True)
class Reply:
    """Outcome of a command: accepted or not, and the node's reason."""

    success: bool
    message: str


#: GoalStatus codes as words (the terminal ones a result carries, and the rest).
GOAL_STATUS = {
    GoalStatus.STATUS_UNKNOWN: "unknown",
    GoalStatus.STATUS_ACCEPTED: "accepted",
    GoalStatus.STATUS_EXECUTING: "executing",
    GoalStatus.STATUS_CANCELING: "canceling",
    GoalStatus.STATUS_SUCCEEDED: "succeeded",
    GoalStatus.STATUS_CANCELED: "canceled",
    GoalStatus.STATUS_ABORTED: "aborted",
}


@dataclass(frozen=True)
class GoalOutcome:
    """How an action goal went: rejected (``accepted`` False, no result), or its final
    status (``GOAL_STATUS`` names it), its result message and the feedback received."""

    accepted: bool
    status: str
    result: Any
    feedback: list[Any]


@dataclass(frozen=True)
class DiagnosticEntry:
    """The latest status of one diagnostic name (level 0 OK, 1 WARN, 2 ERROR, 3 STALE)."""

    level: int
    message: str
    values: dict[str, str]


@dataclass
class GripperState:
    """The latest of every stream the client follows (None until first received)."""

    pressure_kpa: float | None = None
    mode: str | None = None
    joint_names: list[str] = field(default_factory=list)
    joint_positions_rad: list[float] = field(default_factory=list)
    joint_velocities_rad_s: list[float] = field(default_factory=list)
    joint_efforts_nm: list[float] = field(default_factory=list)
    joint_stamp_s: float | None = None
    joint_state_count: int = 0
    diagnostics: dict[str, DiagnosticEntry] = field(default_factory=dict)
    diagnostic_count: int = 0  # DiagnosticArray messages with a status of this gripper's

    def finger_angle_rad(self, finger: str) -> float | None:
        """Sum of the fold angles of ``finger`` ("left" or "right"): its tip angle."""
        values = self.fold_angles_rad(finger)
        return sum(values) if values else None

    def fold_angles_rad(self, finger: str) -> list[float]:
        """Fold angles of ``finger``, proximal first."""
        pairs = []
        for name, pos in zip(self.joint_names, self.joint_positions_rad, strict=False):
            parsed = parse_joint_name(name)
            if parsed is not None and parsed[0] == finger:
                pairs.append((parsed[1], pos))
        return [pos for _, pos in sorted(pairs)]

    def worst_diagnostic_level(self) -> int:
        """Highest level over the diagnostics seen (0 OK, 1 WARN, 2 ERROR, 3 STALE)."""
        return max((d.level for d in self.diagnostics.values()), default=0)

    def diagnostic_value(self, key: str) -> str | None:
        """A key's value from whichever diagnostic status reports it (None if none does)."""
        for entry in self.diagnostics.values():
            if key in entry.values:
                return entry.values[key]
        return None


def _parameter(name: str, value: bool | int | float | str) -> ParameterMsg:
    """A parameter message typed after the Python value (bool before int: bool is an int)."""
    if isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    elif isinstance(value, int):
        v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    elif isinstance(value, float):
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    elif isinstance(value, str):
        v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    else:
        raise TypeError(f"parameter {name}: unsupported value type {type(value).__name__}")
    return ParameterMsg(name=name, value=v)


class GripperClient:
    """Blocking client of the driver (and, when present, the sim) in ``namespace``."""

    def __init__(
        self,
        namespace: str = DEFAULT_NAMESPACE,
        node_name: str | None = None,
        follow: frozenset[str] = ALL_STREAMS,
    ) -> None:
        """``follow`` names the streams to subscribe to (a subset of :data:`ALL_STREAMS`);
        a client that only calls services can skip the 100 Hz joint states."""
        unknown = set(follow) - ALL_STREAMS
        if unknown:
            raise ValueError(
                f"follow: unknown streams {sorted(unknown)}; known {sorted(ALL_STREAMS)}"
            )
        self.namespace = namespace.rstrip("/") or ""
        self._context = rclpy.Context()
        rclpy.init(context=self._context)
        # One name per client: two in one process (one per gripper) would be two nodes of
        # one name on the graph, whose parameter services collide.
        name = node_name or f"vel_gripper_client_{os.getpid()}_{next(_CLIENT_SEQUENCE)}"
        self._spin = SpinThread(self._context, name="vel_gripper_client")
        self.node = self._spin.node(name)
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self.state = GripperState()
        n = self.node
        streams = {
            "pressure": (
                FluidPressure,
                self._name(names.PRESSURE_TOPIC),
                self._on_pressure,
                qos.SENSOR_STREAM,
            ),
            "mode": (String, self._name(names.MODE_TOPIC), self._on_mode, qos.LATCHED_STATE),
            "joint_states": (
                JointState,
                self._name(names.JOINT_STATES_TOPIC),
                self._on_joints,
                qos.SENSOR_STREAM,
            ),
            "diagnostics": (
                DiagnosticArray,
                names.DIAGNOSTICS_TOPIC,
                self._on_diagnostics,
                qos.DIAGNOSTICS,
            ),
        }
        for stream in follow:
            n.create_subscription(*streams[stream])
        self._clients: dict[str, Any] = {}
        self._action_clients: dict[str, Any] = {}

    # -- lifecycle ----------------------------------------------------------------
    def close(self) -> None:
        """Stop spinning and release the node (with its action clients) and context."""
        self._spin.close()
        rclpy.try_shutdown(context=self._context)

    def paused(self) -> AbstractContextManager[None]:
        """The client's spin thread held for a ``with`` block: where an entity of
        :attr:`node` may be destroyed (``SpinThread.paused``)."""
        return self._spin.paused()

    def __enter__(self) -> GripperClient:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def _name(self, relative: str) -> str:
        return names.service_path(self.namespace or "/", relative)

    # -- subscriptions ------------------------------------------------------------
    def _update(self, apply: Callable[[GripperState], None]) -> None:
        with self._changed:
            apply(self.state)
            self._changed.notify_all()

    def _on_pressure(self, msg: FluidPressure) -> None:
        self._update(lambda s: setattr(s, "pressure_kpa", msg.fluid_pressure / PA_PER_KPA))

    def _on_mode(self, msg: String) -> None:
        self._update(lambda s: setattr(s, "mode", msg.data))

    def _on_joints(self, msg: JointState) -> None:
        def apply(s: GripperState) -> None:
            s.joint_names = list(msg.name)
            s.joint_positions_rad = list(msg.position)
            s.joint_velocities_rad_s = list(msg.velocity)
            s.joint_efforts_nm = list(msg.effort)
            s.joint_stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            s.joint_state_count += 1

        self._update(apply)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        # /diagnostics is global: keep only this gripper's statuses, named
        # "<namespace>/<node>: <what>" (another gripper's fault is not ours).
        mine = f"{self.namespace}/"

        ours = [status for status in msg.status if status.name.startswith(mine)]
        if not ours:
            return

        def apply(s: GripperState) -> None:
            for status in ours:
                values = {kv.key: kv.value for kv in status.values}
                s.diagnostics[status.name] = DiagnosticEntry(_level(status), status.message, values)
            s.diagnostic_count += 1

        self._update(apply)

    def wait_for(
        self, predicate: Callable[[GripperState], bool], timeout_s: float, what: str
    ) -> GripperState:
        """Block until ``predicate(state)`` holds, else GripperTimeoutError naming ``what``.

        A timeout here means the state did not come (a stuck valve, say), not that the
        gripper is missing: the error names ``what`` and gives no start-up hint.
        """
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while not predicate(self.state):
                left = deadline - time.monotonic()
                if left <= 0.0:
                    raise GripperTimeoutError(f"{what} not seen within {timeout_s:g} s")
                self._changed.wait(left)
            return self.state

    def snapshot(self) -> GripperState:
        """A copy of the latest state."""
        with self._lock:
            return GripperState(**{k: _copy(v) for k, v in vars(self.state).items()})

    # -- services -----------------------------------------------------------------
    def _client(self, srv_type: Any, name: str) -> Any:
        if name not in self._clients:
            self._clients[name] = self.node.create_client(srv_type, name)
        return self._clients[name]

    def call(
        self,
        srv_type: Any,
        relative: str,
        request: Any,
        timeout_s: float,
        resend_after_s: float | None = None,
    ) -> Any:
        """Call a service and return its response, waiting at most ``timeout_s`` in all.

        With ``resend_after_s`` an idempotent request is sent again every
        ``resend_after_s`` until a reply comes: on Fast DDS the first requests of a
        brand-new client can be lost while discovery completes, even after
        wait_for_service.
        """
        name = self._name(relative)
        client = self._client(srv_type, name)
        deadline = time.monotonic() + timeout_s
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise GripperUnavailableError(
                f"service {name} not available after {timeout_s:g} s; {_HINT}"
            )
        done = threading.Event()
        futures = []
        while True:
            future = client.call_async(request)
            future.add_done_callback(lambda _f: done.set())
            futures.append(future)
            left = deadline - time.monotonic()
            wait_s = left if resend_after_s is None else min(resend_after_s, left)
            if done.wait(max(wait_s, 0.0)) or time.monotonic() >= deadline:
                break
        for future in futures:
            if future.done():
                return future.result()
        for future in futures:
            client.remove_pending_request(future)
        raise GripperUnavailableError(f"service {name} did not reply within {timeout_s:g} s")

    def send_goal(
        self,
        action_type: Any,
        relative: str,
        goal: Any,
        result_timeout_s: float,
        server_timeout_s: float = SERVICE_TIMEOUT_S,
        on_feedback: Callable[[Any], None] | None = None,
    ) -> GoalOutcome:
        """Send one action goal and wait for its result, each wait bounded.

        GripperUnavailableError if the server is not there within ``server_timeout_s`` or
        does not answer the goal; GripperTimeoutError if the result takes longer than
        ``result_timeout_s`` (the goal is then canceled, so it does not run on unwatched).
        """
        name = self._name(relative)
        first = name not in self._action_clients
        if first:
            self._action_clients[name] = LockedActionClient(self.node, action_type, name)
        client = self._action_clients[name]
        if not client.wait_for_server(timeout_sec=server_timeout_s):
            raise GripperUnavailableError(
                f"action {name} not available after {server_timeout_s:g} s; is the "
                f"controller running (`vel-gripper launch` starts it)?"
            )
        if first and not action_ready(self.node, action_type, name, server_timeout_s):
            raise GripperUnavailableError(
                f"action {name}: no answer to a probe within {server_timeout_s:g} s"
            )
        feedback: list[Any] = []

        def on_fb(msg: Any) -> None:
            feedback.append(msg.feedback)
            if on_feedback is not None:
                on_feedback(msg.feedback)

        accepted = threading.Event()
        sent = client.send_goal_async(goal, feedback_callback=on_fb)
        sent.add_done_callback(lambda _f: accepted.set())
        if not accepted.wait(server_timeout_s):
            raise GripperUnavailableError(
                f"action {name}: no reply to the goal within {server_timeout_s:g} s"
            )
        handle = sent.result()
        if not handle.accepted:
            return GoalOutcome(False, "rejected", None, feedback)
        finished = threading.Event()
        result = handle.get_result_async()
        result.add_done_callback(lambda _f: finished.set())
        if not finished.wait(result_timeout_s):
            handle.cancel_goal_async()
            raise GripperTimeoutError(
                f"action {name}: no result within {result_timeout_s:g} s (goal canceled)"
            )
        response = result.result()
        return GoalOutcome(
            True,
            GOAL_STATUS.get(response.status, str(response.status)),
            response.result,
            feedback,
        )

    def set_tip_mode(self, tip: bool, timeout_s: float = SERVICE_TIMEOUT_S) -> Reply:
        """``set_tip_mode``: True for tip mode, False for full mode."""
        resp = self.call(
            SetBool, names.SET_TIP_MODE_SERVICE, SetBool.Request(data=bool(tip)), timeout_s
        )
        return Reply(resp.success, resp.message)

    def trigger(self, relative: str, timeout_s: float = SERVICE_TIMEOUT_S) -> Reply:
        """A Trigger service such as ``vent``, ``recover``, ``home_tendon`` or ``reset``.

        ``vent`` and ``recover`` are idempotent, so they are resent if the first is lost.
        """
        resend = graph.REPLY_RESEND_S if relative in _IDEMPOTENT_TRIGGERS else None
        resp = self.call(Trigger, relative, Trigger.Request(), timeout_s, resend)
        return Reply(resp.success, resp.message)

    def set_parameters(
        self,
        node: str,
        values: dict[str, bool | int | float | str],
        timeout_s: float = SERVICE_TIMEOUT_S,
    ) -> Reply:
        """Set parameters of ``node`` together (SetParametersAtomically): all or none."""
        req = SetParametersAtomically.Request(
            parameters=[_parameter(k, v) for k, v in values.items()]
        )
        resp = self.call(
            SetParametersAtomically,
            f"{node}/set_parameters_atomically",
            req,
            timeout_s,
            graph.REPLY_RESEND_S,
        )
        return Reply(resp.result.successful, resp.result.reason)

    def set_parameter(
        self,
        node: str,
        name: str,
        value: bool | int | float | str,
        timeout_s: float = SERVICE_TIMEOUT_S,
    ) -> Reply:
        """Set one parameter of ``node`` as ``ros2 param set`` does; the reply has the reason."""
        req = SetParameters.Request(parameters=[_parameter(name, value)])
        resp = self.call(
            SetParameters, f"{node}/set_parameters", req, timeout_s, graph.REPLY_RESEND_S
        )
        result = resp.results[0]
        return Reply(result.successful, result.reason)

    def get_parameter(
        self, node: str, name: str, timeout_s: float = SERVICE_TIMEOUT_S
    ) -> bool | int | float | str | None:
        """The current value of one parameter of ``node`` (None if it is not set)."""
        req = GetParameters.Request(names=[name])
        resp = self.call(
            GetParameters, f"{node}/get_parameters", req, timeout_s, graph.REPLY_RESEND_S
        )
        return _value(resp.values[0]) if resp.values else None

    def set_pressure_kpa(self, pressure_kpa: float, timeout_s: float = SERVICE_TIMEOUT_S) -> Reply:
        """Set the driver's ``pressure_kpa`` setpoint; the driver refuses a bad value (NaN too)."""
        return self.set_parameter("driver", "pressure_kpa", float(pressure_kpa), timeout_s)

    # -- the managed driver's lifecycle ----------------------------------------------
    def lifecycle_state(self, timeout_s: float = SERVICE_TIMEOUT_S) -> str:
        """The driver's lifecycle state (``unconfigured``, ``inactive``, ``active``, ...)."""
        resp = self.call(
            GetState,
            f"{names.DRIVER_NODE}/get_state",
            GetState.Request(),
            timeout_s,
            graph.REPLY_RESEND_S,
        )
        return str(resp.current_state.label)

    def change_state(self, transition: str, timeout_s: float = TRANSITION_TIMEOUT_S) -> Reply:
        """Take the driver through one lifecycle ``transition`` (:data:`TRANSITIONS`), as
        ``ros2 lifecycle set`` does; the reply says the new state, or why not."""
        if transition not in TRANSITIONS:
            raise ValueError(f"transition {transition!r} is not one of {', '.join(TRANSITIONS)}")
        before = self.lifecycle_state()
        available = self.call(
            GetAvailableTransitions,
            f"{names.DRIVER_NODE}/get_available_transitions",
            GetAvailableTransitions.Request(),
            SERVICE_TIMEOUT_S,
            graph.REPLY_RESEND_S,
        ).available_transitions
        offered = [t.transition.label for t in available]
        if transition not in offered:
            return Reply(
                False,
                f"{transition} is not a transition from {before} "
                f"(offered: {', '.join(offered) or 'none'})",
            )
        request = ChangeState.Request(transition=Transition(label=transition))
        resp = self.call(ChangeState, f"{names.DRIVER_NODE}/change_state", request, timeout_s)
        after = self.lifecycle_state()
        if resp.success:
            return Reply(True, f"{transition}: {before} -> {after}")
        return Reply(False, f"{transition} failed: {before} -> {after}: {self._last_error(after)}")

    def _last_error(self, state: str) -> str:
        """The reason the driver's lifecycle diagnostic gives for its failed transition."""
        key = f"{self.namespace}/{names.DRIVER_NODE}: lifecycle"

        def reported(s: GripperState) -> bool:
            entry = s.diagnostics.get(key)
            return (
                entry is not None
                and entry.values.get("state") == state
                and entry.values.get("last_error", "none") != "none"
            )

        try:
            entry = self.wait_for(reported, REASON_TIMEOUT_S, key).diagnostics[key]
        except GripperTimeoutError:
            return f"see the driver's log and /diagnostics {key!r}"
        return entry.values["last_error"]


_VALUE_FIELDS = {
    ParameterType.PARAMETER_BOOL: "bool_value",
    ParameterType.PARAMETER_INTEGER: "integer_value",
    ParameterType.PARAMETER_DOUBLE: "double_value",
    ParameterType.PARAMETER_STRING: "string_value",
}


def _value(value: ParameterValue) -> bool | int | float | str | None:
    """The Python value of a scalar ParameterValue (None for unset or array types)."""
    field_name = _VALUE_FIELDS.get(value.type)
    return None if field_name is None else getattr(value, field_name)


def _level(status: DiagnosticStatus) -> int:
    level = status.level
    return int.from_bytes(level, "little") if isinstance(level, bytes) else int(level)


def _copy(value: Any) -> Any:
    if isinstance(value, list):
        return list(value)
    if isinstance(value, dict):
        return dict(value)
    return value
