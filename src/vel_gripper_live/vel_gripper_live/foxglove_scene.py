"""The page's frame as a Foxglove ``SceneUpdate``, for the Foxglove app's 3D panel.

Pure message building from :meth:`vel_gripper_live.scene.LiveScene.frame`'s mapping: the
palm, each finger segment (free and locked folds in two colours) and the object as boxes,
a cylinder or an outline, and each contact as a sphere with an arrow for its force (the
markers' arrow, finger on object green, finger on finger red). Everything lies in the
palm frame's plane (z = 0); the depth out of the plane is for display only.
"""

from __future__ import annotations

import math
from typing import Any

from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

#: Depth of the drawn bodies out of the plane (m): display only, the sim is planar.
DEPTH_M = 0.02
CONTACT_POINT_M = 0.002
ARROW_SHAFT_M = 0.0006
ARROW_HEAD_M = 0.0015
#: The page's colours (web/live.js), as RGBA.
FREE = Color(r=0.25, g=0.5, b=0.88, a=0.9)
LOCKED = Color(r=0.54, g=0.31, b=0.75, a=0.9)
PALM = Color(r=0.4, g=0.4, b=0.4, a=0.9)
OBJECT = Color(r=0.63, g=0.44, b=0.23, a=0.8)
ON_OBJECT = Color(r=0.18, g=0.62, b=0.27, a=1.0)
FINGER_ON_FINGER = Color(r=0.88, g=0.13, b=0.13, a=1.0)


def _pose(x: float, y: float, yaw_rad: float = 0.0) -> Pose:
    return Pose(
        position=Vector3(x=x, y=y, z=0.0),
        orientation=Quaternion(z=math.sin(yaw_rad / 2.0), w=math.cos(yaw_rad / 2.0)),
    )


def _object(o: dict[str, Any]) -> dict[str, Any]:
    pose = _pose(o["x"], o["y"], o["angle"])
    if o["kind"] == "round":
        size = Vector3(x=o["size"][0], y=o["size"][0], z=DEPTH_M)
        return {"cylinders": [CylinderPrimitive(pose=pose, size=size, color=OBJECT)]}
    if o["kind"] == "box":
        size = Vector3(x=o["size"][0], y=o["size"][1], z=DEPTH_M)
        return {"cubes": [CubePrimitive(pose=pose, size=size, color=OBJECT)]}
    lines = [
        LinePrimitive(
            type=LinePrimitiveLineType.LineLoop,
            pose=pose,
            thickness=0.002,
            points=[Point3(x=px, y=py, z=0.0) for px, py in poly],
            color=OBJECT,
        )
        for poly in o["outline"]
    ]
    return {"lines": lines}


def _contacts(rows: list[list[Any]]) -> dict[str, Any]:
    spheres, arrows = [], []
    for x, y, tip_x, tip_y, between in rows:
        color = FINGER_ON_FINGER if between else ON_OBJECT
        size = Vector3(x=CONTACT_POINT_M, y=CONTACT_POINT_M, z=CONTACT_POINT_M)
        spheres.append(SpherePrimitive(pose=_pose(x, y), size=size, color=color))
        length = math.hypot(tip_x - x, tip_y - y)
        if length > 0.0:
            arrows.append(
                ArrowPrimitive(
                    pose=_pose(x, y, math.atan2(tip_y - y, tip_x - x)),
                    shaft_length=0.7 * length,
                    shaft_diameter=ARROW_SHAFT_M,
                    head_length=0.3 * length,
                    head_diameter=ARROW_HEAD_M,
                    color=color,
                )
            )
    return {"spheres": spheres, "arrows": arrows}


def primitives(frame: dict[str, Any]) -> dict[str, dict[str, list[Any]]]:
    """Entity id (``fingers``, ``palm``, ``object``, ``contacts``) -> its primitives by
    kind (``cubes``, ``cylinders``, ``lines``, ``spheres``, ``arrows``)."""
    cubes = [
        CubePrimitive(
            pose=_pose(cx, cy, angle),
            size=Vector3(x=length, y=height, z=DEPTH_M),
            color=LOCKED if locked else FREE,
        )
        for finger in frame["fingers"]
        for cx, cy, angle, length, height, locked in finger
    ]
    out: dict[str, dict[str, list[Any]]] = {"fingers": {"cubes": cubes}, "palm": {}}
    if frame["palm"] is not None:
        size = Vector3(x=frame["palm"][0], y=frame["palm"][1], z=DEPTH_M)
        out["palm"] = {"cubes": [CubePrimitive(pose=_pose(0, 0), size=size, color=PALM)]}
    out["object"] = _object(frame["object"]) if frame["object"] else {}
    out["contacts"] = _contacts(frame["contacts"])
    return out


def scene_update(frame: dict[str, Any], frame_id: str, stamp_ns: int) -> SceneUpdate:
    """:func:`primitives` as entities in ``frame_id`` (the sim's palm frame), each
    replacing the one of the same id in the last update."""
    stamp = Timestamp(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
    entities = []
    for name, kinds in primitives(frame).items():
        entities.append(
            SceneEntity(
                timestamp=stamp,
                frame_id=frame_id,
                id=name,
                cubes=kinds.get("cubes"),
                cylinders=kinds.get("cylinders"),
                lines=kinds.get("lines"),
                spheres=kinds.get("spheres"),
                arrows=kinds.get("arrows"),
            )
        )
    return SceneUpdate(entities=entities)
