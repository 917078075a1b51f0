"""The Grasp core: vent -> mode -> ramp -> contact -> hold, or failed with a reason.

The contact rule is the one of ``vel_gripper_bringup.grasp``: a free finger bends as the
model predicts for the measured pressure, so when *both* fingers fall short of that by
``max(contact_deficit_rad, contact_fraction * free angle)`` for ``contact_samples``
samples in a row (above ``min_contact_kpa``), they press on something. It needs measured
joint states (the sim's or a sensor's): with model estimates there is no shortfall, and
the grasp fails with that reason instead of squeezing blind.

Phases (each step's output says what the caller must do):

- ``VENT``: ``vent`` is asked once; wait until the pressure is below ``vented_kpa``
  (the driver moves the tendon lock only vented);
- ``MODE``: ``free_folds`` is asked once (the node calls ``set_effective_length``);
  wait until the measured lock matches. A refusal is reported with
  :meth:`GraspCore.refused`;
- ``RAMP``: ``setpoint_kpa`` rises at ``ramp_kpa_per_s`` up to the goal's maximum;
- ``CONFIRM``: both fingers fell short; the setpoint holds until the pressure has reached
  it and the joint states have advanced ``confirm_s`` of *their own* time (the sim's clock
  or the sensor's stamps). A free finger catches up within that and the ramp resumes; a
  blocked one still falls short, and that is contact. This is what makes the rule hold
  when the plant lags the measured pressure (a sim behind real time: seen at 11.9 kPa
  instead of 34 kPa on the 202 g block under load). Without stamps, wall time is used;
- ``CONTACT``: contact confirmed at ``contact_kpa``; ``setpoint_kpa`` is the hold pressure
  ``contact + hold_margin_kpa`` (capped); wait until the pressure reaches it;
- ``HOLD``: held (terminal, success); the setpoint stays at the hold pressure;
- ``FAILED``: terminal; ``vent`` is asked and the setpoint is 0.

Failures, each with its reason: a fault, a refused mode, a timeout of a phase, no joint
states for ``joint_state_wait_s`` (a gap shorter than that holds the ramp: under load the
sim's stream can pause, and contact cannot be judged without it), no contact up to the
maximum, and a pressure that lags its command by more than
``max_lag_kpa`` for ``lag_timeout_s`` (a leak or a regulator fault).

**auto mode**: the model chooses the lock count
(:func:`vel_gripper_model.choose_effective_length`, criterion ``hold``: the model's
pull-out force, for an object of ``object_width_m`` centred between finger faces
``opening_m`` apart at the model's table-top placement, at the goal's maximum pressure,
each lock count rated at its worst placement within ``placement_error_m``).
An unknown width (0), or one that no lock count reaches, is grasped in full mode, and the
result's message says why.

It never sleeps: the caller steps it with measurements and time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

from vel_gripper_common.fields import param
from vel_gripper_common.lock import Lock
from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS, GripperMode
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_model import (
    PAPER_TESTED_MAX_PRESSURE_PA,
    FingerModel,
    choose_effective_length,
    tables_for,
)
from vel_gripper_model.effective_length import PLACEMENT_ERROR_M, check_placement_error

from .measurement import Measurement
from .statics import Rejection, free_angle_rad

Clock = Callable[[], float]
AUTO = "auto"
GRASP_MODES = (GripperMode.FULL.value, GripperMode.TIP.value, AUTO)


class GraspPhase(StrEnum):
    IDLE = "idle"
    VENT = "vent"
    MODE = "mode"
    RAMP = "ramp"
    CONFIRM = "confirm"
    CONTACT = "contact"
    HOLD = "hold"
    FAILED = "failed"
    CANCELED = "canceled"


TERMINAL = frozenset({GraspPhase.HOLD, GraspPhase.FAILED, GraspPhase.CANCELED})


def lock_words(lock: Lock, tip_free_folds: int) -> str:
    """A lock in the effective length's words, ``6 free, 4 locked folds``; named a mode only
    when it is one: ``(full mode)`` with no fold locked, ``(tip mode)`` for the configured
    tip lock (``tip_free_folds``) and for no other."""
    text = f"{lock.free_folds} free, {lock.locked_folds} locked folds"
    if lock.mode is GripperMode.FULL:
        return f"{text} (full mode)"
    return f"{text} (tip mode)" if lock.is_tip_preset(tip_free_folds) else text


@dataclass(frozen=True)
class GraspGoal:
    """The Grasp action goal: ``mode`` full/tip/auto, ``object_width_m`` (0: unknown),
    ``max_pressure_kpa`` (0: the cap), ``hold_margin_kpa`` added to the contact pressure."""

    mode: str = GripperMode.FULL.value
    object_width_m: float = 0.0
    max_pressure_kpa: float = 0.0
    hold_margin_kpa: float = 15.0
    goal_id: str = ""


@dataclass(frozen=True)
class GraspParams:
    """The grasp's tuning (units in the names); defaults are grasp.py's GraspSettings. The
    ``param`` fields are also the node's ``grasp.*`` ROS parameters."""

    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS
    opening_m: float = param(
        0.06,
        "gap between the finger faces for grasp mode auto (the model's lock choice; the "
        "sim's default)",
        "m",
        0.005,
        0.3,
        read_only=True,
    )
    placement_error_m: float = param(
        PLACEMENT_ERROR_M,
        "grasp mode auto rates each lock count at its worst placement of the object within "
        "this distance along the finger (0: the model's placement alone)",
        "m",
        0.0,
        0.004,
        read_only=True,
    )
    max_pressure_kpa: float = PAPER_TESTED_MAX_PRESSURE_PA / PA_PER_KPA  # the cap
    ramp_kpa_per_s: float = param(
        25.0, "pressure ramp of a grasp until contact", "kPa/s", 0.1, 500.0, read_only=True
    )
    contact_deficit_rad: float = 0.08
    contact_fraction: float = 0.1
    contact_samples: int = 5
    # Plant time the pressure is held before a shortfall counts as contact: several times
    # the sim's free-finger settling time (30-55 ms to 95 % for 10-100 kPa steps, measured).
    confirm_s: float = 0.3
    min_contact_kpa: float = 2.0
    vented_kpa: float = 2.0
    reached_fraction: float = 0.95
    mode_timeout_s: float = param(
        10.0, "venting, and then the lock move, each", "s", 0.1, 120.0, read_only=True
    )
    settle_s: float = 1.0  # extra time for the hold pressure, on top of margin / ramp
    timeout_s: float = param(30.0, "a whole grasp", "s", 0.1, 600.0, read_only=True)
    max_lag_kpa: float = 10.0
    lag_timeout_s: float = 2.0
    joint_state_wait_s: float = 2.0  # measured fold angles missing this long fail the ramp

    def __post_init__(self) -> None:
        positive = (
            "opening_m", "max_pressure_kpa", "ramp_kpa_per_s", "contact_deficit_rad",
            "mode_timeout_s", "timeout_s", "max_lag_kpa", "lag_timeout_s", "vented_kpa",
            "joint_state_wait_s",
        )  # fmt: skip
        for name in positive:
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} = {v!r} must be finite and > 0")
        for name in ("contact_fraction", "min_contact_kpa", "settle_s", "confirm_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} = {v!r} must be finite and >= 0")
        check_placement_error(self.placement_error_m)  # the model's own bound, refused early
        if not 0.0 < self.reached_fraction <= 1.0:
            raise ValueError(f"reached_fraction = {self.reached_fraction!r} must be in (0, 1]")
        if self.contact_samples < 1:
            raise ValueError(f"contact_samples = {self.contact_samples!r} must be >= 1")


