"""One equilibrium of the two chains and a round object: the residual, its tangent and
the damped Newton iteration (the formulation is in the package README, "Quasi-static
fidelity").

Unknowns ``q``: the free joint angles of both fingers (model sign) and, once released,
the object's pose (x, y, angle). Equations: at every free joint the fold law's moment
``M(P, k phi_j)`` plus the moments of gravity and of the contact forces about the joint
is zero; on the object its weight, the pull and the contact forces balance. Contacts are
unilateral penalties on the gap beyond pymunk's collision slop (the dynamic world's
resting overlap), Coulomb friction an elastic stick with a return map onto the cone,
measured from the material points where the last converged load step left each contact.
numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.quasi_static.geometry import (
    FingerGeometry,
    circle_capsule,
    circle_polygons,
    cross,
    perp,
)

FloatArray = NDArray[np.float64]

#: Normal penalty (N/m): 20 N closes a contact 2 um beyond the slop, 1/500 of the
#: compliance of the stiffest grasp here (the locked tip, ~1 mm/N... see README).
NORMAL_STIFFNESS_N_M = 1e7
#: Stick stiffness (N/m) of Coulomb friction before it slips.
STICK_STIFFNESS_N_M = 1e7
#: Gap at which a contact closes (m): 0, where the dynamic reference rests (measured: its
#: contacts overlap under 1 um, well inside pymunk's 0.1 mm collision slop).
SLOP_M = 0.0
#: Convergence: joint moments (N m), object forces (N) and torque (N m).
TOL_MOMENT_NM = 1e-7
TOL_FORCE_N = 1e-6
MAX_ITERATIONS = 30
#: A Newton run whose residual has not fallen below STALL_RATIO of what it was
#: STALL_ITERATIONS iterations before gives up (the caller splits the load step).
STALL_ITERATIONS = 5
STALL_RATIO = 0.9
#: With ``stall``, a Newton step that would move the object further than this (m) means
#: the tangent has (nearly) no stiffness against the load left: past a limit point.
RUNAWAY_M = 0.05
#: Largest Newton move per iteration: joint (rad), object (m), object turn (rad).
MAX_JOINT_STEP_RAD = 0.05
MAX_OBJECT_STEP_M = 1e-3
#: Levenberg shift on the tangent's diagonal (units of the matching residual per unit q).
REGULARISATION = 1e-9


@dataclass
class Contacts:
    """The active contacts of one evaluation (finger-side points, normals from the
    object toward the finger, forces on the finger)."""

    candidate: NDArray[np.int_]
    point: FloatArray
    normal: FloatArray
    normal_force: FloatArray
    friction_force: FloatArray  # along perp(normal)
    sliding: NDArray[np.bool_]


@dataclass
class Memory:
    """Friction memory per contact candidate, from the last converged step: the
    tangential force vector on the finger and the material points (finger body frame,
    object body frame) at the contact then."""

    force: FloatArray
    finger_local: FloatArray
    object_local: FloatArray
    #: The candidate an idle one inherited its stick state from (-1: none): a contact
    #: that passes to the next segment of the finger keeps its friction.
    donor: NDArray[np.int_] = field(default_factory=lambda: np.zeros(0, dtype=int))


@dataclass
class Problem:
    """What an equilibrium depends on, besides ``q``."""

    law: FoldLaw
    fingers: tuple[FingerGeometry, FingerGeometry]
    k: int
    locked: int  # welded segments a finger (the rigid tendon lock)
    radius: float
    mu: float
    mass: float
    gravity: float
    pressure_pa: float = 0.0
    released: bool = False
    support: FloatArray = field(default_factory=lambda: np.zeros(3))
    pull: FloatArray = field(default_factory=lambda: np.zeros(2))
    #: What is left of the support's reaction (fx, fy, tz) on the released object,
    #: ramped to zero by the release.
    hold: FloatArray = field(default_factory=lambda: np.zeros(3))
    palm: tuple[FloatArray, FloatArray, float] | None = None

    @property
    def n_free(self) -> int:
        """Free joints a finger."""
        return self.fingers[0].n - self.locked

    @property
    def n_dof(self) -> int:
        """Unknowns: free joints of both fingers, and the object's pose once released."""
        return 2 * self.n_free + (3 if self.released else 0)

    def split(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Joint angles (2, n) with the locked ones 0, and the object pose (3,)."""
        n, nf = self.fingers[0].n, self.n_free
        phi = np.zeros((2, n))
        phi[0, self.locked :] = q[:nf]
        phi[1, self.locked :] = q[nf : 2 * nf]
        pose = q[2 * nf :] if self.released else self.support
        return phi, np.asarray(pose, dtype=float)


def _geometry(prob: Problem, phi: FloatArray, pose: FloatArray) -> dict[str, FloatArray]:
    """Segment poses, every candidate's gap, normal and finger-side point: the segments
    of both fingers, then the two mounts, then the palm."""
    poses = [f.poses(phi[i]) for i, f in enumerate(prob.fingers)]
    polys = np.concatenate(
        [f.corners(p) for f, p in zip(prob.fingers, poses, strict=True)]
        + [np.stack([f.mount_box for f in prob.fingers])]
    )
    centre = pose[:2]
    gap, normal, point = circle_polygons(centre, prob.radius, polys)
    if prob.palm is not None:
        g, n, pt = circle_capsule(centre, prob.radius, *prob.palm)
        gap, normal = np.append(gap, g), np.vstack((normal, n))
        point = np.vstack((point, pt))
    return {"poses": np.stack(poses), "gap": gap, "normal": normal, "point": point}


def _point_jacobians(
    prob: Problem, poses: FloatArray, cand: NDArray[np.int_], pts: FloatArray, pose: FloatArray
) -> FloatArray:
    """d(finger point - object point)/dq (m, 2, n_dof) of world points ``pts`` on
    candidates ``cand`` (mounts and palm do not move)."""
    n, nf = prob.fingers[0].n, prob.n_free
    jac = np.zeros((len(cand), 2, prob.n_dof))
    for f, geom in enumerate(prob.fingers):
        mine = (cand >= f * n) & (cand < (f + 1) * n)
        if not np.any(mine):
            continue
        seg = cand[mine] - f * n
        pivots = poses[f, prob.locked :, :2]  # (nf, 2)
        lever = pts[mine][:, None, :] - pivots[None, :, :]  # (m, nf, 2)
        cols = geom.sign * perp(lever)
        cols *= (np.arange(prob.locked, n)[None, :] <= seg[:, None])[..., None]
        jac[np.flatnonzero(mine), :, f * nf : (f + 1) * nf] = np.swapaxes(cols, 1, 2)
    if prob.released:
        jac[:, 0, 2 * nf] -= 1.0
        jac[:, 1, 2 * nf + 1] -= 1.0
        jac[:, :, 2 * nf + 2] -= perp(pts - pose[:2])
    return jac


def _material_points(
    prob: Problem, poses: FloatArray, pose: FloatArray, cand: NDArray[np.int_], mem: Memory
) -> FloatArray:
    """Finger material point minus object material point (m, 2) of the remembered
    contacts ``cand``: the slip since the last converged step."""
    n = prob.fingers[0].n
    finger_pts = mem.finger_local[cand].copy()
    for f in range(2):
        mine = (cand >= f * n) & (cand < (f + 1) * n)
        if np.any(mine):
            seg = cand[mine] - f * n
            local = mem.finger_local[cand[mine]]
            c, s = np.cos(poses[f, seg, 2]), np.sin(poses[f, seg, 2])
            finger_pts[mine] = poses[f, seg, :2] + np.column_stack(
                (c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1])
            )
    c, s = np.cos(pose[2]), np.sin(pose[2])
    ol = mem.object_local[cand]
    object_pts = pose[:2] + np.column_stack(
        (c * ol[:, 0] - s * ol[:, 1], s * ol[:, 0] + c * ol[:, 1])
    )
    return finger_pts - object_pts


def friction_of(cand: NDArray[np.int_], prob: Problem) -> FloatArray:
    """Friction coefficient of each candidate: fingers and mounts ``mu``, the palm 0
    (pymunk's default friction of the world's palm segment)."""
    n_boxes = 2 * prob.fingers[0].n + 2
    return np.where(cand < n_boxes, prob.mu, 0.0)


def _contact_forces(
    prob: Problem, geo: dict[str, FloatArray], pose: FloatArray, mem: Memory
) -> tuple[Contacts, FloatArray]:
    """The active contacts' forces and the matrix ``d f_t / d gap`` couplings: returns
    the contacts and, per contact, the slip tangent's stiffness (0 when sliding)."""
    cand = np.flatnonzero(geo["gap"] + SLOP_M < 0.0)
    normal = geo["normal"][cand]
    lam = -NORMAL_STIFFNESS_N_M * (geo["gap"][cand] + SLOP_M)
    tangent = perp(normal)
    slip = _material_points(prob, geo["poses"], pose, cand, mem)
    base = mem.force[cand]
    if len(mem.donor):
        # An inherited stick force counts only while its donor is out of contact.
        base = np.where(np.isin(mem.donor[cand], cand)[:, None], 0.0, base)
    trial = np.sum(base * tangent, axis=1) - STICK_STIFFNESS_N_M * np.sum(slip * tangent, axis=1)
    cap = friction_of(cand, prob) * lam
    sliding = np.abs(trial) > cap
    ft = np.where(sliding, np.sign(trial) * cap, trial)
    contacts = Contacts(cand, geo["point"][cand], normal, lam, ft, sliding)
    return contacts, np.sign(trial)


def assemble(
    prob: Problem, q: FloatArray, mem: Memory
) -> tuple[FloatArray, FloatArray, Contacts, dict[str, FloatArray]]:
    """Residual (generalised forces, zero at equilibrium), tangent ``-dR/dq`` and the
    active contacts at ``q``."""
    phi, pose = prob.split(q)
    geo = _geometry(prob, phi, pose)
    poses = geo["poses"]
    nf = prob.n_free
    res = np.zeros(prob.n_dof)
    tan = np.zeros((prob.n_dof, prob.n_dof))
    # Fold law at every free joint: a joint takes 1/k of its fold's angle.
    fold = prob.k * phi[:, prob.locked :].ravel()
    r_eq = prob.law.wall_moment(prob.law.equilibrium_angle(prob.pressure_pa))
    res[: 2 * nf] = r_eq - prob.law.wall_moment(fold)  # the model's M(P, phi)
    diag = np.arange(2 * nf)
    tan[diag, diag] = prob.k * prob.law.stiffness(fold)
    _gravity(prob, poses, res)
    if prob.released:
        res[2 * nf : 2 * nf + 2] += prob.pull + np.array([0.0, -prob.mass * prob.gravity])
        res[2 * nf :] += prob.hold
    contacts, sign = _contact_forces(prob, geo, pose, mem)
    if len(contacts.candidate):
        jac = _point_jacobians(prob, poses, contacts.candidate, contacts.point, pose)
        tangent = perp(contacts.normal)
        jn = np.einsum("mi,mid->md", contacts.normal, jac)
        jt = np.einsum("mi,mid->md", tangent, jac)
        res += jn.T @ contacts.normal_force + jt.T @ contacts.friction_force
        stick = ~contacts.sliding
        tan += NORMAL_STIFFNESS_N_M * jn.T @ jn
        tan += STICK_STIFFNESS_N_M * jt[stick].T @ jt[stick]
        mu = friction_of(contacts.candidate, prob)[contacts.sliding]
        coupling = (mu * sign[contacts.sliding])[:, None] * jt[contacts.sliding]
        tan += NORMAL_STIFFNESS_N_M * coupling.T @ jn[contacts.sliding]
        _geometric_stiffness(prob, poses, contacts, tangent, tan)
    tan[np.diag_indices_from(tan)] += REGULARISATION
    return res, tan, contacts, geo


def _geometric_stiffness(
    prob: Problem, poses: FloatArray, contacts: Contacts, tangent: FloatArray, tan: FloatArray
) -> None:
    """Add the contact forces' geometric stiffness on the joints: a force ``f`` at ``x``
    on segment ``i`` has moment ``sign (x - p_j) x f`` about joint ``j``; turning joint
    ``m`` moves ``x - p_j`` by ``sign perp(x - p_max(j, m))``, so ``-dQ_j/dphi_m =
    (x - p_max(j, m)) . f`` for ``j, m <= i`` (``f`` held in the world frame)."""
    n, nf, lk = prob.fingers[0].n, prob.n_free, prob.locked
    force = (
        contacts.normal_force[:, None] * contacts.normal
        + contacts.friction_force[:, None] * tangent
    )
    later = np.maximum.outer(np.arange(nf), np.arange(nf))
    for f in range(2):
        mine = np.flatnonzero((contacts.candidate >= f * n) & (contacts.candidate < (f + 1) * n))
        if not len(mine):
            continue
        seg = contacts.candidate[mine] - f * n - lk  # free-joint index of the segment
        lever = contacts.point[mine][:, None, :] - poses[f, lk:, :2][None]  # (m, nf, 2)
        dots = np.einsum("mki,mi->mk", lever, force[mine])
        dots = np.where(np.arange(nf)[None, :] <= seg[:, None], dots, 0.0)
        block = dots.sum(axis=0)[later] if len(seg) == 1 else np.sum(dots[:, later], axis=0)
        tan[f * nf : (f + 1) * nf, f * nf : (f + 1) * nf] += block


def _gravity(prob: Problem, poses: FloatArray, res: FloatArray) -> None:
    """Add the segments' weights' moments about each free joint to ``res``."""
    if prob.gravity == 0.0:
        return
    nf = prob.n_free
    for f, geom in enumerate(prob.fingers):
        cog = geom.to_world(poses[f], geom.cog_local)  # (n, 2)
        weight = np.column_stack((np.zeros(geom.n), -geom.masses * prob.gravity))
        moment_o = cross(cog, weight)  # about the world origin
        f_suffix = np.cumsum(weight[::-1], axis=0)[::-1]
        m_suffix = np.cumsum(moment_o[::-1])[::-1]
        pivots = poses[f, :, :2]
        q_j = geom.sign * (m_suffix - cross(pivots, f_suffix))
        res[f * nf : (f + 1) * nf] += q_j[prob.locked :]


def _converged(prob: Problem, res: FloatArray) -> bool:
    nf = prob.n_free
    if np.max(np.abs(res[: 2 * nf]), initial=0.0) > TOL_MOMENT_NM:
        return False
    if prob.released:
        return bool(
            np.max(np.abs(res[2 * nf : 2 * nf + 2])) <= TOL_FORCE_N
            and abs(res[2 * nf + 2]) <= TOL_MOMENT_NM
        )
    return True


def _scaled_norm(prob: Problem, res: FloatArray) -> float:
    nf = prob.n_free
    scale = np.full(len(res), 1.0 / TOL_MOMENT_NM)
    if prob.released:
        scale[2 * nf : 2 * nf + 2] = 1.0 / TOL_FORCE_N
    return float(np.linalg.norm(res * scale))


def _limit(prob: Problem, dq: FloatArray) -> FloatArray:
    """``dq`` shrunk so no joint turns, and the object neither moves nor turns, more
    than the per-iteration limits."""
    nf = prob.n_free
    worst = np.max(np.abs(dq[: 2 * nf]), initial=0.0) / MAX_JOINT_STEP_RAD
    if prob.released:
        worst = max(
            worst,
            float(np.max(np.abs(dq[2 * nf : 2 * nf + 2]))) / MAX_OBJECT_STEP_M,
            abs(float(dq[2 * nf + 2])) / MAX_JOINT_STEP_RAD,
        )
    return dq / max(1.0, worst)


@dataclass
class Solution:
    """A Newton run's end: ``q``, whether it converged, its iterations and residual
    evaluations, and the contacts and geometry at ``q`` (what :func:`commit` stores)."""

    q: FloatArray
    converged: bool
    iterations: int
    evaluations: int
    contacts: Contacts
    geo: dict[str, FloatArray]


def solve(prob: Problem, q0: FloatArray, mem: Memory, stall: bool = False) -> Solution:
    """Damped Newton from ``q0`` with a backtracking line search on the scaled residual;
    ``stall``: give up early once the residual stops falling (the pull-out search, where
    a failed step is the expected answer)."""
    q = q0.copy()
    res, tan, contacts, geo = assemble(prob, q, mem)
    norm, evals = _scaled_norm(prob, res), 1
    history = [norm]
    for it in range(MAX_ITERATIONS):
        if _converged(prob, res):
            return Solution(q, True, it, evals, contacts, geo)
        if stall and it >= STALL_ITERATIONS and norm > STALL_RATIO * history[it - STALL_ITERATIONS]:
            return Solution(q, False, it, evals, contacts, geo)  # stalled: give the step up
        try:
            full = np.asarray(np.linalg.solve(tan, res), dtype=float)
        except np.linalg.LinAlgError:
            return Solution(q, False, it, evals, contacts, geo)
        if stall and prob.released and np.linalg.norm(full[2 * prob.n_free :][:2]) > RUNAWAY_M:
            return Solution(q, False, it, evals, contacts, geo)  # no stiffness left: runs away
        dq = _limit(prob, full)
        alpha = 1.0
        for _ in range(2 if stall else 5):
            trial = q + alpha * dq
            r_new, t_new, contacts, geo = assemble(prob, trial, mem)
            n_new, evals = _scaled_norm(prob, r_new), evals + 1
            if n_new < norm or alpha < 0.1:
                break
            alpha *= 0.5
        q, res, tan, norm = trial, r_new, t_new, n_new
        history.append(norm)
    return Solution(q, _converged(prob, res), MAX_ITERATIONS, evals, contacts, geo)


def commit(prob: Problem, sol: Solution, mem: Memory) -> Contacts:
    """Store the converged step's friction forces and contact material points in
    ``mem`` (the next step's stick reference); return the contacts."""
    contacts, geo = sol.contacts, sol.geo
    _, pose = prob.split(sol.q)
    tangent = perp(contacts.normal)
    mem.force[:] = 0.0
    mem.force[contacts.candidate] = contacts.friction_force[:, None] * tangent
    n = prob.fingers[0].n
    pts = geo["point"]
    finger_local = pts.copy()  # mounts and palm: the world frame
    for f, geom in enumerate(prob.fingers):
        idx = np.arange(n)
        finger_local[f * n : (f + 1) * n] = geom.to_local(
            geo["poses"][f], idx, pts[f * n : (f + 1) * n]
        )
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = pts - pose[:2]
    mem.finger_local[:] = finger_local
    mem.object_local[:] = np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))
    _hand_over(prob, contacts, geo, mem)
    return contacts


