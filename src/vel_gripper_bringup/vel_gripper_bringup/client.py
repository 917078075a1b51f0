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
from typing import Any

import rclpy
from action_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rcl_interfaces.srv import GetParameters, SetParameters, SetParametersAtomically
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import String
from std_srvs.srv import SetBool, Trigger

from vel_gripper_common import graph, names, qos
from vel_gripper_common.action_client import LockedActionClient
from vel_gripper_common.lock import Lock
from vel_gripper_common.names import DEFAULT_NAMESPACE
from vel_gripper_common.spin import SpinThread, action_ready
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_interfaces.srv import SetEffectiveLength

# The plain data a client hands back, re-exported where callers have always found it.
from .messages import diagnostic_level, driver_status, parameter_msg, parameter_value
from .state import (
    DiagnosticEntry,
    DriverStatus,
    GoalOutcome,
    GripperState,
    JointSample,
    LengthReply,
    Reply,
)

__all__ = [
    "DiagnosticEntry",
    "DriverStatus",
    "GoalOutcome",
    "GripperClient",
    "GripperState",
    "GripperTimeoutError",
    "GripperUnavailableError",
    "JointSample",
    "LengthReply",
    "Reply",
]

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
#: How long ``set_effective_length`` may take: vent check, clamp open, the stepper's travel
#: and the clamp closing again (the controller allows a driver reply 15 s too).
LOCK_MOVE_TIMEOUT_S = 15.0
#: The largest value the interface's uint8 fold counts carry.
_UINT8_MAX = 255
#: The streams a client can follow.
ALL_STREAMS = frozenset(
    {"pressure", "mode", "joint_states", "diagnostics", "status", "grasp_wrench"}
)
#: Numbers the default node names of this process's clients.
_CLIENT_SEQUENCE = itertools.count(1)
_HINT = "is the gripper running (`vel-gripper launch`)?"


class GripperUnavailableError(RuntimeError):
    """A node, service or topic did not answer within its timeout."""


class GripperTimeoutError(GripperUnavailableError):
    """The gripper answers, but a state it was waited for did not come in time."""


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
            "status": (
                GripperStatus,
                self._name(names.STATUS_TOPIC),
                self._on_status,
                qos.LATCHED_STATE,
            ),
            "grasp_wrench": (
                WrenchStamped,
                self._name(names.GRASP_WRENCH_TOPIC),
                self._on_wrench,
                qos.SENSOR_STREAM,
            ),
        }
        self.follows = frozenset(follow)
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

    def _on_status(self, msg: GripperStatus) -> None:
        status = driver_status(msg)

        def apply(s: GripperState) -> None:
            s.status = status
            s.status_count += 1

        self._update(apply)

    def _on_wrench(self, msg: WrenchStamped) -> None:
        w = msg.wrench
        self._update(lambda s: setattr(s, "wrench", (w.force.x, w.force.y, w.torque.z)))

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
                s.diagnostics[status.name] = DiagnosticEntry(
                    diagnostic_level(status), status.message, values
                )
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
            return self.state.copy()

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
            parameters=[parameter_msg(k, v) for k, v in values.items()]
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
        req = SetParameters.Request(parameters=[parameter_msg(name, value)])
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
        return parameter_value(resp.values[0]) if resp.values else None

    def set_pressure_kpa(self, pressure_kpa: float, timeout_s: float = SERVICE_TIMEOUT_S) -> Reply:
        """Set the driver's ``pressure_kpa`` setpoint; the driver refuses a bad value (NaN too)."""
        return self.set_parameter("driver", "pressure_kpa", float(pressure_kpa), timeout_s)

    # -- the lock and the joints ------------------------------------------------------
    def _followed(self, stream: str) -> None:
        if stream not in self.follows:
            raise ValueError(
                f"this client does not follow {stream!r} (follow={sorted(self.follows)})"
            )

    def status(self, timeout_s: float = TOPIC_TIMEOUT_S) -> DriverStatus:
        """The driver's latest ``status`` (lock, tendon, setpoint, latched faults), waiting
        up to ``timeout_s`` for the first one (it is latched: it comes at once)."""
        self._followed("status")
        topic = self._name(names.STATUS_TOPIC)
        state = self.wait_stream(lambda s: s.status is not None, timeout_s, f"driver topic {topic}")
        assert state.status is not None
        return state.status

    def joint_states(self, timeout_s: float = TOPIC_TIMEOUT_S) -> JointSample:
        """The latest ``joint_states`` (every fold's angle, velocity and effort), waiting up
        to ``timeout_s`` for the first one."""
        self._followed("joint_states")
        topic = self._name(names.JOINT_STATES_TOPIC)
        wanted = f"sim topic {topic}"
        return self.wait_stream(lambda s: s.joint_state_count > 0, timeout_s, wanted).joint_sample()

    def wait_stream(
        self, predicate: Callable[[GripperState], bool], timeout_s: float, what: str
    ) -> GripperState:
        """:meth:`wait_for` for a stream's first message: one that never came means its node
        is missing, so the error is GripperUnavailableError with the start-up hint."""
        try:
            self.wait_for(predicate, timeout_s, what)
        except GripperTimeoutError as exc:
            raise GripperUnavailableError(f"{exc}; {_HINT}") from None
        return self.snapshot()

    def set_effective_length(
        self,
        free_folds: int | None = None,
        locked_folds: int | None = None,
        timeout_s: float = LOCK_MOVE_TIMEOUT_S,
    ) -> LengthReply:
        """Lock the tendon so that ``free_folds`` distal folds bend, or so that
        ``locked_folds`` proximal folds are held (give one): ``set_effective_length``.

        The driver judges ``free_folds`` (1..n; n is full mode) and refuses with a reason
        naming the value and the range; ``locked_folds`` (0..n-1) needs the finger's fold
        count, which the driver's ``status`` gives. ValueError, naming the value and the
        limit, for a request the service cannot carry (both or neither given, not an
        integer, outside what the reply's counts can hold or the finger has).
        """
        if (free_folds is None) == (locked_folds is None):
            raise ValueError(
                f"give free_folds or locked_folds, not both or neither "
                f"(free_folds={free_folds!r}, locked_folds={locked_folds!r})"
            )
        for label, value in (("free_folds", free_folds), ("locked_folds", locked_folds)):
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
                raise ValueError(f"{label} {value!r} must be an integer")
        if locked_folds is not None:
            n = self.status(min(timeout_s, TOPIC_TIMEOUT_S)).n_folds
            reason = Lock.check(n, locked_folds)
            if reason:
                raise ValueError(f"{reason} (0: full mode; at least one fold stays free)")
            free_folds = Lock(n, locked_folds).free_folds
        assert free_folds is not None
        if not 0 <= free_folds <= _UINT8_MAX:
            raise ValueError(self._fold_range(free_folds, timeout_s))
        request = SetEffectiveLength.Request(free_folds=free_folds)
        resp = self.call(SetEffectiveLength, names.SET_EFFECTIVE_LENGTH_SERVICE, request, timeout_s)
        return LengthReply(
            bool(resp.success), str(resp.message), int(resp.free_folds), int(resp.locked_folds)
        )

    def _fold_range(self, free_folds: int, timeout_s: float) -> str:
        """Why ``free_folds`` cannot be sent: the finger's range if the status says it."""
        try:
            n = self.status(min(timeout_s, TOPIC_TIMEOUT_S)).n_folds
        except GripperUnavailableError:
            return f"free_folds {free_folds} must be in [0, {_UINT8_MAX}] (uint8)"
        return f"{Lock.check(n, free_folds, 'free_folds')} ({n}: full mode)"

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
