"""The GripperCommand core: ros2_controllers' GripperActionController semantics, stepped.

One goal is active at a time. Like upstream:

- a new goal preempts the active one;
- ``reached_goal``: every commanded finger's tip angle is within ``goal_tolerance_rad``
  of the goal; the goal succeeds;
- ``stalled``: the fingers moved slower than ``stall_velocity_threshold_rad_s`` for
  ``stall_timeout_s`` while short of the goal (the velocity over ``velocity_window_s``;
  pressing on an object, or held back by
  ``max_effort``); the goal aborts, or succeeds with ``allow_stalling`` (the parallel
  gripper controller's option). The setpoint stays: the finger keeps squeezing;
- cancel holds where it is: the setpoint becomes the pressure measured now.

Unlike upstream, goals are checked: a NaN, infinite, unreachable position or a bad
``max_effort`` is refused with a reason naming the value and the limit.

One difference is forced by rclpy: a preempted goal ends ABORTED with the reason
"preempted by ...", not CANCELED as upstream's C++ ``setCanceled`` does, because an
rclpy goal handle may only go to CANCELED after a cancel request.

No ROS here: dataclasses in and out, time from an injected clock (or ``now``).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum

from vel_gripper_common.fields import check_fields, param
from vel_gripper_common.names import FINGERS
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_model import PAPER_TESTED_MAX_PRESSURE_PA, FingerModel

from .measurement import Measurement
from .statics import (
    Rejection,
    check_max_effort,
    check_position,
    contact_moment_nm,
    free_angle_rad,
    pressure_for_effort_kpa,
    pressure_for_position_kpa,
)

Clock = Callable[[], float]


@dataclass(frozen=True)
class CommandParams:
    """Controller parameters (ros2_controllers' names with their units). Each field is also
    the node's ROS parameter: its default, range, doc and read-only flag live here, once."""

    #: Upstream's ``goal_tolerance`` default is 0.01.
    goal_tolerance_rad: float = param(
        0.02, "tip-angle error within which a goal counts as reached", "rad", 1e-4, 0.5
    )
    stall_velocity_threshold_rad_s: float = param(
        0.02, "slower than this the fingers count as not moving", "rad/s", 0.0, 10.0
    )
    #: Upstream's ``stall_timeout`` default is 1.0.
    stall_timeout_s: float = param(
        1.0, "not moving this long short of the goal is a stall", "s", 0.0, 60.0
    )
    #: Goals beyond the angle it reaches are refused; also checked against the model's domain.
    max_pressure_kpa: float = param(
        PAPER_TESTED_MAX_PRESSURE_PA / PA_PER_KPA,
        "the controller's pressure cap (at most the driver's max_pressure_kpa)",
        "kPa",
        1.0,
        470.0,
        read_only=True,
    )
    #: The parallel gripper controller's option.
    allow_stalling: bool = param(False, "a stall ends a position goal SUCCEEDED instead of ABORTED")
    #: Measured tip angles jitter by a few mrad with the pressure noise (the sim: about
    #: 3 mrad at 100 kPa and 0.2 kPa noise), which between 50 Hz steps reads as 0.1-0.4
    #: rad/s and would hide every stall; over 0.5 s it is below 0.015 rad/s.
    velocity_window_s: float = param(
        0.5,
        "the stall check's velocity is the change over this window (0: one tick)",
        "s",
        0.0,
        10.0,
    )

    def __post_init__(self) -> None:
        check_fields(self)


class Outcome(StrEnum):
    """How a goal ended (the rclpy goal-handle call the node makes)."""

    SUCCEEDED = "succeeded"
    ABORTED = "aborted"
    CANCELED = "canceled"


@dataclass(frozen=True)
class PositionGoal:
    """A tip-angle goal (rad) for ``fingers``, with ``max_effort_nm`` (0: no limit)."""

    position_rad: float
    max_effort_nm: float = 0.0
    goal_id: str = ""
    fingers: tuple[str, ...] = FINGERS


@dataclass(frozen=True)
class CommandFeedback:
    """GripperCommand feedback, plus the per-finger values and the pressures behind them.

    ``position_rad``: the mean tip angle of the commanded fingers; ``effort_nm``: the
    largest contact moment of their proximal free folds (statics module).
    """

    position_rad: float
    effort_nm: float
    stalled: bool
    reached_goal: bool
    positions_rad: dict[str, float]
    efforts_nm: dict[str, float]
    velocity_rad_s: float
    pressure_kpa: float
    setpoint_kpa: float
    estimated: bool


@dataclass(frozen=True)
class CommandResult:
    goal_id: str
    outcome: Outcome
    reason: str
    position_rad: float
    effort_nm: float
    stalled: bool
    reached_goal: bool


@dataclass(frozen=True)
class StepOutput:
    """The pressure to command now (kPa), the feedback (None without an active goal or
    a pressure reading) and the results of goals that ended since the last step."""

    setpoint_kpa: float
    feedback: CommandFeedback | None
    results: tuple[CommandResult, ...] = ()


@dataclass
class _Active:
    goal: PositionGoal
    locked_folds: int
    pressure_kpa: float
    last_movement_s: float
    #: (time, tip angles) of the samples in the velocity window, oldest first.
    history: deque[tuple[float, dict[str, float]]] = field(default_factory=deque)
    reason_limit: str = ""


@dataclass
class _Last:
    feedback: CommandFeedback | None = None
    pressure_kpa: float | None = None
    pending: list[CommandResult] = field(default_factory=list)


class GripperCommandCore:
    """Position goals for both fingers (one pressure: one regulator feeds both)."""

    def __init__(
        self,
        model: FingerModel,
        params: CommandParams | None = None,
        clock: Clock = time.monotonic,
        locked_folds: int = 0,
        setpoint_kpa: float = 0.0,
    ) -> None:
        self.model = model
        self.params = params or CommandParams()
        top_kpa = model.domain.max_pressure_pa / PA_PER_KPA
        if self.params.max_pressure_kpa > top_kpa:
            raise ValueError(
                f"max_pressure_kpa = {self.params.max_pressure_kpa!r} kPa is above the "
                f"model's domain limit {top_kpa:.6g} kPa"
            )
        self.clock = clock
        model.free_folds(locked_folds)
        self.locked_folds = locked_folds
        self.setpoint_kpa = setpoint_kpa
        self._active: _Active | None = None
        self._last = _Last()

    @property
    def active_goal(self) -> PositionGoal | None:
        return self._active.goal if self._active else None

    def check(self, goal: PositionGoal) -> Rejection | None:
        """None if ``goal`` is acceptable for the current lock, else the reason."""
        bad_fingers = [f for f in goal.fingers if f not in FINGERS]
        if not goal.fingers or bad_fingers or len(set(goal.fingers)) != len(goal.fingers):
            return Rejection(
                "fingers", f"fingers {goal.fingers!r} must be distinct, from {FINGERS}"
            )
        return check_max_effort(goal.max_effort_nm) or check_position(
            self.model, goal.position_rad, self.locked_folds, self.params.max_pressure_kpa
        )

    def accept(self, goal: PositionGoal, now: float | None = None) -> Rejection | None:
        """Check and start ``goal``, preempting the active one (its result comes out of the
        next ``step``); a refused goal changes nothing."""
        rejection = self.check(goal)
        if rejection is not None:
            return rejection
        t = self.clock() if now is None else now
        if self._active is not None:
            old = self._active.goal
            self._finish(Outcome.ABORTED, f"preempted by goal {goal.goal_id or '(no id)'}", old)
        free_kpa = pressure_for_position_kpa(self.model, goal.position_rad, self.locked_folds)
        effort_kpa = pressure_for_effort_kpa(self.model, goal.max_effort_nm)
        pressure = min(free_kpa, effort_kpa, self.params.max_pressure_kpa)
        self._active = _Active(goal, self.locked_folds, pressure, t)
        if effort_kpa < free_kpa:
            self._active.reason_limit = (
                f"; max_effort {goal.max_effort_nm:g} N*m limits the pressure to "
                f"{effort_kpa:.1f} kPa (the goal needs {free_kpa:.1f} kPa)"
            )
        self.setpoint_kpa = pressure
        return None

    def cancel(self, goal_id: str | None = None) -> CommandResult | None:
        """Cancel the active goal (if ``goal_id`` is None or names it): hold the pressure
        measured now. None if there is no such goal (as upstream, nothing changes)."""
        if self._active is None or (goal_id is not None and goal_id != self._active.goal.goal_id):
            return None
        self.setpoint_kpa = self._hold_now()
        result = self._result(
            self._active.goal, Outcome.CANCELED, f"canceled: holding {self.setpoint_kpa:.1f} kPa"
        )
        self._active = None
        return result

    def step(self, measured: Measurement, now: float | None = None) -> StepOutput:
        """Advance with one sample: the setpoint, the feedback and any ended goals."""
        t = self.clock() if now is None else now
        if measured.pressure_kpa is not None and math.isfinite(measured.pressure_kpa):
            self._last.pressure_kpa = measured.pressure_kpa
        self.locked_folds = measured.locked_folds
        active = self._active
        if active is not None and measured.locked_folds != active.locked_folds:
            self.setpoint_kpa = self._hold_now()
            self._finish(
                Outcome.ABORTED,
                f"the tendon lock changed from {active.locked_folds} to "
                f"{measured.locked_folds} locked folds during the goal",
                active.goal,
            )
            active = None
        feedback = None if active is None else self._feedback(active, measured, t)
        if active is not None and feedback is not None:
            self._last.feedback = feedback
            self._conclude(active, feedback)
        results, self._last.pending = tuple(self._last.pending), []
        return StepOutput(self.setpoint_kpa, feedback, results)

    # -- internals -------------------------------------------------------------------
    def _hold_now(self) -> float:
        now_kpa = self._last.pressure_kpa
        hold = self.setpoint_kpa if now_kpa is None else now_kpa
        return min(max(hold, 0.0), self.params.max_pressure_kpa)

    def _feedback(self, active: _Active, m: Measurement, t: float) -> CommandFeedback | None:
        if m.pressure_kpa is None or not math.isfinite(m.pressure_kpa):
            return None
        fingers = active.goal.fingers
        measured_angles = m.tip_angles_rad() is not None
        estimated = m.estimated or not measured_angles
        source = (
            m
            if measured_angles
            else Measurement.from_model(self.model, m.pressure_kpa, m.locked_folds)
        )
        positions: dict[str, float] = {}
        efforts: dict[str, float] = {}
        for finger in fingers:
            tip = source.tip_angle_rad(finger)
            base = source.base_fold_angle_rad(finger)
            if tip is None:  # from_model always fills both fingers
                tip = free_angle_rad(self.model, m.pressure_kpa, m.locked_folds)
            positions[finger] = tip
            efforts[finger] = (
                0.0 if base is None else contact_moment_nm(self.model, m.pressure_kpa, base)
            )
        velocity = 0.0
        history = active.history
        # Keep the newest sample at least a window old as the reference.
        while len(history) > 1 and t - history[1][0] >= self.params.velocity_window_s:
            history.popleft()
        if history and t > history[0][0]:
            t0, old = history[0]
            velocity = max(abs(positions[f] - old[f]) / (t - t0) for f in fingers)
            if velocity > self.params.stall_velocity_threshold_rad_s:
                active.last_movement_s = t
        history.append((t, positions))
        goal = active.goal.position_rad
        reached = all(abs(goal - positions[f]) < self.params.goal_tolerance_rad for f in fingers)
        stalled = not reached and t - active.last_movement_s > self.params.stall_timeout_s
        return CommandFeedback(
            position_rad=sum(positions.values()) / len(positions),
            effort_nm=max(efforts.values()),
            stalled=stalled,
            reached_goal=reached,
            positions_rad=positions,
            efforts_nm=efforts,
            velocity_rad_s=velocity,
            pressure_kpa=m.pressure_kpa,
            setpoint_kpa=self.setpoint_kpa,
            estimated=estimated,
        )

    def _conclude(self, active: _Active, fb: CommandFeedback) -> None:
        goal = active.goal
        if fb.reached_goal:
            self._finish(
                Outcome.SUCCEEDED,
                f"reached {fb.position_rad:.4f} rad (goal {goal.position_rad:.4f} rad, "
                f"tolerance {self.params.goal_tolerance_rad:g} rad) at {fb.pressure_kpa:.1f} kPa",
                goal,
            )
        elif fb.stalled:
            outcome = Outcome.SUCCEEDED if self.params.allow_stalling else Outcome.ABORTED
            self._finish(
                outcome,
                f"stalled at {fb.position_rad:.4f} rad, short of the goal "
                f"{goal.position_rad:.4f} rad: no motion above "
                f"{self.params.stall_velocity_threshold_rad_s:g} rad/s for "
                f"{self.params.stall_timeout_s:g} s, effort {fb.effort_nm:.3f} N*m at "
                f"{fb.pressure_kpa:.1f} kPa{active.reason_limit}",
                goal,
            )

    def _result(self, goal: PositionGoal, outcome: Outcome, reason: str) -> CommandResult:
        fb = self._last.feedback
        if fb is None:
            return CommandResult(goal.goal_id, outcome, reason, 0.0, 0.0, False, False)
        return CommandResult(
            goal.goal_id, outcome, reason, fb.position_rad, fb.effort_nm, fb.stalled,
            fb.reached_goal,
        )  # fmt: skip

    def _finish(self, outcome: Outcome, reason: str, goal: PositionGoal) -> None:
        self._last.pending.append(self._result(goal, outcome, reason))
        self._active = None
