"""The planar pymunk world: two VEL fingers on a palm and an optional object.

Frames and conventions (world frame, metres, radians):

* the palm is at y = 0, the fingers point down (-y), gravity is along -y;
* the left finger's mount is at x = -opening/2, the right one's at +opening/2,
  ``opening`` being the gap between the fingers' inner (contact) faces;
* fold angles follow the model: positive closes the finger (bends it toward
  the other finger), for both fingers.

Each finger is ``n_folds * segments_per_fold`` rigid box segments hinged on
their inner edge, which is the inextensible strain-limiting layer: the fold
walls on the outer side open up as the finger bends, as on the printed finger.
The rigid mount from the finger base to the first joint belongs to the palm.
Every joint is a pymunk ``PivotJoint`` and a ``DampedRotarySpring`` driven by
:class:`~vel_gripper_sim.fold_law.FoldLaw` (rest angle at the model
equilibrium, secant stiffness). The springs carry no damping: pymunk applies a
rotary spring's damping to the relative spin about the bodies' centres of
gravity, which fights the pivots and tears the chain apart (measured). The
fingers are damped mass-proportionally through ``Space.damping`` instead,
with the object exempt. The tendon lock (a
:class:`~vel_gripper_common.lock.Lock`, :meth:`GripperWorld.set_lock`) welds the
segments of its locked proximal folds to the mount (kinematic bodies, their
joints out of the space): the locked section is one rigid body with the palm,
exact under any load, not an iterative constraint that gives. Locking while bent
first drives the section straight at :data:`RELOCK_RATE_RAD_S` (as the tendon
pulls it straight), in legs of :data:`RELOCK_LEG_S`; unlocking gives the
segments back their mass, pose and velocity and fresh joints.

The chain itself is :mod:`vel_gripper_sim.chain`, contact measurement
:mod:`vel_gripper_sim.contacts`, plot and marker geometry
:mod:`vel_gripper_sim.outlines`, and the fast stepping and reads that use
pymunk's private API :mod:`vel_gripper_sim._chipmunk`. :class:`GripperWorld` is one
class built from parts in modules of their own: the object and the loads on it
(:mod:`vel_gripper_sim.held_object`), the adaptive contact fidelity
(:mod:`vel_gripper_sim.fidelity`) and the health check and recovery
(:mod:`vel_gripper_sim.health`); what it contains and reports is
:mod:`vel_gripper_sim.world_types`. This module imports no ROS.
"""

from __future__ import annotations

import math
import warnings
from collections import deque

import numpy as np
import pymunk

from vel_gripper_common import layout
from vel_gripper_common.lock import Lock
from vel_gripper_common.modes import GripperMode
from vel_gripper_model import FingerModel
from vel_gripper_sim import outlines
from vel_gripper_sim._chipmunk import read_bodies, step_many
from vel_gripper_sim.chain import CAT_OBJECT, CAT_PALM, FingerChain, write_body
from vel_gripper_sim.contacts import (
    FINGER_NAMES,
    ContactReport,
    measure_contacts,
    measure_finger_contacts,
)
from vel_gripper_sim.fidelity import REST_FORCE_CHECKS, AdaptiveFidelity, Phase
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.health import ENERGY_BLOWUP_FACTOR, WorldHealth
from vel_gripper_sim.held_object import HeldObject
from vel_gripper_sim.resolution import (
    ContactFidelity,
    choose_contact_fidelity,
    choose_resolution,
    first_mode_rad_s,
    quasi_static_inertia_scale,
)
from vel_gripper_sim.world_types import AUTO_INERTIA_SCALE, FingerState, SceneConfig, WorldState

#: Health check and secant refresh interval (s of sim time), counted across
#: step() calls, so callers stepping in small slices do not check more often.
CHECK_INTERVAL_S = 0.05
#: Refresh a joint's secant stiffness once its fold angle moved this far (rad).
RELIN_TOL_RAD = 0.01
#: ...and write it to pymunk only if it changed by more than this fraction.
SECANT_RTOL = 0.01
#: Overlap the contact solver leaves uncorrected (m).
COLLISION_SLOP_M = 1e-4
#: Radius of the palm segment between the finger mounts (m): thin, so an object
#: pressed up against it stops where the palm face is. Shared with the URDF.
PALM_RADIUS_M = layout.PALM_RADIUS_M
#: A fold turning slower than this is at rest (rad/s).
SETTLED_RATE_RAD_S = 1e-3
SETTLE_CHUNK_S = 0.05
#: Fastest a locked fold is pulled straight when the tendon locks while bent (rad/s).
RELOCK_RATE_RAD_S = 2.0
#: Length of one straight-line leg of that drive (s): pymunk moves a kinematic
#: body's centre of gravity in a line, so a leg turns the section by at most
#: RELOCK_RATE_RAD_S * RELOCK_LEG_S a fold (0.01 rad) and stays on the chain.
RELOCK_LEG_S = 0.005


