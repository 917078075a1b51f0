"""The numpy oracle of the polygon evaluation's geometry and friction
(:mod:`.kernel_polygon`): every slot of :mod:`.pairs` in array arithmetic, written
apart from the compiled loops so ``tests/unit/test_sim_qs_polygon.py`` can hold the
two equal. Used by the tests only.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vel_gripper_sim.quasi_static.geometry import FloatArray, perp
from vel_gripper_sim.quasi_static.kernel_polygon import FAR_M

IntArray = NDArray[np.int64]


def box_corners(poses: FloatArray, box_local: FloatArray, mounts: FloatArray) -> FloatArray:
    """World corners (2 n + 2, 4, 2) of the finger boxes, then the mounts."""
    seg = poses.reshape(-1, 3)
    c, s = np.cos(seg[:, 2])[:, None], np.sin(seg[:, 2])[:, None]
    lx, ly = box_local[..., 0], box_local[..., 1]
    world = np.stack((seg[:, 0, None] + c * lx - s * ly, seg[:, 1, None] + s * lx + c * ly), -1)
    return np.concatenate((world, mounts))


def object_world(parts: FloatArray, pose: FloatArray) -> FloatArray:
    """The object's parts' vertices in the world."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    rot = np.array([[c, -s], [s, c]])
    return np.asarray(pose[:2] + parts @ rot.T)


def point_polygons(
    pts: FloatArray, polys: FloatArray, counts: IntArray
) -> tuple[FloatArray, FloatArray]:
    """Signed distance (m,) of each point (m, 2) to its convex polygon (m, V, 2; the
    first ``counts`` vertices), and the outward unit normal of the closest feature:
    inside, the deepest edge; outside, the nearest boundary point."""
    m, size = polys.shape[:2]
    nxt = (np.arange(size)[None, :] + 1) % counts[:, None]
    b = np.take_along_axis(polys, nxt[..., None], axis=1)
    e = b - polys
    valid = np.arange(size)[None, :] < counts[:, None]
    area = np.sum(np.where(valid, polys[..., 0] * b[..., 1] - b[..., 0] * polys[..., 1], 0.0), 1)
    orient = np.where(area > 0.0, 1.0, -1.0)[:, None]
    length = np.hypot(e[..., 0], e[..., 1])
    rel = pts[:, None, :] - polys
    side = orient * (e[..., 1] * rel[..., 0] - e[..., 0] * rel[..., 1]) / length
    side = np.where(valid, side, -np.inf)
    deepest = np.argmax(side, axis=1)
    rows = np.arange(m)
    best = side[rows, deepest]
    out_n = (
        orient[:, 0, None]
        * np.stack((e[rows, deepest, 1], -e[rows, deepest, 0]), -1)
        / length[rows, deepest, None]
    )
    t = np.clip(np.sum(rel * e, -1) / np.sum(e * e, -1), 0.0, 1.0)
    near = polys + t[..., None] * e
    dist = np.where(valid, np.linalg.norm(pts[:, None, :] - near, axis=-1), np.inf)
    closest = np.argmin(dist, axis=1)
    d = dist[rows, closest]
    inside = np.all(side <= 0.0, axis=1)
    away = (pts - near[rows, closest]) / np.where(inside, 1.0, d)[:, None]
    gap = np.where(inside, best, d)
    return gap, np.where(inside[:, None], out_n, away)


