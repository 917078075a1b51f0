"""The quasi-static fidelity's scene: the same description as the pymunk world (a
:class:`~vel_gripper_sim.world_types.SceneConfig`, the mode, the pressure ramp, the
release and the pull) answered as a sequence of equilibria (:mod:`.solver`).

:class:`QuasiStaticGrasp` mirrors the :class:`~vel_gripper_sim.world.GripperWorld` calls
the scenes use (``set_mode``, ``set_pressure``, ``close_on``, ``release_object``,
``set_object_force``) and reports per-finger normal force, object pose, the contact set
and the fold angles. A load step that does not converge is split in halves (down to
MIN_LOAD_FRACTION of it); one that still fails raises :class:`NoEquilibriumError`: the
load passed a limit point (the object is pulled out) or the equilibrium branch ended.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vel_gripper_common.lock import Lock
from vel_gripper_common.modes import GripperMode
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FingerDims, FoldLaw, finger_dims
from vel_gripper_sim.held_object import OBJECT_CLEARANCE_M
from vel_gripper_sim.objects import ROUND_SHAPES, ObjectSpec
from vel_gripper_sim.quasi_static.commit import commit, empty_memory, fingers_overlap
from vel_gripper_sim.quasi_static.geometry import finger_geometry
from vel_gripper_sim.quasi_static.polygon_solver import PolygonContact
from vel_gripper_sim.quasi_static.solver import (
    Contacts,
    Memory,
    Problem,
    Solution,
    assemble,
    solve,
)
from vel_gripper_sim.quasi_static.stability import StepRecord, pull_limit_type, step_record
from vel_gripper_sim.resolution import segments_for_curvature
from vel_gripper_sim.scenes import RAMP_STEP_PA
from vel_gripper_sim.world import PALM_RADIUS_M
from vel_gripper_sim.world_types import SceneConfig

FloatArray = NDArray[np.float64]

#: A failing load step is halved until it is this fraction of the step asked for.
MIN_LOAD_FRACTION = 1.0 / 256.0
#: Pull-out: the first pull step (N) and the resolution the limit load is found to (N).
PULL_STEP_N = 2.0
PULL_TOL_N = 0.05
#: Object displacement (m) past which an equilibrium counts as escaped (the lab's
#: PULL_SLIP_M): the chain has let go even if an equilibrium exists further on.
ESCAPE_M = 0.01


#: The loads whose steps the secant predictor starts (the ramps: measured, it halves
#: their Newton iterations; across the release, where contacts change from sliding to
#: sticking, it doubled the full-mode hold's evaluations).
PREDICTED = ("pressure", "pull")


class NoEquilibriumError(RuntimeError):
    """No equilibrium near the last one for the load asked: a limit point was passed."""


class UnsupportedSceneError(ValueError):
    """The scene needs what the quasi-static fidelity does not model yet (use dynamic)."""


@dataclass
class QuasiStaticState:
    """One equilibrium: per-finger normal force (N, finger segments only, as the world's
    ``FingerState.normal_force_n``), per-fold angles (rad), object pose, contacts."""

    pressure_pa: float
    normal_force_n: tuple[float, float]
    fold_angle_rad: tuple[FloatArray, FloatArray]
    object_pose: tuple[float, float, float]
    contacts: list[dict[str, Any]] = field(default_factory=list)
    newton_iterations: int = 0


class QuasiStaticGrasp:
    """Two fingers and a round object as a sequence of equilibria (module doc)."""

    def __init__(self, model: FingerModel, config: SceneConfig, law: FoldLaw | None = None) -> None:
        spec = config.obj
        if spec is None:
            raise UnsupportedSceneError("no object: the quasi-static fidelity needs one")
        if config.lock_law != "rigid":
            raise UnsupportedSceneError(
                f"lock_law {config.lock_law!r}: only the rigid tendon lock is modelled"
            )
        self.model, self.config = model, config
        self.law = law or FoldLaw(model)
        dims = finger_dims(model)
        round_object = spec.shape in ROUND_SHAPES
        radius = spec.extent_m[0] / 2.0 if round_object else 0.0
        k = (
            config.resolution.segments_per_fold
            if config.resolution is not None
            else segments_for_curvature(dims, spec.min_radius_m)
        )
        fingers = (
            finger_geometry(dims, k, 1, config.opening_m),
            finger_geometry(dims, k, -1, config.opening_m),
        )
        depth = spec.depth_m if spec.depth_m is not None else _default_depth(dims, spec)
        half = config.opening_m / 2.0
        self.prob = Problem(
            law=self.law,
            fingers=fingers,
            k=k,
            locked=0,
            radius=radius,
            mu=float(spec.friction),
            mass=float(spec.mass_kg),
            gravity=float(config.gravity_m_s2),
            support=np.array([0.0, -depth, 0.0]),
            palm=(np.array([-half, 0.0]), np.array([half, 0.0]), PALM_RADIUS_M),
        )
        #: A box or polygon object's contact (the fingers' with each other included);
        #: None: the round object's (:mod:`.solver`, :mod:`.commit`).
        self.polygon = None if round_object else PolygonContact(self.prob, spec)
        self.mem = self.polygon.empty_memory(self.prob) if self.polygon else empty_memory(self.prob)
        self.q = np.zeros(self.prob.n_dof)
        self.mode = GripperMode.FULL
        self.iterations = 0
        self.steps = 0
        self.evaluations = 0
        #: The last committed load step: (kind, size, change of q), for the predictor.
        self._trend: tuple[str, float, FloatArray] | None = None
        #: Every committed load step as it came (its tangent kept: :attr:`history`
        #: computes the eigenvalues only when asked), the records made of them so far,
        #: the failed attempts since the last step, the pull search's step (N) or None.
        self._steps: list[tuple[Any, ...]] = []
        self._records: list[StepRecord] = []
        self._halvings = 0
        self._search_n: float | None = None
        #: The last pull-out limit's type and why (:func:`.stability.pull_limit_type`).
        self.pull_limit: tuple[str, str] | None = None
        #: The last failed attempt's contacts at its end (touching, sliding).
        self._failed = (0, 0)
        self._contacts = self._commit(self._solve(self.q))

    # -- inputs ---------------------------------------------------------------
    def set_mode(self, mode: GripperMode | str) -> None:
        """Full or tip (the rigid lock at ``config.tip_free_folds``); only while the
        fingers are straight (the quasi-static scene locks before it closes)."""
        self.mode = GripperMode(mode)
        n_folds = self.model.geometry.n_folds
        n_locked = Lock.for_mode(n_folds, mode, self.config.tip_free_folds).locked_folds
        phi, pose = self.prob.split(self.q)
        if np.any(phi[:, : n_locked * self.prob.k] != 0.0):
            raise UnsupportedSceneError("relocking a bent finger is not modelled quasi-statically")
        self.prob.locked = n_locked * self.prob.k
        self.q = self._pack(phi, pose)

    def _pack(self, phi: FloatArray, pose: FloatArray) -> FloatArray:
        parts = [phi[0, self.prob.locked :], phi[1, self.prob.locked :]]
        if self.prob.released:
            parts.append(pose)
        return np.concatenate(parts)

    def set_pressure(self, p_pa: float) -> None:
        """Equilibrium at ``p_pa`` from the current one (the load step split if need be)."""
        start = self.prob.pressure_pa
        target = self.law.check_pressure(p_pa)
        self._load(
            lambda a: setattr(self.prob, "pressure_pa", start + a * (target - start)),
            "pressure",
            target - start,
        )

    def close_on(self, pressure_pa: float, step_pa: float = RAMP_STEP_PA) -> None:
        """The scenes' closing ramp (``scenes.close_on``): ``step_pa`` steps (the scenes'
        RAMP_STEP_PA), each an equilibrium (the settling after it is the equilibrium
        itself). A friction-held grasp depends on the step (docs/quasi-static.md):
        1 kPa steps give the converged path."""
        if not (math.isfinite(step_pa) and step_pa > 0.0):
            raise ValueError(f"closing step {step_pa!r} Pa must be finite and > 0")
        p = self.prob.pressure_pa
        while p < pressure_pa:
            p = min(pressure_pa, p + step_pa)
            self.set_pressure(p)

    def release_object(self) -> None:
        """Take the support away: the object's pose joins the unknowns, its weight (with
        gravity on) is applied, and the support's reaction, the force it then carries,
        is ramped to zero as a load (split if need be)."""
        if self.prob.released:
            return
        phi, _ = self.prob.split(self.q)
        self.prob.released = True
        self.prob.gravity = self.config.gravity_m_s2
        self.q = self._pack(phi, self.prob.support.copy())
        assemble_at = self.polygon.assemble if self.polygon else assemble
        res, _, _, _ = assemble_at(self.prob, self.q, self.mem)
        reaction = -res[2 * self.prob.n_free :]
        self._load(lambda a: setattr(self.prob, "hold", (1.0 - a) * reaction), "release", 1.0)

    def set_object_force(self, fx_n: float, fy_n: float) -> None:
        """Equilibrium under the pull (fx, fy) (N) on the object's centre."""
        if not (math.isfinite(fx_n) and math.isfinite(fy_n)):
            raise ValueError(f"object force ({fx_n!r}, {fy_n!r}) N must be finite")
        start, target = self.prob.pull.copy(), np.array([fx_n, fy_n], dtype=float)
        self._load(
            lambda a: setattr(self.prob, "pull", start + a * (target - start)),
            "pull",
            float(np.linalg.norm(target - start)),
        )

    # -- the load stepping ----------------------------------------------------
    def _load(self, apply: Callable[[float], None], kind: str, size: float) -> None:
        """Go from load fraction 0 to 1 (``apply(a)`` sets fraction ``a``) of a load
        change ``size`` of ``kind``, halving a step that fails, committing each
        converged one."""
        done, step, held = 0.0, 1.0, -1
        failed: dict[float, int] = {}  # step fraction: its failures in this load
        while done < 1.0:
            a = min(1.0, done + step)
            apply(a)
            if self._try(load=(kind, (a - done) * size)):
                done, held = a, held + 1 if held >= 0 else -1
                # After a split the step grows again only after two in a row hold, and
                # to a size that failed f times only after 2**f (a retry that fails costs 6-17
                # evaluations, a held step 3-5: the box holds' releases).
                if held < 0 or held >= 2 ** max(1, failed.get(2.0 * step, 0)):
                    step = min(1.0, 2.0 * step)
                continue
            failed[step] = failed.get(step, 0) + 1
            step, held = step / 2.0, 0
            if step < MIN_LOAD_FRACTION:
                apply(done)
                raise NoEquilibriumError(
                    f"no equilibrium past load fraction {done:.4f} of the step "
                    f"(pressure {self.prob.pressure_pa:.0f} Pa, pull {self.prob.pull} N)"
                )

    def _guess(self, load: tuple[str, float] | None) -> FloatArray:
        """Where Newton starts for a load step ``(kind, size)``: the secant predictor,
        the last committed step of that kind scaled to this one's size (the ramps'
        steps are alike, so it starts near the answer), else the current state."""
        trend = self._trend
        if load is None or load[0] not in PREDICTED or trend is None or trend[0] != load[0]:
            return self.q
        if trend[1] == 0.0 or len(trend[2]) != len(self.q):
            return self.q
        return self.q + trend[2] * (load[1] / trend[1])

    def _try(
        self, stall: bool = False, load: tuple[str, float] | None = None, patient: bool = False
    ) -> bool:
        """Solve at the load now set (a step ``load`` = (kind, size) of the load, for
        the predictor); commit and return True if it converged, held the object and
        left the fingers apart."""
        sol = self._solve(self._guess(load), stall, patient)
        self.iterations += sol.iterations
        self.evaluations += sol.evaluations
        if not (sol.converged and self._held(sol.q)):
            self._halvings += 1
            self._failed = (len(sol.contacts.sliding), int(np.sum(sol.contacts.sliding)))
            return False
        if self.polygon is None and fingers_overlap(self.prob, sol.geo["poses"]):
            raise UnsupportedSceneError(
                f"the fingers touch each other at {self.prob.pressure_pa:.0f} Pa: "
                "finger-finger contact is not modelled quasi-statically; use the dynamic world"
            )
        # The secant predicts only across a smooth stretch: the same contacts, each
        # sticking or sliding as before (looked at only for the loads it predicts).
        same = load is not None and load[0] in PREDICTED
        same = same and np.array_equal(sol.contacts.candidate, self._contacts.candidate)
        same = same and np.array_equal(sol.contacts.sliding, self._contacts.sliding)
        self._trend = (load[0], load[1], sol.q - self.q) if load is not None and same else None
        self._record(sol, load)
        self.q = sol.q
        self._contacts = self._commit(sol)
        self.steps += 1
        return True

    def _record(self, sol: Solution, load: tuple[str, float] | None) -> None:
        """Keep the converged step for its :class:`StepRecord`: its tangent with the stick
        state it converged under (the Newton run's last), the state's jump, its
        contacts' sliding."""
        # From q itself (same layout: the release repacks q before its load steps): the
        # locked joints' zeros and an unreleased pose add nothing to either jump.
        dq, joints = sol.q - self.q, 2 * self.prob.n_free
        move = float(np.hypot(dq[joints], dq[joints + 1])) if self.prob.released else 0.0
        jumps = (move, float(np.max(np.abs(dq[:joints]))))
        kind, size = load if load is not None else ("start", 0.0)
        if self._search_n is not None:
            kind, size = "pull search", self._search_n
        raw = (kind, abs(size), self._halvings, sol.tangent, jumps, sol.contacts.sliding)
        self._steps.append(raw)
        self._halvings = 0

    @property
    def history(self) -> list[StepRecord]:
        """Every committed load step's :class:`StepRecord` (:mod:`.stability`)."""
        for raw in self._steps[len(self._records) :]:
            self._records.append(step_record(*raw))
        return self._records

    def _solve(self, q0: FloatArray, stall: bool = False, patient: bool = False) -> Solution:
        """Damped Newton from ``q0`` with the object's contact model."""
        run = self.polygon.solve if self.polygon else solve
        return run(self.prob, q0, self.mem, stall, patient)

    def _commit(self, sol: Solution) -> Contacts:
        """Store a converged step's stick state; its contacts."""
        store = self.polygon.commit if self.polygon else commit
        return store(self.prob, sol, self.mem)

    def pull_out_force(
        self, max_pull_n: float, step_n: float = PULL_STEP_N, tol_n: float = PULL_TOL_N
    ) -> float | None:
        """Raise a pull along -y on the released object from the current one until no
        equilibrium holds it (or it has moved ESCAPE_M): the limit load (N), found to
        ``tol_n`` by halving the step; None if it holds up to ``max_pull_n``."""
        if not self.prob.released:
            raise ValueError("release the object before pulling it out")
        force = -float(self.prob.pull[1])
        start = max(len(self._steps) - 1, 0)
        while force < max_pull_n and step_n >= tol_n:
            target = min(max_pull_n, force + step_n)
            # A stalled short Newton run is only a candidate limit: at the last
            # resolution a full run confirms it (a stick-slip point, past which the
            # object slips and is caught again within ESCAPE_M, is not the limit).
            confirm = step_n < 2.0 * tol_n
            if self._pull_to(target, stall=not confirm):
                force = target
                step_n = min(PULL_STEP_N, 2.0 * step_n)
                continue
            step_n /= 2.0
        if force >= max_pull_n:
            self.pull_limit = None
            return None
        ends = [step_record(*self._steps[i]) for i in (start, -1)]  # all the type needs
        self.pull_limit = pull_limit_type(ends, self._failed)
        return force + step_n

    def _pull_to(self, target_n: float, stall: bool) -> bool:
        """Try the equilibrium under a pull of ``target_n`` (N) along -y; on failure
        put everything back as it was."""
        saved = (self.q.copy(), self._contacts, self.prob.pull.copy(), self._memory())
        self.prob.pull = np.array([self.prob.pull[0], -target_n])
        self._search_n = target_n + float(saved[2][1])
        held = self._try(stall=stall, patient=not stall)
        self._search_n = None
        if held:
            return True
        self.q, self._contacts, self.prob.pull, self.mem = saved
        return False

    def _memory(self) -> Memory:
        m = self.mem
        return Memory(m.force.copy(), m.finger_local.copy(), m.object_local.copy(), m.donor.copy())

    def _held(self, q: FloatArray) -> bool:
        """The object has not moved ESCAPE_M down or sideways from its support pose (the
        lab's escape; settling up into the hand is no escape)."""
        _, pose = self.prob.split(q)
        down = self.prob.support[1] - pose[1]
        return bool(max(down, abs(pose[0] - self.prob.support[0])) <= ESCAPE_M)

    # -- outputs --------------------------------------------------------------
    def state(self) -> QuasiStaticState:
        """The current equilibrium (see :class:`QuasiStaticState`)."""
        phi, pose = self.prob.split(self.q)
        k, n = self.prob.k, self.prob.fingers[0].n
        c = self._contacts
        forces = [0.0, 0.0]
        contacts = []
        tangent = np.column_stack((-c.normal[:, 1], c.normal[:, 0]))
        on_finger = c.normal_force[:, None] * c.normal + c.friction_force[:, None] * tangent
        for i, cand in enumerate(c.candidate):
            finger = int(cand // n) if cand < 2 * n else None
            if finger is not None:
                forces[finger] += float(c.normal_force[i])
            contacts.append(
                {
                    "body": ("left", "right")[finger] if finger is not None else _static(cand, n),
                    "segment": int(cand % n) if finger is not None else None,
                    "point_m": tuple(float(v) for v in c.point[i]),
                    "normal": tuple(float(v) for v in c.normal[i]),
                    "force_on_finger_n": tuple(float(v) for v in on_finger[i]),
                    "normal_force_n": float(c.normal_force[i]),
                    "friction_force_n": float(abs(c.friction_force[i])),
                    "sliding": bool(c.sliding[i]),
                }
            )
        folds = tuple(phi[f].reshape(-1, k).sum(axis=1) for f in range(2))
        return QuasiStaticState(
            pressure_pa=self.prob.pressure_pa,
            normal_force_n=(forces[0], forces[1]),
            fold_angle_rad=(folds[0], folds[1]),
            object_pose=(float(pose[0]), float(pose[1]), float(pose[2])),
            contacts=contacts,
            newton_iterations=self.iterations,
        )


def _static(cand: int, n: int) -> str:
    return {2 * n: "left mount", 2 * n + 1: "right mount"}.get(int(cand), "palm")


def _default_depth(dims: FingerDims, spec: ObjectSpec) -> float:
    """The world's default centre depth (``held_object``): under the palm's clearance."""
    return float(dims.base_length_m + spec.extent_m[1] / 2.0 + OBJECT_CLEARANCE_M)
