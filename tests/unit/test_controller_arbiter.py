"""GoalArbiter: one goal owns the pressure, preemption across actions, cancel, hand-over.

Pure: the cores on a fake clock, goal handles as plain objects with ``is_cancel_requested``.
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from vel_gripper_controller import (
    CommandParams,
    GraspCore,
    GraspGoal,
    GraspParams,
    GripperCommandCore,
    Measurement,
    Outcome,
    PositionGoal,
)
from vel_gripper_controller.arbiter import GoalArbiter, Kind
from vel_gripper_controller.command import CommandResult
from vel_gripper_controller.grasp import GraspResult
from vel_gripper_model import FingerModel

MODEL = FingerModel()
DT_S = 0.02


@pytest.fixture
def arbiter(fake_clock):
    log: list[tuple[bool, str]] = []
    a = GoalArbiter(
        GripperCommandCore(MODEL, CommandParams(), clock=fake_clock),
        GraspCore(MODEL, GraspParams(), clock=fake_clock),
        lambda ok, text: log.append((ok, text)),
    )
    a.log = log  # type: ignore[attr-defined]
    return a


def handle() -> SimpleNamespace:
    return SimpleNamespace(is_cancel_requested=False)


def start_command(arbiter: GoalArbiter, key: str, position_rad: float = 1.0):
    slot = arbiter.register(Kind.COMMAND, key, handle())
    assert arbiter.start_command(slot, PositionGoal(position_rad, goal_id=key))
    return slot


def test_a_command_goal_streams_its_setpoint(arbiter, fake_clock):
    start_command(arbiter, "c1")
    out = arbiter.tick(Measurement(0.0, 0), fake_clock(), feedback_due=True)
    assert arbiter.owner is Kind.COMMAND
    assert out.stream_kpa == pytest.approx(arbiter.command.setpoint_kpa)
    assert out.hold_kpa is None and out.command_feedback is not None


def test_a_grasp_preempts_a_command_and_says_by_whom(arbiter, fake_clock):
    command = start_command(arbiter, "c1")
    arbiter.tick(Measurement(0.0, 0), fake_clock(), feedback_due=False)
    grasp = arbiter.register(Kind.GRASP, "g1", handle())
    assert arbiter.start_grasp(grasp, GraspGoal("full", goal_id="g1"))
    assert command.done.is_set() and command.outcome is Outcome.ABORTED
    assert isinstance(command.result, CommandResult)
    assert command.result.reason == "preempted by goal g1"
    assert arbiter.owner is Kind.GRASP and not grasp.done.is_set()


def test_a_refused_grasp_ends_at_once_and_leaves_the_active_goal(arbiter, fake_clock):
    command = start_command(arbiter, "c1")
    bad = arbiter.register(Kind.GRASP, "g1", handle())
    assert not arbiter.start_grasp(bad, GraspGoal("pinch", goal_id="g1"))
    assert bad.outcome is Outcome.ABORTED and "refused: " in str(bad.result)
    assert "'pinch'" in str(bad.result)
    assert not command.done.is_set() and arbiter.owner is Kind.COMMAND


def test_a_refused_position_goal_is_aborted_with_the_reason(arbiter):
    slot = arbiter.register(Kind.COMMAND, "c1", handle())
    assert not arbiter.start_command(slot, PositionGoal(float("nan"), goal_id="c1"))
    assert slot.outcome is Outcome.ABORTED and "nan" in str(slot.result)
    assert arbiter.owner is None
    assert arbiter.log[-1] == (False, f"c1: aborted: {slot.result}")


def test_cancel_holds_and_hands_the_setpoint_over_until_the_reply(arbiter, fake_clock):
    slot = start_command(arbiter, "c1", position_rad=2.0)
    arbiter.tick(Measurement(20.0, 0), fake_clock(), feedback_due=False)
    slot.handle.is_cancel_requested = True
    fake_clock.advance(DT_S)
    out = arbiter.tick(Measurement(20.0, 0), fake_clock(), feedback_due=False)
    assert slot.outcome is Outcome.CANCELED
    assert out.hold_kpa == pytest.approx(20.0) and out.stream_kpa == pytest.approx(20.0)
    assert arbiter.owner is None
    # The stream goes on, with no goal, until set_pressure replies.
    out = arbiter.tick(Measurement(20.0, 0), fake_clock(), feedback_due=False)
    assert out.stream_kpa == pytest.approx(20.0) and out.hold_kpa is None
    arbiter.hold_replied()
    assert arbiter.tick(Measurement(20.0, 0), fake_clock(), feedback_due=False).stream_kpa is None


def test_a_grasp_asks_for_its_lock_and_a_late_refusal_is_not_the_next_grasps(arbiter, fake_clock):
    first = arbiter.register(Kind.GRASP, "g1", handle())
    arbiter.start_grasp(first, GraspGoal("tip", goal_id="g1"))
    asked = None
    for _ in range(50):  # it vents first, then locks
        asked = asked or arbiter.tick(Measurement(0.0, 0), fake_clock(), False).lock
        fake_clock.advance(DT_S)
    assert asked is not None and asked.asked_by == "g1"
    second = arbiter.register(Kind.GRASP, "g2", handle())
    arbiter.start_grasp(second, GraspGoal("full", goal_id="g2"))
    assert first.outcome is Outcome.ABORTED
    arbiter.lock_refused("g1", "tendon not homed")  # the first grasp's late reply
    fake_clock.advance(DT_S)
    arbiter.tick(Measurement(0.0, 0), fake_clock(), feedback_due=False)
    assert not second.done.is_set()
    arbiter.lock_refused("g2", "tendon not homed")
    fake_clock.advance(DT_S)
    arbiter.tick(Measurement(0.0, 0), fake_clock(), feedback_due=False)
    assert second.outcome is Outcome.ABORTED and isinstance(second.result, GraspResult)
    assert "tendon not homed" in second.result.message


def test_abort_all_ends_every_goal_once(arbiter, fake_clock):
    command = start_command(arbiter, "c1")
    waiting = arbiter.register(Kind.PARALLEL, "p1", handle())
    arbiter.abort_all("the controller is shutting down")
    for slot in (command, waiting):
        assert slot.outcome is Outcome.ABORTED
    assert waiting.result == "the controller is shutting down"
    assert arbiter.owner is None
    arbiter.abort(command, "again")  # an ended goal keeps its first outcome
    assert isinstance(command.result, CommandResult)


def test_a_driver_fault_preempts_the_command(arbiter, fake_clock):
    slot = start_command(arbiter, "c1")
    arbiter.tick(Measurement(0.0, 0, fault="regulator: overpressure"), fake_clock(), False)
    assert slot.outcome is Outcome.ABORTED
    assert isinstance(slot.result, CommandResult)
    assert slot.result.reason == "driver fault: regulator: overpressure"
