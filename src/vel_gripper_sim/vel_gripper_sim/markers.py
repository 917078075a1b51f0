"""RViz markers for the sim plane: one box per finger segment, the palm, the object, and
each contact as a point with an arrow for its normal force (the finger's push on the
object; between the fingers, the left one's push on the right).

Pure message building from a :class:`~vel_gripper_sim.world.GripperWorld`: no
node, no publishing, so it is testable without a ROS context.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from vel_gripper_common import layout
from vel_gripper_sim.objects import BOX_SHAPES, ROUND_SHAPES
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import WorldState

FINGER_NAMESPACES = ("left_finger", "right_finger")
OBJECT_NAMESPACE = "object"
PALM_NAMESPACE = "palm"
#: Contacts with the object, and between the fingers: a SPHERE and an ARROW each.
CONTACT_NAMESPACE = "contacts"
FINGER_CONTACT_NAMESPACE = "finger_contacts"
#: Arrow length per newton of normal force (m/N), and its cap (m), so a 40 N hold stays
#: on the picture.
ARROW_M_PER_N = 0.002
ARROW_MAX_M = 0.03
CONTACT_POINT_M = 0.002
PALM_RGBA = (0.4, 0.4, 0.4, 0.9)
CONTACT_RGBA = (0.1, 0.7, 0.2, 1.0)
FINGER_CONTACT_RGBA = (0.9, 0.1, 0.1, 1.0)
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


def _header(m: Marker, stamp: Time, frame: str) -> Marker:
    m.header.stamp, m.header.frame_id = stamp, frame
    m.pose.orientation.w = 1.0
    return m


def palm_marker(world: GripperWorld, stamp: Time, frame: str) -> Marker:
    """The palm: the segment between the finger bases, as a CUBE at y = 0."""
    m = _header(Marker(ns=PALM_NAMESPACE, id=0, type=Marker.CUBE), stamp, frame)
    m.scale.x = world.config.opening_m + 2.0 * layout.PALM_RADIUS_M
    m.scale.y = 2.0 * layout.PALM_RADIUS_M
    m.scale.z = world.dims.width_m
    _color(m, PALM_RGBA)
    return m


def _arrow(
    ns: str, i: int, at: tuple[float, float], push: tuple[float, float], force_n: float
) -> Marker:
    """An ARROW from ``at`` along the unit vector ``push``, its length the force's."""
    length = min(ARROW_MAX_M, ARROW_M_PER_N * force_n)
    m = Marker(ns=ns, id=i, type=Marker.ARROW)
    m.points = [
        Point(x=at[0], y=at[1], z=0.0),
        Point(x=at[0] + push[0] * length, y=at[1] + push[1] * length, z=0.0),
    ]
    m.scale.x, m.scale.y, m.scale.z = 0.6e-3, 1.5e-3, 2e-3  # shaft, head diameter, head
    return m


def _point(ns: str, i: int, at: tuple[float, float]) -> Marker:
    m = Marker(ns=ns, id=i, type=Marker.SPHERE)
    m.pose.position.x, m.pose.position.y = at
    m.scale.x = m.scale.y = m.scale.z = CONTACT_POINT_M
    return m


def contact_markers(st: WorldState, stamp: Time, frame: str) -> list[Marker]:
    """Each contact as a SPHERE at its point and an ARROW for its normal force."""
    out: list[Marker] = []
    rows = [
        (CONTACT_NAMESPACE, c.point_m, (-c.normal[0], -c.normal[1]), c.normal_force_n)
        for c in st.contacts
    ] + [
        (FINGER_CONTACT_NAMESPACE, c.point_m, c.normal, c.normal_force_n)
        for c in st.finger_contacts
    ]
    for i, (ns, at, push, force_n) in enumerate(rows):
        rgba = CONTACT_RGBA if ns == CONTACT_NAMESPACE else FINGER_CONTACT_RGBA
        for m in (_point(ns, 2 * i, at), _arrow(ns, 2 * i + 1, at, push, force_n)):
            _color(_header(m, stamp, frame), rgba)
            out.append(m)
    return out


def world_markers(
    world: GripperWorld, stamp: Time, frame: str, st: WorldState | None = None
) -> MarkerArray:
    """Finger segments as CUBEs; the palm; the object as a CYLINDER, CUBE or outline
    LINE_STRIP; with ``st``, its contacts (:func:`contact_markers`). A DELETEALL first, so
    that a contact gone since the last array does not linger in RViz."""
    dims = world.dims
    out = MarkerArray()
    out.markers.append(_header(Marker(action=Marker.DELETEALL), stamp, frame))
    out.markers.append(palm_marker(world, stamp, frame))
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
    if st is not None:
        out.markers += contact_markers(st, stamp, frame)
    return out
