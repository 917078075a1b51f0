"""The driver node: a thin rclpy layer over the controller and its hardware worker.

ROS API (DESIGN.md): services ``set_tip_mode`` (SetBool), ``vent``, ``home_tendon`` and
``recover`` (Trigger); parameter ``pressure_kpa`` (the setpoint) and configuration
parameters; ``pressure_setpoint`` (Float64, kPa) in; ``pressure`` (FluidPressure, Pa),
``mode`` (String, transient local) and ``/diagnostics`` out.

All backend I/O runs on the worker thread. Service callbacks (a reentrant group that
:class:`DriverExecutor` runs on pool threads) wait for the worker with a timeout; parameter,
timer and topic callbacks run inline and never wait.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import fields
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    SetParametersResult,
)
from rclpy.callback_groups import CallbackGroup, ReentrantCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import (
    ConditionReachedException,
    Executor,
    ExternalShutdownException,
    ShutdownException,
    TimeoutException,
    TimeoutObject,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool, Trigger

from vel_gripper_common.parameters import descriptor
from vel_gripper_driver.controller import (
    LOCK_FAULTS,
    REGULATOR_FAULTS,
    Controller,
    ControllerConfig,
    Fault,
    FaultCode,
    Result,
    Snapshot,
    already_in_mode,
    check_config,
    check_setpoint,
)
from vel_gripper_driver.hal import BACKENDS, Backend, HalError, make_backend
from vel_gripper_driver.protocol import FULL_SCALE_KPA
from vel_gripper_driver.runtime import Command, HardwareWorker
from vel_gripper_driver.serial_backend import SerialBackend, SerialConfig
from vel_gripper_driver.sim import SimBackend, SimConfig, parse_faults

NODE_NAME = "driver"
DEFAULT_NAMESPACE = "/vel_gripper"
COMMAND_TIMEOUT_S = 3.0  # vent, recover (self-tests: a few serial round trips, with retries)
STARTUP_TIMEOUT_S = 30.0  # connect, vent and home the lock
DIAGNOSTICS_PERIOD_S = 0.5  # plus an immediate message on any state change
WORKER_STALE_S = 2.0  # > worst-case step: a few serial calls x (1 + retries) x reply timeout
EXECUTOR_THREADS = 4
LOG_THROTTLE_S = 1.0
FRAME_ID = "vel_gripper_regulator"

# The mechanism (read-only `lock.<field>`, both backends), then backend options exposed as
# read-only parameters `sim.<field>` / `serial.<field>`.
MECHANISM_FIELDS = [f for f in fields(SimConfig) if f.name in ("steps_per_mm", "fold_pitch_mm")]
SIM_FIELDS = [
    f for f in fields(SimConfig) if f not in MECHANISM_FIELDS and f.name != "max_pressure_kpa"
]
SERIAL_OPTIONS = ("baudrate", "reply_timeout_s", "retries", "reconnect_interval_s")
SERIAL_FIELDS = [f for f in fields(SerialConfig) if f.name in SERIAL_OPTIONS]


class DriverExecutor(Executor):
    """Runs callbacks inline, like SingleThreadedExecutor, except those of ``offload``.

    Callbacks in the ``offload`` group (the services that wait for the hardware worker) go to a
    small thread pool, so a mode switch never stalls the pressure topic or parameter sets. This
    keeps the fast paths at single-threaded latency: a stock MultiThreadedExecutor hands every
    callback to a pool thread, which measured about 2x slower for SetParameters here.
    """

    def __init__(
        self, offload: CallbackGroup, threads: int = EXECUTOR_THREADS, **kwargs: Any
    ) -> None:
        super().__init__(**kwargs)
        self._offload = offload
        self._pool = ThreadPoolExecutor(threads, thread_name_prefix="driver_service")
        self._offloaded: list[Any] = []

    def _spin_once_impl(
        self, timeout_sec: float | TimeoutObject | None = None, wait_condition: Any = lambda: False
    ) -> None:
        try:
            ready: tuple[Any, Any, Any] = self.wait_for_ready_callbacks(
                timeout_sec, None, wait_condition
            )
        except (ShutdownException, TimeoutException, ConditionReachedException):
            return
        handler, entity = ready[0], ready[1]
        if getattr(entity, "callback_group", None) is self._offload:
            self._pool.submit(handler)
            self._offloaded.append(handler)
        else:
            handler()
            handler.result()  # raise any exception from the callback
        for task in [t for t in self._offloaded if t.done()]:
            self._offloaded.remove(task)
            task.result()

    def spin_once(self, timeout_sec: float | None = None) -> None:
        self._spin_once_impl(timeout_sec)

    def spin_once_until_future_complete(
        self, future: Any, timeout_sec: float | TimeoutObject | None = None
    ) -> None:
        future.add_done_callback(lambda _f: self.wake())
        self._spin_once_impl(timeout_sec, future.done)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        done = super().shutdown(timeout_sec)
        self._pool.shutdown(wait=False, cancel_futures=True)
        return done


def _setpoint_command(value: object, source: str) -> Command:
    return lambda c: c.set_setpoint(value, source)


def _reconfigure_command(name: str, value: object) -> Command:
    return lambda c: c.reconfigure(**{name: value})


class DriverStartupError(RuntimeError):
    """The backend could not be brought up; the message says why."""


class DriverNode(Node):
    """The ``driver`` node. Raises DriverStartupError if the backend cannot start."""

    def __init__(self, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("namespace", DEFAULT_NAMESPACE)
        super().__init__(NODE_NAME, **node_kwargs)
        self._worker: HardwareWorker | None = None
        self._backend: Backend | None = None
        self._publish_lock = threading.Lock()
        self._published_mode = ""
        self._diag_key: tuple[object, ...] = ()
        self._diag_t = -math.inf
        self._pressure_param_s = -math.inf  # when pressure_kpa was last applied
        self._logged_faults: set[Fault] = set()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)
        try:
            self._declare_parameters()
        except ParameterException as exc:
            raise DriverStartupError(f"invalid parameter: {exc}") from None
        try:
            self._start_hardware()
        except DriverStartupError:
            self.shutdown_hardware()
            raise

        services = self.service_group = ReentrantCallbackGroup()
        self.create_service(SetBool, "set_tip_mode", self._on_set_tip_mode, callback_group=services)
        self.create_service(Trigger, "vent", self._on_vent, callback_group=services)
        self.create_service(Trigger, "home_tendon", self._on_home, callback_group=services)
        self.create_service(Trigger, "recover", self._on_recover, callback_group=services)
        latched = QoSProfile(
            depth=1,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
            reliability=ReliabilityPolicy.RELIABLE,
        )
        self._pressure_pub = self.create_publisher(
            FluidPressure, "pressure", qos_profile_sensor_data
        )
        self._mode_pub = self.create_publisher(String, "mode", latched)
        self._pressure_subscribers_seen = 0
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(
            Float64,
            "pressure_setpoint",
            self._on_setpoint,
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
        )
        self._timer = self.create_timer(1.0 / self._param("publish_rate_hz"), self._on_timer)
        self._publish(self._snapshot)
        self.get_logger().info(
            f"ready: backend {self._backend.hardware_id() if self._backend else '?'}, "
            f"{self._snapshot.mode.value} mode, cap {self._param('max_pressure_kpa')} kPa"
        )

    # -- parameters ------------------------------------------------------------------
    def _declare_parameters(self) -> None:
        d = self.declare_parameter
        d(
            "max_pressure_kpa",
            130.0,
            descriptor(
                "hard pressure cap in kPa, enforced in the node, the controller and the HAL",
                read_only=True,
                float_range=(1.0, FULL_SCALE_KPA),
            ),
        )
        cap = self._param("max_pressure_kpa")
        d(
            "n_folds",
            10,
            descriptor(
                "folds per finger (the model's default geometry)", read_only=True, int_range=(2, 30)
            ),
        )
        d(
            "tip_free_folds",
            3,
            descriptor(
                "folds left free in tip mode (the paper locks at the third-last)", int_range=(1, 29)
            ),
        )
        d(
            "pressure_kpa",
            0.0,
            descriptor(
                "pressure setpoint in kPa; the driver always starts vented", float_range=(0.0, cap)
            ),
        )
        d(
            "backend",
            "sim",
            descriptor(f"hardware backend: {' | '.join(BACKENDS)}", read_only=True),
        )
        d(
            "serial_port",
            "/dev/ttyACM0",
            descriptor("serial device of the VELG controller", read_only=True),
        )
        d(
            "publish_rate_hz",
            50.0,
            descriptor("rate of the pressure topic in Hz", float_range=(1.0, 500.0)),
        )
        d(
            "control_rate_hz",
            100.0,
            descriptor(
                "rate of the hardware loop in Hz", read_only=True, float_range=(1.0, 1000.0)
            ),
        )
        d(
            "setpoint_timeout_s",
            0.5,
            descriptor(
                "pressure_setpoint stream watchdog in s (0 disables)", float_range=(0.0, 60.0)
            ),
        )
        d(
            "tracking_timeout_s",
            1.5,
            descriptor(
                "how long pressure may miss its setpoint before a tracking fault, s",
                read_only=True,
                float_range=(0.05, 60.0),
            ),
        )
        d(
            "motion_timeout_s",
            5.0,
            descriptor(
                "time limit for each lock motion phase in s",
                read_only=True,
                float_range=(0.1, 120.0),
            ),
        )
        d(
            "sim_faults",
            "none",
            descriptor(
                "sim fault injection: none or a comma list of "
                "leak, stuck_valve, sensor_dropout, sensor_nan, stepper_stall, "
                "missed_steps, lock_failure, comm_loss"
            ),
        )
        for f in MECHANISM_FIELDS:
            d(f"lock.{f.name}", f.default, descriptor(f"tendon lock: {f.name}", read_only=True))
        for f in SIM_FIELDS:
            d(f"sim.{f.name}", f.default, descriptor(f"sim backend: {f.name}", read_only=True))
        for f in SERIAL_FIELDS:
            d(
                f"serial.{f.name}",
                f.default,
                descriptor(f"serial backend: {f.name}", read_only=True),
            )

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate only; nothing changes here."""
        for prm in params:
            reason = self._check_parameter(prm.name, prm.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _check_parameter(self, name: str, value: Any) -> str | None:
        worker = self._worker
        if name == "pressure_kpa":
            return check_setpoint(value, worker.snapshot) if worker else None
        if name in ("tip_free_folds", "setpoint_timeout_s") and worker:
            return check_config(worker.snapshot, **{name: value})
        if name == "tip_free_folds" and not value < self._param("n_folds"):
            return f"tip_free_folds {value} must be below n_folds {self._param('n_folds')}"
        if name == "backend" and value not in BACKENDS:
            return f"backend {value!r} is not one of {', '.join(BACKENDS)}"
        if name == "sim_faults":
            return self._check_faults(value)
        if name.startswith(("sim.", "lock.", "serial.")):
            config = SerialConfig if name.startswith("serial.") else SimConfig
            try:
                config(**{name.partition(".")[2]: value})
            except (TypeError, ValueError) as exc:
                return f"{name} {value!r}: {exc}"
        return None

    def _check_faults(self, value: str) -> str | None:
        try:
            faults = parse_faults(value)
        except ValueError as exc:
            return f"sim_faults {value!r}: {exc}"
        if faults and self.has_parameter("backend") and self._param("backend") != "sim":
            return f"sim_faults {value!r} needs backend sim (backend is {self._param('backend')})"
        return None

    def _post_set_parameters(self, params: list[Parameter]) -> None:
        """Apply validated values (only once the hardware runs; start-up applies the rest)."""
        worker = self._worker
        if worker is None:
            return
        for prm in params:
            value = prm.value
            if prm.name == "pressure_kpa":
                self._pressure_param_s = time.monotonic()
                worker.submit(_setpoint_command(value, "param"))
            elif prm.name in ("tip_free_folds", "setpoint_timeout_s"):
                worker.submit(_reconfigure_command(prm.name, value))
            elif prm.name == "publish_rate_hz":
                self._timer.timer_period_ns = int(1e9 / value)
                self._timer.reset()
            elif prm.name == "sim_faults" and isinstance(self._backend, SimBackend):
                self._backend.device.set_faults(parse_faults(value))

    # -- start-up and shutdown -------------------------------------------------------
    def _start_hardware(self) -> None:
        kind = self._param("backend")
        cap = self._param("max_pressure_kpa")
        options = {f.name: self._param(f"lock.{f.name}") for f in MECHANISM_FIELDS}
        try:
            if kind == "sim":
                options.update({f.name: self._param(f"sim.{f.name}") for f in SIM_FIELDS})
                backend = make_backend("sim", cap, **options)
                assert isinstance(backend, SimBackend)
                backend.device.set_faults(parse_faults(self._param("sim_faults")))
            else:
                options.update({f.name: self._param(f"serial.{f.name}") for f in SERIAL_FIELDS})
                backend = make_backend("serial", cap, port=self._param("serial_port"), **options)
        except (HalError, ValueError, TypeError) as exc:
            raise DriverStartupError(f"backend {kind!r} failed to start: {exc}") from None
        self._backend = backend
        config = ControllerConfig(
            max_pressure_kpa=cap,
            n_folds=self._param("n_folds"),
            tip_free_folds=self._param("tip_free_folds"),
            setpoint_timeout_s=self._param("setpoint_timeout_s"),
            tracking_timeout_s=self._param("tracking_timeout_s"),
            motion_timeout_s=self._param("motion_timeout_s"),
        )
        controller = Controller(backend.regulator, backend.lock, config)
        self._worker = HardwareWorker(controller, 1.0 / self._param("control_rate_hz"))
        self._worker.start()
        if self._param("pressure_kpa") != 0.0:
            self.get_logger().warning("pressure_kpa from start-up ignored: starting vented")
            self.set_parameters([Parameter("pressure_kpa", value=0.0)])
        self._worker.call(lambda c: c.vent("start-up"), COMMAND_TIMEOUT_S)
        result = self._worker.call(lambda c: c.home(), STARTUP_TIMEOUT_S)
        if not result.ok:
            raise DriverStartupError(
                f"backend {kind!r}: homing the tendon lock failed: {result.message}"
            )

    def shutdown_hardware(self) -> Result | None:
        """Vent, stop the worker and release the backend (idempotent)."""
        worker, self._worker = self._worker, None
        result = worker.stop(final=lambda c: c.vent("shutdown")) if worker else None
        if self._backend is not None:
            self._backend.close()
            self._backend = None
        return result

    def destroy_node(self) -> None:
        self.shutdown_hardware()
        super().destroy_node()

    @property
    def _snapshot(self) -> Snapshot:
        assert self._worker is not None
        return self._worker.snapshot

    @property
    def backend(self) -> Backend | None:
        """The running backend (tests reach the sim device through it)."""
        return self._backend

    # -- services --------------------------------------------------------------------
    def _motion_timeout(self) -> float:
        return 3 * self._param("motion_timeout_s") + COMMAND_TIMEOUT_S

    def _run(self, command: Any, timeout_s: float) -> Result:
        worker = self._worker
        if worker is None:
            return Result(False, "driver is shutting down")
        result = worker.call(command, timeout_s)
        self._publish(worker.snapshot)
        return result

    def _on_set_tip_mode(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        tip = bool(req.data)
        worker = self._worker
        # No motion needed: answer from the snapshot, without a round trip to the worker.
        result = (already_in_mode(tip, worker.snapshot) if worker else None) or self._run(
            lambda c: c.request_mode(tip), self._motion_timeout()
        )
        resp.success, resp.message = result.ok, result.message
        return resp

    def _on_vent(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        result = self._run(lambda c: c.vent(), COMMAND_TIMEOUT_S)
        resp.success, resp.message = result.ok, result.message
        return resp

    def _on_home(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        result = self._run(lambda c: c.home(), self._motion_timeout())
        resp.success, resp.message = result.ok, result.message
        return resp

    def _on_recover(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        result = self._run(lambda c: c.recover(), COMMAND_TIMEOUT_S)
        resp.success, resp.message = result.ok, result.message
        if result.ok:
            self.get_logger().info(result.message)
        return resp

    # -- topics ----------------------------------------------------------------------
    def _on_setpoint(self, msg: Float64) -> None:
        worker = self._worker
        if worker is None:
            return
        reason = check_setpoint(msg.data, worker.snapshot)
        if reason:
            self.get_logger().warning(
                f"pressure_setpoint rejected: {reason}", throttle_duration_sec=LOG_THROTTLE_S
            )
        # The controller validates again and records the rejection for diagnostics.
        worker.submit(_setpoint_command(msg.data, "stream"))

    def _on_timer(self) -> None:
        worker = self._worker
        if worker is None:
            return
        snap = worker.snapshot
        msg = FluidPressure(fluid_pressure=snap.pressure_kpa * 1000.0, variance=self._variance())
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = FRAME_ID
        self._pressure_pub.publish(msg)
        self._publish(snap)
        # Keep the parameter honest when a vent or fault forced the setpoint to 0 after the
        # parameter was last set (both times are time.monotonic, the controller's clock).
        if snap.forced_vent_s > self._pressure_param_s and self._param("pressure_kpa") != 0.0:
            self.set_parameters([Parameter("pressure_kpa", value=0.0)])

    def _variance(self) -> float:
        """Pressure variance in Pa² (0 = unknown), from the sim's noise if there is one."""
        if isinstance(self._backend, SimBackend):
            return (self._backend.device.config.noise_kpa * 1000.0) ** 2
        return 0.0

    def _publish(self, snap: Snapshot) -> None:
        """Publish the mode when it changes and diagnostics when due or changed."""
        with self._publish_lock:
            if snap.mode.value != self._published_mode:
                self._mode_pub.publish(String(data=snap.mode.value))
                self._published_mode = snap.mode.value
                self.get_logger().info(f"mode: {snap.mode.value} ({snap.free_folds} free folds)")
            key = (snap.faults, snap.mode, snap.activity, snap.watchdog_armed, snap.last_rejection)
            now = time.monotonic()
            for fault in snap.faults:
                if fault not in self._logged_faults:
                    self.get_logger().error(f"fault {fault.code.value}: {fault.cause}")
            self._logged_faults = set(snap.faults)
            if key != self._diag_key or now - self._diag_t >= DIAGNOSTICS_PERIOD_S:
                self._diag_key, self._diag_t = key, now
                self._diag_pub.publish(self._diagnostics(snap))

    def _consumers_status(self, hardware_id: str) -> DiagnosticStatus:
        """Who subscribes to ``pressure`` (the sim, controllers); WARN once all have gone.

        No subscriber since start-up is normal (nothing asked yet); losing all of
        them is worth telling, and it clears when one comes back. The node names
        show which consumer left (e.g. a crashed sim).
        """
        infos = self.get_subscriptions_info_by_topic(self._pressure_pub.topic_name)
        nodes = sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos})
        self._pressure_subscribers_seen = max(self._pressure_subscribers_seen, len(nodes))
        lost = not nodes and self._pressure_subscribers_seen > 0
        return DiagnosticStatus(
            level=DiagnosticStatus.WARN if lost else DiagnosticStatus.OK,
            name=f"{self.get_name()}: consumers",
            message="every subscriber of pressure went away"
            if lost
            else f"{len(nodes)} on pressure",
            hardware_id=hardware_id,
            values=[
                KeyValue(key="pressure_subscribers", value=str(len(nodes))),
                KeyValue(key="subscriber_nodes", value=", ".join(nodes) or "none"),
            ],
        )

    def _diagnostics(self, snap: Snapshot) -> DiagnosticArray:
        hw = self._backend.hardware_id() if self._backend else "none"
        codes = {f.code for f in snap.faults}
        prefix = self.get_name()

        def status(name: str, relevant: frozenset[FaultCode], ok: str, values: dict[str, Any]):
            hit = [f for f in snap.faults if f.code in relevant]
            level = DiagnosticStatus.ERROR if hit else DiagnosticStatus.OK
            message = "; ".join(f"{f.code.value}: {f.cause}" for f in hit) or ok
            return DiagnosticStatus(
                level=level,
                name=f"{prefix}: {name}",
                message=message,
                hardware_id=hw,
                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
            )

        lock = snap.lock
        lock_values: dict[str, Any] = {
            "mode": snap.mode.value,
            "activity": snap.activity.value,
            "free_folds": snap.free_folds,
        }
        if lock:
            lock_values.update(
                homed=lock.homed,
                engaged=lock.engaged,
                position_mm=f"{lock.position_mm:.3f}",
                encoder_mm=f"{lock.encoder_mm:.3f}",
            )
        statuses = [
            status(
                "regulator",
                REGULATOR_FAULTS,
                "ok",
                {
                    "pressure_kpa": f"{snap.pressure_kpa:.2f}",
                    "setpoint_kpa": f"{snap.setpoint_kpa:.2f}",
                    "setpoint_source": snap.setpoint_source,
                    "max_pressure_kpa": snap.config.max_pressure_kpa,
                },
            ),
            status(
                "tendon lock",
                LOCK_FAULTS,
                f"{snap.mode.value} mode, {snap.activity.value}",
                lock_values,
            ),
            status(
                "setpoint watchdog",
                frozenset({FaultCode.WATCHDOG}),
                "armed" if snap.watchdog_armed else "idle",
                {
                    "armed": snap.watchdog_armed,
                    "stream_age_s": "none"
                    if snap.stream_age_s is None
                    else f"{snap.stream_age_s:.3f}",
                    "setpoint_timeout_s": snap.config.setpoint_timeout_s,
                },
            ),
        ]
        fault_values = {
            f.code.value: f"{f.cause} (latched {snap.stamp_s - f.stamp_s:.1f} s ago)"
            for f in snap.faults
        }
        fault_values["last_rejection"] = snap.last_rejection or "none"
        if isinstance(self._backend, SerialBackend):
            fault_values.update({k: str(v) for k, v in self._backend.link.stats.items()})
        statuses.append(status("faults", frozenset(codes), "no latched faults", fault_values))
        statuses.append(self._consumers_status(hw))
        # A hung hardware loop (a blocked port, a bug) must not look healthy.
        age_s = time.monotonic() - snap.stamp_s
        if age_s > WORKER_STALE_S:
            statuses[0].level = DiagnosticStatus.ERROR
            statuses[0].message = f"hardware loop stalled: no update for {age_s:.1f} s"
        arr = DiagnosticArray(status=statuses)
        arr.header.stamp = self.get_clock().now().to_msg()
        return arr


def _interrupt(_signum: int, _frame: object) -> None:
    raise KeyboardInterrupt


def main(args: list[str] | None = None) -> int:
    """Entry point of ``python -m vel_gripper_driver`` and ``ros2 run vel_gripper_driver driver``.

    Runs until SIGINT or SIGTERM, then vents, logs and returns 0; a start-up failure is
    logged and returns 1.
    """
    # Own signal handling, so the context (and /rosout) still works while we vent.
    rclpy.init(
        args=args if args is not None else sys.argv,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    node: DriverNode | None = None
    code = 0
    try:
        # Hold signals until node and executor exist, so a signal during start-up still vents.
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
        try:
            node = DriverNode()
            executor = DriverExecutor(node.service_group)
            executor.add_node(node)
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
        executor.spin()
    except DriverStartupError as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(str(exc))
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            result = node.shutdown_hardware()
            node.get_logger().info(
                f"shutting down: {result.message if result else 'vent not confirmed'}"
            )
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
