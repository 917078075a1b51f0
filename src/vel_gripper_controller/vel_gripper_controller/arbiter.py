"""The goal arbiter: which accepted goal owns the pressure, and what each tick commands.

One pressure feeds both fingers, so one goal of the three actions is active at a time: a
new goal preempts the active one (ABORTED, "preempted by ..."), whichever action it came
from. The arbiter steps the cores (:mod:`.command` for ``gripper_cmd`` and
``parallel_gripper_cmd``, :mod:`.grasp` for ``grasp``) and returns what the node must send
the driver (:class:`TickOut`). When a goal ends, the driver is handed its last setpoint
with ``set_pressure``, and that setpoint is streamed until the reply, so the driver's
setpoint watchdog never sees a gap.

No ROS here: goal handles are opaque (only ``is_cancel_requested`` is read), results are
the cores' dataclasses (the node turns them into messages), and log lines go to an
injected callback.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

from vel_gripper_common import names
from vel_gripper_common.lock import Lock

from .command import CommandFeedback, CommandResult, GripperCommandCore, Outcome, PositionGoal
from .grasp import GraspCore, GraspFeedback, GraspGoal, GraspResult
from .measurement import Measurement
from .statics import Rejection

#: ``log(ok, text)``: INFO when ok, else WARN.
Log = Callable[[bool, str], None]
#: What an ended goal's result is built from; a bare ``str`` is the reason of an empty one.
SlotResult = CommandResult | GraspResult | str


class Kind(StrEnum):
    """Which action a goal came from."""

    COMMAND = names.GRIPPER_CMD_ACTION
    PARALLEL = names.PARALLEL_GRIPPER_CMD_ACTION
    GRASP = names.GRASP_ACTION


@dataclass
class Slot:
    """One accepted goal: its handle, and its outcome once a tick has decided it."""

    kind: Kind
    key: str
    handle: Any
    position_goal: PositionGoal | None = None
    done: threading.Event = field(default_factory=threading.Event)
    outcome: Outcome | None = None
    result: SlotResult | None = None


@dataclass(frozen=True)
class LockRequest:
    """Ask the driver for this effective length on behalf of grasp ``asked_by``."""

    lock: Lock
    asked_by: str

    @property
    def free_folds(self) -> int:
        """What ``set_effective_length`` takes (its request's field)."""
        return self.lock.free_folds


@dataclass
class TickOut:
    """What one tick asks of the driver, in the order the node sends it."""

    vent: bool = False
    lock: LockRequest | None = None
    hold_kpa: float | None = None  # set_pressure: hand the setpoint over
    stream_kpa: float | None = None  # the streamed setpoint of this tick
    command_feedback: tuple[Slot, CommandFeedback] | None = None
    grasp_feedback: tuple[Slot, GraspFeedback] | None = None


class GoalArbiter:
    """The accepted goals and the one that owns the pressure. Not thread-safe: the node
    calls it under its lock."""

    def __init__(self, command: GripperCommandCore, grasp: GraspCore, log: Log) -> None:
        self.command = command
        self.grasp = grasp
        self._log = log
        self.slots: dict[str, Slot] = {}
        self.owner: Kind | None = None  # whose core sets the pressure now
        self._handover_kpa: float | None = None  # streamed until set_pressure replies
        self._command_slot: Slot | None = None
        self._grasp_slot: Slot | None = None

    # -- goals -----------------------------------------------------------------------
    def register(self, kind: Kind, key: str, handle: Any) -> Slot:
        slot = Slot(kind, key, handle)
        self.slots[key] = slot
        return slot

    def slot_of(self, handle: Any) -> Slot | None:
        return next((s for s in self.slots.values() if s.handle is handle), None)

    def forget(self, slot: Slot) -> None:
        self.slots.pop(slot.key, None)

    def start_command(self, slot: Slot, target: PositionGoal | Rejection) -> bool:
        """Make ``slot`` the active position goal; False if refused (the slot is ended)."""
        rejection = target if isinstance(target, Rejection) else self.command.accept(target)
        if rejection is not None:  # the state changed since the goal callback
            self.abort(slot, str(rejection))
            return False
        assert isinstance(target, PositionGoal)
        self._preempt_grasp(f"preempted by goal {slot.key}")
        slot.position_goal = target
        # A previous command goal's ABORTED ("preempted by") result comes out of the next step.
        self._command_slot, self.owner = slot, Kind.COMMAND
        return True

    def start_grasp(self, slot: Slot, goal: GraspGoal) -> bool:
        """Make ``slot`` the active grasp; False if refused (the slot is ended)."""
        rejection = self.grasp.accept(goal)
        if rejection is not None:
            self._log(False, f"{slot.key} refused: {rejection}")
            self._end(slot, Outcome.ABORTED, f"refused: {rejection}")
            return False
        if self.grasp.preempted is not None and self._grasp_slot is not None:
            self._finish_grasp(self._grasp_slot, self.grasp.preempted, Outcome.ABORTED)
        self._preempt_command(f"preempted by goal {slot.key}")
        self._grasp_slot, self.owner = slot, Kind.GRASP
        return True

    def abort(self, slot: Slot, reason: str) -> None:
        """End ``slot`` ABORTED with an empty result that carries ``reason``."""
        self._log(False, f"{slot.key}: aborted: {reason}")
        self._end(slot, Outcome.ABORTED, reason)

    def abort_all(self, why: str) -> None:
        self._preempt_command(why)
        self._preempt_grasp(why)
        for slot in list(self.slots.values()):
            if not slot.done.is_set():
                self.abort(slot, why)
        self.owner = None

    def lock_refused(self, asked_by: str, message: str) -> None:
        """The driver refused grasp ``asked_by``'s lock; a late reply to a preempted grasp
        is not the new one's."""
        goal = self.grasp.goal
        if goal is not None and goal.goal_id == asked_by:
            self.grasp.refused(message)

    def hold_replied(self) -> None:
        self._handover_kpa = None

    # -- the tick --------------------------------------------------------------------
    def tick(self, m: Measurement, now: float, feedback_due: bool) -> TickOut:
        out = TickOut()
        if self.owner is Kind.GRASP:
            self._tick_grasp(m, now, feedback_due, out)
        elif self.owner is not None or self.command.active_goal is not None:
            self._tick_command(m, now, feedback_due, out)
        if self.owner is None and self._handover_kpa is not None:
            out.stream_kpa = self._handover_kpa
        return out

    def _tick_command(self, m: Measurement, now: float, feedback_due: bool, out: TickOut) -> None:
        slot = self._command_slot
        if slot is not None and slot.handle.is_cancel_requested:
            result = self.command.cancel(slot.key)
            self._command_slot = None
            if result is not None:
                self._finish_command(slot, result)
        elif slot is not None and m.fault:
            self._preempt_command(f"driver fault: {m.fault}")
        step = self.command.step(m, now)
        for r in step.results:
            done = self.slots.get(r.goal_id)
            if done is not None:
                self._finish_command(done, r)
            if self._command_slot is not None and self._command_slot.key == r.goal_id:
                self._command_slot = None
        if self.command.active_goal is not None:
            out.stream_kpa = step.setpoint_kpa
            if feedback_due and step.feedback is not None and self._command_slot is not None:
                out.command_feedback = (self._command_slot, step.feedback)
        else:
            self.owner = None
            self._hand_over(step.setpoint_kpa, out)

    def _tick_grasp(self, m: Measurement, now: float, feedback_due: bool, out: TickOut) -> None:
        slot = self._grasp_slot
        if slot is not None and slot.handle.is_cancel_requested:
            result = self.grasp.cancel(now)
            if result is not None:
                self._finish_grasp(slot, result, Outcome.CANCELED)
            self._grasp_slot = None
        step = self.grasp.step(m, now)
        c = step.commands
        out.vent = c.vent
        if c.lock is not None and self.grasp.goal is not None:
            out.lock = LockRequest(c.lock, self.grasp.goal.goal_id)
        terminal = step.result is not None or self._grasp_slot is None
        if step.result is not None and self._grasp_slot is not None:
            self._finish_grasp(self._grasp_slot, step.result)
            self._grasp_slot = None
        if terminal:
            self.owner = None
            hold = c.setpoint_kpa or 0.0
            if hold > 0.0:
                self._hand_over(hold, out)
            return
        out.stream_kpa = c.setpoint_kpa
        if feedback_due and self._grasp_slot is not None:
            out.grasp_feedback = (self._grasp_slot, step.feedback)

    def _hand_over(self, pressure_kpa: float, out: TickOut) -> None:
        """Hand the setpoint to the driver (set_pressure) and keep streaming it until the
        reply: stopping the stream first left a gap as long as the call, and under load
        that outlasted the driver's watchdog (setpoint_watchdog latched after a goal)."""
        self._handover_kpa = pressure_kpa
        out.hold_kpa = pressure_kpa

    # -- ending goals ----------------------------------------------------------------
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

    def _finish_command(self, slot: Slot, r: CommandResult) -> None:
        self._log(r.outcome is Outcome.SUCCEEDED, f"{slot.key}: {r.outcome}: {r.reason}")
        self._end(slot, r.outcome, r)

    def _finish_grasp(self, slot: Slot, r: GraspResult, outcome: Outcome | None = None) -> None:
        if outcome is None:
            outcome = Outcome.SUCCEEDED if r.held else Outcome.ABORTED
        self._log(r.held, f"{slot.key}: {outcome}: {r.message}")
        self._end(slot, outcome, r)

    @staticmethod
    def _end(slot: Slot, outcome: Outcome, result: SlotResult) -> None:
        if slot.done.is_set():
            return
        slot.outcome, slot.result = outcome, result
        slot.done.set()
