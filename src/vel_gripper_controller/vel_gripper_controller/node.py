"""The controller node: rclpy plumbing over the pure cores (command, parallel, grasp).

ROS API (names relative to the gripper namespace, ``/vel_gripper`` by default):

- actions: ``gripper_cmd`` (control_msgs/action/GripperCommand), ``parallel_gripper_cmd``
  (control_msgs/action/ParallelGripperCommand), ``grasp`` (vel_gripper_interfaces/action/
  Grasp);
- in: the driver's ``pressure`` (FluidPressure, Pa, sensor QoS) and ``status``
  (GripperStatus, transient local: the lock and the latched faults), the sim's
  ``joint_states`` (sensor QoS; absent on hardware without angle sensors);
- out: ``estimated_joint_states`` (JointState from the model at the measured pressure),
  and the driver calls of :class:`~vel_gripper_controller.driver_adapter.DriverAdapter`.

One pressure feeds both fingers, so one goal of any of the three actions is active at a
time: a new goal preempts the active one (ABORTED, "preempted by ..."), whichever action
it came from. Cancel holds where it is.

**Bad goals.** rclpy's goal callback can only ACCEPT or REJECT, without a reason. A bad
GripperCommand or ParallelGripperCommand goal is REJECTED, and the core's reason (naming
the value and the limit) is logged at WARN on the controller's logger (``/rosout``, the
launch output). Their results have no text field, so accept-then-abort could carry no
reason either; what it would do is make a bad goal look like a failed motion. A
rejection is what MoveIt and ros2_controllers users expect for an invalid goal (MoveIt
reports the goal as rejected and moves nothing), it is immediate, and it leaves the
active goal alone. A bad Grasp goal is accepted and ABORTED at once with the reason in
``result.message`` (the Grasp result has that field; the active goal is not touched), so
``vel-gripper grasp`` and ``grasp()`` can print it.

**Executor.** ``ControllerExecutor``: every callback of the node (subscriptions, the
control tick, the action servers' goal, cancel and result handling, the service
clients) runs inline on the spinning thread, one at a time, and none waits for another.
The action execute callbacks are rclpy tasks of no entity: each runs on a pool thread
and only waits (in bounded steps) for its goal's result, which the control tick hands
over. The tick is the only place where the cores are stepped and where the driver is
commanded.
"""

from __future__ import annotations

import math
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

from control_msgs.action import GripperCommand, ParallelGripperCommand
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure, JointState

from vel_gripper_common import names, qos
from vel_gripper_common.callbacks import GuardedNode, guarded_callback
from vel_gripper_common.executors import OffloadExecutor
from vel_gripper_common.fields import param_fields
from vel_gripper_common.parameters import ParamSpec, declare_all, serve_parameters, spec_of
from vel_gripper_common.process import run_node
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_common.waits import wait_until
from vel_gripper_interfaces.action import Grasp
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_model import FingerModel

from .command import (
    CommandFeedback,
    CommandParams,
    CommandResult,
    GripperCommandCore,
    Outcome,
    PositionGoal,
)
from .driver_adapter import DriverAdapter
from .grasp import GraspCore, GraspFeedback, GraspGoal, GraspParams, GraspResult
from .measurement import Measurement
from .parallel import JointStateData, parallel_goal, parallel_state
from .params import GRASP_PREFIX, RUNTIME_COMMAND_PARAMS, rows
from .statics import Rejection, estimate_joint_positions

NODE_NAME = names.CONTROLLER_NODE
GRIPPER_CMD_ACTION = names.GRIPPER_CMD_ACTION
PARALLEL_GRIPPER_CMD_ACTION = names.PARALLEL_GRIPPER_CMD_ACTION
GRASP_ACTION = names.GRASP_ACTION
ESTIMATED_JOINT_STATES_TOPIC = names.ESTIMATED_JOINT_STATES_TOPIC
ACTIONS = (GRIPPER_CMD_ACTION, PARALLEL_GRIPPER_CMD_ACTION, GRASP_ACTION)
#: An execute callback re-checks for shutdown this often while its goal runs.
EXECUTE_POLL_S = 0.1
#: Throttle of the warnings for ignored input messages.
STATUS_LOG_THROTTLE_S = 1.0
#: Pool threads for the execute callbacks (one per goal waiting at once: a preempted one
#: returns within a tick) and their results' done callbacks.
EXECUTOR_THREADS = 6
#: At shutdown: how long the aborted goals' execute callbacks get to return.
DRAIN_TIMEOUT_S = 0.5
#: Why the controller refuses use_sim_time (vel_gripper_common.parameters.serve_parameters).
WALL_CLOCK_REASON = (
    "the control tick runs on the wall clock, as the driver's setpoint watchdog does; a "
    "paused /clock would stop the setpoint stream and trip it"
)


