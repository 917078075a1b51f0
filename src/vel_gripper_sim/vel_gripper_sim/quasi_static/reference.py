"""The numpy oracle of the quasi-static evaluation: the residual, tangent and contacts
of one state in array arithmetic, the formulation as first written (docs/quasi-static.md,
"Formulation"). The solver runs the compiled :func:`.kernel.evaluate`;
``tests/unit/test_sim_qs_kernel.py`` holds the two equal on random states. Used by the
tests only.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from vel_gripper_sim.quasi_static.geometry import FloatArray, circle_boxes, circle_capsule
from vel_gripper_sim.quasi_static.solver import (
    NORMAL_STIFFNESS_N_M,
    REGULARISATION,
    SLOP_M,
    STICK_STIFFNESS_N_M,
    Contacts,
    Geometry,
    Memory,
    Problem,
)


def geometry_of(prob: Problem, phi: FloatArray, pose: FloatArray) -> Geometry:
    """Segment poses (2, n, 3) and, for every candidate ``index`` (the segments of both
    fingers, then the two mounts, then the palm), its gap, normal, finger-side point and
    the radius its normal turns about."""
    poses = prob.hand.poses(phi)
    centre = pose[:2]
    gap, normal, point, turn = circle_boxes(
        centre, prob.radius, prob.hand.frames(poses), prob.hand.extents
    )
    index = np.arange(len(gap) + (prob.palm is not None))
    if prob.palm is not None:
        g, n, pt = circle_capsule(centre, prob.radius, *prob.palm)
        gap, normal = np.append(gap, g), np.vstack((normal, n))
        point = np.vstack((point, pt))
        turn = np.append(turn, 0.0)  # the palm's flat face: its normal is fixed
    return {
        "poses": poses,
        "index": index,
        "gap": gap,
        "normal": normal,
        "point": point,
        "turn": turn,
    }


def _material_points(
    prob: Problem, poses: FloatArray, pose: FloatArray, cand: NDArray[np.int_], mem: Memory
) -> FloatArray:
    """Finger material point minus object material point (m, 2) of the remembered
    contacts ``cand``: the slip since the last converged step."""
    n = prob.fingers[0].n
    local = mem.finger_local[cand]
    fx, fy = local[:, 0].copy(), local[:, 1].copy()  # mounts and palm: the world frame
    mine = cand < 2 * n
    if np.any(mine):
        seg = poses.reshape(-1, 3)[cand[mine]]
        c, s = np.cos(seg[:, 2]), np.sin(seg[:, 2])
        lx, ly = local[mine, 0], local[mine, 1]
        fx[mine] = seg[:, 0] + c * lx - s * ly
        fy[mine] = seg[:, 1] + s * lx + c * ly
    c0, s0 = math.cos(pose[2]), math.sin(pose[2])
    ol = mem.object_local[cand]
    out = np.empty((len(cand), 2))
    out[:, 0] = fx - (pose[0] + c0 * ol[:, 0] - s0 * ol[:, 1])
    out[:, 1] = fy - (pose[1] + s0 * ol[:, 0] + c0 * ol[:, 1])
    return out


def friction_of(cand: NDArray[np.int_], prob: Problem) -> FloatArray:
    """Friction coefficient of each candidate: fingers and mounts ``mu``, the palm 0
    (pymunk's default friction of the world's palm segment)."""
    n_boxes = 2 * prob.fingers[0].n + 2
    return np.where(cand < n_boxes, prob.mu, 0.0)


def _contact_forces(
    prob: Problem, geo: Geometry, pose: FloatArray, mem: Memory
) -> tuple[Contacts, FloatArray]:
    """The active contacts' forces and, per contact, the sign of its trial stick force
    (the direction a sliding contact's friction takes)."""
    touching = np.flatnonzero(geo["gap"] + SLOP_M < 0.0)
    cand = geo["index"][touching]
    normal = geo["normal"][touching]
    lam = -NORMAL_STIFFNESS_N_M * (geo["gap"][touching] + SLOP_M)
    slip = _material_points(prob, geo["poses"], pose, cand, mem)
    base = mem.force[cand]
    if len(mem.donor):
        donor = mem.donor[cand]
        # An inherited stick force counts only while its donor is out of contact.
        donor_touching = (donor[:, None] == cand[None, :]).any(axis=1)
        base = np.where(donor_touching[:, None], 0.0, base)
    stick = base - STICK_STIFFNESS_N_M * slip
    trial = stick[:, 1] * normal[:, 0] - stick[:, 0] * normal[:, 1]  # along (-ny, nx)
    mu = friction_of(cand, prob)
    cap = mu * lam
    sliding = np.abs(trial) > cap
    ft = np.where(sliding, np.sign(trial) * cap, trial)
    contacts = Contacts(
        cand, geo["point"][touching], normal, lam, ft, sliding, mu, geo["turn"][touching]
    )
    return contacts, np.sign(trial)


def assemble(
    prob: Problem, q: FloatArray, mem: Memory
) -> tuple[FloatArray, FloatArray, Contacts, Geometry]:
    """Residual (generalised forces, zero at equilibrium), tangent ``-dR/dq`` and the
    active contacts at ``q``."""
    phi, pose = prob.split(q)
    geo = geometry_of(prob, phi, pose)
    poses = geo["poses"]
    nf = prob.n_free
    res = np.zeros(prob.n_dof)
    tan = np.zeros((prob.n_dof, prob.n_dof))
    # Fold law at every free joint: a joint takes 1/k of its fold's angle.
    fold = prob.k * phi[:, prob.locked :].ravel()
    res[: 2 * nf] = prob.rest_moment() - prob.law.wall_moment(fold)  # the model's M(P, phi)
    step = prob.n_dof + 1  # along the flattened diagonal
    tan.flat[: 2 * nf * step : step] = prob.k * prob.law.stiffness(fold)
    _gravity(prob, poses, res)
    if prob.released:
        res[2 * nf : 2 * nf + 2] += prob.pull
        res[2 * nf + 1] -= prob.mass * prob.gravity
        res[2 * nf :] += prob.hold
    contacts, sign = _contact_forces(prob, geo, pose, mem)
    if len(contacts.candidate):
        _contact_terms(prob, poses, pose, contacts, sign, res, tan)
    tan.flat[:: prob.n_dof + 1] += REGULARISATION
    return res, tan, contacts, geo


def _contact_terms(
    prob: Problem,
    poses: FloatArray,
    pose: FloatArray,
    c: Contacts,
    sign: FloatArray,
    res: FloatArray,
    tan: FloatArray,
) -> None:
    """Add the contacts' generalised forces to ``res`` and their stiffness to ``tan``.

    Rows ``jn``, ``jt`` (m, n_dof) of d(finger point - object point)/dq projected on the
    normal and the tangent: turning free joint ``j`` moves a point ``x`` of segment
    ``i >= j`` by ``sign perp(x - p_j)`` (mounts and palm do not move); the object's pose
    moves its own point. Stiffness: the penalty ``kappa_n jn^T jn``, the stick spring
    ``kappa_t jt^T jt`` or the sliding coupling ``kappa_n mu s jt^T jn``; the geometric
    stiffness on the joints (``-dQ_j/dphi_m = (x - p_max(j, m)) . f`` for ``j, m <= i``,
    ``f`` held in the world frame); and the forces turning with their normal (``n``
    turned by ``w``: ``f`` gains ``w (lam t - f_t n)``; on a box edge ``w`` is the
    segment's turn, ``sign`` per free joint up to it; at a corner the corner's move
    across the normal over its distance to the centre, which the object's own turn does
    not move; a static edge does not turn)."""
    n, nf, lk, m = prob.fingers[0].n, prob.n_free, prob.locked, len(c.candidate)
    nx, ny = c.normal[:, 0], c.normal[:, 1]  # the tangent is (-ny, nx)
    on_finger = c.candidate < 2 * n
    finger = np.where(on_finger, c.candidate // n, 0)
    upto = (prob.joint_index[None, :] <= (c.candidate % n - lk)[:, None]) & on_finger[:, None]
    pivots = poses[finger, lk:, :2]  # (m, nf, 2)
    lx = np.where(upto, c.point[:, 0, None] - pivots[..., 0], 0.0)
    ly = np.where(upto, c.point[:, 1, None] - pivots[..., 1], 0.0)
    sgn = prob.hand.sign[finger][:, None]
    jn = np.zeros((m, prob.n_dof))
    jt = np.zeros((m, prob.n_dof))
    omega = np.zeros((m, prob.n_dof))
    rows = np.arange(m)
    corner = c.turn_radius > 0.0
    for out, rows_of in (
        (jn, sgn * (lx * ny[:, None] - ly * nx[:, None])),
        (jt, sgn * (lx * nx[:, None] + ly * ny[:, None])),
        (omega, np.where(corner[:, None], 0.0, sgn * upto)),
    ):
        block = np.zeros((m, 2, nf))
        block[rows, finger] = rows_of  # each contact's finger's columns
        out[:, : 2 * nf] = block.reshape(m, 2 * nf)
    if prob.released:
        ax, ay = c.point[:, 0] - pose[0], c.point[:, 1] - pose[1]
        jn[:, 2 * nf], jn[:, 2 * nf + 1], jn[:, 2 * nf + 2] = -nx, -ny, nx * ay - ny * ax
        jt[:, 2 * nf], jt[:, 2 * nf + 1], jt[:, 2 * nf + 2] = ny, -nx, -(ax * nx + ay * ny)
    if np.any(corner):
        omega[corner] = jt[corner] / c.turn_radius[corner, None]
        if prob.released:
            omega[corner, 2 * nf + 2] = 0.0
    lam, ft = c.normal_force, c.friction_force
    res += jn.T @ lam + jt.T @ ft
    # The stick spring where sticking, the sliding coupling where sliding, in one product.
    kt = np.where(c.sliding, 0.0, STICK_STIFFNESS_N_M)
    slide = np.where(c.sliding, NORMAL_STIFFNESS_N_M * c.mu * sign, 0.0)
    tan += jn.T @ (NORMAL_STIFFNESS_N_M * jn + ft[:, None] * omega)
    tan += jt.T @ (kt[:, None] * jt + slide[:, None] * jn - lam[:, None] * omega)
    fx, fy = lam * nx - ft * ny, lam * ny + ft * nx  # the force on the finger
    dots = lx * fx[:, None] + ly * fy[:, None]  # (m, nf); 0 beyond each segment
    later = prob.later_index
    for f in range(2):
        mine = on_finger & (finger == f)
        if np.any(mine):
            tan[f * nf : (f + 1) * nf, f * nf : (f + 1) * nf] += dots[mine].sum(axis=0)[later]


def _gravity(prob: Problem, poses: FloatArray, res: FloatArray) -> None:
    """Add the segments' weights' moments about each free joint to ``res``: the weight
    of segment ``i`` at its centre of mass ``c_i`` has moment ``sign (c_i - p_j) x w``
    about joint ``j <= i``, with ``w = (0, -m_i g)``."""
    if prob.gravity == 0.0:
        return
    hand, nf = prob.hand, prob.n_free
    lx, ly = hand.cog_x_local
    c, s = np.cos(poses[..., 2]), np.sin(poses[..., 2])
    cog_x = poses[..., 0] + c * lx - s * ly  # (2, n)
    g = prob.gravity
    moment_suffix = np.cumsum((-g * hand.masses * cog_x)[:, ::-1], axis=1)[:, ::-1]
    q_j = hand.sign[:, None] * (moment_suffix + g * poses[..., 0] * hand.mass_suffix)
    res[: 2 * nf] += q_j[:, prob.locked :].ravel()