@dataclass(frozen=True)
class LockChoice:
    """The lock a goal runs with and, for auto, why."""

    lock: Lock
    why: str = ""

    @property
    def mode(self) -> GripperMode:
        return self.lock.mode

    @property
    def locked_folds(self) -> int:
        return self.lock.locked_folds


@dataclass(frozen=True)
class GraspCommands:
    """What the caller does this step: vent (once), ask for ``lock`` (once), and
    command ``setpoint_kpa`` (None: leave the driver's setpoint alone)."""

    vent: bool = False
    lock: Lock | None = None
    setpoint_kpa: float | None = None

    @property
    def free_folds(self) -> int | None:
        """The free folds ``set_effective_length`` takes for :attr:`lock` (None: no ask)."""
        return None if self.lock is None else self.lock.free_folds


@dataclass(frozen=True)
class GraspFeedback:
    phase: GraspPhase
    pressure_kpa: float | None
    setpoint_kpa: float | None
    left_tip_rad: float | None
    right_tip_rad: float | None
    left_contact: bool
    right_contact: bool


@dataclass(frozen=True)
class GraspResult:
    goal_id: str
    held: bool
    message: str
    mode: GripperMode | None
    free_folds: int | None
    locked_folds: int | None
    contact_pressure_kpa: float | None
    hold_pressure_kpa: float | None
    elapsed_s: float


