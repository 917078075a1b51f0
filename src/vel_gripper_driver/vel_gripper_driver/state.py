"""The driver core's values and its pure checks: the activity, phase, setpoint source and
fault codes; a latched :class:`Fault`; a :class:`Result`; the :class:`ControllerConfig`;
the :class:`Snapshot` the worker publishes; and the checks that answer from a snapshot
alone (a setpoint, a configuration change, a mode already in force). No I/O."""

from __future__ import annotations

import dataclasses
import enum
import math
from dataclasses import dataclass

from vel_gripper_common import faults
from vel_gripper_common.fields import param
from vel_gripper_common.lock import Lock
from vel_gripper_common.modes import (
    DEFAULT_N_FOLDS,
    DEFAULT_TIP_FREE_FOLDS,
    MAX_N_FOLDS,
    MIN_N_FOLDS,
    GripperMode,
)
from vel_gripper_driver.hal import LockStatus


class Activity(enum.Enum):
    IDLE = "idle"
    SWITCHING = "switching"
    HOMING = "homing"
    RESTORING = "restoring"  # bringing the lock and setpoint back after a device reset


class Phase(enum.Enum):
    """The step of a lock motion in progress."""

    MOVE = "move"  # carry the clamp to the locked-fold position
    ENGAGE = "engage"  # close it on the tendon
    RELEASE = "release"  # open it (full mode)
    HOME = "home"  # run to the home switch


class SetpointSource(enum.StrEnum):
    """Who set the current pressure setpoint (a StrEnum: it is published as text)."""

    NONE = "none"
    PARAM = "param"  # the pressure_kpa parameter
    SERVICE = "service"  # the set_pressure service
    STREAM = "stream"  # the pressure_setpoint topic (watchdogged)
    VENT = "vent"
    FAULT = "fault"
    RESET = "device_reset"  # the device reset in place: vented until the restore is done


class FaultCode(enum.Enum):
    COMM_LOSS = "comm_loss"
    SENSOR = "pressure_sensor"
    TRACKING = "pressure_tracking"
    OVERPRESSURE = "overpressure"
    STEPPER_STALL = "stepper_stall"
    MISSED_STEPS = "missed_steps"
    LOCK_FAILURE = "lock_failure"
    WATCHDOG = "setpoint_watchdog"
    DEVICE_RESET = "device_reset"  # a warning: latched for the record, blocks nothing


REGULATOR_FAULTS = frozenset(
    {FaultCode.COMM_LOSS, FaultCode.SENSOR, FaultCode.TRACKING, FaultCode.OVERPRESSURE}
)
LOCK_FAULTS = frozenset({FaultCode.STEPPER_STALL, FaultCode.MISSED_STEPS, FaultCode.LOCK_FAILURE})
#: Latched and reported (at WARN), cleared by recover, but never blocking a command.
WARNING_FAULTS = frozenset(c for c in FaultCode if c.value in faults.WARNING_FAULTS)


@dataclass(frozen=True)
class Fault:
    code: FaultCode
    cause: str
    stamp_s: float  # controller clock (monotonic) when it latched


@dataclass(frozen=True)
class Result:
    ok: bool
    message: str


#: The finger's rated pressure: the paper's operating range, 0-130 kPa. The cap may be
#: lowered below it, never raised above it (the regulator itself spans 500 kPa).
RATED_PRESSURE_KPA = 130.0


