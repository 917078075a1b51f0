"""The quasi-static evaluation of a polygon object (and of the fingers touching each
other), compiled: geometry of every slot of :mod:`.pairs` (a vertex against a convex
outline), the friction return map, residual and tangent in one call (:func:`evaluate`,
the same outputs as :func:`.kernel.evaluate`). Its numpy oracles are :mod:`.polygon`
and :mod:`.polygon_terms`. One file, with its own copies of the kernel's fold-law,
pose and gravity helpers: numba's cache tracks a compiled function's own file only, so
a cached caller in another file keeps an edited helper's old code.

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

#: A vertex farther than this (m) outside an outline's bounding box is not measured: its
#: gap reads FAR_M (never touching; the fingers' boxes make ~1,000 such slots). Defined
#: here, beside the compiled code that freezes it (numba's cache tracks this file only).
FAR_M = 1e-3


@numba.njit(cache=True)
def _interp(x: float, xp: Any, fp: Any) -> float:
    """``np.interp`` at one point, numpy's formula (numba's: 0.7 us a call, measured)."""
    if x < xp[0]:
        return float(fp[0])
    if x >= xp[-1]:
        return float(fp[-1])
    j = np.searchsorted(xp, x, side="right") - 1
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    return float(slope * (x - xp[j]) + fp[j])


@numba.njit(cache=True)
def _wall_moment(phi: float, grid: Any, r_grid: Any, k_grid: Any) -> float:
    """:meth:`FoldLaw.wall_moment`: the table, linear beyond it with its end slopes."""
    if phi < grid[0]:
        return float(r_grid[0] + k_grid[0] * (phi - grid[0]))
    if phi > grid[-1]:
        return float(r_grid[-1] + k_grid[-1] * (phi - grid[-1]))
    return _interp(phi, grid, r_grid)


@numba.njit(cache=True)
def _poses(phi: Any, sign: Any, base_xy: Any, base_angle: float, anchor_x: Any) -> Any:
    """Segment origins (x, y, angle), (2, n, 3): :meth:`HandGeometry.poses`."""
    n = phi.shape[1]
    out = np.empty((2, n, 3))
    for f in range(2):
        turn, parent = 0.0, base_angle
        x, y = 0.0, 0.0  # summed apart from the base, in the oracle's order
        for i in range(n):
            turn += phi[f, i]
            x += anchor_x[f, i] * math.cos(parent)
            y += anchor_x[f, i] * math.sin(parent)
            out[f, i, 0], out[f, i, 1] = base_xy[f, 0] + x, base_xy[f, 1] + y
            out[f, i, 2] = parent = base_angle + sign[f] * turn
    return out


@numba.njit(cache=True)
def _gravity(poses: Any, hand: Any, g: float, nf: int, res: Any) -> None:
    """The segments' weights' moments about each free joint (:mod:`.kernel`'s copy)."""
    sign, cog_x, cog_y, masses, mass_suffix = hand[0], hand[5], hand[6], hand[7], hand[8]
    n = poses.shape[1]
    lk = n - nf
    for f in range(2):
        acc = 0.0
        for i in range(n - 1, -1, -1):
            c, s = math.cos(poses[f, i, 2]), math.sin(poses[f, i, 2])
            acc += -g * masses[f, i] * (poses[f, i, 0] + c * cog_x[f, i] - s * cog_y[f, i])
            if i >= lk:
                q_j = sign[f] * (acc + g * poses[f, i, 0] * mass_suffix[f, i])
                res[f * nf + i - lk] += q_j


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
    """Signed distance of a point to a convex polygon (< 0 inside: the deepest edge's;
    outside: the nearest edge point's, the first of equals), outward normal, the point."""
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
def _bounds(boxes: Any, obj: Any, counts: Any) -> Any:
    """Each outline's bounding box grown by FAR_M (lo x, hi x, lo y, hi y), once an
    evaluation: the boxes, then the object's parts."""
    nb = len(boxes)
    out = np.empty((nb + len(obj), 4))
    for i in range(len(out)):
        poly = boxes[i] if i < nb else obj[i - nb]
        count = 4 if i < nb else counts[i - nb]
        lo_x, hi_x, lo_y, hi_y = poly[0, 0], poly[0, 0], poly[0, 1], poly[0, 1]
        for k in range(1, count):
            lo_x, hi_x = min(lo_x, poly[k, 0]), max(hi_x, poly[k, 0])
            lo_y, hi_y = min(lo_y, poly[k, 1]), max(hi_y, poly[k, 1])
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = (
            lo_x - FAR_M,
            hi_x + FAR_M,
            lo_y - FAR_M,
            hi_y + FAR_M,
        )
    return out


@numba.njit(cache=True)
def slot_geometry(boxes: Any, obj: Any, counts: Any, palm: Any, slots: Any, n: int) -> Any:
    """Every slot's gap, unit normal (from b toward a) and vertex (the force's point)."""
    m = len(slots)
    gap, normal, point = np.empty(m), np.zeros((m, 2)), np.empty((m, 2))
    size = obj.shape[1]
    bounds = _bounds(boxes, obj, counts)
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
            box = len(boxes) + oi if ob == 2 * n + 3 else ob
            lo_x, hi_x, lo_y, hi_y = bounds[box, 0], bounds[box, 1], bounds[box, 2], bounds[box, 3]
            if px < lo_x or px > hi_x or py < lo_y or py > hi_y:
                gap[a] = FAR_M  # more than FAR_M outside the outline's bounding box
                continue
            poly = obj[oi] if ob == 2 * n + 3 else boxes[ob]
            count = counts[oi] if ob == 2 * n + 3 else 4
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


@numba.njit(cache=True)
def _field(
    code: int, x: float, y: float, poses: Any, pose: Any, sign: Any, nf: int, nd: int, out: Any
) -> None:
    """Add body ``code``'s velocity field at (x, y) to ``out`` (nd, 2): d(its material
    point there)/dq; static bodies (mounts, palm, the object on its support) none."""
    n = poses.shape[1]
    lk = n - nf
    if code < 2 * n:
        f, seg = code // n, code % n
        for j in range(min(seg - lk + 1, nf)):
            px, py = poses[f, lk + j, 0], poses[f, lk + j, 1]
            out[f * nf + j, 0] += -sign[f] * (y - py)
            out[f * nf + j, 1] += sign[f] * (x - px)
    elif code == 2 * n + 3 and nd > 2 * nf:
        out[2 * nf, 0] += 1.0
        out[2 * nf + 1, 1] += 1.0
        out[2 * nf + 2, 0] += -(y - pose[1])
        out[2 * nf + 2, 1] += x - pose[0]


@numba.njit(cache=True)
def _turn(code: int, n: int, nf: int, nd: int, sign: Any, out: Any) -> None:
    """d(angle of body ``code``)/dq into ``out`` (nd,)."""
    lk = n - nf
    if code < 2 * n:
        f, seg = code // n, code % n
        for j in range(min(seg - lk + 1, nf)):
            out[f * nf + j] = sign[f]
    elif code == 2 * n + 3 and nd > 2 * nf:
        out[2 * nf + 2] = 1.0


@numba.njit(cache=True)
def _geometric(
    code: int,
    sigma: float,
    x: Any,
    f: Any,
    vv: Any,
    poses: Any,
    pose: Any,
    sign: Any,
    nf: int,
    tan: Any,
) -> None:
    """Add ``-sigma d(V_r(x) . f)/dq_s`` of body ``code``'s fields to ``tan``, ``x``
    moving as ``vv`` (the vertex body's field), ``f`` fixed in the world."""
    n, nd = poses.shape[1], tan.shape[0]
    lk = n - nf
    if code < 2 * n:
        fi, seg = code // n, code % n
        for j in range(min(seg - lk + 1, nf)):
            r = fi * nf + j
            for s in range(nd):
                wx, wy = vv[s, 0], vv[s, 1]
                if fi * nf <= s < r:  # the pivot moves with the joints before it
                    k = s - fi * nf
                    dx = poses[fi, lk + j, 0] - poses[fi, lk + k, 0]
                    dy = poses[fi, lk + j, 1] - poses[fi, lk + k, 1]
                    wx, wy = wx + sign[fi] * dy, wy - sign[fi] * dx
                tan[r, s] += -sigma * sign[fi] * (wx * f[1] - wy * f[0])
    elif code == 2 * n + 3 and nd > 2 * nf:
        r = 2 * nf + 2
        for s in range(nd):
            wx, wy = vv[s, 0], vv[s, 1]
            if s == 2 * nf:
                wx -= 1.0
            elif s == 2 * nf + 1:
                wy -= 1.0
            tan[r, s] += -sigma * (wx * f[1] - wy * f[0])


@numba.njit(cache=True)
def _slot_terms(
    a: int,
    slots: Any,
    poses: Any,
    pose: Any,
    geo: Any,
    fr: Any,
    sign: Any,
    nf: int,
    stiff: Any,
    res: Any,
    tan: Any,
) -> None:
    """Add one touching slot's generalised force and stiffness."""
    _, lam, ft, sliding, mu_c, sgn = fr
    normal, point = geo[1], geo[2]
    nd, n = len(res), poses.shape[1]
    nx, ny, x, y = normal[a, 0], normal[a, 1], point[a, 0], point[a, 1]
    va, vb = np.zeros((nd, 2)), np.zeros((nd, 2))
    _field(slots[a, 0], x, y, poses, pose, sign, nf, nd, va)
    _field(slots[a, 1], x, y, poses, pose, sign, nf, nd, vb)
    jn = (va[:, 0] - vb[:, 0]) * nx + (va[:, 1] - vb[:, 1]) * ny
    jt = -(va[:, 0] - vb[:, 0]) * ny + (va[:, 1] - vb[:, 1]) * nx
    om = np.zeros(nd)
    edge_body = slots[a, 1] if slots[a, 2] == 1 else slots[a, 0]
    _turn(edge_body, n, nf, nd, sign, om)
    kt = 0.0 if sliding[a] else stiff[1]
    slide = stiff[0] * mu_c[a] * sgn[a] if sliding[a] else 0.0
    for r in range(nd):
        if jn[r] == 0.0 and jt[r] == 0.0:
            continue
        res[r] += jn[r] * lam[a] + jt[r] * ft[a]
        for col in range(nd):
            tan[r, col] += jn[r] * (stiff[0] * jn[col] + ft[a] * om[col]) + jt[r] * (
                kt * jt[col] + slide * jn[col] - lam[a] * om[col]
            )
    f = np.array([lam[a] * nx - ft[a] * ny, lam[a] * ny + ft[a] * nx])  # on a
    vv = va if slots[a, 2] == 1 else vb
    xy = np.array([x, y])
    _geometric(slots[a, 0], 1.0, xy, f, vv, poses, pose, sign, nf, tan)
    _geometric(slots[a, 1], -1.0, xy, f, vv, poses, pose, sign, nf, tan)


@numba.njit(cache=True)
def evaluate(
    q: Any, scal: Any, hand: Any, law: Any, shapes: Any, slots: Any, mem: Any, stiff: Any
) -> Any:
    """Residual, tangent ``-dR/dq`` and every slot's geometry and contact at ``q``.

    ``scal``, ``hand``, ``law``, ``stiff``: as :func:`.kernel.evaluate`'s (the radius
    unused). ``shapes``: the boxes' body-frame corners (2 n, 4, 2), the mounts' world
    corners (2, 4, 2), the object's parts (P, V, 2) and their vertex counts, the palm
    (ax, ay, bx, by, radius), the friction per slot kind. ``slots``: :mod:`.pairs`'s
    table. ``mem``: per slot stick force, a's and b's material points, donor."""
    n, nf, released, k = int(scal[0]), int(scal[1]), scal[2] > 0.0, scal[3]
    mass, g, rest, reg, slop = scal[6], scal[7], scal[8], scal[9], scal[10]
    nd = 2 * nf + (3 if released else 0)
    lk = n - nf
    phi = np.zeros((2, n))
    phi[0, lk:] = q[:nf]
    phi[1, lk:] = q[nf : 2 * nf]
    pose = q[2 * nf : 2 * nf + 3] if released else scal[11:14]
    poses = _poses(phi, hand[0], hand[1], hand[9][0], hand[2])
    boxes = _box_corners(poses, shapes[0], shapes[1])
    obj = _object_world(shapes[2], pose)
    geo = slot_geometry(boxes, obj, shapes[3], shapes[4], slots, n)
    res, tan = np.zeros(nd), np.zeros((nd, nd))
    grid, r_grid, k_grid = law
    for f in range(2):
        for j in range(nf):
            fold = k * phi[f, lk + j]  # a joint takes 1/k of its fold's angle
            res[f * nf + j] = rest - _wall_moment(fold, grid, r_grid, k_grid)
            tan[f * nf + j, f * nf + j] = k * _interp(fold, grid, k_grid)
    if g != 0.0:
        _gravity(poses, hand, g, nf, res)
    if released:
        res[2 * nf] += scal[14]
        res[2 * nf + 1] += scal[15] - mass * g
        for i in range(3):
            res[2 * nf + i] += scal[16 + i]
    fr = pair_friction(poses, pose, geo, mem, shapes[5], slots, stiff, slop)
    for a in range(len(slots)):
        if fr[0][a]:
            _slot_terms(a, slots, poses, pose, geo, fr, hand[0], nf, stiff, res, tan)
    for i in range(nd):
        tan[i, i] += reg
    edge = np.zeros(len(slots))
    return res, tan, poses, geo[0], geo[1], geo[2], edge, fr[0], fr[1], fr[2], fr[3], fr[4], fr[5]


# -- the damped Newton run with its evaluations, one call a load step (a call from Python
# costs ~35-80 us of argument checks): :func:`.kernel.newton`'s, with ``c``
# (:data:`.polygon_solver.NEWTON_CONSTANTS`): tolerances, iterations, stall, slow,
# runaway, step limits, halvings, damping, new contact, diverging, crawling, correct.


@numba.njit(cache=True)
def _norm(v: Any, nf: int, rel: bool, joint: float, obj: float) -> float:
    """Euclidean norm, joints and torque over ``joint``, object forces or moves over ``obj``."""
    acc = 0.0
    for i in range(len(v)):
        scale = obj if rel and 2 * nf <= i < 2 * nf + 2 else joint
        acc += (v[i] * (1.0 / scale)) ** 2
    return math.sqrt(acc)


@numba.njit(cache=True)
def _converged(res: Any, nf: int, rel: bool, c: Any) -> bool:
    """Every joint moment and object force within its tolerance."""
    for i in range(len(res)):
        tol = c[1] if rel and 2 * nf <= i < 2 * nf + 2 else c[0]
        if abs(res[i]) > tol:
            return False
    return True


@numba.njit(cache=True)
def _limit(dq: Any, nf: int, rel: bool, c: Any) -> Any:
    """``dq`` shrunk to the per-iteration step limits."""
    worst = 0.0
    for i in range(2 * nf):
        worst = max(worst, abs(dq[i]) / c[8])
    if rel:
        moved = max(abs(dq[2 * nf]), abs(dq[2 * nf + 1])) / c[9]
        worst = max(worst, moved, abs(dq[2 * nf + 2]) / c[8])
    return dq / max(1.0, worst)


@numba.njit(cache=True)
def _accept(
    tan: Any,
    size: float,
    alpha: float,
    res: Any,
    new: Any,
    before: Any,
    nf: int,
    rel: bool,
    c: Any,
) -> bool:
    """:func:`.kernel._acceptable` (the residual falls, or the natural monotonicity test)."""
    after = new[7]
    if rel and before.any() and not after.any():
        return False
    if _norm(new[0], nf, rel, c[0], c[1]) < _norm(res, nf, rel, c[0], c[1]):
        return True
    if np.any(before & ~after):
        return False
    correction = np.linalg.solve(tan, new[0])  # the old tangent's
    return _norm(correction, nf, rel, c[8], c[9]) <= (1.0 - 0.5 * alpha) * size


@numba.njit(cache=True)
def _to_contact(gap: Any, trial_gap: Any, depth: float) -> float:
    """The fraction of a step that closes every slot open before it at most ``depth``
    deep (the gaps linear along the step); 1: none deeper."""
    reach = 1.0
    for i in range(len(gap)):
        if gap[i] >= 0.0 and trial_gap[i] < -depth:
            reach = min(reach, (gap[i] + depth) / (gap[i] - trial_gap[i]))
    return reach


@numba.njit(cache=True)
def _gap_rows(idx: Any, slots: Any, ev: Any, pose: Any, sign: Any, nf: int, nd: int) -> Any:
    """d(gap)/dq (len(idx), nd) of slots ``idx`` at the state ``ev`` evaluates."""
    out = np.zeros((len(idx), nd))
    for i, a in enumerate(idx):
        va, vb = np.zeros((nd, 2)), np.zeros((nd, 2))
        x, y = ev[5][a, 0], ev[5][a, 1]
        _field(slots[a, 0], x, y, ev[2], pose, sign, nf, nd, va)
        _field(slots[a, 1], x, y, ev[2], pose, sign, nf, nd, vb)
        out[i] = (va[:, 0] - vb[:, 0]) * ev[4][a, 0] + (va[:, 1] - vb[:, 1]) * ev[4][a, 1]
    return out


@numba.njit(cache=True)
def _restore(trial: Any, new: Any, touch: Any, kept: Any, args: Any) -> Any:
    """A second-order correction: the slots ``touch`` that the step's linear model keeps
    closed (``kept``: their linear gaps) but the trial opened are moved, least squares
    along their gap's gradient, back to those gaps; the corrected trial if it closes
    them all, else ``trial`` (and the evaluations it took)."""
    lost = touch[~new[7][touch] & (kept < 0.0)]
    if len(lost) == 0:
        return trial, new, 0
    nf, pose = int(args[0][1]), args[0][11:14]
    rows = _gap_rows(lost, args[4], new, pose, args[1][0], nf, len(trial))
    gram = rows @ rows.T
    gram += 1e-9 * np.max(np.diag(gram)) * np.eye(len(lost))  # two rows of one finger
    fixed = trial + rows.T @ np.linalg.solve(
        gram, kept[~new[7][touch] & (kept < 0.0)] - new[3][lost]
    )
    again = evaluate(fixed, *args)
    return (fixed, again, 1) if np.all(again[7][lost]) else (trial, new, 1)


@numba.njit(cache=True)
def newton(q0: Any, args: Any, stall: bool, patient: bool, c: Any) -> Any:
    """Damped Newton from ``q0`` (``args``: :func:`evaluate`'s after ``q``): the end
    state, converged, iterations, evaluations and its evaluation. A step that would
    close a new contact deeper than ``c[13]`` is cut to close it that deep."""
    nf, rel = int(args[0][1]), args[0][2] > 0.0
    q = q0.copy()
    ev = evaluate(q, *args)
    evals, history, fulls, damped = 1, np.zeros(int(c[2])), np.zeros(int(c[2])), np.ones(int(c[2]))
    for it in range(int(c[2])):
        res, before = ev[0], ev[7]
        if _converged(res, nf, rel, c):
            return q, True, it, evals, ev
        full = np.linalg.solve(ev[1], res)
        # A released object's step runs away (no stiffness left): in any run, not only
        if rel and math.sqrt(full[2 * nf] ** 2 + full[2 * nf + 1] ** 2) > c[7]:
            return q, False, it, evals, ev  # the pull search's (the box holds' releases)
        dq = _limit(full, nf, rel, c)
        size = _norm(dq, nf, rel, c[8], c[9])
        history[it], fulls[it] = size, _norm(full, nf, rel, c[8], c[9])
        if stall and it >= c[3] and size > c[4] * history[it - int(c[3])]:
            return q, False, it, evals, ev
        if it >= c[5] and size > c[6] * history[it - int(c[5])] and not (stall or patient):
            return q, False, it, evals, ev
        grew = it >= 2 and fulls[it] > c[14] * fulls[it - 1] > c[14] ** 2 * fulls[it - 2]
        crawl = it >= 2 and np.max(damped[it - 2 : it]) <= c[15] and fulls[it] > fulls[it - 2]
        if (grew or crawl) and not (stall or patient):  # split now, not at the slow test
            return q, False, it, evals, ev
        touch = np.flatnonzero(before)
        if not rel:  # the touching slots' gaps after the step, linearised
            kept = (
                ev[3][touch]
                + _gap_rows(touch, args[4], ev, args[0][11:14], args[1][0], nf, len(q)) @ dq
            )
        alpha, trial, new = 1.0, q, ev
        for _ in range(int(c[11] if stall else c[10])):
            trial = q + alpha * dq
            new = evaluate(trial, *args)
            evals += 1
            reach = _to_contact(ev[3], new[3], c[13]) if alpha == 1.0 else 1.0
            if reach < 1.0:  # stop where a new contact closes: its stiffness is unknown
                trial = q + reach * dq
                new = evaluate(trial, *args)
                evals += 1
                break
            if alpha == 1.0 and not rel and c[16] > 0.0:  # on the support: keep it closed
                trial, new, more = _restore(trial, new, touch, kept, args)
                evals += more
            if alpha <= c[12] or _accept(ev[1], size, alpha, res, new, before, nf, rel, c):
                break
            alpha *= 0.5
        q, ev, damped[it] = trial, new, alpha
    return q, _converged(ev[0], nf, rel, c), int(c[2]), evals, ev
