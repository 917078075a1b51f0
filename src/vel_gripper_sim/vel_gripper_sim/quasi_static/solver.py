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
One evaluation is the compiled :func:`.kernel.evaluate` (its numpy oracle: :mod:`.reference`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.quasi_static.geometry import FingerGeometry, HandGeometry
from vel_gripper_sim.quasi_static.kernel import evaluate_at, newton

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
#: A committed sliding contact's friction is stored this fraction inside the cone.
CONE_INSET = 1e-9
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


#: The kernel's outputs for one state (:data:`kernel.N_OUTPUTS` arrays, in its order).
Evaluation = tuple[Any, ...]


def _static_inputs(prob: Problem) -> tuple[Any, Any, FloatArray, int]:
    """The kernel's inputs that never change for a problem (hand, fold-law table, palm,
    candidate count), built once."""
    cache = prob.__dict__.get("_kernel_static")
    if cache is None:
        hand = prob.hand
        cog_x, cog_y = hand.cog_x_local
        arrays: tuple[FloatArray, ...] = (
            hand.sign,
            hand.base_xy,
            hand.anchor_x,
            hand.mount_frames,
            hand.extents,
        )
        arrays = (*arrays, cog_x, cog_y, hand.masses, hand.mass_suffix)
        hand_in = tuple(np.ascontiguousarray(a, dtype=float) for a in arrays)
        hand_in += (np.array([prob.fingers[0].base_angle]),)
        law = tuple(np.ascontiguousarray(a, dtype=float) for a in prob.law.wall_table)
        m = 2 * prob.fingers[0].n + 2
        palm = np.zeros(5)
        if prob.palm is not None:
            a, b, r = prob.palm
            palm, m = np.array([a[0], a[1], b[0], b[1], r], dtype=float), m + 1
        cache = (hand_in, law, palm, m)
        prob.__dict__["_kernel_static"] = cache
    return cache  # type: ignore[no-any-return]


def kernel_inputs(prob: Problem, mem: Memory) -> tuple[Any, ...]:
    """Everything :func:`kernel.evaluate` takes besides ``q``, for the load now set
    (built with as few numpy calls as it takes: once a load step)."""
    hand, law, palm, m = _static_inputs(prob)
    n, nf = prob.fingers[0].n, prob.n_free
    scal = np.empty(19)
    scal[:11] = (n, nf, prob.released, prob.k, prob.radius, prob.mu, prob.mass, prob.gravity,
                 prob.rest_moment(), REGULARISATION, SLOP_M)  # fmt: skip
    scal[11:14], scal[14:16], scal[16:19] = prob.support, prob.pull, prob.hold
    if len(mem.donor) != m:
        mem.donor = np.full(m, -1, dtype=np.int64)
    memory = (mem.force, mem.finger_local, mem.object_local, mem.donor)
    return scal, hand, law, palm, memory, _STIFFNESS, m


#: The kernel's normal and stick stiffness (N/m).
_STIFFNESS = np.array([NORMAL_STIFFNESS_N_M, STICK_STIFFNESS_N_M])


def contacts_of(ev: Evaluation) -> Contacts:
    """The touching candidates of an evaluation."""
    idx = np.flatnonzero(ev[7])
    point, normal, turn = ev[5], ev[4], ev[6]
    lam, ft, sliding, mu = ev[8], ev[9], ev[10], ev[11]
    return Contacts(
        idx, point[idx], normal[idx], lam[idx], ft[idx], sliding[idx], mu[idx], turn[idx]
    )


def geometry_of(ev: Evaluation) -> Geometry:
    """Segment poses (2, n, 3) and every candidate's index, gap, normal, finger-side
    point and normal turn radius (the segments of both fingers, the mounts, the palm)."""
    index = np.arange(len(ev[3]))
    return {
        "poses": ev[2],
        "index": index,
        "gap": ev[3],
        "normal": ev[4],
        "point": ev[5],
        "turn": ev[6],
    }


def assemble(
    prob: Problem, q: FloatArray, mem: Memory
) -> tuple[FloatArray, FloatArray, Contacts, Geometry]:
    """Residual (generalised forces, zero at equilibrium), tangent ``-dR/dq``, the
    active contacts and the geometry at ``q`` (the compiled :func:`kernel.evaluate`)."""
    ev = evaluate_at(np.asarray(q, dtype=float), kernel_inputs(prob, mem))
    return ev[0], ev[1], contacts_of(ev), geometry_of(ev)


@dataclass
class Solution:
    """A Newton run's end: ``q``, whether it converged, its iterations and residual
    evaluations, and the contacts, geometry and tangent at ``q`` (what :func:`commit`
    stores)."""

    q: FloatArray
    converged: bool
    iterations: int
    evaluations: int
    contacts: Contacts
    geo: Geometry
    #: The tangent at ``q`` (the stability records' eigenvalue, :mod:`.stability`).
    tangent: FloatArray


def solve(
    prob: Problem, q0: FloatArray, mem: Memory, stall: bool = False, patient: bool = False
) -> Solution:
    """Damped Newton from ``q0`` (compiled: :func:`.kernel.newton`). A damped step is
    kept if the scaled residual falls or, failing that, by Deuflhard's natural
    monotonicity test (the old tangent's correction at the trial point smaller than the
    step itself): with stiff penalty contacts a good step in ``q`` can raise the force
    residual a hundredfold (a contact sliding 1 mm round a 15 mm cylinder overlaps it
    33 um: 330 N), and a residual test alone takes dozens of tiny steps there
    (full-mode closing: 28 iterations a load step, now 5-9). ``stall``: give up once the
    steps stop shrinking (the pull-out search, where a failed step is the expected
    answer); otherwise a run whose steps stop halving is given up for the caller to
    split, unless ``patient``."""
    q, ok, iterations, evals, ev = newton(
        np.array(q0, dtype=float), kernel_inputs(prob, mem), stall, patient
    )
    return Solution(
        q, bool(ok), int(iterations), int(evals), contacts_of(ev), geometry_of(ev), ev[1]
    )