@dataclass(frozen=True)
class GraspStep:
    commands: GraspCommands
    feedback: GraspFeedback
    result: GraspResult | None = None


class GraspCore:
    """One grasp at a time; :meth:`accept` starts one, :meth:`step` runs it."""

    def __init__(
        self, model: FingerModel, params: GraspParams | None = None, clock: Clock = time.monotonic
    ) -> None:
        self.model = model
        self.params = params or GraspParams()
        n = model.geometry.n_folds
        why = Lock.check(n, self.params.tip_free_folds, "tip_free_folds")
        if why:
            raise ValueError(why)
        top = model.domain.max_pressure_pa / PA_PER_KPA
        if self.params.max_pressure_kpa > top:
            raise ValueError(
                f"max_pressure_kpa = {self.params.max_pressure_kpa!r} kPa is above the "
                f"model's domain limit {top:.6g} kPa"
            )
        tables_for(model)  # the auto rule's tables, built once (0.03-0.1 s)
        self.clock = clock
        self.phase = GraspPhase.IDLE
        self.goal: GraspGoal | None = None
        self.lock: Lock | None = None  # the goal's lock (LockChoice), once accepted
        self.why = ""  # the auto rule's reason for the lock
        self.max_kpa = self.params.max_pressure_kpa
        #: The result of the grasp the last accept() preempted, or None.
        self.preempted: GraspResult | None = None
        self._reset(0.0)

    def _reset(self, t: float) -> None:
        self.start_s = self.phase_s = t
        self.command_kpa = 0.0
        self.contact_kpa: float | None = None
        self.hold_kpa: float | None = None
        self.in_contact = 0
        self.lag_since: float | None = None
        self.unmeasured_since: float | None = None  # when the fold angles went missing
        self.confirm_from_s: float | None = None  # plant time the held pressure was reached
        self.last_t: float | None = None
        self._asked = False
        self._refused: str | None = None
        self._pressure: float | None = None
        self._result: GraspResult | None = None
        self._asked_vent_on_fail = False

    # -- goals -----------------------------------------------------------------------
    def resolve(self, goal: GraspGoal) -> LockChoice:
        """The lock a goal runs with; ``auto`` by the model (module doc)."""
        n = self.model.geometry.n_folds
        if goal.mode != AUTO:
            return LockChoice(Lock.for_mode(n, goal.mode, self.params.tip_free_folds))
        if goal.object_width_m == 0.0:
            return LockChoice(Lock.full(n), "auto: width unknown, full mode")
        cap_kpa = goal.max_pressure_kpa or self.params.max_pressure_kpa
        try:
            choice = choose_effective_length(
                self.model,
                opening_m=self.params.opening_m,
                max_pressure_pa=cap_kpa * PA_PER_KPA,
                width_m=goal.object_width_m,
                placement_error_m=self.params.placement_error_m,
            )
        except ValueError as exc:
            return LockChoice(Lock.full(n), f"auto: full mode ({exc})")
        return LockChoice(Lock(n, choice.locked_folds), f"auto: {choice.why}")

    def check(self, goal: GraspGoal) -> Rejection | None:
        if goal.mode not in GRASP_MODES:
            return Rejection("mode", f"mode {goal.mode!r} must be one of {list(GRASP_MODES)}")
        if not (math.isfinite(goal.object_width_m) and goal.object_width_m >= 0.0):
            return Rejection(
                "object_width_m",
                f"object_width_m {goal.object_width_m!r} m must be finite and >= 0 (0: unknown)",
            )
        cap = self.params.max_pressure_kpa
        if not (math.isfinite(goal.max_pressure_kpa) and 0.0 <= goal.max_pressure_kpa <= cap):
            return Rejection(
                "max_pressure_kpa",
                f"max_pressure_kpa {goal.max_pressure_kpa!r} kPa must be in [0, {cap:g}] kPa "
                f"(0: the cap)",
            )
        if not (math.isfinite(goal.hold_margin_kpa) and goal.hold_margin_kpa >= 0.0):
            return Rejection(
                "hold_margin_kpa", f"hold_margin_kpa {goal.hold_margin_kpa!r} kPa must be >= 0"
            )
        return None

    def accept(self, goal: GraspGoal, now: float | None = None) -> Rejection | None:
        """Check and start ``goal``; an active grasp ends failed ("preempted") first, its
        result available from :meth:`preempted_result`."""
        rejection = self.check(goal)
        if rejection is not None:
            return rejection
        t = self.clock() if now is None else now
        self.preempted = None
        if self.goal is not None and self.phase not in TERMINAL and self.phase != GraspPhase.IDLE:
            self.preempted = self._make_result(False, f"preempted by grasp {goal.goal_id}", t)
        self._reset(t)
        self.goal = goal
        lock = self.resolve(goal)
        self.lock, self.why = lock.lock, lock.why
        self.max_kpa = goal.max_pressure_kpa or self.params.max_pressure_kpa
        self.phase = GraspPhase.VENT
        return None

    def refused(self, reason: str) -> None:
        """The driver refused the mode (or another request) with ``reason``."""
        self._refused = reason

    def cancel(self, now: float | None = None) -> GraspResult | None:
        """Stop the grasp and hold the pressure measured now; None if none is running."""
        if self.goal is None or self.phase in TERMINAL or self.phase == GraspPhase.IDLE:
            return None
        t = self.clock() if now is None else now
        hold = self._pressure if self._pressure is not None else 0.0
        self.command_kpa = min(max(hold, 0.0), self.max_kpa)
        self.phase = GraspPhase.CANCELED
        self._result = self._make_result(False, f"canceled: holding {self.command_kpa:.1f} kPa", t)
        return self._result

    # -- stepping --------------------------------------------------------------------
    def step(self, m: Measurement, now: float | None = None) -> GraspStep:
        t = self.clock() if now is None else now
        if m.pressure_kpa is not None and math.isfinite(m.pressure_kpa):
            self._pressure = m.pressure_kpa
        contact = (False, False)
        commands = GraspCommands()
        if self.phase not in TERMINAL and self.phase != GraspPhase.IDLE:
            why = self._failure(m, t)
            if why is not None:
                self._fail(why, t)
            else:
                commands, contact = self._advance(m, t)
        if self.phase == GraspPhase.FAILED:
            commands = GraspCommands(vent=not self._asked_vent_on_fail, setpoint_kpa=0.0)
            self._asked_vent_on_fail = True
        elif self.phase in {GraspPhase.HOLD, GraspPhase.CANCELED}:
            commands = GraspCommands(setpoint_kpa=self.command_kpa)
        self.last_t = t
        tips = (m.tip_angle_rad("left"), m.tip_angle_rad("right"))
        fb = GraspFeedback(
            self.phase, m.pressure_kpa, commands.setpoint_kpa, tips[0], tips[1], *contact
        )
        result, self._result = self._result, None
        return GraspStep(commands, fb, result)

    def _failure(self, m: Measurement, t: float) -> str | None:
        p = self.params
        if m.fault:
            return f"fault: {m.fault}"
        if self._refused is not None:
            return f"the lock at {self._lock_text()} refused: {self._refused}"
        if t - self.start_s > p.timeout_s:
            return f"no grasp within {p.timeout_s:g} s (in phase {self.phase})"
        if self.phase in {GraspPhase.VENT, GraspPhase.MODE} and t - self.phase_s > p.mode_timeout_s:
            what = (
                f"pressure below {p.vented_kpa:g} kPa"
                if self.phase == GraspPhase.VENT
                else f"lock at {self._lock_text()}"
            )
            return f"{self.phase}: no {what} within {p.mode_timeout_s:g} s"
        return None

    def _lock_text(self) -> str:
        lock = self.lock or Lock.full(self.model.geometry.n_folds)
        return lock_words(lock, self.params.tip_free_folds)

    def _enter(self, phase: GraspPhase, t: float) -> None:
        self.phase, self.phase_s, self._asked = phase, t, False

    def _advance(self, m: Measurement, t: float) -> tuple[GraspCommands, tuple[bool, bool]]:
        p = self.params
        pressure = m.pressure_kpa
        if self.phase == GraspPhase.VENT:
            first = not self._asked
            self._asked = True
            if not first and pressure is not None and pressure < p.vented_kpa:
                self._enter(GraspPhase.MODE, t)
            else:
                return GraspCommands(vent=first, setpoint_kpa=0.0), (False, False)
        if self.phase == GraspPhase.MODE:
            first = not self._asked
            self._asked = True
            if not first and self.lock is not None and m.locked_folds == self.lock.locked_folds:
                self._enter(GraspPhase.RAMP, t)
                self.command_kpa = 0.0
            else:
                return GraspCommands(lock=self.lock if first else None), (False, False)
        if self.phase == GraspPhase.RAMP:
            return self._ramp(m, t)
        if self.phase == GraspPhase.CONFIRM:
            return self._confirm(m, t)
        if self.phase == GraspPhase.CONTACT:
            assert self.hold_kpa is not None
            if pressure is not None and pressure >= p.reached_fraction * self.hold_kpa:
                self.phase = GraspPhase.HOLD
                self._result = self._make_result(
                    True,
                    f"contact at {self.contact_kpa:.1f} kPa, holding {self.hold_kpa:.1f} kPa "
                    f"with {self._lock_text()}" + (f"; {self.why}" if self.why else ""),
                    t,
                )
            else:
                allowed = (
                    p.settle_s + (self.hold_kpa - (self.contact_kpa or 0.0)) / p.ramp_kpa_per_s
                )
                if t - self.phase_s > allowed:
                    self._fail(
                        f"pressure {pressure} kPa did not reach the hold pressure "
                        f"{self.hold_kpa:.1f} kPa within {allowed:.2f} s (a leak?)",
                        t,
                    )
            return GraspCommands(setpoint_kpa=self.hold_kpa), (True, True)
        return GraspCommands(), (False, False)

    def _lagging(self, measured: float | None, t: float) -> bool:
        """The leak/regulator rule: the pressure must follow its command (fails if not)."""
        p = self.params
        if measured is None or self.command_kpa - measured <= p.max_lag_kpa:
            self.lag_since = None
            return False
        self.lag_since = t if self.lag_since is None else self.lag_since
        if t - self.lag_since <= p.lag_timeout_s:
            return False
        self._fail(
            f"pressure {measured:.1f} kPa lags its command {self.command_kpa:.1f} kPa by "
            f"more than {p.max_lag_kpa:g} kPa for {p.lag_timeout_s:g} s "
            f"(a leak or a regulator fault)",
            t,
        )
        return True

    def _ramp(self, m: Measurement, t: float) -> tuple[GraspCommands, tuple[bool, bool]]:
        p = self.params
        measured = m.pressure_kpa
        dt = 0.0 if self.last_t is None else max(t - self.last_t, 0.0)
        if self._lagging(measured, t):
            return GraspCommands(), (False, False)
        reached = measured is not None and measured >= p.reached_fraction * self.command_kpa
        if self.command_kpa >= self.max_kpa and reached:
            self._fail(f"no contact up to {self.max_kpa:g} kPa", t)
            return GraspCommands(), (False, False)
        contact = (False, False)
        if measured is not None and measured > p.min_contact_kpa:
            if m.estimated or m.tip_angles_rad() is None:
                if self.unmeasured_since is None:
                    self.unmeasured_since = t
                if t - self.unmeasured_since <= p.joint_state_wait_s:
                    return GraspCommands(setpoint_kpa=self.command_kpa), (False, False)  # hold
                self._fail(
                    f"no measured joint states for {p.joint_state_wait_s:g} s: contact "
                    "detection needs the sim's or a sensor's fold angles (the model estimate "
                    "bends freely by definition)",
                    t,
                )
                return GraspCommands(), (False, False)
            self.unmeasured_since = None
            contact = self._contact(m, measured)
            self.in_contact = self.in_contact + 1 if all(contact) else 0
            if self.in_contact >= p.contact_samples:
                self._enter(GraspPhase.CONFIRM, t)
                self.confirm_from_s = None
                return GraspCommands(setpoint_kpa=self.command_kpa), contact
        self.command_kpa = min(self.command_kpa + p.ramp_kpa_per_s * dt, self.max_kpa)
        return GraspCommands(setpoint_kpa=self.command_kpa), contact

    def _confirm(self, m: Measurement, t: float) -> tuple[GraspCommands, tuple[bool, bool]]:
        """Hold the setpoint until the plant has had ``confirm_s`` of its time (module doc)."""
        p = self.params
        measured = m.pressure_kpa
        hold = GraspCommands(setpoint_kpa=self.command_kpa)
        if self._lagging(measured, t):
            return GraspCommands(), (False, False)
        plant_s = m.stamp_s if m.stamp_s is not None else t
        if measured is None or measured < p.reached_fraction * self.command_kpa:
            self.confirm_from_s = None  # the pressure is still on its way
            return hold, (False, False)
        if self.confirm_from_s is None or plant_s < self.confirm_from_s:  # or a clock reset
            self.confirm_from_s = plant_s
        if plant_s - self.confirm_from_s < p.confirm_s:
            return hold, (False, False)
        contact = self._contact(m, measured)
        if not all(contact):  # the fingers caught up: they were lagging, not blocked
            self.in_contact = 0
            self._enter(GraspPhase.RAMP, t)
            return hold, contact
        self.contact_kpa = measured
        self.hold_kpa = min(measured + self.goal_margin(), self.max_kpa)
        self.command_kpa = self.hold_kpa  # what HOLD keeps commanding
        self._enter(GraspPhase.CONTACT, t)
        return GraspCommands(setpoint_kpa=self.hold_kpa), contact

    def goal_margin(self) -> float:
        return self.goal.hold_margin_kpa if self.goal else 0.0

    def _contact(self, m: Measurement, measured_kpa: float) -> tuple[bool, bool]:
        p = self.params
        free = free_angle_rad(self.model, measured_kpa, m.locked_folds)
        limit = max(p.contact_deficit_rad, p.contact_fraction * free)
        flags = []
        for finger in ("left", "right"):
            tip = m.tip_angle_rad(finger)
            flags.append(tip is not None and free - tip > limit)
        return flags[0], flags[1]

    def _fail(self, why: str, t: float) -> None:
        self.phase = GraspPhase.FAILED
        self._asked_vent_on_fail = False
        self._result = self._make_result(False, why, t)

    def _make_result(self, held: bool, message: str, t: float) -> GraspResult:
        return GraspResult(
            self.goal.goal_id if self.goal else "",
            held,
            message,
            None if self.lock is None else self.lock.mode,
            None if self.lock is None else self.lock.free_folds,
            None if self.lock is None else self.lock.locked_folds,
            self.contact_kpa,
            self.hold_kpa,
            t - self.start_s,
        )