class GripperWorld(HeldObject, AdaptiveFidelity, WorldHealth):
    """Two-finger VEL gripper in pymunk, driven by pressure and mode.

    ``law`` may be shared between worlds of the same model (it tabulates the
    model once).
    """

    def __init__(
        self, model: FingerModel, config: SceneConfig | None = None, law: FoldLaw | None = None
    ) -> None:
        self.model = model
        self.config = config or SceneConfig()
        self.law = law or FoldLaw(model)
        self.dims = finger_dims(model)
        cfg = self.config
        problem = Lock.check(self.dims.n_folds, cfg.tip_free_folds, "tip_free_folds")
        if problem is not None:
            raise ValueError(problem)
        if cfg.obj is not None and cfg.obj.extent_m[0] >= cfg.opening_m:
            raise ValueError(
                f"object width {cfg.obj.extent_m[0]:.4g} m does not fit the opening "
                f"{cfg.opening_m:.4g} m"
            )
        self._adaptive = (
            cfg.adaptive and cfg.resolution is None and cfg.inertia_scale == AUTO_INERTIA_SCALE
        )
        #: The adaptive rule's choice for an object scene (None: one fixed fidelity).
        self.fidelity: ContactFidelity | None = None
        if self._adaptive and cfg.obj is not None:
            self.resolution, self.fidelity = choose_contact_fidelity(
                self.law, self.dims, cfg.obj.min_radius_m, cfg.damping_ratio
            )
            scale = self.fidelity.quasi_static_scale
        elif cfg.inertia_scale != AUTO_INERTIA_SCALE:
            scale = cfg.inertia_scale
        elif cfg.obj is None and cfg.resolution is None:
            scale = quasi_static_inertia_scale(self.law, self.dims, cfg.damping_ratio)
        else:
            scale = 1.0
        #: The scale the scene is built at, and the one in use now (1: physical).
        self._base_scale = float(scale)
        self.inertia_scale = self._base_scale
        if self.fidelity is None:
            self.resolution = cfg.resolution or choose_resolution(
                self.law,
                self.dims,
                None if cfg.obj is None else cfg.obj.min_radius_m,
                cfg.damping_ratio,
                inertia_scale=scale,
            )
        self._k = self.resolution.segments_per_fold
        self.damping_rate_per_s = self._damping_rate_per_s(self.inertia_scale)
        n_fingers = 2
        self._energy_bound_j = (
            ENERGY_BLOWUP_FACTOR * n_fingers * self.dims.n_folds * self.law.stored_energy_j()
        )
        self._build()

    def _damping_rate_per_s(self, inertia_scale: float) -> float:
        """Mass-proportional damping rate (1/s) giving the first bending mode
        ``damping_ratio``; pymunk's rotary-spring damping fights the pivots."""
        omega_1 = first_mode_rad_s(self.law, self.dims, self._k, inertia_scale)
        return 2.0 * self.config.damping_ratio * omega_1

    # -- construction ----------------------------------------------------------
    def _build(self) -> None:
        cfg = self.config
        self.inertia_scale = self._base_scale
        self.damping_rate_per_s = self._damping_rate_per_s(self.inertia_scale)
        self._phase = Phase.QUASI_STATIC
        self._rest_report: ContactReport | None = None
        #: Each finger's normal force at the last checks since rest last ended (the
        #: adaptive rule's steadiness).
        self._check_forces: deque[list[float]] = deque(maxlen=REST_FORCE_CHECKS)
        self._phase_substeps = 1
        self._woken = False  # an input changed since the last health check
        self._last_h = self.resolution.dt_s  # the step last taken (s)
        self.space = pymunk.Space()
        self.space.iterations = self.resolution.iterations
        self.space.gravity = (0.0, -cfg.gravity_m_s2)
        self.space.sleep_time_threshold = float("inf")
        # pymunk's defaults are in pixels: a 0.1 slop would let shapes overlap 10 cm.
        self.space.collision_slop = COLLISION_SLOP_M
        # Velocity kept per second: exp(-rate). The object is exempt (no air drag).
        self.space.damping = math.exp(-self.damping_rate_per_s)
        self.fingers = tuple(
            FingerChain(
                self.space,
                self.dims,
                self.resolution,
                sign,
                cfg.opening_m,
                group,
                self.inertia_scale,
            )
            for group, sign in ((1, 1), (2, -1))
        )
        palm = pymunk.Segment(
            self.space.static_body,
            (-cfg.opening_m / 2.0, 0.0),
            (cfg.opening_m / 2.0, 0.0),
            PALM_RADIUS_M,
        )
        palm.filter = pymunk.ShapeFilter(categories=CAT_PALM, mask=CAT_OBJECT)
        self.space.add(palm)
        self._init_vector_checks()
        self._shape_owner: dict[pymunk.Shape, tuple[int, int]] = {
            shape: (f, i)
            for f, finger in enumerate(self.fingers)
            for i, shape in enumerate(finger.shapes)
        }
        self.object_body: pymunk.Body | None = None
        self.object_shapes: list[pymunk.Shape] = []
        self._support: list[pymunk.Constraint] = []
        if cfg.obj is not None:
            self._add_object(cfg.obj)
        n = len(self.fingers[0].bodies)
        self._phi_lin = np.zeros((2, n))
        self._stiff = np.zeros((2, n))  # what the pymunk springs hold now
        self._rest = np.zeros((2, n))
        self._pressure_pa = 0.0
        self._lock = Lock.full(self.dims.n_folds)  # the lock in force
        self._tip_free_folds = cfg.tip_free_folds  # the preset set_mode("tip") takes
        #: Joint angles (2, locked joints) the relock drive reaches at the end of
        #: its current leg, in ``_leg_left`` steps; None when welded at rest.
        self._relock: np.ndarray | None = None
        self._leg_left = 0
        self._tendons: list[pymunk.RotaryLimitJoint] = []  # lock_law tension_only
        self._object_force = (0.0, 0.0)
        #: Area friction on the object (set_object_shear): its joint and force cap (N).
        self._shear_joint: pymunk.PivotJoint | None = None
        self._shear_n = 0.0
        self._steps = 0  # up to the last health check
        self._since_check = 0  # steps since then
        self._checks = 0  # health checks run since construction or reset
        self._substeps = 1
        self._healthy_steps = 0  # since the last substep change
        self.instability_events = 0
        self._snapshot = self._read_all()
        self._update_springs(all_joints=True)

    # -- commands --------------------------------------------------------------
    @property
    def time_s(self) -> float:
        """Simulated time since construction or reset (s)."""
        return (self._steps + self._since_check) * self.resolution.dt_s

    @property
    def pressure_pa(self) -> float:
        return self._pressure_pa

    @property
    def mode(self) -> GripperMode:
        return self._lock.mode

    @property
    def lock(self) -> Lock:
        """The tendon lock in force (:meth:`set_lock`)."""
        return self._lock

    @property
    def locked_folds(self) -> int:
        """Proximal folds the tendon holds straight now."""
        return self._lock.locked_folds

    @property
    def tip_free_folds(self) -> int:
        """The tip preset: the free folds ``set_mode("tip")`` locks at (the scene's
        ``tip_free_folds``); :meth:`set_lock` does not change it."""
        return self._tip_free_folds

    @property
    def relocking(self) -> bool:
        """True while the rigid lock is still driving the locked section straight."""
        return self._relock is not None

    @property
    def substeps(self) -> int:
        return self._substeps

    @property
    def steps_since_check(self) -> int:
        """Time steps taken since the last health check (state() checks them itself)."""
        return self._since_check

    @property
    def health_checks(self) -> int:
        """Health checks run since construction or the last reset (one per CHECK_INTERVAL_S)."""
        return self._checks

    def set_pressure(self, p_pa: float) -> None:
        """Set the finger pressure (Pa); ValueError outside the model range, state unchanged."""
        p = self.law.check_pressure(p_pa)
        if p != self._pressure_pa:
            self._pressure_pa = p
            self._wake()
            self._update_springs(all_joints=True)

    def set_lock(self, lock: Lock) -> None:
        """Lock ``lock.locked_folds`` proximal folds straight (0: full mode, every fold
        free). ValueError for a lock of another fold count, state unchanged."""
        if lock.n_folds != self.dims.n_folds:
            raise ValueError(
                f"lock of {lock.n_folds} folds ({lock.describe()}) does not fit a finger "
                f"of {self.dims.n_folds} folds"
            )
        if lock == self._lock:
            return
        self._lock = lock
        self._apply_lock()

    def set_mode(self, mode: GripperMode | str) -> None:
        """``full`` frees every fold; ``tip`` is the tip preset (:attr:`tip_free_folds`)."""
        try:
            new = GripperMode(mode)
        except ValueError:
            names = tuple(m.value for m in GripperMode)
            raise ValueError(f"mode {mode!r} must be one of {names}") from None
        self.set_lock(Lock.for_mode(self.dims.n_folds, new, self._tip_free_folds))

    def set_tip_free_folds(self, tip_free_folds: int) -> None:
        """Deprecated: use :meth:`set_lock` (``Lock.from_free(n_folds, free_folds)``).

        Moves the tip preset, and the lock at once if tip mode is on, as it always did."""
        warnings.warn(
            "GripperWorld.set_tip_free_folds is deprecated; use "
            "GripperWorld.set_lock(Lock.from_free(n_folds, free_folds))",
            DeprecationWarning,
            stacklevel=2,
        )
        lock = Lock.tip(self.dims.n_folds, tip_free_folds)  # ValueError: state unchanged
        if tip_free_folds != self._tip_free_folds:
            self._tip_free_folds = tip_free_folds
            if self._lock.locked_folds:
                self._lock = lock
            self._apply_lock()

    def _apply_lock(self) -> None:
        """Lock the proximal folds by the scene's lock law, freeing the others.

        ``rigid``: weld their segments and start the relock drive from the pose
        they are in. ``tension_only``: one-sided limits that keep them from
        closing (and pull them open at RELOCK_RATE_RAD_S), their springs on.
        """
        self._wake()
        joints = self.locked_folds * self._k
        if self.config.lock_law == "tension_only":
            if self._tendons:
                self.space.remove(*self._tendons)
            rate = RELOCK_RATE_RAD_S / self._k  # a fold of k joints turns k times as fast
            self._tendons = [t for f in self.fingers for t in f.tendon_limits(joints, rate)]
            if self._tendons:
                self.space.add(*self._tendons)
        else:
            state = self._read_all()
            for name, finger in zip(FINGER_NAMES, self.fingers, strict=True):
                finger.weld(joints, state[name])
            self._drive_lock(self._joint_angles_all(state)[:, :joints])
        self._update_springs(all_joints=True)

    def _drive_lock(self, start_rad: np.ndarray) -> None:
        """Next leg of the relock drive from the welded segments' joint angles
        ``start_rad`` (2, locked joints): every angle shrinks by the same factor, so
        the section straightens along one path whatever the leg boundaries, and the
        largest fold turns at RELOCK_RATE_RAD_S. Once straight it rests there."""
        peak = float(np.max(np.abs(start_rad), initial=0.0))
        if peak == 0.0:
            for finger, q in zip(self.fingers, start_rad, strict=True):
                finger.drive(q, q, 0.0)
            self._relock = None
            return
        self._leg_left = max(1, round(RELOCK_LEG_S / self.resolution.dt_s))
        leg_s = self._leg_left * self.resolution.dt_s
        # A fold of k joints turns k times as fast as each of them.
        end = start_rad * max(0.0, 1.0 - RELOCK_RATE_RAD_S * leg_s / (self._k * peak))
        for finger, q0, q1 in zip(self.fingers, start_rad, end, strict=True):
            finger.drive(q0, q1, leg_s)
        self._relock = end

    def place_at_rest(self, joint_angles_rad: np.ndarray, object_pose: np.ndarray) -> None:
        """Put every segment at ``joint_angles_rad`` (2, joints; model sign) on the chain's
        own kinematics and the object at ``object_pose`` (x, y, angle), all at rest, and
        set the springs there: a state handed over (``quasi_static.handoff``)."""
        for finger, q in zip(self.fingers, joint_angles_rad, strict=True):
            for body, pose in zip(finger.bodies, finger.chain_poses(q), strict=True):
                write_body(body, np.concatenate((pose, np.zeros(3))))
        if self.object_body is not None:
            write_body(self.object_body, np.concatenate((object_pose, np.zeros(3))))
        self._snapshot = self._read_all()
        self._update_springs(all_joints=True)
        if self._adaptive:  # the phase its contacts call for, at once
            self._enter(self._moving_phase())

    def reset(self) -> None:
        """Straight fingers at rest, zero pressure, full mode, the config's lock point,
        the object back in place."""
        self._build()

    # -- stepping --------------------------------------------------------------
    def step(self, duration_s: float) -> None:
        """Advance by ``duration_s`` (s), rounded to whole time steps.

        Every :data:`CHECK_INTERVAL_S` of sim time (counted across calls) the
        world checks its health and refreshes the secant springs of joints that
        moved; between checks pymunk steps in C with no Python work per step.
        :meth:`state` checks the state it reads as well, so no output is ever
        taken from a blown-up world.
        """
        if not (math.isfinite(duration_s) and duration_s >= 0.0):
            raise ValueError(f"duration_s = {duration_s!r} must be finite and >= 0")
        remaining = round(duration_s / self.resolution.dt_s)
        while remaining > 0:
            n = min(self._per_check - self._since_check, remaining)
            self._advance(n)
            self._since_check += n
            remaining -= n
            if self._since_check >= self._per_check:
                self._check()

    def settle(self, timeout_s: float = 3.0, tol_rad_s: float = SETTLED_RATE_RAD_S) -> bool:
        """Step until every fold turns slower than ``tol_rad_s``; False on ``timeout_s``."""
        deadline = self.time_s + timeout_s
        while self.time_s < deadline:
            self.step(SETTLE_CHUNK_S)
            st = self.state(with_contacts=False)
            rates = np.concatenate([f.fold_velocity_rad_s for f in st.fingers])
            if np.max(np.abs(rates)) < tol_rad_s:
                return True
        return False

    @property
    def _per_check(self) -> int:
        return max(1, round(CHECK_INTERVAL_S / self.resolution.dt_s))

    def _advance(self, n_steps: int) -> None:
        """``n_steps`` time steps, no checks, cut where a relock-drive leg ends."""
        while n_steps > 0:
            n = n_steps if self._relock is None else min(n_steps, self._leg_left)
            self._integrate(n)
            n_steps -= n
            if self._relock is not None:
                self._leg_left -= n
                if self._leg_left == 0:
                    self._drive_lock(self._relock)

    def _integrate(self, n_steps: int) -> None:
        """``n_steps`` time steps of pymunk (each ``substeps`` substeps)."""
        if self._phase is Phase.REST:
            return  # nothing moves and nothing changed: the state stands as it is
        total = n_steps * self._substeps * self._phase_substeps
        if total <= 0:
            return
        h = self.resolution.dt_s / (self._substeps * self._phase_substeps)
        self._last_h = h
        # Nothing is added or removed and no post-step callback is registered
        # between checks, which is what step_many needs (the object's force acts
        # in its velocity function, so no Python runs per step for it either).
        step_many(self.space, h, total)

    def _check(self) -> None:
        """Health check at the end of an interval: recover or raise; then refresh springs."""
        self._checks += 1
        previous = self._snapshot
        state = self._read_all()
        problem = self._health(state)
        while problem is not None:
            n = self._since_check
            self._recover(problem)  # back to the last healthy snapshot, finer substeps
            self._advance(n)
            self._since_check = n
            state = self._read_all()
            problem = self._health(state)
        self._snapshot = state
        self._steps += self._since_check
        self._relax_substeps(self._since_check)
        self._since_check = 0
        self._update_springs(all_joints=False, state=state)
        self._classify(state, previous)

    def _read_all(self) -> dict[str, np.ndarray]:
        both = read_bodies(self._finger_bodies)
        out = {"left": both[: self._n_seg], "right": both[self._n_seg :]}
        if self.object_body is not None:
            out["object"] = read_bodies([self.object_body])
        return out

    # -- the fold law on the springs -------------------------------------------
    def _update_springs(self, all_joints: bool, state: dict[str, np.ndarray] | None = None) -> None:
        """Set rest angles and secant stiffnesses from the fold law.

        The rest angle is always the exact model equilibrium. A joint's secant is
        recomputed when ``all_joints`` (pressure or mode changed) or when its fold
        angle moved more than RELIN_TOL_RAD since its last refresh, and written to
        pymunk only if it changed by more than SECANT_RTOL (attribute writes are
        the costly part).
        """
        # Between checks the last healthy snapshot stands in for the current state.
        state = state or self._snapshot
        k = self._k
        p = self._pressure_pa
        n = self._stiff.shape[1]
        # A welded joint is out of the space; a bare tendon leaves the springs on.
        free = np.arange(n) >= self.fingers[0].welded
        phi = k * self._joint_angles_all(state)
        if all_joints:
            due = np.broadcast_to(free, phi.shape)
        else:
            due = free[None, :] & (np.abs(phi - self._phi_lin) > RELIN_TOL_RAD)
            if not due.any():
                return  # same pressure and mode, no joint moved: nothing to refresh
        stiff = np.where(free, self._stiff, 0.0)
        stiff[due] = k * self.law.secant_stiffness(p, phi[due])
        changed = np.abs(stiff - self._stiff) > SECANT_RTOL * np.abs(self._stiff)
        changed |= (stiff == 0.0) != (self._stiff == 0.0)
        if changed.any():
            for f, i in zip(*np.nonzero(changed), strict=True):
                self.fingers[f].springs[i].stiffness = float(stiff[f, i])
            self._stiff[changed] = stiff[changed]
        # Linearised at phi now; the spring keeps a value within SECANT_RTOL of it.
        self._phi_lin[due] = phi[due]
        if all_joints:
            signs = np.array([[f.sign] for f in self.fingers])
            rest = np.where(free, -signs * (self.law.equilibrium_angle(p) / k), 0.0)
            for f, i in zip(*np.nonzero(rest != self._rest), strict=True):
                # pymunk: a.angle - b.angle
                self.fingers[f].springs[i].rest_angle = float(rest[f, i])
            self._rest = rest

    # -- outputs ---------------------------------------------------------------
    def state(self, with_contacts: bool = True) -> WorldState:
        """Joint states, object pose and (optionally) contact forces now."""
        raw = self._read_all()
        if self._since_check and self._health(raw) is not None:
            self._check()  # recovers (or raises) before anything is reported
            raw = self._read_all()
        k = self._k
        n = self.dims.n_folds
        pairs = list(zip(FINGER_NAMES, self.fingers, strict=True))
        angles = [f.joint_angles(raw[name]) for name, f in pairs]
        phi = np.array([q for q, _ in angles]).reshape(2, n, k).sum(axis=2)
        phi_rate = np.array([qd for _, qd in angles]).reshape(2, n, k).sum(axis=2)
        effort = self.law.moment(self._pressure_pa, phi)  # both fingers in one table lookup
        finger_states = [
            FingerState(
                fold_angle_rad=phi[i],
                fold_velocity_rad_s=phi_rate[i],
                fold_effort_nm=effort[i],
                tip_xy_m=finger.tip_xy(raw[name]),
            )
            for i, (name, finger) in enumerate(pairs)
        ]
        ws = WorldState(
            time_s=self.time_s,
            pressure_pa=self._pressure_pa,
            mode=self.mode,
            fingers=(finger_states[0], finger_states[1]),
            substeps=self._substeps,
            instability_events=self.instability_events,
        )
        if with_contacts:
            ws.finger_contacts = measure_finger_contacts(
                self.fingers[0], self._shape_owner, self._last_h
            )
        if self.object_body is not None:
            row = raw["object"][0]
            ws.object_pose = (float(row[0]), float(row[1]), float(row[2]))
            ws.object_velocity = (float(row[3]), float(row[4]), float(row[5]))
            if with_contacts:
                # At rest nothing is stepped, so the last report stands (and costs nothing).
                report = self._rest_report or measure_contacts(
                    self.object_body,
                    self.object_shapes,
                    self.fingers,
                    self._shape_owner,
                    self._last_h,
                )
                if self._phase is Phase.REST:
                    self._rest_report = report
                ws.contacts = report.contacts
                ws.grasp_wrench = report.wrench
                for i, fs in enumerate(ws.fingers):
                    fs.normal_force_n = report.normal_force_n[i]
                    fs.friction_force_n = report.friction_force_n[i]
                    fs.contact_length_m = report.contact_length_m[i]
        return ws

    def finger_outline(self, finger_index: int) -> list[list[tuple[float, float]]]:
        """World-frame polygons of one finger's segments (m), for plots and markers."""
        return outlines.finger_outline(self.fingers[finger_index])

    def segment_boxes(self) -> list[outlines.SegmentBox]:
        """Every finger segment as (finger, index, centre x, centre y, angle, length) in m, rad.

        Each box is ``length`` by ``dims.height_m`` in the plane, ``dims.width_m`` deep.
        """
        return outlines.segment_boxes(self.fingers, self.dims.height_m)

    def object_outline(self) -> list[list[tuple[float, float]]]:
        """World-frame outline(s) of the object (m); circles as 32-gons."""
        return outlines.object_outline(self.object_body, self.object_shapes)