def _hand_over(prob: Problem, contacts: Contacts, geo: dict[str, FloatArray], mem: Memory) -> None:
    """Give each idle finger segment next to a contact that contact's stick state (its
    force and material points, the finger's in the idle segment's frame): when the
    contact passes over the hinge to that segment, it keeps its friction."""
    n = prob.fingers[0].n
    mem.donor = np.full(len(mem.force), -1, dtype=int)
    active = set(contacts.candidate.tolist())
    order = np.argsort(-contacts.normal_force)  # the stronger contact wins a shared idle one
    for a in contacts.candidate[order]:
        if a >= 2 * n:
            continue
        f, seg = divmod(int(a), n)
        for nb in (seg - 1, seg + 1):
            idle = f * n + nb
            if not 0 <= nb < n or idle in active or mem.donor[idle] >= 0:
                continue
            mem.donor[idle] = a
            mem.force[idle] = mem.force[a]
            mem.object_local[idle] = mem.object_local[a]
            world_pt = geo["point"][a][None, :]
            mem.finger_local[idle] = prob.fingers[f].to_local(
                geo["poses"][f], np.array([nb]), world_pt
            )[0]


def fingers_overlap(prob: Problem, poses: FloatArray) -> bool:
    """Whether a corner of one finger's boxes lies inside a box of the other (the
    fingers touch each other: finger-finger contact is not modelled here)."""
    boxes = [f.corners(poses[i]) for i, f in enumerate(prob.fingers)]
    for mine, other in ((0, 1), (1, 0)):
        pts = boxes[mine].reshape(-1, 2)  # (4n, 2)
        a = boxes[other]  # (n, 4, 2)
        e = np.roll(a, -1, axis=1) - a
        rel = pts[:, None, None, :] - a[None]  # (4n, n, 4, 2)
        side = cross(np.broadcast_to(e, rel.shape), rel)
        if np.any(np.all(side > 0.0, axis=2) | np.all(side < 0.0, axis=2)):
            return True
    return False


def empty_memory(prob: Problem) -> Memory:
    """No friction carried: every candidate's stick force zero."""
    m = 2 * prob.fingers[0].n + 2 + (1 if prob.palm is not None else 0)
    return Memory(np.zeros((m, 2)), np.zeros((m, 2)), np.zeros((m, 2)))
