"""ROS names: the default namespace, node, topic and service names, and the joint names.

Every topic and service name is relative (except ``/diagnostics``, ``/tf`` and ``/clock``,
which are global by ROS convention), so ``__ns`` and remapping work. Beside other grippers
each sim publishes its clock on ``<namespace>/clock`` instead (its ``clock_topic``), and
each gripper's frames carry its prefix (:func:`prefixed`).
"""

from __future__ import annotations

DEFAULT_NAMESPACE = "/vel_gripper"

DRIVER_NODE = "driver"
SIM_NODE = "sim"

# Driver topics and services.
PRESSURE_TOPIC = "pressure"  # sensor_msgs/FluidPressure, Pa
PRESSURE_SETPOINT_TOPIC = "pressure_setpoint"  # std_msgs/Float64, kPa
MODE_TOPIC = "mode"  # std_msgs/String, latched
DIAGNOSTICS_TOPIC = "/diagnostics"
SET_TIP_MODE_SERVICE = "set_tip_mode"
VENT_SERVICE = "vent"
HOME_TENDON_SERVICE = "home_tendon"
RECOVER_SERVICE = "recover"
SET_PRESSURE_SERVICE = "set_pressure"  # vel_gripper_interfaces/srv/SetPressure
SET_EFFECTIVE_LENGTH_SERVICE = "set_effective_length"  # .../srv/SetEffectiveLength
STATUS_TOPIC = "status"  # vel_gripper_interfaces/msg/GripperStatus, latched

# Sim topics and services.
JOINT_STATES_TOPIC = "joint_states"
OBJECT_POSE_TOPIC = "object_pose"
GRASP_WRENCH_TOPIC = "grasp_wrench"
#: The fingers' force on each other (the sim: WrenchStamped, the left finger's on the right).
FINGER_CONTACT_TOPIC = "finger_contact"
MARKERS_TOPIC = "markers"
CLOCK_TOPIC = "/clock"
RESET_SERVICE = "reset"
RELEASE_OBJECT_SERVICE = "release_object"

# Controller actions and topics (vel_gripper_controller).
CONTROLLER_NODE = "controller"
GRIPPER_CMD_ACTION = "gripper_cmd"  # control_msgs/action/GripperCommand
PARALLEL_GRIPPER_CMD_ACTION = "parallel_gripper_cmd"  # control_msgs/action/ParallelGripperCommand
GRASP_ACTION = "grasp"  # vel_gripper_interfaces/action/Grasp
ESTIMATED_JOINT_STATES_TOPIC = "estimated_joint_states"  # sensor_msgs/JointState, model-based

FINGERS = ("left", "right")

# TF: the global topic and the frame names, each frame under an optional prefix (several
# grippers on one TF tree, e.g. ``left_hand_``). The sim publishes world -> palm and
# palm -> object; robot_state_publisher the gripper's own links from the URDF of
# vel_gripper_description (palm -> <finger>_mount -> <finger>_segment_<i> -> <finger>_tip).
TF_TOPIC = "/tf"  # tf2_msgs/TFMessage
WORLD_FRAME = "world"  # REP 103: z up; not prefixed, several grippers share it
PALM_FRAME = "palm"  # the sim plane (x across, y up, z out of the plane); the URDF's root
OBJECT_FRAME = "object"  # the sim's object, its centre and heading in the plane


def joint_name(finger: str, fold: int) -> str:
    """``<finger>_fold_<fold>``, with folds numbered 1 (proximal) to n (distal)."""
    return f"{finger}_fold_{fold}"


def joint_names(n_folds: int) -> list[str]:
    """Every joint of the gripper: the left finger's folds, then the right finger's."""
    return [joint_name(finger, i + 1) for finger in FINGERS for i in range(n_folds)]


def parse_joint_name(name: str) -> tuple[str, int] | None:
    """``(finger, fold)`` of a joint name from :func:`joint_names`, or None for any other."""
    finger, sep, fold = name.partition("_fold_")
    # ASCII digits only: "²".isdigit() is True and int("²") raises (a JointState name
    # "left_fold_²" killed the controller's timer).
    if not sep or finger not in FINGERS or not (fold.isascii() and fold.isdigit()):
        return None
    if int(fold) < 1:
        return None
    return finger, int(fold)


def mount_frame(finger: str) -> str:
    """``<finger>_mount``: the rigid base from the palm to fold 1."""
    return f"{finger}_mount"


def segment_frame(finger: str, fold: int) -> str:
    """``<finger>_segment_<fold>``: the segment distal to fold ``fold``, on its pivot."""
    return f"{finger}_segment_{fold}"


def tip_frame(finger: str) -> str:
    """``<finger>_tip``: the fingertip's inner corner."""
    return f"{finger}_tip"


def prefixed(prefix: str, frame: str) -> str:
    """``frame`` under a gripper's frame ``prefix`` (``""``: none)."""
    return f"{prefix}{frame}"


def service_path(namespace: str, name: str) -> str:
    """The absolute name of a relative ``name`` in ``namespace``."""
    return name if name.startswith("/") else f"{namespace.rstrip('/')}/{name}"
