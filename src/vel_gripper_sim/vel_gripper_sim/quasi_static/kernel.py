"""The quasi-static evaluation compiled: geometry, contact detection, friction return map,
residual and tangent of one state in one call (:func:`evaluate`), and the damped Newton
iteration on it (:func:`newton`).

The same formulation as the numpy oracle (:mod:`.reference`, which
``tests/unit/test_sim_qs_kernel.py`` holds it equal to on random states), written as
loops over the 12-43 unknowns and 2 n + 3 candidates: the numpy form spent ~0.65 ms an
evaluation in ~150 calls on arrays of 2-42 rows (call overhead, not arithmetic).
``cache=True``: the first call in a fresh clone compiles (seconds), later processes load
the cached machine code.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

#: Kernel outputs, in order: residual, tangent, segment poses (2, n, 3), and per
#: candidate gap, normal, finger-side point, turn radius, touching, normal force,
#: friction force, sliding, friction coefficient, sign of the trial stick force.
N_OUTPUTS = 13


@numba.njit(cache=True)
def _interp(x: float, xp: Any, fp: Any) -> float:
    """``np.interp`` at one point, numpy's formula (numba's own costs 0.7 us a call on
    the 3143-point table: 56 us of a full-mode evaluation's 80, measured)."""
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
def _circle_box(cx: float, cy: float, radius: float, frame: Any, ext: Any) -> Any:
    """:func:`geometry.circle_boxes` for one box: gap, normal, point, turn radius."""
    c, s = math.cos(frame[2]), math.sin(frame[2])
    dx, dy = cx - frame[0], cy - frame[1]
    u, v = c * dx + s * dy, c * dy - s * dx
    uc = min(max(u, 0.0), ext[0])
    vc = min(max(v, ext[1]), ext[2])
    d = math.hypot(uc - u, vc - v)
    inside = d == 0.0
    sign = 1.0
    if inside:
        # The centre inside the box: its nearest face, the normal pointing out of it.
        faces = (u, ext[0] - u, v - ext[1], ext[2] - v)
        face, d = 0, faces[0]
        for i in range(1, 4):
            if faces[i] < d:
                face, d = i, faces[i]
        if face < 2:
            uc = 0.0 if face == 0 else ext[0]
        else:
            vc = ext[1] if face == 2 else ext[2]
        sign = -1.0
    safe = max(d, 1e-15)
    nu, nv = sign * (uc - u) / safe, sign * (vc - v) / safe
    corner = uc != u and vc != v and not inside
    return (
        sign * d - radius,
        c * nu - s * nv,
        s * nu + c * nv,
        frame[0] + c * uc - s * vc,
        frame[1] + s * uc + c * vc,
        d if corner else 0.0,
    )


