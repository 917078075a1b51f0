"""The polygon evaluation's residual and tangent (:func:`evaluate`), compiled: the
slots' forces (:mod:`.kernel_polygon`) as generalised forces, with the penalty, stick
or sliding stiffness, the forces' turn with their outline's body and the geometric
stiffness (module doc of :mod:`.kernel_polygon`). Oracle: :mod:`.polygon_terms`."""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from vel_gripper_sim.quasi_static.kernel import _gravity, _interp, _poses, _wall_moment
from vel_gripper_sim.quasi_static.kernel_polygon import (
    _box_corners,
    _object_world,
    pair_friction,
    slot_geometry,
)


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
    """Add ``-sigma d(V_r(x) . f)/dq_s`` of body ``code``'s fields ``V_r`` to ``tan``,
    ``x`` moving as ``vv`` (the vertex body's field), ``f`` fixed in the world."""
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
