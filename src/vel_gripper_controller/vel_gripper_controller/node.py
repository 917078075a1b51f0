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

One goal owns the pressure at a time (:mod:`.arbiter`). Why bad goals are rejected, and
which callbacks run on which thread: the package README.
"""

from __future__ import annotations

import math
import sys
import threading
import time
import uuid
from functools import partial
from typing import Any

from control_msgs.action import GripperCommand, ParallelGripperCommand
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure, JointState

from vel_gripper_common import faults, names, qos
from vel_gripper_common.callbacks import GuardedNode, guarded_callback
from vel_gripper_common.fields import config_from
from vel_gripper_common.parameters import ParamSpec, declare_all, serve_parameters, spec_of
from vel_gripper_common.process import run_node
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_common.waits import wait_until
from vel_gripper_interfaces.action import Grasp
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_model import FingerModel

from . import messages
from .arbiter import GoalArbiter, Kind, Slot, TickOut
from .command import CommandParams, GripperCommandCore, Outcome, PositionGoal
from .driver_adapter import DriverAdapter
from .executor import ControllerExecutor
from .grasp import GraspCore, GraspParams
from .measurement import Measurement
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


def _short(handle: Any) -> str:
    return uuid.UUID(bytes=bytes(handle.goal_id.uuid)).hex[:8]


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
            config_from(
                GraspParams,
                p,
                GRASP_PREFIX,
                tip_free_folds=self.tip_free_folds,
                max_pressure_kpa=float(p("max_pressure_kpa")),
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
        self.arbiter = GoalArbiter(self.command, self.grasp, self._log_outcome)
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
            self._server(GripperCommand, Kind.COMMAND, partial(self._check_position, Kind.COMMAND)),
            self._server(
                ParallelGripperCommand, Kind.PARALLEL, partial(self._check_position, Kind.PARALLEL)
            ),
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
        return config_from(CommandParams, self._param, **changes)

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
            # A warning (device_reset: restored after a reset) does not end a goal.
            self._fault = ", ".join(faults.blocking(msg.faults)) or None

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
        return messages.position_goal_of(
            kind, goal, self.command.params.goal_tolerance_rad, goal_id
        )

    def _check_position(self, kind: Kind, goal: Any) -> Rejection | None:
        self.command.locked_folds = self.locked_folds()
        target = self._position_goal(kind, goal, "")
        return target if isinstance(target, Rejection) else self.command.check(target)

    def _accepted_or_abort(self, kind: Kind, handle: ServerGoalHandle) -> None:
        """:meth:`_accepted`; if it raises, the goal is aborted (its execute callback finds
        no slot) instead of left accepted and never answered."""
        try:
            self._accepted(kind, handle)
        except Exception as exc:  # the net of vel_gripper_common.callbacks
            self._callback_failed(f"{kind} goal accepted", exc)
            with self._lock:
                slot = self.arbiter.slot_of(handle)
                if slot is not None:
                    self.arbiter.forget(slot)
            try:
                handle.execute()
            except Exception as again:  # already executing: rclpy refuses the transition
                self._callback_failed(f"{kind} goal execute", again)

    def _accepted(self, kind: Kind, handle: ServerGoalHandle) -> None:
        with self._lock:
            slot = self.arbiter.register(kind, f"{kind.value}/{_short(handle)}", handle)
            if self._closing.is_set():
                self.arbiter.abort(slot, "shutting down")
            elif kind is Kind.GRASP:
                self._start_grasp(slot)
            else:
                self._start_command(slot)
        handle.execute()

    def _start_command(self, slot: Slot) -> None:
        target = self._position_goal(slot.kind, slot.handle.request, slot.key)
        self.command.locked_folds = self.locked_folds()
        if not self.arbiter.start_command(slot, target):
            return
        assert isinstance(target, PositionGoal)
        if not self.joint_states_fresh(time.monotonic()):
            self.get_logger().info(
                f"{slot.key}: no joint_states (estimated mode): position from the model at "
                "the measured pressure, effort 0, a stall is seen on the pressure only"
            )
        self.get_logger().info(
            f"{slot.key}: position {target.position_rad:.4f} rad, max_effort "
            f"{target.max_effort_nm:g} N*m -> {self.command.setpoint_kpa:.1f} kPa"
        )

    def _start_grasp(self, slot: Slot) -> None:
        goal = messages.grasp_goal_of(slot.handle.request, slot.key)
        if self.arbiter.start_grasp(slot, goal):
            lock = self.grasp.lock.describe() if self.grasp.lock else "-"
            self.get_logger().info(
                f"{slot.key}: mode {goal.mode} -> {lock}, max "
                f"{self.grasp.max_kpa:g} kPa, hold margin {goal.hold_margin_kpa:g} kPa"
            )

    # -- results ---------------------------------------------------------------------
    def _log_outcome(self, ok: bool, text: str) -> None:
        # One severity per call site: rclpy refuses a call site whose severity changes.
        if ok:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    def _execute(self, handle: ServerGoalHandle) -> Any:
        """Runs on a pool thread: wait (bounded steps) for the tick to decide the goal."""
        with self._lock:
            slot = self.arbiter.slot_of(handle)
        if slot is None:  # cannot happen: _accepted registers it before execute()
            handle.abort()
            return handle._action_server.action_type.Result()
        while not slot.done.wait(EXECUTE_POLL_S):
            if self._closing.is_set():
                with self._lock:
                    self.arbiter.abort_all("the controller is shutting down")
        with self._lock:
            self.arbiter.forget(slot)
        if slot.outcome is Outcome.SUCCEEDED:
            handle.succeed()
        elif slot.outcome is Outcome.CANCELED and handle.is_cancel_requested:
            handle.canceled()
        else:
            handle.abort()
        return messages.result_of(slot)

    def goals_in_flight(self) -> bool:
        """An accepted goal's execute callback has not returned yet."""
        with self._lock:
            return bool(self.arbiter.slots)

    def shutdown_goals(self) -> None:
        """Abort every goal (the execute callbacks return at once); the driver keeps what
        it has: a hold set by a finished goal, or a stream that stops (its watchdog vents)."""
        self._closing.set()
        with self._lock:
            self.arbiter.abort_all("the controller is shutting down")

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
            if self.arbiter.owner is not None and self._pressure_stale(now):
                age = "never" if self._pressure_t is None else f"{now - self._pressure_t:.2f} s ago"
                self.arbiter.abort_all(
                    f"no pressure reading from the driver (last {age}; pressure_timeout_s "
                    f"{self._param('pressure_timeout_s'):g} s)"
                )
                return
            self._send(self.arbiter.tick(m, now, feedback_due))

    def _pressure_stale(self, now: float) -> bool:
        timeout = float(self._param("pressure_timeout_s"))
        return self._pressure_t is None or now - self._pressure_t > timeout

    def _send(self, out: TickOut) -> None:
        """Send the driver what the arbiter decided, then the goals' feedback."""
        if out.vent:
            self.adapter.vent(self._on_vent_reply)
        if out.lock is not None:
            asked_by = out.lock.asked_by

            def on_lock_reply(ok: bool, message: str) -> None:
                if not ok:
                    self.arbiter.lock_refused(asked_by, message)

            self.adapter.set_free_folds(out.lock.free_folds, on_lock_reply)
        if out.hold_kpa is not None:
            self.adapter.hold(out.hold_kpa, self._on_hold_reply)
        if out.stream_kpa is not None:
            self.adapter.stream(out.stream_kpa)
        if out.command_feedback is not None:
            slot, fb = out.command_feedback
            slot.handle.publish_feedback(messages.command_feedback(slot, fb))
        if out.grasp_feedback is not None:
            slot, gfb = out.grasp_feedback
            slot.handle.publish_feedback(messages.grasp_feedback(gfb))

    def _on_hold_reply(self, ok: bool, message: str) -> None:
        self.arbiter.hold_replied()  # replies come in adapter.poll, under the lock
        if not ok:
            self.get_logger().warning(f"hold refused by the driver: {message}")

    def _on_vent_reply(self, ok: bool, message: str) -> None:
        if not ok:
            self.get_logger().warning(f"vent: {message}")

    def _publish_estimate(self, m: Measurement) -> None:
        if m.pressure_kpa is None:
            return
        est = estimate_joint_positions(self.model, m.pressure_kpa, m.locked_folds)
        msg = JointState(name=list(est), position=list(est.values()))
        msg.header.stamp = self.get_clock().now().to_msg()
        self._estimate_pub.publish(msg)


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