@dataclass(frozen=True)
class ControllerConfig:
    """Limits and timing. Pressures in kPa, times in s, lengths in mm.

    A :func:`~vel_gripper_common.fields.param` field is also the node's ROS parameter: its
    default, doc, range and read-only flag live here, once (``params.py`` declares them).
    """

    max_pressure_kpa: float = param(
        RATED_PRESSURE_KPA,
        "hard pressure cap, enforced in the node, the controller, the HAL and the device; "
        "at most the finger's rated 130 kPa (lower it, never raise it)",
        "kPa",
        1.0,
        RATED_PRESSURE_KPA,
        read_only=True,
    )
    n_folds: int = param(
        DEFAULT_N_FOLDS,
        "folds per finger (the model's default geometry)",
        "",
        MIN_N_FOLDS,
        MAX_N_FOLDS,
        read_only=True,
    )
    # The tip preset: the lock set_tip_mode(true) takes. The lock in force is the core's.
    tip_free_folds: int = param(
        DEFAULT_TIP_FREE_FOLDS,
        "the tip preset: folds left free by set_tip_mode(true) (the paper locks at the "
        "third-last); set_effective_length does not change it",
        "",
        1,
        DEFAULT_N_FOLDS - 1,  # the node's range comes from n_folds
    )
    setpoint_timeout_s: float = param(
        0.5, "pressure_setpoint stream watchdog (0 disables)", "s", 0.0, 60.0
    )
    mode_switch_max_kpa: float = 3.0  # "vented" for mode switches, homing and recover
    tracking_tolerance_kpa: float = 5.0
    # The tracking band is the larger of tracking_tolerance_kpa and this share of the setpoint.
    tracking_tolerance_fraction: float = 0.05
    tracking_timeout_s: float = param(
        1.5,
        "how long pressure may miss its setpoint before a tracking fault",
        "s",
        0.05,
        60.0,
        read_only=True,
    )
    overpressure_margin_kpa: float = 10.0
    position_tolerance_mm: float = 0.5
    motion_timeout_s: float = param(
        5.0, "time limit for each lock motion phase", "s", 0.1, 120.0, read_only=True
    )
    sensor_fail_limit: int = 3  # consecutive failed reads before a sensor fault
    restore_after_device_reset: bool = param(
        True,
        "after a device reset in place (a brown-out): re-send the cap, then restore the "
        "lock (homing first) and the setpoint the device had taken, and latch the warning "
        "device_reset; false: re-send the cap only and latch comm_loss until recover",
        read_only=True,
    )

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_pressure_kpa) and self.max_pressure_kpa > 0):
            raise ValueError(f"max_pressure_kpa must be > 0, got {self.max_pressure_kpa!r}")
        if self.n_folds < 2:
            raise ValueError(f"n_folds must be >= 2, got {self.n_folds!r}")
        reason = Lock.check(self.n_folds, self.tip_free_folds, "tip_free_folds")
        if reason:
            raise ValueError(reason)
        if not 0.0 <= self.tracking_tolerance_fraction < 1.0:
            raise ValueError(
                f"tracking_tolerance_fraction must be in [0, 1), "
                f"got {self.tracking_tolerance_fraction!r}"
            )
        if not (math.isfinite(self.setpoint_timeout_s) and self.setpoint_timeout_s >= 0):
            raise ValueError(f"setpoint_timeout_s must be >= 0, got {self.setpoint_timeout_s!r}")

    @property
    def tip_lock(self) -> Lock:
        """The configured tip lock (the preset ``tip_free_folds``)."""
        return Lock.tip(self.n_folds, self.tip_free_folds)

    @property
    def full_lock(self) -> Lock:
        """No lock: every fold free."""
        return Lock.full(self.n_folds)


@dataclass(frozen=True)
class Snapshot:
    """Everything the node publishes, copied out of the controller after each call."""

    stamp_s: float
    lock: Lock  # the tendon lock in force
    activity: Activity
    target: Lock | None  # the lock a motion in progress goes to
    setpoint_kpa: float
    setpoint_source: SetpointSource
    pressure_kpa: float  # last measurement; NaN when unavailable
    faults: tuple[Fault, ...]
    lock_status: LockStatus | None  # the stepper and clamp, as last polled
    watchdog_armed: bool
    stream_age_s: float | None
    last_rejection: str
    forced_vent_s: float  # clock time of the last vent or fault that forced the setpoint to 0
    config: ControllerConfig
    disabled_reason: str = ""  # why commands are refused (the lifecycle state); "" enabled

    @property
    def blocking_faults(self) -> tuple[Fault, ...]:
        """The latched faults that refuse commands (all but the warnings)."""
        return blocking(self.faults)

    @property
    def mode(self) -> GripperMode:
        return self.lock.mode

    @property
    def free_folds(self) -> int:
        return self.lock.free_folds

    @property
    def target_mode(self) -> GripperMode | None:
        return None if self.target is None else self.target.mode


def tracking_band_kpa(config: ControllerConfig, setpoint_kpa: float) -> float:
    """Half-width of the band around ``setpoint_kpa`` that counts as tracking [kPa].

    The larger of ``tracking_tolerance_kpa`` and ``tracking_tolerance_fraction`` of the
    setpoint: the tracking fault and the ``set_pressure`` settle wait use the same band.
    """
    return max(config.tracking_tolerance_kpa, config.tracking_tolerance_fraction * setpoint_kpa)


