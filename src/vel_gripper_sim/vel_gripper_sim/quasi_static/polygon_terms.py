"""The numpy oracle of the polygon evaluation's residual and tangent
(:func:`.kernel_polygon.evaluate`): the same formulation (its
module doc) as matrix products over the touching slots. Used by the tests only."""

from __future__ import annotations

from typing import Any

import numpy as np

from vel_gripper_sim.quasi_static import polygon
from vel_gripper_sim.quasi_static.geometry import FloatArray, perp
from vel_gripper_sim.quasi_static.polygon import IntArray


def fields(
    codes: IntArray,
    pts: FloatArray,
    poses: FloatArray,
    pose: FloatArray,
    sign: FloatArray,
    nf: int,
    nd: int,
) -> FloatArray:
    """Each body's velocity field at its point: (m, nd, 2)."""
    n = poses.shape[1]
    lk = n - nf
    out = np.zeros((len(codes), nd, 2))
    for i, (code, x) in enumerate(zip(codes, pts, strict=True)):
        if code < 2 * n:
            f, seg = divmod(int(code), n)
            upto = max(0, min(seg - lk + 1, nf))
            rel = x - poses[f, lk : lk + upto, :2]
            out[i, f * nf : f * nf + upto] = sign[f] * perp(rel)
        elif code == 2 * n + 3 and nd > 2 * nf:
            out[i, 2 * nf : 2 * nf + 2] = np.eye(2)
            out[i, 2 * nf + 2] = perp(x - pose[:2])
    return out


def turns(codes: IntArray, n: int, nf: int, nd: int, sign: FloatArray) -> FloatArray:
    """d(body angle)/dq of each body (m, nd)."""
    lk = n - nf
    out = np.zeros((len(codes), nd))
    for i, code in enumerate(codes):
        if code < 2 * n:
            f, seg = divmod(int(code), n)
            out[i, f * nf : f * nf + max(0, min(seg - lk + 1, nf))] = sign[f]
        elif code == 2 * n + 3 and nd > 2 * nf:
            out[i, 2 * nf + 2] = 1.0
    return out


def geometric(
    code: int,
    x: FloatArray,
    force: FloatArray,
    vv: FloatArray,
    poses: FloatArray,
    pose: FloatArray,
    sign: FloatArray,
    nf: int,
) -> FloatArray:
    """``-d(V_r(x) . f)/dq_s`` (nd, nd) of body ``code``'s fields, ``x`` moving as
    ``vv`` (nd, 2), ``f`` fixed in the world."""
    n, nd = poses.shape[1], len(vv)
    lk = n - nf
    out = np.zeros((nd, nd))
    if code < 2 * n:
        f, seg = divmod(int(code), n)
        for j in range(max(0, min(seg - lk + 1, nf))):
            w = vv.copy()
            before = slice(f * nf, f * nf + j)
            w[before] -= sign[f] * perp(poses[f, lk + j, :2] - poses[f, lk : lk + j, :2])
            out[f * nf + j] = -sign[f] * (perp(w) @ force)
    elif code == 2 * n + 3 and nd > 2 * nf:
        w = vv.copy()
        w[2 * nf : 2 * nf + 2] -= np.eye(2)
        out[2 * nf + 2] = -(perp(w) @ force)
    return out


def contact_terms(
    slots: IntArray,
    geo: Any,
    fr: Any,
    poses: FloatArray,
    pose: FloatArray,
    sign: FloatArray,
    nf: int,
    stiff: FloatArray,
    res: FloatArray,
    tan: FloatArray,
) -> None:
    """Add the touching slots' generalised forces and stiffness to ``res``, ``tan``."""
    touching, lam, ft, sliding, mu, sgn = fr
    idx = np.flatnonzero(touching)
    if not len(idx):
        return
    n, nd = poses.shape[1], len(res)
    sl, normal, pts = slots[idx], geo[1][idx], geo[2][idx]
    va = fields(sl[:, 0], pts, poses, pose, sign, nf, nd)
    vb = fields(sl[:, 1], pts, poses, pose, sign, nf, nd)
    rel = va - vb
    jn = np.einsum("mdk,mk->md", rel, normal)
    jt = np.einsum("mdk,mk->md", rel, perp(normal))
    edge = np.where(sl[:, 2] == 1, sl[:, 1], sl[:, 0])
    om = turns(edge, n, nf, nd, sign)
    lam, ft = lam[idx], ft[idx]
    kt = np.where(sliding[idx], 0.0, stiff[1])
    slide = np.where(sliding[idx], stiff[0] * mu[idx] * sgn[idx], 0.0)
    res += jn.T @ lam + jt.T @ ft
    tan += jn.T @ (stiff[0] * jn + ft[:, None] * om)
    tan += jt.T @ (kt[:, None] * jt + slide[:, None] * jn - lam[:, None] * om)
    force = lam[:, None] * normal + ft[:, None] * perp(normal)
    for i in range(len(idx)):
        vv = va[i] if sl[i, 2] == 1 else vb[i]
        for code, sigma in ((sl[i, 0], 1.0), (sl[i, 1], -1.0)):
            tan += sigma * geometric(code, pts[i], force[i], vv, poses, pose, sign, nf)


def assemble(
    q: FloatArray,
    scal: FloatArray,
    hand: Any,
    law_fn: Any,
    shapes: Any,
    slots: IntArray,
    mem: Any,
    stiff: FloatArray,
    hand_geometry: Any,
) -> tuple[FloatArray, FloatArray, Any, Any]:
    """Residual, tangent, geometry and friction of state ``q``: the kernel's inputs,
    plus the fold law's callables ``law_fn`` = (wall_moment, stiffness) and the
    :class:`HandGeometry` the poses come from."""
    n, nf, released, k = int(scal[0]), int(scal[1]), scal[2] > 0.0, scal[3]
    mass, g, rest, reg, slop = scal[6], scal[7], scal[8], scal[9], scal[10]
    nd = 2 * nf + (3 if released else 0)
    lk = n - nf
    phi = np.zeros((2, n))
    phi[0, lk:], phi[1, lk:] = q[:nf], q[nf : 2 * nf]
    pose = np.asarray(q[2 * nf : 2 * nf + 3] if released else scal[11:14])
    poses = hand_geometry.poses(phi)
    boxes = polygon.box_corners(poses, shapes[0], shapes[1])
    obj = polygon.object_world(shapes[2], pose)
    geo = polygon.slot_geometry(boxes, obj, shapes[3], shapes[4], slots, n)
    fold = k * phi[:, lk:].ravel()
    res = np.zeros(nd)
    res[: 2 * nf] = rest - law_fn[0](fold)
    tan = np.zeros((nd, nd))
    tan[np.arange(2 * nf), np.arange(2 * nf)] = k * law_fn[1](fold)
    if g != 0.0:
        lx, ly = hand[5], hand[6]
        c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
        cog_x = poses[..., 0] + c * lx - s * ly
        suffix = np.cumsum((-g * hand[7] * cog_x)[:, ::-1], axis=1)[:, ::-1]
        res[: 2 * nf] += (hand[0][:, None] * (suffix + g * poses[..., 0] * hand[8]))[:, lk:].ravel()
    if released:
        res[2 * nf : 2 * nf + 2] += scal[14:16]
        res[2 * nf + 1] -= mass * g
        res[2 * nf :] += scal[16:19]
    fr = polygon.pair_friction(poses, pose, geo, mem, shapes[5], slots, stiff, slop)
    contact_terms(slots, geo, fr, poses, pose, hand[0], nf, stiff, res, tan)
    tan[np.arange(nd), np.arange(nd)] += reg
    return res, tan, geo, fr