@numba.njit(cache=True)
def _circle_capsule(cx: float, cy: float, radius: float, palm: Any) -> Any:
    """:func:`geometry.circle_capsule`: palm = (ax, ay, bx, by, capsule radius)."""
    ax, ay, ex, ey = palm[0], palm[1], palm[2] - palm[0], palm[3] - palm[1]
    t = min(max(((cx - ax) * ex + (cy - ay) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
    px, py = ax + t * ex, ay + t * ey
    d = math.hypot(px - cx, py - cy)
    nx, ny = (px - cx) / max(d, 1e-15), (py - cy) / max(d, 1e-15)
    return d - palm[4] - radius, nx, ny, px - palm[4] * nx, py - palm[4] * ny


@numba.njit(cache=True)
def _geometry(poses: Any, pose: Any, radius: float, hand: Any, palm: Any, m: int) -> Any:
    """Gap, normal, finger-side point and turn radius of every candidate: the finger
    boxes, the two mounts (``hand[3]``: their frames), the palm (if ``m`` counts it)."""
    n = poses.shape[1]
    gap, turn = np.zeros(m), np.zeros(m)
    normal, point = np.zeros((m, 2)), np.zeros((m, 2))
    extents, mount_frames = hand[4], hand[3]
    for b in range(2 * n + 2):
        frame = poses[b // n, b % n] if b < 2 * n else mount_frames[b - 2 * n]
        g, nx, ny, px, py, r = _circle_box(pose[0], pose[1], radius, frame, extents[b])
        gap[b], normal[b, 0], normal[b, 1], point[b, 0], point[b, 1], turn[b] = g, nx, ny, px, py, r
    if m > 2 * n + 2:
        g, nx, ny, px, py = _circle_capsule(pose[0], pose[1], radius, palm)
        gap[m - 1], normal[m - 1, 0], normal[m - 1, 1] = g, nx, ny
        point[m - 1, 0], point[m - 1, 1] = px, py
    return gap, normal, point, turn


@numba.njit(cache=True)
def _friction(poses: Any, pose: Any, geo: Any, mem: Any, mu: float, stiff: Any, slop: float) -> Any:
    """Touching candidates, their normal force, friction force (along perp(normal)),
    sliding, friction coefficient and trial sign: the elastic stick's return map."""
    gap, normal = geo[0], geo[1]
    force, finger_local, object_local, donor = mem
    n, m = poses.shape[1], len(gap)
    touching = gap + slop < 0.0
    lam, ft, mu_c, sgn = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)
    sliding = np.zeros(m, dtype=np.bool_)
    c0, s0 = math.cos(pose[2]), math.sin(pose[2])
    for a in range(m):
        if not touching[a]:
            continue
        lam[a] = -stiff[0] * (gap[a] + slop)
        lx, ly = finger_local[a, 0], finger_local[a, 1]  # mounts and palm: world frame
        if a < 2 * n:
            seg = poses[a // n, a % n]
            c, s = math.cos(seg[2]), math.sin(seg[2])
            lx, ly = seg[0] + c * lx - s * ly, seg[1] + s * lx + c * ly
        ox, oy = object_local[a, 0], object_local[a, 1]
        slip_x = lx - (pose[0] + c0 * ox - s0 * oy)
        slip_y = ly - (pose[1] + s0 * ox + c0 * oy)
        bx, by = force[a, 0], force[a, 1]
        # An inherited stick force counts only while its donor is out of contact.
        if donor[a] >= 0 and touching[donor[a]]:
            bx, by = 0.0, 0.0
        trial = (by - stiff[1] * slip_y) * normal[a, 0] - (bx - stiff[1] * slip_x) * normal[a, 1]
        mu_c[a] = mu if a < 2 * n + 2 else 0.0
        cap = mu_c[a] * lam[a]
        sgn[a] = np.sign(trial)
        sliding[a] = abs(trial) > cap
        ft[a] = sgn[a] * cap if sliding[a] else trial
    return touching, lam, ft, sliding, mu_c, sgn


@numba.njit(cache=True)
def _gravity(poses: Any, hand: Any, g: float, nf: int, res: Any) -> None:
    """The segments' weights' moments about each free joint (oracle's ``_gravity``)."""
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
def _rows(a: int, poses: Any, pose: Any, geo: Any, sign: Any, nf: int, nd: int) -> Any:
    """Candidate ``a``'s rows of d(finger point - object point)/dq on the normal (jn)
    and the tangent (jt), its normal's turn rate (omega) and its arms to the pivots."""
    normal, point, turn = geo[1], geo[2], geo[3]
    n = poses.shape[1]
    lk = n - nf
    nx, ny, px, py = normal[a, 0], normal[a, 1], point[a, 0], point[a, 1]
    jn, jt, om = np.zeros(nd), np.zeros(nd), np.zeros(nd)
    arm = np.zeros((nf, 2))
    corner = turn[a] > 0.0
    if a < 2 * n:
        f, seg = a // n, a % n
        for j in range(min(seg - lk + 1, nf)):
            lx, ly = px - poses[f, lk + j, 0], py - poses[f, lk + j, 1]
            arm[j, 0], arm[j, 1] = lx, ly
            col = f * nf + j
            jn[col] = sign[f] * (lx * ny - ly * nx)
            jt[col] = sign[f] * (lx * nx + ly * ny)
            om[col] = 0.0 if corner else sign[f]
    if nd > 2 * nf:
        ax, ay = px - pose[0], py - pose[1]
        jn[2 * nf], jn[2 * nf + 1], jn[2 * nf + 2] = -nx, -ny, nx * ay - ny * ax
        jt[2 * nf], jt[2 * nf + 1], jt[2 * nf + 2] = ny, -nx, -(ax * nx + ay * ny)
    if corner:
        om[:] = jt / turn[a]
        if nd > 2 * nf:
            om[2 * nf + 2] = 0.0
    return jn, jt, om, arm


@numba.njit(cache=True)
def _columns(a: int, n: int, nf: int, nd: int) -> Any:
    """The unknowns candidate ``a``'s point moves with: the free joints up to its
    segment, and the object's pose once released (mounts and palm: the object only)."""
    mine = min(a % n - (n - nf) + 1, nf) if a < 2 * n else 0
    cols = np.empty(max(mine, 0) + nd - 2 * nf, dtype=np.int64)
    for j in range(mine):
        cols[j] = (a // n) * nf + j
    for i in range(2 * nf, nd):
        cols[max(mine, 0) + i - 2 * nf] = i
    return cols


@numba.njit(cache=True)
def _contact_terms(
    poses: Any, pose: Any, geo: Any, fr: Any, sign: Any, nf: int, stiff: Any, res: Any, tan: Any
) -> None:
    """Add the contacts' generalised forces and stiffness (oracle's ``_contact_terms``:
    penalty, stick spring or sliding coupling, the forces' turn with their normal, and
    the geometric stiffness ``(x - p_max(j, m)) . f`` on the joints)."""
    touching, lam, ft, sliding, mu_c, sgn = fr
    normal, nd, n = geo[1], len(res), poses.shape[1]
    for a in range(len(touching)):
        if not touching[a]:
            continue
        jn, jt, om, arm = _rows(a, poses, pose, geo, sign, nf, nd)
        kt = 0.0 if sliding[a] else stiff[1]
        slide = stiff[0] * mu_c[a] * sgn[a] if sliding[a] else 0.0
        cols = _columns(a, n, nf, nd)  # the rest of the rows are zero
        for r in cols:
            res[r] += jn[r] * lam[a] + jt[r] * ft[a]
            for col in cols:
                tan[r, col] += jn[r] * (stiff[0] * jn[col] + ft[a] * om[col]) + jt[r] * (
                    kt * jt[col] + slide * jn[col] - lam[a] * om[col]
                )
        if a >= 2 * n:
            continue
        fx = lam[a] * normal[a, 0] - ft[a] * normal[a, 1]  # the force on the finger
        fy = lam[a] * normal[a, 1] + ft[a] * normal[a, 0]
        off = (a // n) * nf
        for j in range(nf):
            for k in range(nf):
                later = max(j, k)
                tan[off + j, off + k] += arm[later, 0] * fx + arm[later, 1] * fy


@numba.njit(cache=True)
def evaluate(
    q: Any, scal: Any, hand: Any, law: Any, palm: Any, mem: Any, stiff: Any, m: int
) -> Any:
    """Residual, tangent ``-dR/dq`` and the geometry and contacts of state ``q``.

    ``scal``: n, free joints a finger, released (0/1), k, radius, mu, object mass,
    gravity, rest moment, Levenberg shift, slop; then the support pose (3), pull (2)
    and hold (3). ``hand``: sign, base_xy, anchor_x, mount frames, extents, centre of
    mass x and y, masses, mass suffix (:class:`HandGeometry`), base angle. ``law``:
    angle grid, wall moments, stiffnesses. ``mem``: the friction memory (stick force,
    finger and object material points, donor). ``stiff``: normal and stick stiffness.
    ``m``: candidates (2 n + 2, + 1 with the palm). Returns the N_OUTPUTS arrays."""
    n, nf, released, k = int(scal[0]), int(scal[1]), scal[2] > 0.0, scal[3]
    radius, mu, mass, g, rest, reg, slop = (
        scal[4],
        scal[5],
        scal[6],
        scal[7],
        scal[8],
        scal[9],
        scal[10],
    )
    nd = 2 * nf + (3 if released else 0)
    lk = n - nf
    phi = np.zeros((2, n))
    phi[0, lk:] = q[:nf]
    phi[1, lk:] = q[nf : 2 * nf]
    pose = q[2 * nf : 2 * nf + 3] if released else scal[11:14]
    poses = _poses(phi, hand[0], hand[1], hand[9][0], hand[2])
    geo = _geometry(poses, pose, radius, hand, palm, m)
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
        res[2 * nf + 1] += scal[15]
        res[2 * nf + 1] -= mass * g
        for i in range(3):
            res[2 * nf + i] += scal[16 + i]
    fr = _friction(poses, pose, geo, mem, mu, stiff, slop)
    _contact_terms(poses, pose, geo, fr, hand[0], nf, stiff, res, tan)
    for i in range(nd):
        tan[i, i] += reg
    return res, tan, poses, geo[0], geo[1], geo[2], geo[3], fr[0], fr[1], fr[2], fr[3], fr[4], fr[5]


# -- the damped Newton iteration, compiled with its evaluations: one call a load step, no
# Python between the iterations (the numpy loop cost ~0.2 ms an evaluation beside the
# kernel's ~0.02 ms). One file with the kernel: numba's cache tracks a function's own file
# only, so a Newton loop cached in another file kept running an edited kernel's old code
# (seen here). The damping's reasons are in solver.solve's docstring.

#: Convergence: joint moments (N m), object forces (N) and torque (N m); 1e-5 N against
#: the 3-16 N contact forces of the scenes (the answers move by under 1e-5 N from the
#: 10x tighter tolerances, measured).
TOL_MOMENT_NM = 1e-6
TOL_FORCE_N = 1e-5
#: A load step not converged in this many iterations is split by the caller (fewer
#: iterations on a step that will fail cost less than the split's smaller steps).
MAX_ITERATIONS = 12
#: A Newton run whose residual has not fallen below STALL_RATIO of what it was
#: STALL_ITERATIONS iterations before gives up (the caller splits the load step).
STALL_ITERATIONS = 5
STALL_RATIO = 0.9
#: A load step whose Newton step has not halved in SLOW_ITERATIONS iterations is given
#: up for the caller to split (measured: full-mode hold 276 -> 207 evaluations), unless
#: the run is ``patient`` (the pull-out search's confirming run).
SLOW_ITERATIONS = 6
SLOW_RATIO = 0.5
#: With ``stall``, a Newton step that would move the object further than this (m) means
#: the tangent has (nearly) no stiffness against the load left: past a limit point.
RUNAWAY_M = 0.05
#: Largest Newton move per iteration: joint (rad), object (m), object turn (rad).
MAX_JOINT_STEP_RAD = 0.05
MAX_OBJECT_STEP_M = 1e-3
#: Damping: a step is halved at most MAX_HALVINGS times, down to MIN_DAMPING of it.
MAX_HALVINGS = 5
#: In the pull-out search, where a failing step is expected, fewer.
STALL_HALVINGS = 2
MIN_DAMPING = 0.1
#: A run whose full Newton step has grown more than this factor in each of two
#: iterations in a row is given up (the load step split) before the slow test would;
#: likewise one damped to CRAWL_DAMPING of its step or less in two iterations in a row
#: while its full step grew. Both end the polygon object's runs (kernel_polygon), the
#: round object's only once it is released (its first closing step converges through
#: such a start). Measured: on the box holds, the released round holds and the ramp they
#: fired on no run that would have converged (the answers unchanged bit for bit; the
#: full-mode cylinder hold 207 -> 171 evaluations, block_202g 180 -> 161, 207g 231 -> 208).
DIVERGING_RATIO = 2.0
CRAWL_DAMPING = 0.125


@numba.njit(cache=True)
def converged(res: Any, nf: int, released: bool) -> bool:
    """Every joint moment and object force within its tolerance."""
    for i in range(2 * nf):
        if abs(res[i]) > TOL_MOMENT_NM:
            return False
    if released:
        return bool(
            abs(res[2 * nf]) <= TOL_FORCE_N
            and abs(res[2 * nf + 1]) <= TOL_FORCE_N
            and abs(res[2 * nf + 2]) <= TOL_MOMENT_NM
        )
    return True


@numba.njit(cache=True)
def _norm(v: Any, nf: int, released: bool, joint: float, obj: float) -> float:
    """Euclidean norm of ``v`` with the joints' and the torque's entries over ``joint``
    and the object's forces or moves over ``obj``."""
    acc = 0.0
    for i in range(len(v)):
        scale = obj if released and 2 * nf <= i < 2 * nf + 2 else joint
        acc += (v[i] * (1.0 / scale)) ** 2  # as the numpy form scaled it
    return math.sqrt(acc)


@numba.njit(cache=True)
def scaled_norm(res: Any, nf: int, released: bool) -> float:
    """The residual's size in units of its tolerances."""
    return _norm(res, nf, released, TOL_MOMENT_NM, TOL_FORCE_N)


@numba.njit(cache=True)
def step_norm(dq: Any, nf: int, released: bool) -> float:
    """A Newton step's size, the object's moves in units of MAX_OBJECT_STEP_M against
    the joints' in MAX_JOINT_STEP_RAD."""
    return _norm(dq, nf, released, MAX_JOINT_STEP_RAD, MAX_OBJECT_STEP_M)


@numba.njit(cache=True)
def limit(dq: Any, nf: int, released: bool) -> Any:
    """``dq`` shrunk so no joint turns, and the object neither moves nor turns, more
    than the per-iteration limits."""
    worst = 0.0
    for i in range(2 * nf):
        worst = max(worst, abs(dq[i]) / MAX_JOINT_STEP_RAD)
    if released:
        moved = max(abs(dq[2 * nf]), abs(dq[2 * nf + 1])) / MAX_OBJECT_STEP_M
        worst = max(worst, moved, abs(dq[2 * nf + 2]) / MAX_JOINT_STEP_RAD)
    return dq / max(1.0, worst)


@numba.njit(cache=True)
def lu_factor(a: Any) -> Any:
    """LU factors of ``a`` with partial pivoting (rows swapped as ``piv`` lists) and
    whether every pivot is nonzero: factored once an iteration for the step and the
    damping's correction (numba's solve factors anew each call)."""
    lu = a.copy()
    nd = len(a)
    piv = np.arange(nd)
    for c in range(nd):
        p = c
        for r in range(c + 1, nd):
            if abs(lu[r, c]) > abs(lu[p, c]):
                p = r
        if lu[p, c] == 0.0:
            return lu, piv, False
        if p != c:
            for j in range(nd):
                lu[c, j], lu[p, j] = lu[p, j], lu[c, j]
            piv[c], piv[p] = piv[p], piv[c]
        for r in range(c + 1, nd):
            f = lu[r, c] / lu[c, c]
            lu[r, c] = f
            if f != 0.0:  # the tangent's two finger blocks do not couple
                for j in range(c + 1, nd):
                    lu[r, j] -= f * lu[c, j]
    return lu, piv, True


@numba.njit(cache=True)
def lu_solve(factors: Any, b: Any) -> Any:
    """``x`` with ``a x = b`` from :func:`lu_factor`'s factors of ``a``."""
    lu, piv = factors[0], factors[1]
    nd = len(b)
    x = b[piv].copy()
    for r in range(nd):
        for j in range(r):
            x[r] -= lu[r, j] * x[j]
    for r in range(nd - 1, -1, -1):
        for j in range(r + 1, nd):
            x[r] -= lu[r, j] * x[j]
        x[r] /= lu[r, r]
    return x


@numba.njit(cache=True)
def _acceptable(
    factors: Any, size: float, alpha: float, res: Any, new: Any, before: Any, nf: int, rel: bool
) -> bool:
    """Keep a damped step: its scaled residual falls, or the old tangent's correction
    at the trial is below ``(1 - alpha / 2)`` of the step (only while the trial keeps
    every contact it had); never a trial that lets a held object float free."""
    after = new[7]
    if rel and before.any() and not after.any():
        return False  # a free-floating object has no stiffness: never a useful iterate
    if scaled_norm(new[0], nf, rel) < scaled_norm(res, nf, rel):
        return True
    if np.any(before & ~after):
        return False  # the old tangent's stiffness from a lost contact no longer exists
    correction = lu_solve(factors, new[0])  # the old tangent's
    return step_norm(correction, nf, rel) <= (1.0 - 0.5 * alpha) * size


@numba.njit(cache=True)
def evaluate_at(q: Any, inputs: Any) -> Any:
    """:func:`evaluate` at ``q`` (``inputs``: :func:`.solver.kernel_inputs`). Python
    calls this, not the kernel itself: with the Newton loop cached in another file, the
    kernel called from Python after it had run failed to box its result (numba 0.68:
    "NRT_adapt_ndarray_to_python: descr is NULL", seen once)."""
    return evaluate(q, *inputs)


@numba.njit(cache=True)
def newton(q0: Any, inputs: Any, stall: bool, patient: bool) -> Any:
    """Damped Newton from ``q0`` (``inputs``: :func:`.solver.kernel_inputs`): the end
    state, whether it converged, its iterations and evaluations, and its evaluation."""
    nf, rel = int(inputs[0][1]), inputs[0][2] > 0.0
    q = q0.copy()
    ev = evaluate(q, *inputs)
    evals = 1
    history, fulls = np.zeros(MAX_ITERATIONS), np.zeros(MAX_ITERATIONS)
    damped = np.ones(MAX_ITERATIONS)
    for it in range(MAX_ITERATIONS):
        res, before = ev[0], ev[7]
        if converged(res, nf, rel):
            return q, True, it, evals, ev
        factors = lu_factor(ev[1])
        if not factors[2]:  # a singular tangent: the caller splits the step
            return q, False, it, evals, ev
        full = lu_solve(factors, res)
        if stall and rel and math.sqrt(full[2 * nf] ** 2 + full[2 * nf + 1] ** 2) > RUNAWAY_M:
            return q, False, it, evals, ev  # no stiffness left: runs away
        dq = limit(full, nf, rel)
        size = step_norm(dq, nf, rel)
        history[it], fulls[it] = size, step_norm(full, nf, rel)
        ratio, last = DIVERGING_RATIO, fulls[it - 2 : it]
        grew = it >= 2 and fulls[it] > ratio * last[1] > ratio**2 * last[0]
        crawl = it >= 2 and np.max(damped[it - 2 : it]) <= CRAWL_DAMPING and fulls[it] > last[0]
        if rel and (grew or crawl) and not (stall or patient):
            return q, False, it, evals, ev  # released: split now, not at the slow test
        if stall and it >= STALL_ITERATIONS and size > STALL_RATIO * history[it - STALL_ITERATIONS]:
            return q, False, it, evals, ev  # stalled: give the step up
        slow = it >= SLOW_ITERATIONS and size > SLOW_RATIO * history[it - SLOW_ITERATIONS]
        if slow and not (stall or patient):
            return q, False, it, evals, ev  # not converging: split
        alpha, trial, new = 1.0, q, ev
        for _ in range(STALL_HALVINGS if stall else MAX_HALVINGS):
            trial = q + alpha * dq
            new = evaluate(trial, *inputs)
            evals += 1
            if alpha <= MIN_DAMPING or _acceptable(factors, size, alpha, res, new, before, nf, rel):
                break
            alpha *= 0.5
        q, ev, damped[it] = trial, new, alpha
    return q, converged(ev[0], nf, rel), MAX_ITERATIONS, evals, ev
