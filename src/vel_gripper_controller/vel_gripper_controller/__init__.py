"""vel_gripper_controller: the pure cores behind the gripper controller's actions (no ROS).

- :mod:`.statics`: position (tip angle, rad) and effort (contact moment, N*m) of a soft
  pneumatic finger, the goal checks, and the model-based joint-state estimate;
- :mod:`.command`: :class:`GripperCommandCore`, control_msgs GripperCommand semantics;
- :mod:`.parallel`: the ParallelGripperCommand JointState goal mapping;
- :mod:`.grasp`: :class:`GraspCore`, the stepped grasp state machine.
"""

from importlib import import_module
from typing import Any

from vel_gripper_common import lazy_version

#: Where each exported name lives. Imported on first use (PEP 562), so that
#: ``python -m vel_gripper_controller`` catches the stop signals before numpy and the model
#: are imported (vel_gripper_common.process).
_EXPORTS = {
    ".command": (
        "CommandFeedback",
        "CommandParams",
        "CommandResult",
        "GripperCommandCore",
        "Outcome",
        "PositionGoal",
        "StepOutput",
    ),
    ".grasp": (
        "GraspCommands",
        "GraspCore",
        "GraspFeedback",
        "GraspGoal",
        "GraspParams",
        "GraspPhase",
        "GraspResult",
        "GraspStep",
        "LockChoice",
    ),
    ".measurement": ("Measurement",),
    ".parallel": ("FINGER_JOINTS", "JointStateData", "parallel_goal", "parallel_state"),
    ".statics": ("Rejection", "estimate_joint_positions"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}


_version = lazy_version(__name__)


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        return _version(name)  # __version__, or AttributeError
    return getattr(import_module(module, __name__), name)


__all__ = [
    "FINGER_JOINTS",
    "CommandFeedback",
    "CommandParams",
    "CommandResult",
    "GraspCommands",
    "GraspCore",
    "GraspFeedback",
    "GraspGoal",
    "GraspParams",
    "GraspPhase",
    "GraspResult",
    "GraspStep",
    "GripperCommandCore",
    "JointStateData",
    "LockChoice",
    "Measurement",
    "Outcome",
    "PositionGoal",
    "Rejection",
    "StepOutput",
    "estimate_joint_positions",
    "parallel_goal",
    "parallel_state",
]
