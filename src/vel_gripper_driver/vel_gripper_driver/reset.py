"""A device reset in place: what the driver restores, in which order, and what it says.

A device that resets without re-enumerating (a brown-out, its own watchdog) comes back in
its safe state: vented, clamp open, not homed, cap 0. The serial backend sees the reset
(``STAT`` without the capped flag, ``SETP`` answered ``ERR NOCAP``, or ``MOVE`` refused
while ``STAT`` shows the cap gone), re-sends the cap at once and raises
:class:`~.hal.DeviceResetError`. The core then (``restore_after_device_reset``, the default)
restores the state the device had, in a safe order: the cap first (done by then), then the
lock (homing, since the reset lost the home; then the lock position it had, if any), then
the pressure setpoint the device had taken. Pressure comes last because a finger
pressurised before its lock is back bends in the wrong mode.

What is not restored, and why:

* a setpoint the device refused with the reset (the command that met it replies "not
  applied", and a reply that said "not applied" is never applied later);
* a stream's setpoint (``pressure_setpoint``): the stream's next message sets it once the
  restore is done, and its watchdog must not time out over a restore that refuses it;
* anything, while a blocking fault is latched or the node is disabled: then the driver
  stays vented in full mode, as after any fault (``recover``, then ``home_tendon``).

The reset is latched as the warning ``device_reset`` (:mod:`vel_gripper_common.faults`):
it names the count and what was restored, shows at WARN on ``/diagnostics`` and blocks
nothing; ``recover`` clears it. With ``restore_after_device_reset`` false the driver keeps
the conservative behaviour: cap only, ``comm_loss`` latched, ``recover`` after homing.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass

from vel_gripper_common.lock import Lock
from vel_gripper_driver.hal import DeviceResetError, HalError, PressureRegulator, TendonLock
from vel_gripper_driver.state import (
    Activity,
    ControllerConfig,
    Fault,
    FaultCode,
    Phase,
    Result,
    SetpointSource,
    blocking,
)

#: Setpoints a restore re-sends: those a client set and the device took.
RESTORED_SOURCES = frozenset({SetpointSource.PARAM, SetpointSource.SERVICE})


@dataclass
class RestorePlan:
    """The state to bring back after a reset, and how the restore stands."""

    lock: Lock  # the lock in force before the reset
    setpoint_kpa: float  # the setpoint the device had taken (0: nothing to re-send)
    source: SetpointSource  # who set it (restored with it)
    evidence: str  # how the reset was seen (the backend's words)
    resets: int  # resets seen since start-up, this one included

    @classmethod
    def before(
        cls, lock: Lock, setpoint_kpa: float, source: SetpointSource, evidence: str, resets: int
    ) -> RestorePlan:
        """The plan for the state before the reset (a stream's setpoint is not held)."""
        kept = setpoint_kpa if source in RESTORED_SOURCES else 0.0
        return cls(lock, kept, source if kept else SetpointSource.NONE, evidence, resets)

    def steps(self) -> str:
        """What the restore does, in order."""
        lock = f"lock {self.lock.describe()}" if self.lock.locked_folds else "full mode"
        pressure = (
            f"{self.setpoint_kpa:g} kPa ({self.source.value})"
            if self.setpoint_kpa
            else "vented (no setpoint to restore)"
        )
        return f"homing, {lock}, {pressure}"

    def _head(self) -> str:
        times = "once" if self.resets == 1 else f"{self.resets} times"
        return f"the device reset {times} (last: {self.evidence}); cap re-sent"

    def restoring(self) -> str:
        return f"{self._head()}; restoring: {self.steps()}"

    def restored(self) -> str:
        return f"{self._head()}; restored: {self.steps()}; recover clears this warning"

    def abandoned(self, why: str) -> str:
        return (
            f"{self._head()}; restore of {self.steps()} abandoned: {why}; the driver is "
            "vented in full mode"
        )

    def not_restored(self, why: str) -> str:
        return f"{self._head()}; nothing restored ({why}): vented in full mode, not homed"


class ResetHandling:
    """The controller's reaction to a device reset (a mixin of
    :class:`~vel_gripper_driver.controller.Controller`, which owns the state below)."""

    config: ControllerConfig
    _reg: PressureRegulator
    _tendon: TendonLock
    _clock: Callable[[], float]
    _lock: Lock
    _activity: Activity
    _phase: Phase | None
    _target: Lock | None
    _setpoint_kpa: float
    _source: SetpointSource
    _stream_t: float | None
    _track_since: float | None
    _vent_pending: bool
    _disabled_reason: str
    _faults: dict[FaultCode, Fault]
    _restore: RestorePlan | None
    _resets: int

    # The controller's own (declared here for the type checker).
    def _latch(self, code: FaultCode, cause: str) -> None:
        raise NotImplementedError

    def _io(
        self, action: Callable[[], object], refused: FaultCode = FaultCode.LOCK_FAILURE
    ) -> bool:
        raise NotImplementedError

    def _start_phase(self, phase: Phase, action: Callable[[], object]) -> None:
        raise NotImplementedError

    def _finish_motion(self, result: Result) -> None:
        raise NotImplementedError

    def _busy_text(self) -> str:
        raise NotImplementedError

    def _fault_names(self) -> str:
        raise NotImplementedError

    def _device_reset(self, exc: DeviceResetError) -> None:
        """The device reset in place (the backend re-sent the cap): restore the lock, then
        the setpoint (reset.py), or latch comm_loss (``restore_after_device_reset`` off)."""
        if not self.config.restore_after_device_reset:
            self._lock = self.config.full_lock  # the reset opened the clamp
            self._latch(FaultCode.COMM_LOSS, f"{exc}; call home_tendon, then recover")
            return
        self._resets += 1
        plan = self._restore or RestorePlan.before(
            self._lock, self._setpoint_kpa, self._source, exc.evidence, self._resets
        )
        plan.resets, plan.evidence = self._resets, exc.evidence
        if self._activity not in (Activity.IDLE, Activity.RESTORING):
            self._finish_motion(Result(False, f"{self._busy_text()} aborted: {exc}"))
        # What the device is now: vented, clamp open, not homed.
        self._activity, self._phase, self._target = Activity.IDLE, None, None
        self._lock = self.config.full_lock
        self._setpoint_kpa, self._source = 0.0, SetpointSource.RESET
        self._stream_t = self._track_since = None
        self._vent_pending = True  # it vented on reset; say so anyway (step() resends)
        with contextlib.suppress(HalError):
            self._reg.vent()
            self._vent_pending = False
        held = blocking(tuple(self._faults.values()))
        if held or self._disabled_reason:
            why = self._disabled_reason or f"fault(s) {', '.join(f.code.value for f in held)}"
            self._restore = None
            return self._warn(plan.not_restored(why))
        self._restore = plan
        self._warn(plan.restoring())
        self._activity, self._target = Activity.RESTORING, self.config.full_lock
        self._start_phase(Phase.HOME, self._tendon.home)

    def _restore_next(self, done: Result) -> None:
        """The restore's next step once its last motion ended with ``done``."""
        plan = self._restore
        if plan is None:
            return
        if not done.ok or self._disabled_reason:
            self._restore = None
            return self._warn(plan.abandoned(self._disabled_reason or done.message))
        if plan.lock.locked_folds and self._lock != plan.lock:  # homed: the lock next
            self._activity, self._target = Activity.RESTORING, plan.lock
            self._start_phase(Phase.MOVE, lambda: self._tendon.lock(plan.lock.locked_folds))
            return
        kpa = plan.setpoint_kpa  # the lock is back: the pressure last
        if kpa and not self._io(lambda: self._reg.set_target_kpa(kpa), FaultCode.OVERPRESSURE):
            if self._restore is plan:  # not a new reset: a fault latched
                self._restore = None
                self._warn(plan.abandoned(f"setpoint not applied: {self._why_not()}"))
            return
        if kpa:
            self._setpoint_kpa, self._source = kpa, plan.source
        self._restore = None
        self._warn(plan.restored())

    def _warn(self, cause: str) -> None:
        """Latch (or update) the ``device_reset`` warning: no vent, nothing refused."""
        self._faults[FaultCode.DEVICE_RESET] = Fault(FaultCode.DEVICE_RESET, cause, self._clock())

    def _why_not(self) -> str:
        """Why a command was not applied: the latched faults; a reset's cause in full."""
        reset = self._faults.get(FaultCode.DEVICE_RESET)
        if self._activity is Activity.RESTORING and reset is not None:
            return f"{reset.code.value}: {reset.cause}"
        return self._fault_names()
