"""vel_gripper_controller: the pure cores behind the gripper controller's actions (no ROS).

- :mod:`.statics`: position (tip angle, rad) and effort (contact moment, N*m) of a soft
  pneumatic finger, the goal checks, and the model-based joint-state estimate;
- :mod:`.command`: :class:`GripperCommandCore`, control_msgs GripperCommand semantics;
- :mod:`.parallel`: the ParallelGripperCommand JointState goal mapping;
- :mod:`.grasp`: :class:`GraspCore`, the stepped grasp state machine.
"""

from importlib.metadata import version as _version

from .command import (
    PARAM_RANGES,
    CommandFeedback,
    CommandParams,
    CommandResult,
    GripperCommandCore,
    Outcome,
    PositionGoal,
    StepOutput,
)
from .grasp import (
    GraspCommands,
    GraspCore,
    GraspFeedback,
    GraspGoal,
    GraspParams,
    GraspPhase,
    GraspResult,
    GraspStep,
    LockChoice,
)
from .measurement import Measurement
from .parallel import FINGER_JOINTS, JointStateData, parallel_goal, parallel_state
from .statics import Rejection, estimate_joint_positions

__version__ = _version("vel_gripper_controller")

__all__ = [
    "FINGER_JOINTS",
    "PARAM_RANGES",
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
