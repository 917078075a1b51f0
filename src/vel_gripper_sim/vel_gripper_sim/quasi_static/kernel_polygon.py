"""The quasi-static evaluation of a polygon object (and of the fingers touching each
other), compiled: geometry of every slot of :mod:`.pairs` (a vertex against a convex
outline), the friction return map, residual and tangent in one call (:func:`evaluate`,
the same outputs as :func:`.kernel.evaluate`). Its numpy oracle is :mod:`.polygon`.

A slot's gap is the vertex's signed distance to the outline (inside: the deepest
edge's, its normal the edge's), ``lambda = kappa_n max(0, -gap)`` as for the circle.
The force acts at the vertex, a material point of its body; the normal turns with the
outline's body. Jacobians are ``d(x on a - x on b)/dq`` at the vertex; the geometric
stiffness is the derivative of ``sum_r (V_r^a(x) - V_r^b(x)) . f`` with ``f`` held in
the world frame and ``x`` moving with the vertex's body (``V_r``: the velocity field of
unknown ``r``: ``sign perp(x - p_r)`` for a joint, the unit vectors and
``perp(x - c)`` for the object's pose).
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from vel_gripper_sim.quasi_static.pairs import FAR_M


@numba.njit(cache=True)
def _box_corners(poses: Any, box_local: Any, mounts: Any) -> Any:
    """World corners (2 n + 2, 4, 2) of every finger box, then the two mounts."""
    n = poses.shape[1]
    out = np.empty((2 * n + 2, 4, 2))
    for b in range(2 * n):
        seg = poses[b // n, b % n]
        c, s = math.cos(seg[2]), math.sin(seg[2])
        for k in range(4):
            lx, ly = box_local[b, k, 0], box_local[b, k, 1]
            out[b, k, 0] = seg[0] + c * lx - s * ly
            out[b, k, 1] = seg[1] + s * lx + c * ly
    out[2 * n :] = mounts
    return out


@numba.njit(cache=True)
def _object_world(parts: Any, pose: Any) -> Any:
    """The object's parts' vertices in the world (P, V, 2)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    out = np.empty_like(parts)
    for p in range(parts.shape[0]):
        for v in range(parts.shape[1]):
            lx, ly = parts[p, v, 0], parts[p, v, 1]
            out[p, v, 0] = pose[0] + c * lx - s * ly
            out[p, v, 1] = pose[1] + s * lx + c * ly
    return out


@numba.njit(cache=True)
def _point_polygon(px: float, py: float, poly: Any, count: int) -> Any:
    """Signed distance of a point to a convex polygon (< 0 inside), the outward unit
    normal of the closest feature and its closest boundary point. Inside: the deepest
    edge (the first of equals); outside: the nearest edge point (the first of equals)."""
    area = 0.0
    for i in range(count):
        j = (i + 1) % count
        area += poly[i, 0] * poly[j, 1] - poly[j, 0] * poly[i, 1]
    orient = 1.0 if area > 0.0 else -1.0
    best, bi, inside = -math.inf, 0, True
    for i in range(count):
        j = (i + 1) % count
        ex, ey = poly[j, 0] - poly[i, 0], poly[j, 1] - poly[i, 1]
        length = math.hypot(ex, ey)
        side = orient * (ey * (px - poly[i, 0]) - ex * (py - poly[i, 1])) / length
        if side > 0.0:
            inside = False
        if side > best:
            best, bi = side, i
    if inside:
        j = (bi + 1) % count
        ex, ey = poly[j, 0] - poly[bi, 0], poly[j, 1] - poly[bi, 1]
        length = math.hypot(ex, ey)
        nx, ny = orient * ey / length, -orient * ex / length
        return best, nx, ny, px - best * nx, py - best * ny
    dmin, cx, cy = math.inf, 0.0, 0.0
    for i in range(count):
        j = (i + 1) % count
        ex, ey = poly[j, 0] - poly[i, 0], poly[j, 1] - poly[i, 1]
        t = ((px - poly[i, 0]) * ex + (py - poly[i, 1]) * ey) / (ex * ex + ey * ey)
        t = min(max(t, 0.0), 1.0)
        qx, qy = poly[i, 0] + t * ex, poly[i, 1] + t * ey
        d = math.hypot(px - qx, py - qy)
        if d < dmin:
            dmin, cx, cy = d, qx, qy
    return dmin, (px - cx) / dmin, (py - cy) / dmin, cx, cy


