"""RViz markers for the sim plane: one box per finger segment and the object.

Pure message building from a :class:`~vel_gripper_sim.world.GripperWorld`: no
node, no publishing, so it is testable without a ROS context.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from vel_gripper_sim.objects import BOX_SHAPES, ROUND_SHAPES
from vel_gripper_sim.world import GripperWorld

FINGER_NAMESPACES = ("left_finger", "right_finger")
OBJECT_NAMESPACE = "object"
#: RGBA of the finger segments and of the object.
FINGER_RGBA = (0.2, 0.5, 0.9, 0.8)
OBJECT_RGBA = (0.6, 0.4, 0.2, 0.9)
#: Line width of a polygon object's outline (m).
OUTLINE_WIDTH_M = 0.002


def yaw_quaternion(angle_rad: float) -> tuple[float, float]:
    """(z, w) of the rotation by ``angle_rad`` about z."""
    return math.sin(angle_rad / 2.0), math.cos(angle_rad / 2.0)


def _color(m: Marker, rgba: tuple[float, float, float, float]) -> None:
    m.color.r, m.color.g, m.color.b, m.color.a = rgba


def world_markers(world: GripperWorld, stamp: Time, frame: str) -> MarkerArray:
    """Finger segments as CUBEs; the object as a CYLINDER, CUBE or outline LINE_STRIP."""
    dims = world.dims
    out = MarkerArray()
    for f, i, cx, cy, angle, length in world.segment_boxes():
        m = Marker(ns=FINGER_NAMESPACES[f], id=i, type=Marker.CUBE)
        m.header.stamp, m.header.frame_id = stamp, frame
        m.pose.position.x, m.pose.position.y = cx, cy
        m.pose.orientation.z, m.pose.orientation.w = yaw_quaternion(angle)
        m.scale.x, m.scale.y, m.scale.z = length, dims.height_m, dims.width_m
        _color(m, FINGER_RGBA)
        out.markers.append(m)
    spec = world.config.obj
    body = world.object_body
    if spec is not None and body is not None:
        m = Marker(ns=OBJECT_NAMESPACE, id=0)
        m.header.stamp, m.header.frame_id = stamp, frame
        width, height = spec.extent_m
        m.pose.position.x, m.pose.position.y = float(body.position.x), float(body.position.y)
        m.pose.orientation.z, m.pose.orientation.w = yaw_quaternion(float(body.angle))
        if spec.shape in ROUND_SHAPES:
            m.type = Marker.CYLINDER
            m.scale.x = m.scale.y = width
            m.scale.z = dims.width_m
        elif spec.shape in BOX_SHAPES:
            m.type = Marker.CUBE
            m.scale.x, m.scale.y, m.scale.z = width, height, dims.width_m
        else:
            # The outline is already in the world frame: identity pose.
            m.type = Marker.LINE_STRIP
            m.scale.x = OUTLINE_WIDTH_M
            m.pose.position.x = m.pose.position.y = 0.0
            m.pose.orientation.z, m.pose.orientation.w = 0.0, 1.0
            for poly in world.object_outline():
                for x, y in [*poly, poly[0]]:
                    m.points.append(Point(x=float(x), y=float(y), z=0.0))
        _color(m, OBJECT_RGBA)
        out.markers.append(m)
    return out
