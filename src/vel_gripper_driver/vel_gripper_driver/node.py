"""The driver node: a thin rclpy layer over the controller and its hardware worker.

ROS API (the driver README): services ``set_tip_mode`` (SetBool), ``vent``, ``home_tendon`` and
``recover`` (Trigger), ``set_pressure`` and ``set_effective_length`` (vel_gripper_interfaces);
parameter ``pressure_kpa`` (the setpoint) and configuration parameters (:mod:`.params`);
``pressure_setpoint`` (Float64, kPa) in; ``pressure`` (FluidPressure, Pa), ``mode`` (String,
transient local), ``status`` (GripperStatus, transient local) and ``/diagnostics`` out.

``pressure_kpa`` mirrors the controller: whatever changed the setpoint (``set_pressure``,
the stream, ``vent``, a fault), the node writes the new value into the parameter itself
(:meth:`DriverNode._sync_parameters`), marked as a mirror so that it is neither validated
nor applied again. ``tip_free_folds`` is the tip preset only: ``set_effective_length``
moves the lock in force (a :class:`~vel_gripper_common.lock.Lock`), not the preset.

A managed (lifecycle) node, as ros2_control's hardware components and vendor drivers
are: ``configure`` opens the backend, self-tests, vents and homes the lock; ``activate``
accepts setpoints and commands; ``deactivate`` vents and refuses them with a reason;
``cleanup`` and ``shutdown`` vent and close the backend. Services, topics and parameters
exist in every state and answer with the reason they refuse. A failed transition leaves
the backend vented and closed (unconfigured) and reports why on ``/diagnostics``. The
``autostart`` parameter (default true) goes to active at start-up, so that the driver
run alone behaves as an unmanaged one.

All backend I/O runs on the worker thread. Service callbacks (a reentrant group that
:class:`~.executor.DriverExecutor` runs on pool threads) wait for the worker with a timeout;
parameter, timer and topic callbacks run inline and never wait. The node knows the backend
only through :class:`~.hal.Backend`.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from typing import Any, TypeVar

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.lifecycle import LifecycleNodeMixin
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool, Trigger

from vel_gripper_common import names, qos
from vel_gripper_common.callbacks import GuardedNode
from vel_gripper_common.parameters import (
    UnknownParameterError,
    declare_all,
    refuse_unknown_overrides,
    serve_parameters,
)
from vel_gripper_common.process import run_node
from vel_gripper_driver import params
from vel_gripper_driver.executor import DriverExecutor
from vel_gripper_driver.hal import Backend
from vel_gripper_driver.hardware import DriverHardware
from vel_gripper_driver.lifecycle import DriverLifecycle
from vel_gripper_driver.node_base import (
    COMMAND_TIMEOUT_S,
    FRAME_ID,
    LOG_THROTTLE_S,
    MOTION_PHASES,
    SUCCESS,
    UNCONFIGURED_REASON,
    VENT_TIMEOUT_S,
    DriverStartupError,
    setpoint_command,
)
from vel_gripper_driver.param_mirror import DriverParameters
from vel_gripper_driver.publishing import DriverPublishing
from vel_gripper_driver.runtime import (
    SHUTTING_DOWN,
    Command,
    HardwareWorker,
    StreamCoalescer,
    Ticket,
)
from vel_gripper_driver.settle import (
    check_settle_timeout,
    settle_ended,
    settle_result,
)
from vel_gripper_driver.state import (
    Fault,
    Result,
    SetpointSource,
    Snapshot,
    already_in_mode,
    check_setpoint,
)
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_interfaces.srv import SetEffectiveLength, SetPressure

NODE_NAME = names.DRIVER_NODE
DEFAULT_NAMESPACE = names.DEFAULT_NAMESPACE
Response = TypeVar("Response", SetBool.Response, Trigger.Response)


#: Why the driver refuses use_sim_time (vel_gripper_common.parameters.serve_parameters).
WALL_CLOCK_REASON = (
    "the driver runs on the wall clock, as the hardware does; a paused sim's /clock "
    "would stop its pressure stream and diagnostics"
)


class DriverNode(
    DriverLifecycle,
    DriverParameters,
    DriverPublishing,
    DriverHardware,
    LifecycleNodeMixin,
    GuardedNode,
):
    """The ``driver`` node, a managed one (the module docstring). With ``autostart`` it
    comes up active, and raises DriverStartupError if the backend cannot start."""

    def __init__(self, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        GuardedNode.__init__(self, NODE_NAME, start_parameter_services=False, **node_kwargs)
        created_s = time.monotonic()  # discovery of a running twin starts now
        self._declaring = True  # start-up overrides: applied by configure
        self._refusal = UNCONFIGURED_REASON  # why commands are refused without a worker
        self._last_error = ""  # the last failed transition's reason ("" once one succeeds)
        self._hardware_lock = threading.Lock()
        self._transition_lock = threading.Lock()
        try:
            self._parameter_service = serve_parameters(
                self, WALL_CLOCK_REASON, self._accepting_parameters
            )
        except ValueError as exc:
            raise DriverStartupError(str(exc)) from None
        self._worker: HardwareWorker | None = None
        self._stream: StreamCoalescer | None = None  # the pressure_setpoint stream
        self._backend: Backend | None = None
        self._publish_lock = threading.Lock()
        self._published_mode = ""
        self._diag_key: tuple[object, ...] = ()
        self._diag_t = -math.inf
        self._status_key: tuple[object, ...] = ()
        self._param_ticket: Ticket | None = None  # the last parameter command sent to the worker
        self._mirror = threading.local()  # .active: this thread writes mirrored parameters
        self._sync_lock = threading.Lock()
        self._logged_faults: set[Fault] = set()
        self._pressure_subscribers_seen = 0
        self._accept_deprecated_names()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        self._declare_parameters()
        # Before any service or topic exists: a launcher's readiness needs the child's own
        # topics, so a driver refused here can never look ready beside its twin.
        self._refuse_a_running_twin(created_s + self._param("duplicate_check_s"))

        services = self.service_group = ReentrantCallbackGroup()
        self._create_interfaces(services)
        # The lifecycle services wait for the hardware (configure homes the lock): they
        # run on the service pool, one transition at a time.
        LifecycleNodeMixin.__init__(self, callback_group=services)
        self._service_change_state.callback = self._guard_change_state(
            self._service_change_state.callback
        )
        self._autostart()

    def _declare_parameters(self) -> None:
        """Every parameter, validated as declared; an override of none of them refused
        here, before the hardware starts (rclpy would ignore it in silence)."""
        try:
            declare_all(self, params.LIMITS)
            declare_all(self, params.table(self._param("max_pressure_kpa"), self._param("n_folds")))
            refuse_unknown_overrides(self)
        except (ParameterException, UnknownParameterError) as exc:
            raise DriverStartupError(f"invalid parameter: {exc}") from None
        self._declaring = False

    def _create_interfaces(self, services: ReentrantCallbackGroup) -> None:
        """The services (on the service pool), publishers, subscription and timers."""
        for srv_type, name, callback in (
            (SetBool, names.SET_TIP_MODE_SERVICE, self._on_set_tip_mode),
            (Trigger, names.VENT_SERVICE, self._on_vent),
            (Trigger, names.HOME_TENDON_SERVICE, self._on_home),
            (Trigger, names.RECOVER_SERVICE, self._on_recover),
            (SetPressure, names.SET_PRESSURE_SERVICE, self._on_set_pressure),
            (SetEffectiveLength, names.SET_EFFECTIVE_LENGTH_SERVICE, self._on_set_length),
        ):
            self.create_service(srv_type, name, callback, callback_group=services)
        self._pressure_pub = self.create_publisher(
            FluidPressure, names.PRESSURE_TOPIC, qos.SENSOR_STREAM
        )
        self._mode_pub = self.create_publisher(String, names.MODE_TOPIC, qos.LATCHED_STATE)
        self._status_pub = self.create_publisher(
            GripperStatus, names.STATUS_TOPIC, qos.LATCHED_STATE
        )
        self._diag_pub = self.create_publisher(
            DiagnosticArray, names.DIAGNOSTICS_TOPIC, qos.DIAGNOSTICS
        )
        self.create_subscription(
            Float64, names.PRESSURE_SETPOINT_TOPIC, self._on_setpoint, qos.LATEST_COMMAND
        )
        self._frame_id = f"{self._param('frame_prefix')}{FRAME_ID}"
        self._timer = self.create_timer(1.0 / self._param("publish_rate_hz"), self._on_timer)
        self._status_timer = self.create_timer(
            1.0 / self._param("status_rate_hz"), self._on_status_timer
        )

    def _autostart(self) -> None:
        """With ``autostart``: configure and activate now, or raise DriverStartupError."""
        try:
            if self._param("autostart") and self.trigger_configure() is not SUCCESS:
                raise DriverStartupError(self._last_error)
            if self._param("autostart") and self.trigger_activate() is not SUCCESS:
                raise DriverStartupError(self._last_error)
        except DriverStartupError:
            self.shutdown_hardware()
            raise
        if not self._param("autostart"):
            self.get_logger().info(
                "unconfigured (autostart false): configure and activate through "
                f"{self.get_fully_qualified_name()}/change_state"
            )

    # -- state -----------------------------------------------------------------------
    @property
    def snapshot(self) -> Snapshot:
        """The latest controller state (raises RuntimeError once shut down)."""
        worker = self._worker
        if worker is None:
            raise RuntimeError("the driver's hardware is shut down")
        return worker.snapshot

    @property
    def worker_errors(self) -> int:
        """Unexpected exceptions the hardware worker caught (0 unless there is a bug)."""
        return self._worker.errors if self._worker else 0

    @property
    def backend(self) -> Backend | None:
        """The running backend (tests reach the mock device through it)."""
        return self._backend

    def destroy_node(self) -> None:
        self.shutdown_hardware()
        super().destroy_node()
        # rclpy 7.1's lifecycle mixin never destroys its state machine, which holds the
        # node: the node stayed on the graph until garbage collection, so a driver started
        # after it in the same domain refused to run beside its ghost (D4's check).
        self._state_machine.destroy_when_not_in_use()

    # -- services --------------------------------------------------------------------
    def _motion_timeout(self) -> float:
        return MOTION_PHASES * self._param("motion_timeout_s") + COMMAND_TIMEOUT_S

    def _run(
        self, command: Command, timeout_s: float, urgent: bool = False, motion: bool = False
    ) -> Result:
        worker = self._worker
        if worker is None:
            return Result(False, self._refusal)
        result = worker.call(command, timeout_s, urgent, motion)
        self._publish(worker.snapshot)
        self._sync_parameters()
        return result

    @staticmethod
    def _reply(resp: Response, result: Result) -> Response:
        resp.success, resp.message = result.ok, result.message
        return resp

    def _on_set_tip_mode(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        tip = bool(req.data)
        worker = self._worker
        # No motion needed: answer from the snapshot, without a round trip to the worker.
        result = (already_in_mode(tip, worker.snapshot) if worker else None) or self._run(
            lambda c: c.request_mode(tip), self._motion_timeout(), motion=True
        )
        return self._reply(resp, result)

    def _on_vent(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        if self._worker is None and self._refusal != SHUTTING_DOWN:
            # Unconfigured or finalized: the backend was vented when it was closed.
            return self._reply(resp, Result(True, f"nothing to vent: {self._refusal}"))
        # Ahead of every queued command: a vent must not wait behind a dead device's queue.
        return self._reply(resp, self._run(lambda c: c.vent(), VENT_TIMEOUT_S, urgent=True))

    def _on_home(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        return self._reply(resp, self._run(lambda c: c.home(), self._motion_timeout(), motion=True))

    def _on_recover(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        result = self._run(lambda c: c.recover(), COMMAND_TIMEOUT_S)
        if result.ok:
            self.get_logger().info(result.message)
        return self._reply(resp, result)

    def _on_set_pressure(
        self, req: SetPressure.Request, resp: SetPressure.Response
    ) -> SetPressure.Response:
        """Validate both fields, apply through the worker, then optionally wait to settle."""
        worker = self._worker
        if worker is None:
            resp.success, resp.message, resp.measured_kpa = False, self._refusal, math.nan
            return resp
        target, settle_s = req.pressure_kpa, req.settle_timeout_s
        reason = check_settle_timeout(settle_s) or check_setpoint(target, worker.snapshot)
        result = Result(False, reason) if reason else None
        if result is None:
            # The worker validates again against its current state (a race is refused there).
            result = self._run(setpoint_command(target, SetpointSource.SERVICE), COMMAND_TIMEOUT_S)
        if result.ok and settle_s > 0.0:
            result = self._settle(target, settle_s)
            self._sync_parameters()  # a fault during the wait forced the setpoint to 0
        if not result.ok:
            self.get_logger().warning(
                f"set_pressure: {result.message}", throttle_duration_sec=LOG_THROTTLE_S
            )
        resp.success, resp.message = result.ok, result.message
        resp.measured_kpa = float(self._worker.snapshot.pressure_kpa if self._worker else math.nan)
        return resp

    def _settle(self, target_kpa: float, timeout_s: float) -> Result:
        """Wait on the worker's snapshots; the verdict is the core's (:mod:`.settle`)."""
        worker = self._worker
        if worker is None:
            return Result(False, self._refusal)
        t0 = time.monotonic()
        done, snap = worker.wait_for(settle_ended(target_kpa), timeout_s)
        self._publish(snap)
        return settle_result(snap, target_kpa, timeout_s, time.monotonic() - t0, done)

    def _on_set_length(
        self, req: SetEffectiveLength.Request, resp: SetEffectiveLength.Response
    ) -> SetEffectiveLength.Response:
        free = int(req.free_folds)
        result = self._run(
            lambda c: c.request_effective_length(free), self._motion_timeout(), motion=True
        )
        worker = self._worker
        if worker is not None:
            snap = worker.snapshot
            resp.free_folds = snap.lock.free_folds
            resp.locked_folds = snap.lock.locked_folds
        resp.success, resp.message = result.ok, result.message
        return resp

    def _on_setpoint(self, msg: Float64) -> None:
        worker = self._worker
        if worker is None:
            self.get_logger().warning(
                f"pressure_setpoint ignored: {self._refusal}", throttle_duration_sec=LOG_THROTTLE_S
            )
            return
        reason = check_setpoint(msg.data, worker.snapshot)
        if reason:
            self.get_logger().warning(
                f"pressure_setpoint rejected: {reason}", throttle_duration_sec=LOG_THROTTLE_S
            )
        # Coalesced: at most one worker command queued for the stream; the controller
        # validates again and records the rejection for diagnostics.
        if self._stream is not None:
            self._stream.offer(msg.data, valid=reason is None)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m vel_gripper_driver`` and ``ros2 run vel_gripper_driver driver``.

    Runs until SIGINT or SIGTERM, then vents (while the executor still spins, so a
    pending call is answered "driver is shutting down"), logs and returns 0; a start-up
    failure is logged and returns 1.
    """

    def build() -> tuple[DriverNode, DriverExecutor]:
        node = DriverNode()
        executor = DriverExecutor(node.service_group)
        executor.add_node(node)
        return node, executor

    def vent(node: DriverNode) -> None:
        result = node.shutdown_hardware()
        node.get_logger().info(
            f"shutting down: {result.message if result else 'vent not confirmed'}"
        )

    return run_node(
        build,
        args=args if args is not None else sys.argv,
        startup_errors=(DriverStartupError,),
        logger_name=NODE_NAME,
        on_stop=vent,
    )


if __name__ == "__main__":
    sys.exit(main())
