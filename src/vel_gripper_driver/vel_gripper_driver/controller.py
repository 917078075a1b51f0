"""Pure controller: mode state machine, setpoint limits, watchdog and latched faults.

No ROS and no threads here. One owner (the node's hardware worker) calls the methods; each
returns a :class:`Result` (or ``None`` for a motion that has started and finishes in a later
:meth:`Controller.step`). Backend I/O happens only inside these calls.

Mode switch while pressurised: **refused** with the measured pressure, the setpoint and the
limit in the reason. Moving the clamp under pressure either drops a held object (if the
driver vented on its own) or drags the clamp along a loaded tendon (stall, wear, an
uncontrolled jump of the finger). Only the caller knows whether releasing the object is
safe, so the driver asks for an explicit ``vent`` first.

Faults latch with a code, a cause and a time; any fault vents and aborts the motion in
progress. ``recover`` clears them only after the checks for every latched fault pass
(device self-tests, a valid vented pressure reading, the lock in a known position).

Disabled (the managed node's ``inactive`` state, :meth:`Controller.disable`): the devices
are still read and monitored, but every command that would pressurise or move the lock is
refused with the reason; a zero setpoint, ``vent``, ``recover`` and configuration changes
still run, since each only makes the gripper safer.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Callable

from vel_gripper_common.lock import Lock
from vel_gripper_common.modes import GripperMode
from vel_gripper_driver.hal import (
    Backend,
    CommError,
    DeviceResetError,
    HalError,
    LimitError,
    LockStatus,
    SensorError,
)
from vel_gripper_driver.reset import ResetHandling, RestorePlan
from vel_gripper_driver.state import (
    LOCK_FAULTS,
    Activity,
    ControllerConfig,
    Fault,
    FaultCode,
    Phase,
    Result,
    SetpointSource,
    Snapshot,
    already_locked,
    blocking,
    busy_text,
    check_config,
    check_setpoint,
    lock_text,
    tracking_band_kpa,
)

LOCK_POLL_PERIOD_S = 0.5  # how often an idle lock is polled for diagnostics


class Controller(ResetHandling):
    """The gripper's logic over one backend: its regulator and its tendon lock."""

    def __init__(
        self,
        backend: Backend,
        config: ControllerConfig,
        clock: Callable[[], float] | None = None,
        disabled_reason: str = "",
    ) -> None:
        """``disabled_reason``: start disabled (:meth:`disable`) with that reason."""
        self._backend = backend
        self._reg = backend.regulator
        self._tendon = backend.tendon_lock
        self.config = config
        self._clock = clock or time.monotonic
        self._lock = config.full_lock  # the lock in force
        self._activity = Activity.IDLE
        self._target: Lock | None = None  # the lock a motion in progress goes to
        self._phase: Phase | None = None
        self._phase_t = 0.0
        self._motion_result: Result | None = None
        self._setpoint_kpa = 0.0
        self._source = SetpointSource.NONE
        self._pressure_kpa = math.nan
        self._sensor_failures = 0
        self._faults: dict[FaultCode, Fault] = {}
        self._lock_status: LockStatus | None = None
        self._lock_polled_t = -math.inf
        self._stream_t: float | None = None
        self._track_since: float | None = None
        self._last_rejection = ""
        self._forced_vent_s = -math.inf
        self._relock = False  # a RELEASE phase that continues to MOVE (a new lock position)
        self._vent_pending = False  # a vent the device did not take: resent once it answers
        self._disabled_reason = disabled_reason  # why commands are refused; "" when enabled
        self._restore: RestorePlan | None = None  # after a device reset, until restored
        self._resets = 0  # device resets seen

    # -- read-only views -------------------------------------------------------------
    @property
    def faults(self) -> tuple[Fault, ...]:
        return tuple(self._faults.values())

    @property
    def mode(self) -> GripperMode:
        return self._lock.mode

    @property
    def lock(self) -> Lock:
        return self._lock

    @property
    def activity(self) -> Activity:
        return self._activity

    @property
    def setpoint_kpa(self) -> float:
        return self._setpoint_kpa

    def snapshot(self) -> Snapshot:
        now = self._clock()
        return Snapshot(
            stamp_s=now,
            lock=self._lock,
            activity=self._activity,
            target=self._target,
            setpoint_kpa=self._setpoint_kpa,
            setpoint_source=self._source,
            pressure_kpa=self._pressure_kpa,
            faults=self.faults,
            lock_status=self._lock_status,
            watchdog_armed=self._watchdog_armed(),
            stream_age_s=None if self._stream_t is None else now - self._stream_t,
            last_rejection=self._last_rejection,
            forced_vent_s=self._forced_vent_s,
            config=self.config,
            disabled_reason=self._disabled_reason,
        )

    # -- validation (no side effects) ------------------------------------------------
    def check_config(self, **changes: object) -> str | None:
        """Why a run-time change of ``tip_free_folds``/``setpoint_timeout_s`` would be refused."""
        return check_config(self.snapshot(), **changes)

    def reconfigure(self, **changes: object) -> Result:
        reason = self.check_config(**changes)
        if reason:
            return Result(False, reason)
        self.config = dataclasses.replace(self.config, **changes)  # type: ignore[arg-type]
        return Result(True, "configured")

    # -- commands --------------------------------------------------------------------
    def set_setpoint(
        self, pressure_kpa: object, source: SetpointSource = SetpointSource.PARAM
    ) -> Result:
        """Apply a setpoint from ``source`` (``PARAM``, ``SERVICE`` or ``STREAM``)."""
        reason = check_setpoint(pressure_kpa, self.snapshot())
        if reason:
            self._last_rejection = reason
            return Result(False, reason)
        value = float(pressure_kpa)  # type: ignore[arg-type]
        now = self._clock()
        source = SetpointSource(source)
        if (
            source is SetpointSource.STREAM
            and self._source is not SetpointSource.STREAM
            and value == self._setpoint_kpa
        ):
            # A stream message that only repeats the setpoint a service or the parameter
            # set does not take it back: a streaming client hands over by calling
            # set_pressure while it still streams the same value (no gap for the watchdog
            # to trip in), and a copy that arrives after the call must not re-arm it.
            return Result(True, f"setpoint {value} kPa (kept from {self._source.value})")
        # The state changes once the device took the setpoint: a reset that met it
        # restores the setpoint before it (reset.py), never the refused one.
        if not self._io(lambda: self._reg.set_target_kpa(value), FaultCode.OVERPRESSURE):
            return Result(False, f"setpoint {value} kPa not applied: {self._why_not()}")
        self._stream_t = now if source is SetpointSource.STREAM else None
        if value != self._setpoint_kpa:
            self._track_since = None
        self._setpoint_kpa = value
        self._source = source
        if self._restore:  # a zero during a restore (it refuses others): none re-sent
            self._restore.setpoint_kpa = value
        self._vent_pending = False  # the device took a newer target
        return Result(True, f"setpoint {value} kPa")

    def vent(self, why: str = "vent requested") -> Result:
        """Pressure to 0 now. Always accepted; the message says if the device did not answer."""
        was = self._pressure_kpa
        self._setpoint_kpa = 0.0
        self._source = SetpointSource.VENT
        self._forced_vent_s = self._clock()
        self._stream_t = None
        self._track_since = None
        if self._restore:  # a vent wins over the setpoint a restore would re-send
            self._restore.setpoint_kpa = 0.0
        try:
            self._reg.vent()
            self._vent_pending = False
        except HalError as exc:
            self._vent_pending = True
            self._latch(FaultCode.COMM_LOSS, f"vent command failed: {exc}")
            return Result(
                True, f"{why}: vent command failed ({exc}); the device watchdog vents on its own"
            )
        return Result(True, f"{why}: venting from {was:.1f} kPa")

    def disable(self, reason: str) -> Result:
        """Refuse commands from now on, saying ``reason``, and vent.

        A lock motion already under way finishes (it runs vented); the lock stays where
        it ends, since moving it is itself a command.
        """
        self._disabled_reason = reason
        return self.vent(f"disabled ({reason})")

    def enable(self) -> Result:
        """Accept commands again (the gripper stays vented until one comes)."""
        self._disabled_reason = ""
        return Result(True, "enabled: accepting setpoints and commands")

    def request_mode(self, tip: bool) -> Result | None:
        """Start a switch to the tip preset (True) or full mode (False).

        Returns a Result at once if the request is refused or already satisfied, else None;
        the outcome then comes from :meth:`take_motion_result`.
        """
        target = self.config.tip_lock if tip else self.config.full_lock
        return self._request_lock(target, f"switch to {target.mode.value} mode")

    def request_effective_length(self, free_folds: object) -> Result | None:
        """Start locking the tendon so that the last ``free_folds`` folds bend.

        ``n_folds`` free is full mode; fewer lock the rest (:class:`Lock`). From another
        lock position the clamp opens, the stepper moves and the clamp closes again. The
        tip preset ``tip_free_folds`` is not changed. Returns a Result at once if refused
        or already there, else None (the outcome comes from :meth:`take_motion_result`).
        """
        n = self.config.n_folds
        reason = Lock.check(n, free_folds, "free_folds")
        if reason:
            return Result(
                False, f"{reason} ({n}: full mode; fewer: the tendon holds the rest straight)"
            )
        target = Lock.from_free(n, free_folds)  # type: ignore[arg-type]  # checked above
        if target.mode is GripperMode.FULL:
            return self.request_mode(False)
        return self._request_lock(target, f"lock at {target.describe()}")

    def _request_lock(self, target: Lock, what: str) -> Result | None:
        same = already_locked(target, self.snapshot())
        if same:
            return same
        refusal = self._motion_refusal(what)
        if refusal:
            return refusal
        self._activity = Activity.SWITCHING
        self._target = target
        if target.mode is GripperMode.FULL:
            self._start_phase(Phase.RELEASE, self._tendon.release)
        elif self._lock.mode is GripperMode.TIP:  # from one lock position to another
            self._relock = True
            self._start_phase(Phase.RELEASE, self._tendon.release)
        else:
            self._start_phase(Phase.MOVE, lambda: self._tendon.lock(target.locked_folds))
        return None

    def home(self, allow_disabled: bool = False) -> Result | None:
        """Start homing the lock (allowed with latched faults: it is a recovery step;
        ``allow_disabled``: the node's own homing while it configures)."""
        refusal = self._motion_refusal(
            "home the tendon lock", allow_faults=True, allow_disabled=allow_disabled
        )
        if refusal:
            return refusal
        self._activity = Activity.HOMING
        self._target = self.config.full_lock
        self._start_phase(Phase.HOME, self._tendon.home)
        return None

    def take_motion_result(self) -> Result | None:
        """The outcome of the last motion once it has finished (returned once)."""
        result, self._motion_result = self._motion_result, None
        return result

    def recover(self) -> Result:
        """Clear all latched faults if the cause of every one of them is gone."""
        if not self._faults:
            return Result(True, "no latched faults")
        if self._activity is not Activity.IDLE:
            return Result(False, f"recover refused: busy {self._busy_text()}")
        names = self._fault_names()
        if not blocking(self.faults):  # warnings only: nothing to check
            self._faults.clear()
            return Result(True, f"cleared {names}")
        try:
            problems = list(self._backend.self_test().problems)  # one TEST on serial
            pressure = self._reg.read_pressure_kpa()
            status = self._tendon.status()
        except DeviceResetError as exc:
            self._device_reset(exc)
            return Result(False, f"recover refused ({names}): {exc}")
        except HalError as exc:
            return Result(False, f"recover refused ({names}): device check failed: {exc}")
        if not math.isfinite(pressure):
            problems.append(f"pressure reading {pressure!r} is not valid")
        elif pressure > self.config.mode_switch_max_kpa:
            problems.append(
                f"pressure {pressure:.1f} kPa has not vented below "
                f"{self.config.mode_switch_max_kpa} kPa"
            )
        drift = abs(status.position_mm - status.encoder_mm)
        if drift > self.config.position_tolerance_mm or not status.homed:
            problems.append(
                f"lock position unknown (encoder off by {drift:.2f} mm or not homed); "
                "call home_tendon"
            )
        if status.stalled:
            problems.append("stepper reports a stall")
        if problems:
            return Result(False, f"recover refused ({names}): {'; '.join(problems)}")
        self._faults.clear()
        self._sensor_failures = 0
        self._pressure_kpa = pressure
        self._lock_status = status
        return Result(True, f"recovered from {names}")

    # -- periodic update -------------------------------------------------------------
    def step(self) -> Snapshot:
        """Read the devices, run the watchdog and fault checks, advance any motion."""
        now = self._clock()
        if self._read_pressure() and self._vent_pending:
            with contextlib.suppress(HalError):
                self._reg.vent()
                self._vent_pending = False
        self._check_watchdog(now)
        self._check_pressure(now)
        if self._activity is not Activity.IDLE or now - self._lock_polled_t > LOCK_POLL_PERIOD_S:
            status = self._poll_lock(now)
            if status is not None and self._activity is not Activity.IDLE:
                self._advance_motion(now, status)
            elif status is not None and self._lock.locked_folds and not status.engaged:
                # The clamp once opened by itself while idle in tip mode, and the
                # driver kept reporting tip at OK. The lock's safe state is open: latch it.
                self._latch(
                    FaultCode.LOCK_FAILURE,
                    "the tendon clamp opened by itself in tip mode (lock status engaged=False)",
                )
        return self.snapshot()

    # -- internals -------------------------------------------------------------------
    def _io(
        self, action: Callable[[], object], refused: FaultCode = FaultCode.LOCK_FAILURE
    ) -> bool:
        """Run one backend call; latch a fault (and vent) if it fails.

        ``refused`` is the fault for a command the device refuses (LimitError).
        """
        try:
            action()
        except DeviceResetError as exc:
            self._device_reset(exc)
            return False
        except CommError as exc:
            self._latch(FaultCode.COMM_LOSS, str(exc))
            return False
        except LimitError as exc:
            self._latch(refused, f"device refused a command: {exc}")
            return False
        except HalError as exc:
            self._latch(FaultCode.COMM_LOSS, f"device error: {exc}")
            return False
        return True

    def _latch(self, code: FaultCode, cause: str) -> None:
        if code not in self._faults:
            self._faults[code] = Fault(code, cause, self._clock())
        if self._activity is not Activity.IDLE or code in LOCK_FAULTS:
            # The lock's safe state is open (full mode): never leave a half-done clamp.
            with contextlib.suppress(HalError):
                self._tendon.release()
                self._lock = self.config.full_lock
        if self._activity is not Activity.IDLE:
            self._finish_motion(Result(False, f"aborted by fault {code.value}: {cause}"))
        self._setpoint_kpa = 0.0
        self._source = SetpointSource.FAULT
        self._forced_vent_s = self._clock()
        self._stream_t = None
        self._track_since = None
        # If this fails the fault is already latched; step() resends the vent as soon as the
        # device answers again (until then the device's own watchdog vents).
        self._vent_pending = True
        with contextlib.suppress(HalError):
            self._reg.vent()
            self._vent_pending = False

    def _fault_names(self) -> str:
        return ", ".join(f.value for f in self._faults) or "none"

    def _busy_text(self) -> str:
        return busy_text(self._activity, None if self._target is None else self._target.mode)

    def _lock_text(self, word: str) -> str:
        return lock_text(word, self._lock, self.config)

    def _motion_refusal(
        self, what: str, allow_faults: bool = False, allow_disabled: bool = False
    ) -> Result | None:
        if self._disabled_reason and not allow_disabled:
            return Result(False, f"{what} refused: {self._disabled_reason}")
        if blocking(self.faults) and not allow_faults:
            return Result(
                False, f"{what} refused: latched fault(s) {self._fault_names()}; recover first"
            )
        if self._activity is not Activity.IDLE:
            return Result(False, f"{what} refused: busy {self._busy_text()}")
        pressure, setpoint = self._pressure_kpa, self._setpoint_kpa
        limit = self.config.mode_switch_max_kpa
        if not math.isfinite(pressure):
            return Result(False, f"{what} refused: pressure unknown (reading {pressure!r} kPa)")
        if setpoint > limit or pressure > limit:
            return Result(
                False,
                f"{what} refused: pressurised (measured {pressure:.1f} kPa, setpoint "
                f"{setpoint:.1f} kPa, limit {limit} kPa); call vent first, since moving the "
                "lock under pressure drops a held object or drags the clamp on a loaded tendon",
            )
        return None

    def _start_phase(self, phase: Phase, action: Callable[[], object]) -> None:
        self._phase = phase
        self._phase_t = self._clock()
        self._io(action)

    def _finish_motion(self, result: Result) -> None:
        restoring = self._activity is Activity.RESTORING
        self._relock = False
        self._activity = Activity.IDLE
        self._target = None
        self._phase = None
        if restoring:  # no client waits on a restore's motions
            self._restore_next(result)
        else:
            self._motion_result = result

    def _poll_lock(self, now: float) -> LockStatus | None:
        try:
            status = self._tendon.status()
        except DeviceResetError as exc:
            self._device_reset(exc)
            return None
        except HalError as exc:
            self._latch(FaultCode.COMM_LOSS, f"lock status failed: {exc}")
            return None
        self._lock_status = status
        self._lock_polled_t = now
        return status

    def _advance_motion(self, now: float, status: LockStatus) -> None:  # noqa: PLR0912
        cfg = self.config
        phase = self._phase.value if self._phase else "motion"
        if status.stalled:
            self._latch(FaultCode.STEPPER_STALL, f"stepper stalled during {phase}")
            return
        elapsed = now - self._phase_t
        if status.moving:
            if elapsed > cfg.motion_timeout_s:
                self._latch(
                    FaultCode.STEPPER_STALL,
                    f"{phase} did not finish within {cfg.motion_timeout_s} s",
                )
            return
        if self._phase is Phase.HOME and not status.homed:
            if elapsed > cfg.motion_timeout_s:
                self._latch(FaultCode.STEPPER_STALL, "homing never reached the home switch")
            return
        drift = abs(status.position_mm - status.encoder_mm)
        if drift > cfg.position_tolerance_mm:
            self._latch(
                FaultCode.MISSED_STEPS,
                f"encoder {status.encoder_mm:.2f} mm vs commanded {status.position_mm:.2f} mm "
                f"after {phase} (tolerance {cfg.position_tolerance_mm} mm)",
            )
            return
        if self._phase is Phase.MOVE:
            self._start_phase(Phase.ENGAGE, self._tendon.engage)
        elif self._phase is Phase.ENGAGE:
            if not status.engaged:
                self._latch(FaultCode.LOCK_FAILURE, "clamp did not close on the tendon")
                return
            self._lock = self._target or self.config.tip_lock
            self._finish_motion(Result(True, self._lock_text("now")))
        elif self._phase is Phase.RELEASE:
            if status.engaged:
                self._latch(FaultCode.LOCK_FAILURE, "clamp did not open")
                return
            self._lock = self.config.full_lock
            if self._relock and self._target is not None:  # on to the new lock position
                self._relock = False
                locked = self._target.locked_folds
                self._start_phase(Phase.MOVE, lambda: self._tendon.lock(locked))
                return
            self._finish_motion(Result(True, self._lock_text("now")))
        elif self._phase is Phase.HOME:
            self._lock = self.config.full_lock
            self._finish_motion(Result(True, self._lock_text("homed; now")))

    def _read_pressure(self) -> bool:
        """Read the pressure; True if the device answered (even with a NaN reading)."""
        try:
            value = self._reg.read_pressure_kpa()
        except SensorError as exc:
            self._pressure_kpa = math.nan
            self._sensor_failures += 1
            if self._sensor_failures >= self.config.sensor_fail_limit:
                self._latch(
                    FaultCode.SENSOR, f"{self._sensor_failures} reads failed in a row: {exc}"
                )
            return True
        except HalError as exc:
            self._pressure_kpa = math.nan
            self._latch(FaultCode.COMM_LOSS, str(exc))
            return False
        self._pressure_kpa = value
        if not math.isfinite(value):
            self._latch(FaultCode.SENSOR, f"pressure reading {value!r} is not finite")
            return True
        self._sensor_failures = 0
        return True

    def _watchdog_armed(self) -> bool:
        return (
            self._stream_t is not None
            and self._setpoint_kpa > 0.0
            and self.config.setpoint_timeout_s > 0.0
        )

    def _check_watchdog(self, now: float) -> None:
        if self._watchdog_armed() and self._stream_t is not None:
            age = now - self._stream_t
            if age > self.config.setpoint_timeout_s:
                self._latch(
                    FaultCode.WATCHDOG,
                    f"no pressure_setpoint for {age:.2f} s "
                    f"(setpoint_timeout_s {self.config.setpoint_timeout_s} s)",
                )

    def _check_pressure(self, now: float) -> None:
        pressure, cfg = self._pressure_kpa, self.config
        if not math.isfinite(pressure):
            return
        limit = cfg.max_pressure_kpa + cfg.overpressure_margin_kpa
        if pressure > limit:
            self._latch(
                FaultCode.OVERPRESSURE, f"pressure {pressure:.1f} kPa above {limit:.1f} kPa"
            )
            return
        if blocking(self.faults):
            return
        error = pressure - self._setpoint_kpa
        if abs(error) <= tracking_band_kpa(cfg, self._setpoint_kpa):
            self._track_since = None
            return
        if self._track_since is None:
            self._track_since = now
        elif now - self._track_since > cfg.tracking_timeout_s:
            hint = "leak or low supply" if error < 0 else "stuck valve, cannot vent"
            self._latch(
                FaultCode.TRACKING,
                f"pressure {pressure:.1f} kPa vs setpoint {self._setpoint_kpa:.1f} kPa for "
                f"more than {cfg.tracking_timeout_s} s ({hint})",
            )