@numba.njit(cache=True)
def _point_capsule(px: float, py: float, palm: Any) -> Any:
    """Signed distance of a point to the palm's capsule, outward normal, closest point."""
    ax, ay, ex, ey = palm[0], palm[1], palm[2] - palm[0], palm[3] - palm[1]
    t = min(max(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
    qx, qy = ax + t * ex, ay + t * ey
    d = max(math.hypot(px - qx, py - qy), 1e-15)
    nx, ny = (px - qx) / d, (py - qy) / d
    return d - palm[4], nx, ny, qx + palm[4] * nx, qy + palm[4] * ny


@numba.njit(cache=True)
def _far(px: float, py: float, poly: Any, count: int) -> bool:
    """The point lies more than FAR_M outside the polygon's bounding box."""
    lo_x, hi_x, lo_y, hi_y = poly[0, 0], poly[0, 0], poly[0, 1], poly[0, 1]
    for i in range(1, count):
        lo_x, hi_x = min(lo_x, poly[i, 0]), max(hi_x, poly[i, 0])
        lo_y, hi_y = min(lo_y, poly[i, 1]), max(hi_y, poly[i, 1])
    return px < lo_x - FAR_M or px > hi_x + FAR_M or py < lo_y - FAR_M or py > hi_y + FAR_M


@numba.njit(cache=True)
def slot_geometry(boxes: Any, obj: Any, counts: Any, palm: Any, slots: Any, n: int) -> Any:
    """Every slot's gap, unit normal (from b toward a) and vertex (the force's point)."""
    m = len(slots)
    gap, normal, point = np.empty(m), np.zeros((m, 2)), np.empty((m, 2))
    size = obj.shape[1]
    for a in range(m):
        vb, vi, ob, oi = slots[a, 3], slots[a, 4], slots[a, 5], slots[a, 6]
        if vb == 2 * n + 3:
            px, py = obj[vi // size, vi % size, 0], obj[vi // size, vi % size, 1]
        else:
            px, py = boxes[vb, vi, 0], boxes[vb, vi, 1]
        point[a, 0], point[a, 1] = px, py
        if ob == 2 * n + 2:
            g, nx, ny, _, _ = _point_capsule(px, py, palm)
        else:
            poly = obj[oi] if ob == 2 * n + 3 else boxes[ob]
            count = counts[oi] if ob == 2 * n + 3 else 4
            if _far(px, py, poly, count):
                gap[a] = FAR_M
                continue
            g, nx, ny, _, _ = _point_polygon(px, py, poly, count)
        # The outline pushes its vertex out along its outward normal.
        flip = 1.0 if slots[a, 2] == 1 else -1.0
        gap[a], normal[a, 0], normal[a, 1] = g, flip * nx, flip * ny
    return gap, normal, point


@numba.njit(cache=True)
def _frame(code: int, poses: Any, pose: Any) -> Any:
    """Origin and angle of body ``code``'s frame (the mounts' and palm's: the world)."""
    n = poses.shape[1]
    if code < 2 * n:
        return (
            poses[code // n, code % n, 0],
            poses[code // n, code % n, 1],
            poses[code // n, code % n, 2],
        )
    if code == 2 * n + 3:
        return pose[0], pose[1], pose[2]
    return 0.0, 0.0, 0.0


@numba.njit(cache=True)
def to_world(code: int, poses: Any, pose: Any, lx: float, ly: float) -> Any:
    """A point of body ``code``'s frame in the world."""
    ox, oy, th = _frame(code, poses, pose)
    c, s = math.cos(th), math.sin(th)
    return ox + c * lx - s * ly, oy + s * lx + c * ly


@numba.njit(cache=True)
def to_body(code: int, poses: Any, pose: Any, px: float, py: float) -> Any:
    """A world point in body ``code``'s frame."""
    ox, oy, th = _frame(code, poses, pose)
    c, s = math.cos(th), math.sin(th)
    dx, dy = px - ox, py - oy
    return c * dx + s * dy, -s * dx + c * dy


@numba.njit(cache=True)
def pair_friction(
    poses: Any, pose: Any, geo: Any, mem: Any, mu_of: Any, slots: Any, stiff: Any, slop: float
) -> Any:
    """Touching slots, normal force, friction force (along perp(normal)), sliding,
    friction coefficient and trial sign: the elastic stick's return map, the slip
    being a's material point minus b's."""
    gap, normal = geo[0], geo[1]
    force, a_local, b_local, donor = mem
    m = len(gap)
    touching = gap + slop < 0.0
    lam, ft, mu_c, sgn = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)
    sliding = np.zeros(m, dtype=np.bool_)
    for a in range(m):
        if not touching[a]:
            continue
        lam[a] = -stiff[0] * (gap[a] + slop)
        ax, ay = to_world(slots[a, 0], poses, pose, a_local[a, 0], a_local[a, 1])
        bx, by = to_world(slots[a, 1], poses, pose, b_local[a, 0], b_local[a, 1])
        fx, fy = force[a, 0], force[a, 1]
        # An inherited stick force counts only while its donor is out of contact.
        if donor[a] >= 0 and touching[donor[a]]:
            fx, fy = 0.0, 0.0
        sx, sy = fx - stiff[1] * (ax - bx), fy - stiff[1] * (ay - by)
        trial = sy * normal[a, 0] - sx * normal[a, 1]
        mu_c[a] = mu_of[slots[a, 7]]
        cap = mu_c[a] * lam[a]
        sgn[a] = np.sign(trial)
        sliding[a] = abs(trial) > cap
        ft[a] = sgn[a] * cap if sliding[a] else trial
    return touching, lam, ft, sliding, mu_c, sgn