def controller_parameters(n_folds: int) -> list[ParamSpec]:
    """The node's parameter table (declared in this order), from the config fields."""
    return [spec_of(p, name.removesuffix(p.name), span) for name, p, span in rows(n_folds)]


class Kind(StrEnum):
    """Which action a goal came from."""

    COMMAND = GRIPPER_CMD_ACTION
    PARALLEL = PARALLEL_GRIPPER_CMD_ACTION
    GRASP = GRASP_ACTION


@dataclass
class _Slot:
    """One accepted goal: its handle, and its outcome once the tick has decided it."""

    kind: Kind
    key: str
    handle: Any
    position_goal: PositionGoal | None = None
    done: threading.Event = field(default_factory=threading.Event)
    outcome: Outcome | None = None
    result: Any = None
    feedback_due: bool = False


def _short(handle: Any) -> str:
    return uuid.UUID(bytes=bytes(handle.goal_id.uuid)).hex[:8]


def _nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


class ControllerNode(GuardedNode):
    """The ``controller`` node; ``model`` defaults to the model's placeholder finger."""

    def __init__(self, model: FingerModel | None = None, **node_kwargs: Any) -> None:
        super().__init__(NODE_NAME, start_parameter_services=False, **node_kwargs)
        self._parameter_service = serve_parameters(self, WALL_CLOCK_REASON)
        self.model = model or FingerModel()
        self.n_folds = self.model.geometry.n_folds
        declare_all(self, controller_parameters(self.n_folds))
        p = self._param
        self._lock = threading.RLock()
        self._closing = threading.Event()
        self.command = GripperCommandCore(self.model, self._command_params())
        self.tip_free_folds = int(p("tip_free_folds"))
        self.grasp = GraspCore(
            self.model,
            GraspParams(
                tip_free_folds=self.tip_free_folds,
                max_pressure_kpa=float(p("max_pressure_kpa")),
                **{f.name: p(GRASP_PREFIX + f.name) for f in param_fields(GraspParams)},
            ),
        )
        self.adapter = DriverAdapter(self, float(p("driver_reply_timeout_s")))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        # Latest inputs (wall-clock receive times, monotonic).
        self._pressure_kpa: float | None = None
        self._pressure_t: float | None = None
        self._locked_folds: int | None = None  # from the driver's status; None before it
        # (names, positions, header stamp in s on the plant's clock; 0 if unstamped)
        self._joints: tuple[tuple[str, ...], tuple[float, ...], float] | None = None
        self._joints_t: float | None = None
        self._fault: str | None = None
        # Goals.
        self._slots: dict[str, _Slot] = {}
        self._owner: Kind | None = None  # whose core sets the pressure now
        self._handover_kpa: float | None = None  # streamed until set_pressure replies
        self._command_slot: _Slot | None = None
        self._grasp_slot: _Slot | None = None
        self._ticks = 0
        rate = float(p("control_rate_hz"))
        self._feedback_every = max(1, round(rate / float(p("feedback_rate_hz"))))

        self.create_subscription(
            FluidPressure, names.PRESSURE_TOPIC, self._on_pressure, qos.SENSOR_STREAM
        )
        self.create_subscription(
            GripperStatus, names.STATUS_TOPIC, self._on_status, qos.LATCHED_STATE
        )
        self.create_subscription(
            JointState, names.JOINT_STATES_TOPIC, self._on_joints, qos.SENSOR_STREAM
        )
        self._estimate_pub = self.create_publisher(
            JointState, ESTIMATED_JOINT_STATES_TOPIC, qos.SENSOR_STREAM
        )
        self._servers = [
            self._server(GripperCommand, Kind.COMMAND, self._check_command),
            self._server(ParallelGripperCommand, Kind.PARALLEL, self._check_parallel),
            self._server(Grasp, Kind.GRASP, lambda _goal: None),
        ]
        self.create_timer(1.0 / rate, self._tick)
        self.get_logger().info(
            f"ready: {', '.join(ACTIONS)} at {rate:g} Hz, tip_free_folds {self.tip_free_folds}, "
            f"cap {self.command.params.max_pressure_kpa:g} kPa"
        )

    # -- parameters ------------------------------------------------------------------
    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _command_params(self, **changes: Any) -> CommandParams:
        values = {f.name: self._param(f.name) for f in param_fields(CommandParams)}
        return CommandParams(**{**values, **changes})

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate only (rclpy's rule: no side effects here); applied once all are set."""
        changes = {q.name: q.value for q in params if q.name in RUNTIME_COMMAND_PARAMS}
        if changes:
            try:
                self._command_params(**changes)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params: list[Parameter]) -> None:
        if any(q.name in RUNTIME_COMMAND_PARAMS for q in params):
            with self._lock:
                self.command.params = self._command_params()

    # -- inputs ----------------------------------------------------------------------
    def _on_pressure(self, msg: FluidPressure) -> None:
        kpa = msg.fluid_pressure / PA_PER_KPA
        with self._lock:
            self._pressure_kpa = kpa if math.isfinite(kpa) else None
            self._pressure_t = time.monotonic()

    def _on_status(self, msg: GripperStatus) -> None:
        # The status topic is this namespace's driver's alone (unlike /diagnostics, whose
        # status names carry no namespace), so another gripper's fault never ends our goals.
        locked = int(msg.locked_folds)
        if not 0 <= locked <= self.n_folds:  # the model raised in the next tick (audit)
            self.get_logger().warning(
                f"ignored status: locked_folds {locked} is not in [0, {self.n_folds}]",
                throttle_duration_sec=STATUS_LOG_THROTTLE_S,
            )
            return
        with self._lock:
            self._locked_folds = locked
            self._fault = ", ".join(msg.faults) if msg.faults else None

    def _on_joints(self, msg: JointState) -> None:
        with self._lock:
            stamp = msg.header.stamp
            self._joints = (tuple(msg.name), tuple(msg.position), stamp.sec + 1e-9 * stamp.nanosec)
            self._joints_t = time.monotonic()

    def locked_folds(self) -> int:
        """The driver's lock (0 until its first status: the grasp waits for the one it
        asked for, and a position goal maps as full mode)."""
        return self._locked_folds or 0

    def joint_states_fresh(self, now: float) -> bool:
        timeout = float(self._param("joint_state_timeout_s"))
        return self._joints_t is not None and now - self._joints_t <= timeout

    def measurement(self, now: float) -> Measurement:
        locked = self.locked_folds()
        if self._joints is not None and self.joint_states_fresh(now):
            names_, positions, stamp_s = self._joints
            return Measurement.from_joint_state(
                self._pressure_kpa, locked, names_, positions, self.n_folds, self._fault, stamp_s
            )
        return Measurement(self._pressure_kpa, locked, fault=self._fault)

    # -- goals -----------------------------------------------------------------------
    def _server(self, action_type: Any, kind: Kind, check: Any) -> ActionServer:
        def on_goal(goal: Any) -> GoalResponse:
            with self._lock:
                rejection = check(goal)
            if rejection is None:
                return GoalResponse.ACCEPT
            self.get_logger().warning(f"{kind} goal rejected: {rejection}")
            return GoalResponse.REJECT

        return ActionServer(
            self,
            action_type,
            kind.value,
            execute_callback=self._execute,  # rclpy aborts the goal if it raises
            goal_callback=guarded_callback(self, f"{kind} goal", on_goal, GoalResponse.REJECT),
            handle_accepted_callback=lambda handle: self._accepted_or_abort(kind, handle),
            cancel_callback=lambda _handle: CancelResponse.ACCEPT,
        )

    def _position_goal(self, kind: Kind, goal: Any, goal_id: str) -> PositionGoal | Rejection:
        if kind is Kind.COMMAND:
            c = goal.command
            return PositionGoal(float(c.position), float(c.max_effort), goal_id)
        js = goal.command
        data = JointStateData(
            tuple(js.name), tuple(js.position), tuple(js.velocity), tuple(js.effort)
        )
        return parallel_goal(data, self.command.params.goal_tolerance_rad, goal_id)

    def _check_position(self, kind: Kind, goal: Any) -> Rejection | None:
        self.command.locked_folds = self.locked_folds()
        target = self._position_goal(kind, goal, "")
        return target if isinstance(target, Rejection) else self.command.check(target)

    def _check_command(self, goal: Any) -> Rejection | None:
        return self._check_position(Kind.COMMAND, goal)

    def _check_parallel(self, goal: Any) -> Rejection | None:
        return self._check_position(Kind.PARALLEL, goal)

    def _accepted_or_abort(self, kind: Kind, handle: ServerGoalHandle) -> None:
        """:meth:`_accepted`; if it raises, the goal is aborted (its execute callback finds
        no slot) instead of left accepted and never answered."""
        try:
            self._accepted(kind, handle)
        except Exception as exc:  # the net of vel_gripper_common.callbacks
            self._callback_failed(f"{kind} goal accepted", exc)
            with self._lock:
                for key in [k for k, s in self._slots.items() if s.handle is handle]:
                    del self._slots[key]
            try:
                handle.execute()
            except Exception as again:  # already executing: rclpy refuses the transition
                self._callback_failed(f"{kind} goal execute", again)

    def _accepted(self, kind: Kind, handle: ServerGoalHandle) -> None:
        key = f"{kind.value}/{_short(handle)}"
        slot = _Slot(kind, key, handle)
        with self._lock:
            self._slots[key] = slot
            if self._closing.is_set():
                self._finish(slot, Outcome.ABORTED, self._empty_result(slot, "shutting down"))
            elif kind is Kind.GRASP:
                self._start_grasp(slot)
            else:
                self._start_command(slot)
        handle.execute()

    def _start_command(self, slot: _Slot) -> None:
        target = self._position_goal(slot.kind, slot.handle.request, slot.key)
        self.command.locked_folds = self.locked_folds()
        rejection = target if isinstance(target, Rejection) else self.command.accept(target)
        if rejection is not None:  # the state changed since the goal callback
            self._finish(slot, Outcome.ABORTED, self._empty_result(slot, str(rejection)))
            return
        assert isinstance(target, PositionGoal)
        self._preempt_grasp(f"preempted by goal {slot.key}")
        slot.position_goal = target
        # A previous command goal's ABORTED ("preempted by") result comes out of the next step.
        self._command_slot, self._owner = slot, Kind.COMMAND
        if not self.joint_states_fresh(time.monotonic()):
            self.get_logger().info(
                f"{slot.key}: no joint_states (estimated mode): position from the model at "
                "the measured pressure, effort 0, a stall is seen on the pressure only"
            )
        self.get_logger().info(
            f"{slot.key}: position {target.position_rad:.4f} rad, max_effort "
            f"{target.max_effort_nm:g} N*m -> {self.command.setpoint_kpa:.1f} kPa"
        )

    def _start_grasp(self, slot: _Slot) -> None:
        r = slot.handle.request
        goal = GraspGoal(
            str(r.mode),
            float(r.object_width_m),
            float(r.max_pressure_kpa),
            float(r.hold_margin_kpa),
            slot.key,
        )
        rejection = self.grasp.accept(goal)
        if rejection is not None:
            self.get_logger().warning(f"{slot.key} refused: {rejection}")
            result = Grasp.Result(held=False, message=f"refused: {rejection}")
            self._finish(slot, Outcome.ABORTED, result)
            return
        if self.grasp.preempted is not None and self._grasp_slot is not None:
            self._finish_grasp(self._grasp_slot, self.grasp.preempted, Outcome.ABORTED)
        self._preempt_command(f"preempted by goal {slot.key}")
        self._grasp_slot, self._owner = slot, Kind.GRASP
        self.get_logger().info(
            f"{slot.key}: mode {goal.mode} -> {self.grasp.mode}, max "
            f"{self.grasp.max_kpa:g} kPa, hold margin {goal.hold_margin_kpa:g} kPa"
        )

    def _preempt_command(self, why: str) -> None:
        slot = self._command_slot
        if slot is None:
            return
        result = self.command.cancel(slot.key)
        self._command_slot = None
        if result is not None:
            self._finish_command(slot, replace(result, outcome=Outcome.ABORTED, reason=why))

    def _preempt_grasp(self, why: str) -> None:
        slot = self._grasp_slot
        if slot is None:
            return
        result = self.grasp.cancel()
        self._grasp_slot = None
        if result is not None:
            self._finish_grasp(slot, replace(result, message=why), Outcome.ABORTED)

    # -- results ---------------------------------------------------------------------
    def _finish(self, slot: _Slot, outcome: Outcome, result: Any) -> None:
        if slot.done.is_set():
            return
        slot.outcome, slot.result = outcome, result
        slot.done.set()

    def _empty_result(self, slot: _Slot, reason: str) -> Any:
        self.get_logger().warning(f"{slot.key}: aborted: {reason}")
        if slot.kind is Kind.COMMAND:
            return GripperCommand.Result()
        if slot.kind is Kind.PARALLEL:
            return ParallelGripperCommand.Result()
        return Grasp.Result(held=False, message=reason)

    def _finish_command(self, slot: _Slot, r: CommandResult) -> None:
        self._log_outcome(r.outcome is Outcome.SUCCEEDED, f"{slot.key}: {r.outcome}: {r.reason}")
        if slot.kind is Kind.COMMAND:
            msg: Any = GripperCommand.Result(**_command_fields(r))
        else:
            assert slot.position_goal is not None
            state, stalled, reached = parallel_state(r, slot.position_goal)
            msg = ParallelGripperCommand.Result(
                state=_joint_state(state), stalled=stalled, reached_goal=reached
            )
        self._finish(slot, r.outcome, msg)

    def _finish_grasp(self, slot: _Slot, r: GraspResult, outcome: Outcome | None = None) -> None:
        if outcome is None:
            outcome = Outcome.SUCCEEDED if r.held else Outcome.ABORTED
        self._log_outcome(r.held, f"{slot.key}: {outcome}: {r.message}")
        msg = Grasp.Result(
            held=r.held,
            message=r.message,
            contact_pressure_kpa=r.contact_pressure_kpa or 0.0,
            hold_pressure_kpa=r.hold_pressure_kpa or 0.0,
            free_folds=r.free_folds or 0,
            mode=r.mode.value if r.mode is not None else "",
        )
        self._finish(slot, outcome, msg)

    def _log_outcome(self, ok: bool, text: str) -> None:
        # One severity per call site: rclpy refuses a call site whose severity changes.
        if ok:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    def _execute(self, handle: ServerGoalHandle) -> Any:
        """Runs on a pool thread: wait (bounded steps) for the tick to decide the goal."""
        with self._lock:
            slot = next((s for s in self._slots.values() if s.handle is handle), None)
        if slot is None:  # cannot happen: _accepted registers it before execute()
            handle.abort()
            return handle._action_server.action_type.Result()
        while not slot.done.wait(EXECUTE_POLL_S):
            if self._closing.is_set():
                with self._lock:
                    self._abort_all("the controller is shutting down")
        with self._lock:
            self._slots.pop(slot.key, None)
        if slot.outcome is Outcome.SUCCEEDED:
            handle.succeed()
        elif slot.outcome is Outcome.CANCELED and handle.is_cancel_requested:
            handle.canceled()
        else:
            handle.abort()
        return slot.result

    def _abort_all(self, why: str) -> None:
        self._preempt_command(why)
        self._preempt_grasp(why)
        for slot in list(self._slots.values()):
            if not slot.done.is_set():
                self._finish(slot, Outcome.ABORTED, self._empty_result(slot, why))
        self._owner = None

    def goals_in_flight(self) -> bool:
        """An accepted goal's execute callback has not returned yet."""
        with self._lock:
            return bool(self._slots)

    def shutdown_goals(self) -> None:
        """Abort every goal (the execute callbacks return at once); the driver keeps what
        it has: a hold set by a finished goal, or a stream that stops (its watchdog vents)."""
        self._closing.set()
        with self._lock:
            self._abort_all("the controller is shutting down")

    def destroy_node(self) -> None:
        for server in self._servers:
            server.destroy()
        super().destroy_node()

    # -- the control tick ------------------------------------------------------------
    def _tick(self) -> None:
        now = time.monotonic()
        with self._lock:
            self.adapter.poll(now)
            m = self.measurement(now)
            self._publish_estimate(m)
            self._ticks += 1
            feedback_due = self._ticks % self._feedback_every == 0
            if self._owner is not None and self._pressure_stale(now):
                age = "never" if self._pressure_t is None else f"{now - self._pressure_t:.2f} s ago"
                self._abort_all(
                    f"no pressure reading from the driver (last {age}; pressure_timeout_s "
                    f"{self._param('pressure_timeout_s'):g} s)"
                )
                return
            if self._owner is Kind.GRASP:
                self._tick_grasp(m, now, feedback_due)
            elif self._owner is not None or self.command.active_goal is not None:
                self._tick_command(m, now, feedback_due)
            if self._owner is None and self._handover_kpa is not None:
                self.adapter.stream(self._handover_kpa)

    def _pressure_stale(self, now: float) -> bool:
        timeout = float(self._param("pressure_timeout_s"))
        return self._pressure_t is None or now - self._pressure_t > timeout

    def _tick_command(self, m: Measurement, now: float, feedback_due: bool) -> None:
        slot = self._command_slot
        if slot is not None and slot.handle.is_cancel_requested:
            result = self.command.cancel(slot.key)
            self._command_slot = None
            if result is not None:
                self._finish_command(slot, result)
        elif slot is not None and m.fault:
            self._preempt_command(f"driver fault: {m.fault}")
        out = self.command.step(m, now)
        for r in out.results:
            done = self._slots.get(r.goal_id)
            if done is not None:
                self._finish_command(done, r)
            if self._command_slot is not None and self._command_slot.key == r.goal_id:
                self._command_slot = None
        if self.command.active_goal is not None:
            self.adapter.stream(out.setpoint_kpa)
            if feedback_due and out.feedback is not None and self._command_slot is not None:
                self._publish_command_feedback(self._command_slot, out.feedback)
        else:
            self._owner = None
            self._hand_over(out.setpoint_kpa)

    def _tick_grasp(self, m: Measurement, now: float, feedback_due: bool) -> None:
        slot = self._grasp_slot
        if slot is not None and slot.handle.is_cancel_requested:
            result = self.grasp.cancel(now)
            if result is not None:
                self._finish_grasp(slot, result, Outcome.CANCELED)
            self._grasp_slot = None
        step = self.grasp.step(m, now)
        c = step.commands
        if c.vent:
            self.adapter.vent(self._on_vent_reply)
        if c.free_folds is not None and self.grasp.goal is not None:
            asked_by = self.grasp.goal.goal_id

            def on_lock_reply(ok: bool, message: str) -> None:
                # A reply that comes after its grasp was preempted is not the new one's.
                goal = self.grasp.goal
                if not ok and goal is not None and goal.goal_id == asked_by:
                    self.grasp.refused(message)

            self.adapter.set_free_folds(c.free_folds, on_lock_reply)
        terminal = step.result is not None or self._grasp_slot is None
        if step.result is not None and self._grasp_slot is not None:
            self._finish_grasp(self._grasp_slot, step.result)
            self._grasp_slot = None
        if terminal:
            self._owner = None
            hold = c.setpoint_kpa or 0.0
            if hold > 0.0:
                self._hand_over(hold)
            return
        if c.setpoint_kpa is not None:
            self.adapter.stream(c.setpoint_kpa)
        if feedback_due and self._grasp_slot is not None:
            self._grasp_slot.handle.publish_feedback(_grasp_feedback(step.feedback))

    def _hand_over(self, pressure_kpa: float) -> None:
        """Give the setpoint to the driver (set_pressure) and keep streaming it until the
        reply: stopping the stream first left a gap as long as the call, and under load
        that outlasted the driver's watchdog (setpoint_watchdog latched after a goal)."""
        self._handover_kpa = pressure_kpa
        self.adapter.hold(pressure_kpa, self._on_hold_reply)

    def _on_hold_reply(self, ok: bool, message: str) -> None:
        self._handover_kpa = None
        if not ok:
            self._warn(f"hold refused by the driver: {message}")

    def _on_vent_reply(self, ok: bool, message: str) -> None:
        if not ok:
            self._warn(f"vent: {message}")

    def _warn(self, text: str) -> None:
        self.get_logger().warning(text)

    def _publish_command_feedback(self, slot: _Slot, fb: CommandFeedback) -> None:
        if slot.kind is Kind.COMMAND:
            msg: Any = GripperCommand.Feedback(**_command_fields(fb))
        else:
            assert slot.position_goal is not None
            state, _stalled, _reached = parallel_state(fb, slot.position_goal)
            msg = ParallelGripperCommand.Feedback(state=_joint_state(state))
        slot.handle.publish_feedback(msg)

    def _publish_estimate(self, m: Measurement) -> None:
        if m.pressure_kpa is None:
            return
        est = estimate_joint_positions(self.model, m.pressure_kpa, m.locked_folds)
        msg = JointState(name=list(est), position=list(est.values()))
        msg.header.stamp = self.get_clock().now().to_msg()
        self._estimate_pub.publish(msg)