def within_band(state: Snapshot, setpoint_kpa: float) -> bool:
    """The measured pressure in ``state`` is within the tracking band of ``setpoint_kpa``
    (False while the reading is NaN)."""
    error = state.pressure_kpa - setpoint_kpa
    return abs(error) <= tracking_band_kpa(state.config, setpoint_kpa)


def blocking(latched: tuple[Fault, ...]) -> tuple[Fault, ...]:
    """The faults in ``latched`` that refuse commands: all but :data:`WARNING_FAULTS`."""
    return tuple(f for f in latched if f.code not in WARNING_FAULTS)


def busy_text(activity: Activity, target_mode: GripperMode | None) -> str:
    if activity is Activity.SWITCHING and target_mode:
        return f"switching to {target_mode.value} mode"
    if activity is Activity.RESTORING:
        return "restoring the lock and setpoint after a device reset"
    return str(activity.value)


def check_setpoint(pressure_kpa: object, state: Snapshot) -> str | None:
    """Why ``pressure_kpa`` would be refused in ``state``, or None (no side effects)."""
    if isinstance(pressure_kpa, bool) or not isinstance(pressure_kpa, int | float):
        return (
            f"pressure setpoint {pressure_kpa!r} is a {type(pressure_kpa).__name__}, "
            "not a number in kPa"
        )
    value = float(pressure_kpa)
    cap = state.config.max_pressure_kpa
    if not math.isfinite(value):
        return f"pressure setpoint {value!r} kPa is not finite (range [0, {cap}] kPa)"
    if value < 0.0:
        return f"pressure setpoint {value!r} kPa is negative (range [0, {cap}] kPa)"
    if value > cap:
        return f"pressure setpoint {value!r} kPa is above max_pressure_kpa {cap} kPa"
    if value > 0.0 and state.disabled_reason:
        return f"pressure setpoint {value!r} kPa refused: {state.disabled_reason}"
    if value > 0.0 and state.blocking_faults:
        names = ", ".join(f.code.value for f in state.blocking_faults)
        return f"pressure setpoint {value!r} kPa refused: latched fault(s) {names}; recover first"
    if value > 0.0 and state.activity is not Activity.IDLE:
        busy = busy_text(state.activity, state.target_mode)
        return f"pressure setpoint {value!r} kPa refused: busy {busy}"
    return None


def check_config(state: Snapshot, **changes: object) -> str | None:
    """Why a run-time change of ``tip_free_folds``/``setpoint_timeout_s`` would be refused."""
    try:
        new = dataclasses.replace(state.config, **changes)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        return str(exc)
    if new.tip_free_folds != state.config.tip_free_folds and (
        state.mode is GripperMode.TIP or state.activity is not Activity.IDLE
    ):
        return (
            f"tip_free_folds {new.tip_free_folds} refused: the lock is in use "
            f"({state.mode.value} mode, {state.activity.value}); switch to full mode first"
        )
    return None


def lock_text(word: str, lock: Lock, config: ControllerConfig) -> str:
    """``word`` ("now", "already") and ``lock`` stated as free and locked folds; "tip
    mode" names the configured tip lock only, another lock is an effective length."""
    if lock.mode is GripperMode.FULL:
        name = "in full mode"
    elif lock.is_tip_preset(config.tip_free_folds):
        name = "in tip mode"
    else:
        name = "at an effective length"
    return f"{word} {name} ({lock.describe()})"


def already_locked(target: Lock, state: Snapshot) -> Result | None:
    """The answer to a lock request that needs no motion in ``state``, else None.

    Idle, enabled, no latched faults and ``target`` already in force: nothing moves, so
    the request succeeds whatever the pressure. The node answers such requests from a snapshot.
    """
    if (
        state.blocking_faults
        or state.disabled_reason
        or state.activity is not Activity.IDLE
        or target != state.lock
    ):
        return None
    return Result(True, lock_text("already", target, state.config))


def already_in_mode(tip: bool, state: Snapshot) -> Result | None:
    """:func:`already_locked` for the tip preset (``tip``) or full mode."""
    return already_locked(state.config.tip_lock if tip else state.config.full_lock, state)