def point_capsule(pts: FloatArray, palm: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Signed distance of each point to the palm capsule, and the outward normal."""
    a, e = palm[:2], palm[2:4] - palm[:2]
    t = np.clip((pts - a) @ e / (e @ e), 0.0, 1.0)
    rel = pts - (a + t[:, None] * e)
    d = np.maximum(np.hypot(rel[:, 0], rel[:, 1]), 1e-15)
    return d - palm[4], rel / d[:, None]


def _far(pts: FloatArray, polys: FloatArray, counts: IntArray) -> NDArray[np.bool_]:
    """Points more than FAR_M outside their polygon's bounding box."""
    valid = (np.arange(polys.shape[1])[None, :] < counts[:, None])[..., None]
    lo = np.min(np.where(valid, polys, np.inf), axis=1)
    hi = np.max(np.where(valid, polys, -np.inf), axis=1)
    return np.any((pts < lo - FAR_M) | (pts > hi + FAR_M), axis=1)


def slot_geometry(
    boxes: FloatArray, obj: FloatArray, counts: IntArray, palm: FloatArray, slots: IntArray, n: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Every slot's gap, unit normal (from b toward a) and vertex."""
    size = obj.shape[1]
    vb, vi, ob, oi = slots[:, 3], slots[:, 4], slots[:, 5], slots[:, 6]
    on_obj = vb == 2 * n + 3
    flat = obj.reshape(-1, 2)
    pts = np.where(
        on_obj[:, None], flat[np.where(on_obj, vi, 0)], boxes[np.where(on_obj, 0, vb), vi % 4]
    )
    gap, normal = np.full(len(slots), FAR_M), np.zeros((len(slots), 2))
    cap = ob == 2 * n + 2
    gap[cap], normal[cap] = point_capsule(pts[cap], palm)
    poly_obj = ob == 2 * n + 3
    rest = ~cap
    padded = np.concatenate((boxes, np.repeat(boxes[:, -1:], max(size - 4, 0), axis=1)), 1)
    if size < 4:
        obj = np.concatenate((obj, np.repeat(obj[:, -1:], 4 - size, axis=1)), 1)
    width = max(size, 4)
    polys = np.where(
        poly_obj[rest, None, None],
        obj[oi[rest]][:, :width],
        padded[ob[rest] % len(boxes)][:, :width],
    )
    count = np.where(poly_obj[rest], counts[oi[rest]], 4)
    far = _far(pts[rest], polys, count)
    g, nrm = point_polygons(pts[rest], polys, count)
    idx = np.flatnonzero(rest)
    gap[idx] = np.where(far, FAR_M, g)
    normal[idx] = np.where(far[:, None], 0.0, nrm)
    flip = np.where(slots[:, 2] == 1, 1.0, -1.0)
    return gap, flip[:, None] * normal, pts


def frames(codes: IntArray, poses: FloatArray, pose: FloatArray) -> FloatArray:
    """Origin and angle (m, 3) of each body's frame (mounts and palm: the world)."""
    n = poses.shape[1]
    seg = poses.reshape(-1, 3)
    out = np.zeros((len(codes), 3))
    finger = codes < 2 * n
    out[finger] = seg[codes[finger]]
    out[codes == 2 * n + 3] = pose
    return out


def to_world(codes: IntArray, poses: FloatArray, pose: FloatArray, local: FloatArray) -> FloatArray:
    """Body-frame points ``local`` (m, 2) of bodies ``codes`` in the world."""
    fr = frames(codes, poses, pose)
    c, s = np.cos(fr[:, 2]), np.sin(fr[:, 2])
    x, y = local[:, 0], local[:, 1]
    return np.column_stack((fr[:, 0] + c * x - s * y, fr[:, 1] + s * x + c * y))


def pair_friction(
    poses: FloatArray,
    pose: FloatArray,
    geo: tuple[FloatArray, FloatArray, FloatArray],
    mem: tuple[FloatArray, FloatArray, FloatArray, IntArray],
    mu_of: FloatArray,
    slots: IntArray,
    stiff: FloatArray,
    slop: float,
) -> tuple[NDArray[np.bool_], FloatArray, FloatArray, NDArray[np.bool_], FloatArray, FloatArray]:
    """Touching, normal force, friction force, sliding, mu and trial sign per slot."""
    gap, normal = geo[0], geo[1]
    force, a_local, b_local, donor = mem
    touching = gap + slop < 0.0
    lam = np.where(touching, -stiff[0] * (gap + slop), 0.0)
    slip = to_world(slots[:, 0], poses, pose, a_local) - to_world(slots[:, 1], poses, pose, b_local)
    inherited = (donor >= 0) & touching[np.maximum(donor, 0)]
    stick = np.where(inherited[:, None], 0.0, force) - stiff[1] * slip
    trial = np.sum(stick * perp(normal), axis=1)
    mu = np.where(touching, mu_of[slots[:, 7]], 0.0)
    sliding = touching & (np.abs(trial) > mu * lam)
    sgn = np.where(touching, np.sign(trial), 0.0)
    ft = np.where(sliding, sgn * mu * lam, np.where(touching, trial, 0.0))
    return touching, lam, ft, sliding, mu, sgn