def _command_fields(r: CommandResult | CommandFeedback) -> dict[str, Any]:
    """The fields control_msgs' GripperCommand result and feedback share."""
    return {
        "position": r.position_rad,
        "effort": r.effort_nm,
        "stalled": r.stalled,
        "reached_goal": r.reached_goal,
    }


def _joint_state(data: JointStateData) -> JointState:
    return JointState(name=list(data.name), position=list(data.position), effort=list(data.effort))


def _grasp_feedback(fb: GraspFeedback) -> Any:
    return Grasp.Feedback(
        pressure_kpa=_nan(fb.pressure_kpa),
        left_tip_angle_rad=_nan(fb.left_tip_rad),
        right_tip_angle_rad=_nan(fb.right_tip_rad),
        left_contact=fb.left_contact,
        right_contact=fb.right_contact,
        phase=fb.phase.value,
    )


class ControllerExecutor(OffloadExecutor):
    """Callbacks inline; tasks of no entity on a small pool
    (:mod:`vel_gripper_common.executors` says why not a stock executor).

    The tasks of no entity are the ones rclpy makes with ``create_task``: the action
    servers' execute callbacks (here each waits for its goal's result, so it must not run
    on the executor's thread) and the done callbacks of their result futures. Everything
    else (subscriptions, the tick, the action servers' goal/cancel/result handling, the
    service clients) runs on the spinning thread, one at a time.
    """

    def __init__(self, threads: int = EXECUTOR_THREADS, **kwargs: Any) -> None:
        super().__init__(threads, "controller_goal", **kwargs)

    def offloaded(self, handler: Any, entity: Any) -> bool:
        return entity is None


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m vel_gripper_controller`` and ``ros2 run ... controller``.

    Returns 0 after SIGINT or SIGTERM (active goals end ABORTED "the controller is
    shutting down", their results sent while the executor still spins), 1 if the
    parameters are invalid.
    """

    def build() -> tuple[ControllerNode, ControllerExecutor]:
        node = ControllerNode()
        executor = ControllerExecutor()
        executor.add_node(node)
        return node, executor

    def stop(node: ControllerNode) -> None:
        node.shutdown_goals()
        # The execute callbacks return within EXECUTE_POLL_S; run_node then waits for the
        # executor to send their results.
        if not wait_until(lambda: not node.goals_in_flight(), DRAIN_TIMEOUT_S, EXECUTE_POLL_S):
            node.get_logger().warning(f"goals still running after {DRAIN_TIMEOUT_S} s")
        node.get_logger().info("shutting down")

    return run_node(
        build,
        args=args if args is not None else sys.argv,
        startup_errors=(ValueError,),  # a core refused the parameters
        logger_name=NODE_NAME,
        on_stop=stop,
    )


if __name__ == "__main__":
    sys.exit(main())
