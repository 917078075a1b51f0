"""World-frame geometry of the scene for plots and RViz markers, and object decomposition.

Pure functions of pymunk bodies and shapes; nothing here changes the space.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pymunk
from pymunk.autogeometry import convex_decomposition

from vel_gripper_sim.chain import FingerChain
from vel_gripper_sim.objects import polygon_area

#: Tolerance of pymunk's convex decomposition of a concave object contour (m):
#: well below any feature of a gripped object, above float noise.
DECOMPOSITION_TOL_M = 1e-5
#: Vertices of the polygon drawn for a circle (the closing vertex repeats the first).
CIRCLE_VERTICES = 32

#: One segment: (finger index, segment index, centre x, centre y, angle, length), m and rad.
SegmentBox = tuple[int, int, float, float, float, float]


def _xy(v: pymunk.Vec2d) -> tuple[float, float]:
    return float(v.x), float(v.y)


def finger_outline(finger: FingerChain) -> list[list[tuple[float, float]]]:
    """World-frame polygons of one finger's segments (m)."""
    return [
        [_xy(b.local_to_world(v)) for v in s.get_vertices()]
        for b, s in zip(finger.bodies, finger.shapes, strict=True)
    ]


def segment_boxes(fingers: Sequence[FingerChain], height_m: float) -> list[SegmentBox]:
    """Every finger segment as (finger, index, centre x, centre y, angle, length) in m, rad.

    Each box is ``length`` by ``height_m`` in the plane.
    """
    out = []
    for f, finger in enumerate(fingers):
        for i, (b, length) in enumerate(
            zip(finger.bodies, finger.layout.segment_lengths_m, strict=True)
        ):
            c = b.local_to_world((float(length) / 2.0, -finger.sign * height_m / 2.0))
            out.append((f, i, float(c.x), float(c.y), float(b.angle), float(length)))
    return out


def object_outline(
    body: pymunk.Body | None, shapes: Sequence[pymunk.Shape]
) -> list[list[tuple[float, float]]]:
    """World-frame outline(s) of the object (m); circles as CIRCLE_VERTICES-gons."""
    if body is None:
        return []
    out: list[list[tuple[float, float]]] = []
    for s in shapes:
        if isinstance(s, pymunk.Circle):
            c = body.local_to_world(s.offset)
            out.append(
                [
                    (c.x + s.radius * math.cos(a), c.y + s.radius * math.sin(a))
                    for a in np.linspace(0, 2 * math.pi, CIRCLE_VERTICES + 1)
                ]
            )
        elif isinstance(s, pymunk.Poly):
            out.append([_xy(body.local_to_world(v)) for v in s.get_vertices()])
    return out


def convex_parts(vertices: Sequence[tuple[float, float]]) -> list[list[tuple[float, float]]]:
    """Convex pieces of a simple contour, centred on its area centroid (pymunk needs convex)."""
    pts = list(vertices)
    if polygon_area(pts) < 0:
        pts.reverse()
    cx, cy = centroid(pts)
    centred = [(x - cx, y - cy) for x, y in pts]
    closed = [*centred, centred[0]]
    parts = convex_decomposition(closed, DECOMPOSITION_TOL_M)
    return [[(float(v.x), float(v.y)) for v in part] for part in parts]


def centroid(pts: Sequence[tuple[float, float]]) -> tuple[float, float]:
    """Area centroid of a simple polygon (the shoelace formula)."""
    n = len(pts)
    a = polygon_area(pts)
    cx = cy = 0.0
    for i in range(n):
        x0, y0 = pts[i]
        x1, y1 = pts[(i + 1) % n]
        c = x0 * y1 - x1 * y0
        cx += (x0 + x1) * c
        cy += (y0 + y1) * c
    return cx / (6.0 * a), cy / (6.0 * a)
