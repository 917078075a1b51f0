"""The driver node: a thin rclpy layer over the controller and its hardware worker.

ROS API (the driver README): services ``set_tip_mode`` (SetBool), ``vent``, ``home_tendon`` and
``recover`` (Trigger), ``set_pressure`` and ``set_effective_length`` (vel_gripper_interfaces);
parameter ``pressure_kpa`` (the setpoint) and configuration parameters (:mod:`.params`);
``pressure_setpoint`` (Float64, kPa) in; ``pressure`` (FluidPressure, Pa), ``mode`` (String,
transient local), ``status`` (GripperStatus, transient local) and ``/diagnostics`` out.

``pressure_kpa`` and ``tip_free_folds`` mirror the controller: whatever changed the setpoint
(``set_pressure``, the stream, ``vent``, a fault) or the lock (``set_effective_length``), the
node writes the new value into the parameter itself (:meth:`DriverNode._sync_parameters`),
marked as a mirror so that it is neither validated nor applied again.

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

import contextlib
import math
import sys
import threading
import time
from contextlib import AbstractContextManager
from typing import Any, TypeVar

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNodeMixin, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool, Trigger

from vel_gripper_common import graph, names, qos
from vel_gripper_common.callbacks import GuardedNode, internal_error
from vel_gripper_common.modes import check_tip_free_folds
from vel_gripper_common.parameters import (
    UnknownParameterError,
    declare_all,
    refuse_unknown_overrides,
    serve_parameters,
)
from vel_gripper_common.process import run_node, stop_requested
from vel_gripper_common.text import excerpt
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_common.waits import wait_until
from vel_gripper_driver import params
from vel_gripper_driver.backends import BACKENDS, check_option, make_backend
from vel_gripper_driver.controller import (
    Controller,
    ControllerConfig,
    Fault,
    Result,
    SetpointSource,
    Snapshot,
    already_in_mode,
    check_config,
    check_setpoint,
    tracking_band_kpa,
    within_band,
)
from vel_gripper_driver.diagnostics import (
    BackendInfo,
    Consumers,
    build_statuses,
    lifecycle_status,
)
from vel_gripper_driver.executor import DriverExecutor
from vel_gripper_driver.hal import Backend, HalError
from vel_gripper_driver.runtime import (
    SHUTTING_DOWN,
    Command,
    HardwareWorker,
    StreamCoalescer,
    Ticket,
)
from vel_gripper_driver.status import build_status, status_key
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_interfaces.srv import SetEffectiveLength, SetPressure

NODE_NAME = names.DRIVER_NODE
DEFAULT_NAMESPACE = names.DEFAULT_NAMESPACE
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
#: Longest settle wait set_pressure accepts (it holds one of the service pool's threads).
MAX_SETTLE_TIMEOUT_S = 60.0
FRAME_ID = "vel_gripper_regulator"
RUNTIME_CONFIG = ("tip_free_folds", "setpoint_timeout_s")  # applied by the controller

Response = TypeVar("Response", SetBool.Response, Trigger.Response)


#: Why the driver refuses use_sim_time (vel_gripper_common.parameters.serve_parameters).
WALL_CLOCK_REASON = (
    "the driver runs on the wall clock, as the hardware does; a paused sim's /clock "
    "would stop its pressure stream and diagnostics"
)


#: Why commands are refused in each state without an active controller.
INACTIVE_REASON = "the driver is inactive (lifecycle): activate it to accept commands"
UNCONFIGURED_REASON = (
    "the driver is unconfigured (lifecycle): configure and activate it; its backend is "
    "closed, vented at cleanup"
)
FINALIZED_REASON = "the driver is finalized (lifecycle shutdown): restart its process"


class DriverStartupError(RuntimeError):
    """The backend could not be brought up; the message says why."""


class DriverNode(LifecycleNodeMixin, GuardedNode):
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
            if self._param("autostart") and self.trigger_configure() is not _SUCCESS:
                raise DriverStartupError(self._last_error)
            if self._param("autostart") and self.trigger_activate() is not _SUCCESS:
                raise DriverStartupError(self._last_error)
        except DriverStartupError:
            self.shutdown_hardware()
            raise
        if not self._param("autostart"):
            self.get_logger().info(
                "unconfigured (autostart false): configure and activate through "
                f"{self.get_fully_qualified_name()}/change_state"
            )

    # -- lifecycle -------------------------------------------------------------------
    @property
    def lifecycle_state(self) -> str:
        """The lifecycle state's label: ``unconfigured``, ``inactive``, ``active``,
        ``finalized``, or a transition state such as ``configuring``."""
        return str(self._state_machine.current_state[1])

    def _guard_change_state(self, change_state: Any) -> Any:
        """The ``change_state`` service, one transition at a time; an unknown or
        unavailable transition replies failure (rclpy's raises RCLError) and is logged."""

        def guarded(request: Any, response: Any) -> Any:
            transition = request.transition.label or f"id {request.transition.id}"
            if not self._transition_lock.acquire(blocking=False):
                self.get_logger().warning(
                    f"change_state {transition} refused: another transition is in progress"
                )
                response.success = False
                return response
            try:
                return change_state(request, response)
            except _rclpy.RCLError:
                self.get_logger().warning(
                    f"change_state {transition} refused: not a transition from "
                    f"{self.lifecycle_state}"
                )
                response.success = False
                return response
            finally:
                self._transition_lock.release()

        return guarded

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the backend, self-test, vent and home the lock; inactive on success."""
        return self._transition("configure", self._configure, failure=_FAILURE)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition("activate", self._activate)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition("deactivate", self._deactivate)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition("cleanup", lambda: self._release(UNCONFIGURED_REASON))

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition("shutdown", lambda: self._release(FINALIZED_REASON))

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """After a failed transition: vented and closed, back to unconfigured."""
        self._release(UNCONFIGURED_REASON)
        return _SUCCESS

    def _transition(
        self,
        what: str,
        action: Any,
        failure: TransitionCallbackReturn | None = None,
    ) -> TransitionCallbackReturn:
        """Run ``action``; on an exception vent, close, log and report the reason.

        ``failure`` is the code for a DriverStartupError: FAILURE for configure (back to
        unconfigured); otherwise ERROR, as for any other exception, so that on_error
        leaves the node unconfigured, which matches its closed backend. rclpy swallows a
        callback's exception without a word, hence the catch here.
        """
        try:
            action()
        except Exception as exc:
            reason = str(exc) if isinstance(exc, DriverStartupError) else internal_error(exc)
            self._last_error = f"{what}: {reason}"
            self._release(UNCONFIGURED_REASON)
            self.get_logger().error(
                f"lifecycle {what} failed: {reason}; the backend is vented and closed"
            )
            self._publish_lifecycle()
            if isinstance(exc, DriverStartupError) and failure is not None:
                return failure
            return _ERROR
        self._last_error = ""
        worker = self._worker
        if worker is not None:
            self._publish(worker.snapshot)
        else:
            self._publish_lifecycle()
        return _SUCCESS

    def _configure(self) -> None:
        self._start_hardware()
        backend = self._backend
        self.get_logger().info(
            f"configured: backend {backend.hardware_id() if backend else '?'}, "
            f"cap {self._param('max_pressure_kpa')} kPa"
        )

    def _activate(self) -> None:
        worker = self._worker
        if worker is None:
            raise DriverStartupError(self._refusal)
        result = worker.call(lambda c: c.enable(), COMMAND_TIMEOUT_S)
        if not result.ok:
            raise DriverStartupError(f"the hardware worker did not enable: {result.message}")
        self.get_logger().info(
            f"ready: backend {self._backend.hardware_id() if self._backend else '?'}, "
            f"{worker.snapshot.mode.value} mode, cap {self._param('max_pressure_kpa')} kPa"
        )

    def _deactivate(self) -> None:
        worker = self._worker
        if worker is None:
            raise DriverStartupError(self._refusal)
        # Ahead of the queue, as a vent: whatever is queued behind it is then refused.
        result = worker.call(lambda c: c.disable(INACTIVE_REASON), VENT_TIMEOUT_S, urgent=True)
        if not result.ok:
            self.get_logger().warning(f"deactivate: {result.message}")
        self.get_logger().info(f"inactive: {result.message}")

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

    # -- parameters ------------------------------------------------------------------
    def _accept_deprecated_names(self) -> None:
        """Map deprecated parameter names in the start-up overrides onto the new ones.

        rclpy keeps the overrides (``--ros-args -p``, params files, ``parameter_overrides``)
        in ``_parameter_overrides`` until each name is declared; mapping them there, before
        declaring, keeps one declared name per parameter.
        """
        migrated = params.migrate_overrides(self._parameter_overrides)
        self._parameter_overrides = migrated.overrides
        for warning in migrated.warnings:
            self.get_logger().warning(f"{warning} (the old name goes in the next release)")

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _accepting_parameters(self) -> AbstractContextManager[object]:
        """Held around each remote parameter set: no motion starts between its validation
        and its submission, so success means applied (:mod:`.runtime`)."""
        worker = getattr(self, "_worker", None)  # None until the hardware runs
        return worker.accepting() if worker is not None else contextlib.nullcontext()

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate only; nothing changes here. A mirrored value is the controller's own."""
        if self._mirroring():
            return SetParametersResult(successful=True)
        for prm in parameters:
            reason = self._check_parameter(prm.name, prm.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _check_parameter(self, name: str, value: Any) -> str | None:
        name = params.RUNTIME_ALIASES.get(name, name)
        snap = self._worker.snapshot if self._worker else None
        if name == "pressure_kpa":
            if snap:
                return check_setpoint(value, snap)
            if not self._declaring and value != 0.0:
                return f"pressure_kpa {value!r} refused: {self._refusal}"
            return None
        if name in RUNTIME_CONFIG and snap:
            return check_config(snap, **{name: value})
        if name == "tip_free_folds":
            return check_tip_free_folds(value, self._param("n_folds"))
        if name == "backend" and value not in BACKENDS:
            return f"backend {excerpt(value)} is not one of {', '.join(BACKENDS)}"
        if name == "mock_faults" and self._backend is not None:
            return self._backend.check_faults(value)
        section, dot, field = name.partition(".")
        if dot and section in BACKENDS:
            return check_option(section, field, value)
        if dot and section == "lock":
            return check_option("mock", field, value)
        return None

    def _post_set_parameters(self, parameters: list[Parameter]) -> None:
        """Apply validated values (only once the hardware runs; start-up applies the rest)."""
        worker = self._worker
        if worker is None or self._mirroring():
            return
        for prm in parameters:
            value = prm.value
            if prm.name == "pressure_kpa":
                command = _setpoint_command(value, SetpointSource.PARAM)
                self._param_ticket = worker.submit_ahead(command)
            elif prm.name in RUNTIME_CONFIG:
                command = _reconfigure_command(prm.name, value)
                self._param_ticket = worker.submit_ahead(command)
            elif prm.name == "publish_rate_hz":
                self._timer.timer_period_ns = int(1e9 / value)
                self._timer.reset()
            elif prm.name == "status_rate_hz":
                self._status_timer.timer_period_ns = int(1e9 / value)
                self._status_timer.reset()
            elif prm.name == "mock_faults" and self._backend is not None:
                self._backend.set_faults(value)
            elif prm.name in params.RUNTIME_ALIASES:
                new = params.RUNTIME_ALIASES[prm.name]
                self.get_logger().warning(f"parameter {prm.name!r} is deprecated: use {new!r}")
                self.set_parameters([Parameter(new, value=value)])

    def _mirroring(self) -> bool:
        return bool(getattr(self._mirror, "active", False))

    def _sync_parameters(self) -> None:
        """Write the controller's setpoint and tip_free_folds into their parameters.

        Skipped while a parameter set is still on its way to the worker (its ticket resolves
        only once the snapshot shows it; the queue is FIFO), so a fresh set is never
        overwritten with the value it replaces. Runs on the timer and after every service.
        """
        worker = self._worker
        pending = self._param_ticket
        if worker is None or (pending is not None and pending.wait(0.0) is None):
            return
        snap = worker.snapshot  # read after the ticket check: it shows that set
        changes = [
            Parameter(name, value=value)
            for name, value in (
                ("pressure_kpa", float(snap.setpoint_kpa)),
                ("tip_free_folds", snap.config.tip_free_folds),
            )
            if self._param(name) != value
        ]
        self._write_mirrored(changes)

    def _write_mirrored(self, changes: list[Parameter]) -> None:
        """Set parameters to the state in force, without validating or applying them."""
        if not changes:
            return
        with self._sync_lock:
            self._mirror.active = True
            try:
                self.set_parameters(changes)
            finally:
                self._mirror.active = False

    # -- start-up and shutdown -------------------------------------------------------
    def _start_hardware(self) -> None:
        kind = self._param("backend")
        cap = self._param("max_pressure_kpa")
        try:
            backend = make_backend(kind, cap, **params.backend_options(kind, self._param))
            self._backend = backend
            backend.set_faults(self._param("mock_faults"))
        except (HalError, ValueError, TypeError) as exc:
            raise DriverStartupError(f"backend {kind!r} failed to start: {exc}") from None
        config = ControllerConfig(
            max_pressure_kpa=cap,
            n_folds=self._param("n_folds"),
            tip_free_folds=self._param("tip_free_folds"),
            setpoint_timeout_s=self._param("setpoint_timeout_s"),
            tracking_timeout_s=self._param("tracking_timeout_s"),
            motion_timeout_s=self._param("motion_timeout_s"),
        )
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
            result = self._run(_setpoint_command(target, SetpointSource.SERVICE), COMMAND_TIMEOUT_S)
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
        """Wait on the worker's snapshots until the pressure is in the tracking band.

        Ends early, failed, when a fault latches or another source changes the setpoint.
        """
        worker = self._worker
        if worker is None:
            return Result(False, self._refusal)

        def ended(s: Snapshot) -> bool:
            return bool(s.faults) or s.setpoint_kpa != target_kpa or within_band(s, target_kpa)

        t0 = time.monotonic()
        done, snap = worker.wait_for(ended, timeout_s)
        elapsed = time.monotonic() - t0
        self._publish(snap)
        band = tracking_band_kpa(snap.config, target_kpa)
        reading = f"measured {snap.pressure_kpa:.1f} kPa"
        if snap.faults:
            names_ = ", ".join(f.code.value for f in snap.faults)
            return Result(
                False,
                f"setpoint {target_kpa} kPa not reached: fault(s) {names_} latched after "
                f"{elapsed:.2f} s ({reading}; the driver vented)",
            )
        if snap.setpoint_kpa != target_kpa:
            return Result(
                False,
                f"setpoint {target_kpa} kPa not reached: replaced by {snap.setpoint_kpa} kPa "
                f"({snap.setpoint_source.value}) after {elapsed:.2f} s ({reading})",
            )
        if done:
            return Result(
                True,
                f"setpoint {target_kpa} kPa reached in {elapsed:.2f} s "
                f"({reading}, band ±{band:.1f} kPa)",
            )
        return Result(
            False,
            f"setpoint {target_kpa} kPa not reached within settle_timeout_s {timeout_s} s: "
            f"{reading} (band ±{band:.1f} kPa); the setpoint stays applied",
        )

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
            resp.free_folds = snap.free_folds
            resp.locked_folds = snap.config.n_folds - snap.free_folds
        resp.success, resp.message = result.ok, result.message
        return resp

    # -- topics ----------------------------------------------------------------------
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

    def _on_timer(self) -> None:
        worker, backend = self._worker, self._backend
        if worker is None or backend is None:
            return
        snap = worker.snapshot
        msg = FluidPressure(
            fluid_pressure=snap.pressure_kpa * PA_PER_KPA,
            variance=backend.pressure_variance_pa2(),
        )
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self._frame_id
        self._pressure_pub.publish(msg)
        self._publish(snap)
        # The stream, a vent or a fault moved the setpoint: the parameter follows.
        self._sync_parameters()

    def _on_status_timer(self) -> None:
        worker = self._worker
        if worker is not None:
            self._publish(worker.snapshot, status_due=True)
        elif time.monotonic() - self._diag_t >= DIAGNOSTICS_PERIOD_S:
            self._publish_lifecycle()

    def _publish_lifecycle(self) -> None:
        """Diagnostics without a backend (unconfigured, finalized): the lifecycle only."""
        with self._publish_lock:
            self._diag_key, self._diag_t = (), time.monotonic()
            arr = DiagnosticArray(status=[self._lifecycle_diagnostic("none")])
            arr.header.stamp = self.get_clock().now().to_msg()
            self._diag_pub.publish(arr)

    def _lifecycle_diagnostic(self, hardware_id: str) -> Any:
        state = self.lifecycle_state if hasattr(self, "_state_machine") else "unconfigured"
        return lifecycle_status(
            state, self._last_error, self.get_fully_qualified_name(), hardware_id
        )

    def _publish(self, snap: Snapshot, status_due: bool = False) -> None:
        """Publish mode and status when they change (status also when due), diagnostics
        when due or changed."""
        with self._publish_lock:
            worker = self._worker
            if worker is not None:
                snap = worker.snapshot  # the newest, read under the lock: never go back in time
            status = build_status(snap, self.get_clock().now().to_msg())
            key = status_key(status)
            if status_due or key != self._status_key:
                self._status_key = key
                self._status_pub.publish(status)
            if snap.mode.value != self._published_mode:
                self._mode_pub.publish(String(data=snap.mode.value))
                self._published_mode = snap.mode.value
                self.get_logger().info(f"mode: {snap.mode.value} ({snap.free_folds} free folds)")
            for fault in snap.faults:
                if fault not in self._logged_faults:
                    self.get_logger().error(f"fault {fault.code.value}: {fault.cause}")
            self._logged_faults = set(snap.faults)
            key = (
                snap.faults,
                snap.mode,
                snap.activity,
                snap.watchdog_armed,
                snap.last_rejection,
                snap.disabled_reason,
            )
            now = time.monotonic()
            if key != self._diag_key or now - self._diag_t >= DIAGNOSTICS_PERIOD_S:
                self._diag_key, self._diag_t = key, now
                self._diag_pub.publish(self._diagnostics(snap, now))

    def _consumers(self) -> Consumers:
        """Who subscribes to ``pressure`` (the sim, controllers), by node name."""
        infos = self.get_subscriptions_info_by_topic(self._pressure_pub.topic_name)
        nodes = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos})
        self._pressure_subscribers_seen = max(self._pressure_subscribers_seen, len(nodes))
        return Consumers(nodes, self._pressure_subscribers_seen)

    def _diagnostics(self, snap: Snapshot, now: float) -> DiagnosticArray:
        backend = self._backend
        info = (
            BackendInfo(backend.hardware_id(), backend.link_stats())
            if backend
            else BackendInfo("none")
        )
        arr = DiagnosticArray(
            status=[
                self._lifecycle_diagnostic(info.hardware_id),
                *build_statuses(
                    snap, info, self._consumers(), now, self.get_fully_qualified_name()
                ),
            ]
        )
        arr.header.stamp = self.get_clock().now().to_msg()
        return arr


_SUCCESS = TransitionCallbackReturn.SUCCESS
_FAILURE = TransitionCallbackReturn.FAILURE
_ERROR = TransitionCallbackReturn.ERROR


def check_settle_timeout(settle_timeout_s: float) -> str | None:
    """Why a set_pressure ``settle_timeout_s`` would be refused, or None."""
    limit = f"range [0, {MAX_SETTLE_TIMEOUT_S}] s; 0 replies at once"
    if not math.isfinite(settle_timeout_s):
        return f"settle_timeout_s {settle_timeout_s!r} s is not finite ({limit})"
    if settle_timeout_s < 0.0:
        return f"settle_timeout_s {settle_timeout_s!r} s is negative ({limit})"
    if settle_timeout_s > MAX_SETTLE_TIMEOUT_S:
        return (
            f"settle_timeout_s {settle_timeout_s!r} s is above the limit "
            f"{MAX_SETTLE_TIMEOUT_S} s ({limit})"
        )
    return None


def _setpoint_command(value: object, source: SetpointSource) -> Command:
    return lambda c: c.set_setpoint(value, source)


def _reconfigure_command(name: str, value: object) -> Command:
    return lambda c: c.reconfigure(**{name: value})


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
