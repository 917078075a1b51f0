"""The sim's state messages, built from a :class:`~vel_gripper_sim.world_types.WorldState`:
pure message building, no node, no publishing (testable without a ROS context)."""

from __future__ import annotations

from collections.abc import Sequence

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TransformStamped, WrenchStamped
from sensor_msgs.msg import JointState

from vel_gripper_sim.frames import Transform
from vel_gripper_sim.markers import yaw_quaternion
from vel_gripper_sim.world_types import WorldState


def stamp_of(sim_s: float) -> Time:
    """A sim time (s) as a ROS stamp."""
    ns = round(sim_s * 1e9)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def joint_state(st: WorldState, joint_names: Sequence[str], stamp: Time) -> JointState:
    """``left_fold_1..N``, ``right_fold_1..N``: rad, rad/s, N m."""
    js = JointState()
    js.header.stamp = stamp
    js.name = list(joint_names)
    js.position = [float(x) for f in st.fingers for x in f.fold_angle_rad]
    js.velocity = [float(x) for f in st.fingers for x in f.fold_velocity_rad_s]
    js.effort = [float(x) for f in st.fingers for x in f.fold_effort_nm]
    return js


def object_pose(st: WorldState, stamp: Time, frame: str) -> PoseStamped | None:
    """The object's pose in the palm plane, or None without an object."""
    if st.object_pose is None:
        return None
    pose = PoseStamped()
    pose.header.stamp, pose.header.frame_id = stamp, frame
    pose.pose.position.x, pose.pose.position.y = st.object_pose[0], st.object_pose[1]
    pose.pose.orientation.z, pose.pose.orientation.w = yaw_quaternion(st.object_pose[2])
    return pose


def grasp_wrench(st: WorldState, stamp: Time, frame: str) -> WrenchStamped:
    """The fingers' force (N) and torque (N m, about its centre) on the object."""
    wrench = WrenchStamped()
    wrench.header.stamp, wrench.header.frame_id = stamp, frame
    wrench.wrench.force.x, wrench.wrench.force.y = st.grasp_wrench[0], st.grasp_wrench[1]
    wrench.wrench.torque.z = st.grasp_wrench[2]
    return wrench


def finger_contact(st: WorldState, stamp: Time, frame: str) -> WrenchStamped:
    """The force of the left finger on the right one (N), summed over their contacts, and
    its moment about the palm frame's origin (N m); all zero while they are apart."""
    msg = WrenchStamped()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    fx = fy = tz = 0.0
    for c in st.finger_contacts:
        cfx, cfy = c.normal[0] * c.normal_force_n, c.normal[1] * c.normal_force_n
        fx, fy = fx + cfx, fy + cfy
        tz += c.point_m[0] * cfy - c.point_m[1] * cfx
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z = fx, fy, tz
    return msg


def transform(t: Transform, stamp: Time) -> TransformStamped:
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = t.parent
    msg.child_frame_id = t.child
    tr, q = msg.transform.translation, msg.transform.rotation
    tr.x, tr.y, tr.z = t.translation_m
    q.x, q.y, q.z, q.w = t.rotation_xyzw
    return msg
