"""The cores' results and feedback as control_msgs and vel_gripper_interfaces messages."""

from __future__ import annotations

import math
from typing import Any

from control_msgs.action import GripperCommand, ParallelGripperCommand
from sensor_msgs.msg import JointState

from vel_gripper_interfaces.action import Grasp

from .arbiter import Kind, Slot
from .command import CommandFeedback, CommandResult, PositionGoal
from .grasp import GraspFeedback, GraspGoal, GraspResult
from .parallel import JointStateData, parallel_goal, parallel_state
from .statics import Rejection


def position_goal_of(
    kind: Kind, goal: Any, tolerance_rad: float, goal_id: str
) -> PositionGoal | Rejection:
    """The core's goal from a GripperCommand or ParallelGripperCommand goal message."""
    if kind is Kind.COMMAND:
        c = goal.command
        return PositionGoal(float(c.position), float(c.max_effort), goal_id)
    js = goal.command
    data = JointStateData(tuple(js.name), tuple(js.position), tuple(js.velocity), tuple(js.effort))
    return parallel_goal(data, tolerance_rad, goal_id)


def grasp_goal_of(request: Any, goal_id: str) -> GraspGoal:
    """The core's goal from a Grasp goal message."""
    return GraspGoal(
        str(request.mode),
        float(request.object_width_m),
        float(request.max_pressure_kpa),
        float(request.hold_margin_kpa),
        goal_id,
    )


def result_of(slot: Slot) -> Any:
    """The action result of an ended goal (an empty one, or the grasp's reason, for a
    bare reason)."""
    r = slot.result
    if isinstance(r, CommandResult):
        return _command_result(slot, r)
    if isinstance(r, GraspResult):
        return Grasp.Result(
            held=r.held,
            message=r.message,
            contact_pressure_kpa=r.contact_pressure_kpa or 0.0,
            hold_pressure_kpa=r.hold_pressure_kpa or 0.0,
            free_folds=r.free_folds or 0,
            mode=r.mode.value if r.mode is not None else "",
        )
    if slot.kind is Kind.COMMAND:
        return GripperCommand.Result()
    if slot.kind is Kind.PARALLEL:
        return ParallelGripperCommand.Result()
    return Grasp.Result(held=False, message=r or "")


def _command_result(slot: Slot, r: CommandResult) -> Any:
    if slot.kind is Kind.COMMAND:
        return GripperCommand.Result(**_command_fields(r))
    assert slot.position_goal is not None
    state, stalled, reached = parallel_state(r, slot.position_goal)
    return ParallelGripperCommand.Result(
        state=_joint_state(state), stalled=stalled, reached_goal=reached
    )


def command_feedback(slot: Slot, fb: CommandFeedback) -> Any:
    if slot.kind is Kind.COMMAND:
        return GripperCommand.Feedback(**_command_fields(fb))
    assert slot.position_goal is not None
    state, _stalled, _reached = parallel_state(fb, slot.position_goal)
    return ParallelGripperCommand.Feedback(state=_joint_state(state))


def grasp_feedback(fb: GraspFeedback) -> Any:
    return Grasp.Feedback(
        pressure_kpa=_nan(fb.pressure_kpa),
        left_tip_angle_rad=_nan(fb.left_tip_rad),
        right_tip_angle_rad=_nan(fb.right_tip_rad),
        left_contact=fb.left_contact,
        right_contact=fb.right_contact,
        phase=fb.phase.value,
    )


def _command_fields(r: CommandResult | CommandFeedback) -> dict[str, Any]:
    """The fields control_msgs' GripperCommand result and feedback share."""
    return {
        "position": r.position_rad,
        "effort": r.effort_nm,
        "stalled": r.stalled,
        "reached_goal": r.reached_goal,
    }


def _joint_state(data: JointStateData) -> JointState:
    return JointState(name=list(data.name), position=list(data.position), effort=list(data.effort))


def _nan(value: float | None) -> float:
    return math.nan if value is None else float(value)
