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

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.quasi_static.geometry import (
    FingerGeometry,
    HandGeometry,
    circle_boxes,
    circle_capsule,
)

FloatArray = NDArray[np.float64]
#: One evaluation's geometry: segment poses, and the candidates' index, gap, normal,
#: finger-side point and normal turn radius.
Geometry = dict[str, NDArray[Any]]

#: Normal penalty (N/m): 20 N closes a contact 2 um beyond the slop, 1/500 of the
#: compliance of the stiffest grasp here (the locked tip, ~1 mm/N... see README).
NORMAL_STIFFNESS_N_M = 1e7
#: Stick stiffness (N/m) of Coulomb friction before it slips.
STICK_STIFFNESS_N_M = 1e7
#: Gap at which a contact closes (m): 0, where the dynamic reference rests (measured: its
#: contacts overlap under 1 um, well inside pymunk's 0.1 mm collision slop).
SLOP_M = 0.0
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
#: A committed sliding contact's friction is stored this fraction inside the cone.
CONE_INSET = 1e-9
#: Damping: a step is halved at most MAX_HALVINGS times, down to MIN_DAMPING of it.
MAX_HALVINGS = 5
#: In the pull-out search, where a failing step is expected, fewer.
STALL_HALVINGS = 2
MIN_DAMPING = 0.1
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
    mu: FloatArray = field(default_factory=lambda: np.zeros(0))
    #: The radius (m) each normal turns about: 0 on an edge, else corner to centre.
    turn_radius: FloatArray = field(default_factory=lambda: np.zeros(0))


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

    @cached_property
    def hand(self) -> HandGeometry:
        """Both fingers stacked, for the vectorised evaluation."""
        return HandGeometry(self.fingers)

    @property
    def joint_index(self) -> NDArray[np.int_]:
        """0 .. n_free - 1, cached per lock."""
        cache = self.__dict__.get("_joint_index")
        if cache is None or len(cache) != self.n_free:
            cache = np.arange(self.n_free)
            self.__dict__["_joint_index"] = cache
        return np.asarray(cache)

    @property
    def later_index(self) -> NDArray[np.int_]:
        """``max(j, m)`` for free joints ``j, m`` (the geometric stiffness's pivot)."""
        cache = self.__dict__.get("_later")
        if cache is None or len(cache) != self.n_free:
            cache = np.maximum.outer(self.joint_index, self.joint_index)
            self.__dict__["_later"] = cache
        return np.asarray(cache)

    def rest_moment(self) -> float:
        """The wall moment at the free fold angle of the pressure now set (N m), cached
        per pressure (one fold-law lookup per load step, not per evaluation)."""
        cache = self.__dict__.get("_rest")
        if cache is None or cache[0] != self.pressure_pa:
            value = float(self.law.wall_moment(self.law.equilibrium_angle(self.pressure_pa)))
            cache = (self.pressure_pa, value)
            self.__dict__["_rest"] = cache
        return float(cache[1])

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
    geo: Geometry


def solve(
    prob: Problem, q0: FloatArray, mem: Memory, stall: bool = False, patient: bool = False
) -> Solution:
    """Damped Newton from ``q0``. A damped step is kept if the scaled residual falls or,
    failing that, by Deuflhard's natural monotonicity test (the old tangent's correction
    at the trial point smaller than the step itself): with stiff penalty contacts a good
    step in ``q`` can raise the force residual a hundredfold (a contact sliding 1 mm
    round a 15 mm cylinder overlaps it 33 um: 330 N), and a residual test alone takes
    dozens of tiny steps there (full-mode closing: 28 iterations a load step, now 5-9).
    ``stall``: give up once the steps stop shrinking (the pull-out search, where a
    failed step is the expected answer); otherwise a run whose steps stop halving is
    given up for the caller to split, unless ``patient``."""
    q = q0.copy()
    res, tan, contacts, geo = assemble(prob, q, mem)
    evals = 1
    history: list[float] = []
    for it in range(MAX_ITERATIONS):
        if _converged(prob, res):
            return Solution(q, True, it, evals, contacts, geo)
        try:
            full = np.asarray(np.linalg.solve(tan, res), dtype=float)
        except np.linalg.LinAlgError:
            return Solution(q, False, it, evals, contacts, geo)
        if stall and prob.released and np.linalg.norm(full[2 * prob.n_free :][:2]) > RUNAWAY_M:
            return Solution(q, False, it, evals, contacts, geo)  # no stiffness left: runs away
        dq = _limit(prob, full)
        size = _step_norm(prob, dq)
        history.append(size)
        if stall and it >= STALL_ITERATIONS and size > STALL_RATIO * history[it - STALL_ITERATIONS]:
            return Solution(q, False, it, evals, contacts, geo)  # stalled: give the step up
        slow = it >= SLOW_ITERATIONS and size > SLOW_RATIO * history[it - SLOW_ITERATIONS]
        if slow and not (stall or patient):
            return Solution(q, False, it, evals, contacts, geo)  # not converging: split
        alpha = 1.0
        for _ in range(STALL_HALVINGS if stall else MAX_HALVINGS):
            trial = q + alpha * dq
            r_new, t_new, c_new, g_new = assemble(prob, trial, mem)
            evals += 1
            if alpha <= MIN_DAMPING or _acceptable(
                prob, tan, size, alpha, res, r_new, contacts, c_new
            ):
                break
            alpha *= 0.5
        q, res, tan, contacts, geo = trial, r_new, t_new, c_new, g_new
    return Solution(q, _converged(prob, res), MAX_ITERATIONS, evals, contacts, geo)


def _acceptable(
    prob: Problem,
    tan: FloatArray,
    size: float,
    alpha: float,
    res: FloatArray,
    r_new: FloatArray,
    before: Contacts,
    after: Contacts,
) -> bool:
    """Keep a damped step (see :func:`solve`); the monotonicity test only while the
    trial keeps every contact it had (the old tangent's stiffness from a lost contact no
    longer exists), and never a trial that lets a held object float free."""
    if prob.released and len(before.candidate) and not len(after.candidate):
        return False  # a free-floating object has no stiffness: never a useful iterate
    if _scaled_norm(prob, r_new) < _scaled_norm(prob, res):
        return True
    if np.all(np.isin(before.candidate, after.candidate)):
        correction = np.asarray(np.linalg.solve(tan, r_new), dtype=float)
        return _step_norm(prob, correction) <= (1.0 - 0.5 * alpha) * size
    return False


def _step_norm(prob: Problem, dq: FloatArray) -> float:
    """A Newton step's size, the object's moves in units of MAX_OBJECT_STEP_M against
    the joints' in MAX_JOINT_STEP_RAD."""
    nf = prob.n_free
    scale = np.full(len(dq), 1.0 / MAX_JOINT_STEP_RAD)
    if prob.released:
        scale[2 * nf : 2 * nf + 2] = 1.0 / MAX_OBJECT_STEP_M
    return float(np.linalg.norm(dq * scale))
