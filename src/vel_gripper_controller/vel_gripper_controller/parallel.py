"""ParallelGripperCommand <-> PositionGoal: which joint names its JointState goal may use.

control_msgs/action/ParallelGripperCommand's goal is a sensor_msgs/JointState. Its joints
here are two *virtual* tip-angle joints, one per finger: ``left_finger`` and
``right_finger``, each the sum of that finger's fold angles (rad), as in
:mod:`vel_gripper_controller.statics`. A goal may name

- no joint and give one position (ros2_controllers' parallel gripper takes
  ``position[0]`` and ignores the names): both fingers;
- ``left_finger``, ``right_finger`` or both: those fingers (the others are not judged
  for ``reached_goal``, but they bend too: one regulator feeds both).

Both fingers share one pressure, so two *different* positions cannot both be met: a goal
whose positions differ by more than the goal tolerance is **rejected** with a reason
(averaging would silently miss both). Within the tolerance the mean is used.

``effort`` (optional) is the max effort in N*m per joint, as GripperCommand's
``max_effort`` (0: no limit); with two values the smaller one applies. ``velocity``
(optional) must be finite and >= 0 if given, but is not used: the regulator has no
velocity interface (ros2_controllers ignores it too without ``max_velocity_interface``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .command import CommandFeedback, CommandResult, PositionGoal
from .statics import Rejection

LEFT_FINGER_JOINT = "left_finger"
RIGHT_FINGER_JOINT = "right_finger"
#: Virtual joint name -> finger (vel_gripper_common.names.FINGERS).
FINGER_JOINTS = {LEFT_FINGER_JOINT: "left", RIGHT_FINGER_JOINT: "right"}


@dataclass(frozen=True)
class JointStateData:
    """A sensor_msgs/JointState's name, position, velocity and effort, as plain data."""

    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...] = ()
    effort: tuple[float, ...] = ()


def _finite(values: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in values)


def parallel_goal(
    command: JointStateData, goal_tolerance_rad: float, goal_id: str = ""
) -> PositionGoal | Rejection:
    """The PositionGoal for a ParallelGripperCommand goal, or why it is refused.

    Position ranges are checked later, by ``GripperCommandCore.check``, for the lock.
    """
    names, pos = tuple(command.name), tuple(command.position)
    if names:
        unknown = [n for n in names if n not in FINGER_JOINTS]
        if unknown or len(set(names)) != len(names):
            return Rejection(
                "name",
                f"joint names {list(names)} must be distinct, from {sorted(FINGER_JOINTS)}",
            )
        if len(pos) != len(names):
            return Rejection(
                "position", f"{len(pos)} positions for {len(names)} joint names {list(names)}"
            )
        fingers = tuple(FINGER_JOINTS[n] for n in names)
    else:
        if len(pos) != 1:
            return Rejection(
                "position", f"without joint names exactly 1 position is expected, got {len(pos)}"
            )
        fingers = tuple(FINGER_JOINTS.values())
    if not _finite(pos):
        return Rejection("position", f"position {list(pos)} rad is not finite")
    if max(pos) - min(pos) > goal_tolerance_rad:
        return Rejection(
            "position",
            f"positions {list(pos)} rad differ by {max(pos) - min(pos):.4g} rad, more than the "
            f"goal tolerance {goal_tolerance_rad:g} rad: one pressure feeds both fingers",
        )
    for label, values in (("velocity", command.velocity), ("effort", command.effort)):
        if values and len(values) not in {1, len(pos)}:
            return Rejection(label, f"{len(values)} {label} values for {len(pos)} positions")
        if not _finite(values) or any(v < 0.0 for v in values):
            return Rejection(label, f"{label} {list(values)} must be finite and >= 0")
    max_effort = min(command.effort) if command.effort else 0.0
    return PositionGoal(sum(pos) / len(pos), max_effort, goal_id, fingers)


def parallel_state(
    fb: CommandFeedback | CommandResult, goal: PositionGoal
) -> tuple[JointStateData, bool, bool]:
    """(state, stalled, reached_goal) for the ParallelGripperCommand feedback or result.

    The state lists the goal's fingers as virtual joints with their position and effort;
    a result carries only the aggregate values, repeated per joint.
    """
    joints = {finger: name for name, finger in FINGER_JOINTS.items()}
    names = tuple(joints[f] for f in goal.fingers)
    if isinstance(fb, CommandFeedback):
        pos = tuple(fb.positions_rad[f] for f in goal.fingers)
        eff = tuple(fb.efforts_nm[f] for f in goal.fingers)
    else:
        pos = tuple(fb.position_rad for _ in goal.fingers)
        eff = tuple(fb.effort_nm for _ in goal.fingers)
    return JointStateData(names, pos, (), eff), fb.stalled, fb.reached_goal
