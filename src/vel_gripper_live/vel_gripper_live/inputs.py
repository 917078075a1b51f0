"""The gripper's messages as the plain values of :mod:`vel_gripper_live.scene`.

Message reading only: no node, no publishing, so it is testable without a ROS context.
The markers are the sim's (``vel_gripper_sim.markers``: namespaces ``palm``,
``left_finger``/``right_finger``, ``object``, ``contacts``, ``finger_contacts``).
"""

from __future__ import annotations

import math
from typing import Any

from vel_gripper_common import names
from vel_gripper_live.scene import Box, Contact, Folds, MarkerScene, ObjectShape

FINGER_NAMESPACES = ("left_finger", "right_finger")
CONTACT_NAMESPACES = {"contacts": False, "finger_contacts": True}
#: visualization_msgs/Marker types and actions the sim uses.
CUBE, SPHERE, CYLINDER, LINE_STRIP, ARROW = 1, 2, 3, 4, 0
DELETEALL = 3


def stamp_ns(stamp: Any) -> int:
    """A builtin_interfaces/Time as integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def yaw_of(q: Any) -> float:
    """The heading (rad) of a quaternion about z (the sim's poses turn about z only)."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def folds_of(msg: Any) -> Folds | None:
    """The fold angles (rad) of each finger from a JointState, in fold order; None when a
    finger has no folds or its folds are not 1..n (another robot's joint states)."""
    found: dict[str, dict[int, float]] = {f: {} for f in names.FINGERS}
    for name, position in zip(msg.name, msg.position, strict=False):
        parsed = names.parse_joint_name(name)
        if parsed is not None and math.isfinite(position):
            found[parsed[0]][parsed[1]] = float(position)
    out = []
    for finger in names.FINGERS:
        folds = found[finger]
        if not folds or sorted(folds) != list(range(1, len(folds) + 1)):
            return None
        out.append(tuple(folds[i] for i in range(1, len(folds) + 1)))
    return out[0], out[1]


def _pose_xy_yaw(m: Any) -> tuple[float, float, float]:
    return float(m.pose.position.x), float(m.pose.position.y), yaw_of(m.pose.orientation)


def _object_shape(m: Any) -> tuple[ObjectShape, tuple[float, float, float] | None] | None:
    pose = _pose_xy_yaw(m)
    if m.type == CYLINDER:
        return ObjectShape("round", (float(m.scale.x), float(m.scale.y))), pose
    if m.type == CUBE:
        return ObjectShape("box", (float(m.scale.x), float(m.scale.y))), pose
    if m.type == LINE_STRIP and m.points:
        # Palm-frame points (an identity pose): LiveScene.on_markers moves them into the
        # object's own frame by the object pose of the same stamp.
        outline = tuple((float(p.x), float(p.y)) for p in m.points)
        return ObjectShape("outline", (0.0, 0.0), (outline,)), None
    return None


def marker_scene(msg: Any) -> MarkerScene:
    """A MarkerArray as a :class:`MarkerScene`; markers of other namespaces are ignored."""
    stamp = 0
    frame_id = ""
    palm: tuple[float, float] | None = None
    boxes: tuple[dict[int, Box], dict[int, Box]] = ({}, {})
    obj: ObjectShape | None = None
    object_pose: tuple[float, float, float] | None = None
    points: dict[tuple[str, int], tuple[float, float]] = {}
    arrows: dict[tuple[str, int], tuple[float, float]] = {}
    for m in msg.markers:
        stamp = max(stamp, stamp_ns(m.header.stamp))
        frame_id = frame_id or str(m.header.frame_id)
        if m.action == DELETEALL:
            continue
        if m.ns == "palm":
            palm = (float(m.scale.x), float(m.scale.y))
        elif m.ns in FINGER_NAMESPACES and m.type == CUBE:
            x, y, yaw = _pose_xy_yaw(m)
            box = (x, y, yaw, float(m.scale.x), float(m.scale.y))
            boxes[FINGER_NAMESPACES.index(m.ns)][int(m.id)] = box
        elif m.ns == "object":
            shape = _object_shape(m)
            if shape is not None:
                obj, object_pose = shape
        elif m.ns in CONTACT_NAMESPACES and m.type == SPHERE:
            points[(m.ns, int(m.id))] = (float(m.pose.position.x), float(m.pose.position.y))
        elif m.ns in CONTACT_NAMESPACES and m.type == ARROW and len(m.points) == 2:
            arrows[(m.ns, int(m.id) - 1)] = (float(m.points[1].x), float(m.points[1].y))
    contacts = tuple(
        Contact(at, arrows.get(key, at), CONTACT_NAMESPACES[key[0]])
        for key, at in sorted(points.items())
    )
    return MarkerScene(
        stamp,
        palm,
        (
            [boxes[0][i] for i in sorted(boxes[0])],
            [boxes[1][i] for i in sorted(boxes[1])],
        ),
        obj,
        object_pose,
        contacts,
        frame_id,
    )
