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
with the object exempt. The tendon lock
of tip mode welds the segments of the ``n_folds - tip_free_folds`` proximal
folds to the mount (kinematic bodies, their joints out of the space): the
locked section is one rigid body with the palm, exact under any load, not an
iterative constraint that gives. Locking while bent first drives the section
straight at :data:`RELOCK_RATE_RAD_S` (as the tendon pulls it straight), in
legs of :data:`RELOCK_LEG_S`; unlocking gives the segments back their mass,
pose and velocity and fresh joints.

The chain itself is :mod:`vel_gripper_sim.chain`, contact measurement
:mod:`vel_gripper_sim.contacts`, plot and marker geometry
:mod:`vel_gripper_sim.outlines`, and the fast stepping and reads that use
pymunk's private API :mod:`vel_gripper_sim._chipmunk`. This module imports no ROS.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
import pymunk

from vel_gripper_common import layout
from vel_gripper_common.modes import (
    DEFAULT_TIP_FREE_FOLDS,
    GripperMode,
    check_tip_free_folds,
    locked_folds,
)
from vel_gripper_model import FingerModel
from vel_gripper_sim import outlines
from vel_gripper_sim._chipmunk import read_bodies, step_many
from vel_gripper_sim.chain import CAT_OBJECT, CAT_PALM, FINGER_FRICTION, FingerChain
from vel_gripper_sim.chain import write_body as _write_body
from vel_gripper_sim.contacts import (
    FINGER_NAMES,
    Contact,
    ContactReport,
    face_length_near,
    measure_contacts,
)
from vel_gripper_sim.fold_law import FloatArray, FoldLaw, finger_dims
from vel_gripper_sim.objects import BOX_SHAPES, ROUND_SHAPES, ObjectSpec
from vel_gripper_sim.resolution import (
    DEFAULT_DAMPING_RATIO,
    ContactFidelity,
    Resolution,
    choose_contact_fidelity,
    choose_resolution,
    first_mode_rad_s,
    quasi_static_inertia_scale,
)

INSTABILITY_POLICIES = ("substep", "raise")
#: What the locked tendon does (the README gives the statics): ``rigid`` (the
#: default) welds the locked section to the mount, so it resists bending both
#: ways, as the paper's pull-out result requires; ``tension_only`` is a bare
#: tendon, which keeps a locked fold from closing but lets the load open it
#: outward once that beats the fold's pressure moment.
LOCK_LAWS = ("rigid", "tension_only")
#: Health check and secant refresh interval (s of sim time), counted across
#: step() calls, so callers stepping in small slices do not check more often.
CHECK_INTERVAL_S = 0.05
#: ``SceneConfig.inertia_scale`` value selecting the quasi-static rule.
AUTO_INERTIA_SCALE = 0.0
#: Refresh a joint's secant stiffness once its fold angle moved this far (rad).
RELIN_TOL_RAD = 0.01
#: ...and write it to pymunk only if it changed by more than this fraction.
SECANT_RTOL = 0.01
#: A pivot whose anchors drift apart by more than this has come apart (m).
JOINT_SEPARATION_TOL_M = 1e-3
#: Kinetic energy above this multiple of the actuators' stored energy is blow-up.
ENERGY_BLOWUP_FACTOR = 10.0
#: Healthy sim time (s) after which substeps are halved again.
SUBSTEP_RELAX_S = 1.0
#: Substep doubling stops here; beyond it the world raises SimulationUnstableError.
MAX_SUBSTEPS = 16
#: Overlap the contact solver leaves uncorrected (m).
COLLISION_SLOP_M = 1e-4
#: Radius of the palm segment between the finger mounts (m): thin, so an object
#: pressed up against it stops where the palm face is. Shared with the URDF.
PALM_RADIUS_M = layout.PALM_RADIUS_M
#: Clearance between the palm and the top of a default-placed object (m).
OBJECT_CLEARANCE_M = 2e-3
MAX_OPENING_M = 0.3
MAX_GRAVITY_M_S2 = 50.0
MAX_INERTIA_SCALE = 100.0
#: Damping ratios of the first bending mode the scene accepts: below, the
#: fingers ring for many seconds; above, the step response is far too slow.
DAMPING_RATIO_RANGE = (0.05, 5.0)
#: A fold turning slower than this is at rest (rad/s).
SETTLED_RATE_RAD_S = 1e-3
SETTLE_CHUNK_S = 0.05
#: Fastest a locked fold is pulled straight when the tendon locks while bent (rad/s).
RELOCK_RATE_RAD_S = 2.0
#: Length of one straight-line leg of that drive (s): pymunk moves a kinematic
#: body's centre of gravity in a line, so a leg turns the section by at most
#: RELOCK_RATE_RAD_S * RELOCK_LEG_S a fold (0.01 rad) and stays on the chain.
RELOCK_LEG_S = 0.005
#: The adaptive rule (automatic scenes, ``SceneConfig.adaptive``), decided at every
#: health check. The scene is at rest, and is no longer stepped, when no input changed
#: since the last check, the free object moved less than REST_MOVE_M and every fold less
#: than REST_FOLD_MOVE_RAD since then (no creep), and every point of the object is
#: slower than REST_SPEED_M_S and every fold slower than REST_FOLD_RATE_RAD_S (what is
#: left is a small rocking: at the held bottle's ~200 rad/s, 2e-3 m/s is 0.01 mm).
REST_MOVE_M = 2e-5
REST_FOLD_MOVE_RAD = 1e-3
REST_SPEED_M_S = 2e-3
REST_FOLD_RATE_RAD_S = 0.2
#: Without an object the folds alone decide, 10x tighter: fingertips pressed on each
#: other creep for seconds, and the thresholds above froze the default scene 3.6e-3 rad
#: a fold from the fixed rule's end state (0.9 % of its bend); these 2.5e-4 rad, at 124x
#: real time against 146x (measured, README). With one, its force window governs.
FREE_REST_FOLD_MOVE_RAD = 1e-4
FREE_REST_FOLD_RATE_RAD_S = 0.02
#: ... and each finger's normal force on the object stayed within this fraction (of at
#: least REST_FORCE_FLOOR_N) over the last REST_FORCE_CHECKS checks: the forces are what
#: a scene measures, and a contact can still ring when the motion is below the thresholds.
REST_FORCE_CHANGE = 0.005
REST_FORCE_FLOOR_N = 0.01
REST_FORCE_CHECKS = 4
#: A finger this close to the object's bounding box (m) counts as in contact for the
#: adaptive rule: a check interval (50 ms) of closing at up to ~0.06 m/s.
NEAR_OBJECT_M = 3e-3


class Phase(StrEnum):
    """What the adaptive rule runs the scene at now (README, "Adaptive contact fidelity")."""

    #: No free object (none, or on its support): quasi-static inertia, the base step.
    QUASI_STATIC = "quasi_static"
    #: A free object falls, strikes or slips: physical inertia, finer step, more iterations.
    DYNAMIC = "dynamic"
    #: The same under an external force (a pull): its contacts slip, a finer step still.
    LOADED = "loaded"
    #: Nothing moves and no input changed: time passes, the space is not stepped.
    REST = "rest"


class SimulationUnstableError(RuntimeError):
    """The integration blew up and substepping could not recover it."""


@dataclass(frozen=True)
class SceneConfig:
    """What the world contains.

    opening_m: gap between the finger faces (m); gravity_m_s2: gravity along
    -y (m/s^2), 0 for the paper's horizontal bending test; tip_free_folds:
    folds left free in tip mode; obj: the object, None for free bending;
    damping_ratio: of the first bending mode; resolution: None to apply the
    rule of :mod:`vel_gripper_sim.resolution`; lock_law: one of :data:`LOCK_LAWS`,
    what the locked tendon does; on_instability: ``substep``
    (restore the last healthy state and halve the step) or ``raise``;
    inertia_scale: multiplies the segments' rotational inertia (1: physical;
    larger trades first-mode fidelity for a longer stable step, statics and
    gravity, which act on the unscaled mass, are unchanged);
    :data:`AUTO_INERTIA_SCALE` (0, the default) applies the quasi-static rule
    of :mod:`vel_gripper_sim.resolution`: scaled in a scene without an object
    and with the automatic resolution, physical (1) otherwise; adaptive (the
    default): with the automatic resolution and inertia, let the rule switch the
    fidelity by :class:`Phase` (an object scene) and stop stepping a scene at rest (any
    scene); False keeps one fixed fidelity (the fixed rule).
    """

    opening_m: float = layout.DEFAULT_OPENING_M
    gravity_m_s2: float = 9.81
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS
    obj: ObjectSpec | None = None
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    resolution: Resolution | None = None
    on_instability: str = "substep"
    inertia_scale: float = AUTO_INERTIA_SCALE
    lock_law: str = "rigid"
    adaptive: bool = True

    def __post_init__(self) -> None:
        if self.lock_law not in LOCK_LAWS:
            raise ValueError(f"lock_law = {self.lock_law!r} must be one of {LOCK_LAWS}")
        if not (
            self.inertia_scale == AUTO_INERTIA_SCALE
            or (
                math.isfinite(self.inertia_scale) and 1.0 <= self.inertia_scale <= MAX_INERTIA_SCALE
            )
        ):
            raise ValueError(
                f"inertia_scale = {self.inertia_scale!r} must be in [1, {MAX_INERTIA_SCALE}] "
                f"or {AUTO_INERTIA_SCALE:g} (automatic)"
            )
        if not (math.isfinite(self.opening_m) and 0.0 < self.opening_m <= MAX_OPENING_M):
            raise ValueError(f"opening_m = {self.opening_m!r} must be in (0, {MAX_OPENING_M}] m")
        if not (math.isfinite(self.gravity_m_s2) and 0.0 <= self.gravity_m_s2 <= MAX_GRAVITY_M_S2):
            raise ValueError(
                f"gravity_m_s2 = {self.gravity_m_s2!r} must be in [0, {MAX_GRAVITY_M_S2}] m/s^2"
            )
        low, high = DAMPING_RATIO_RANGE
        if not (math.isfinite(self.damping_ratio) and low <= self.damping_ratio <= high):
            raise ValueError(
                f"damping_ratio = {self.damping_ratio!r} must be in [{low:g}, {high:g}]"
            )
        if self.on_instability not in INSTABILITY_POLICIES:
            raise ValueError(
                f"on_instability = {self.on_instability!r} must be one of {INSTABILITY_POLICIES}"
            )


@dataclass
class FingerState:
    """One finger, per fold (proximal first); angles in rad, efforts in N m."""

    fold_angle_rad: FloatArray
    fold_velocity_rad_s: FloatArray
    fold_effort_nm: FloatArray
    tip_xy_m: tuple[float, float]
    contact_length_m: float = 0.0
    normal_force_n: float = 0.0
    friction_force_n: float = 0.0

    @property
    def bend_angle_rad(self) -> float:
        """Tip angle relative to the base, theta = sum of the fold angles (rad)."""
        return float(np.sum(self.fold_angle_rad))


@dataclass
class WorldState:
    """A snapshot of the world. Forces on the object in N, torque in N m about its centre."""

    time_s: float
    pressure_pa: float
    mode: GripperMode
    fingers: tuple[FingerState, FingerState]
    object_pose: tuple[float, float, float] | None = None  # x (m), y (m), angle (rad)
    object_velocity: tuple[float, float, float] | None = None  # m/s, m/s, rad/s
    grasp_wrench: tuple[float, float, float] = (0.0, 0.0, 0.0)  # fx, fy (N), tz (N m)
    substeps: int = 1
    instability_events: int = 0
    contacts: list[Contact] = field(default_factory=list)


@dataclass(frozen=True)
class WorldCheckpoint:
    """What recovery carries from the blown-up space into a fresh one.

    Everything else is rebuilt from the config; a field left out here would be
    silently reset by a recovery, so every input and counter belongs here.
    """

    snapshot: dict[str, np.ndarray]  # the last healthy body rows
    steps: int
    health_checks: int
    instability_events: int
    pressure_pa: float
    mode: GripperMode
    tip_free_folds: int
    object_force: tuple[float, float]
    object_supported: bool
    object_shear_n: float


class GripperWorld:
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
        problem = check_tip_free_folds(cfg.tip_free_folds, self.dims.n_folds)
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
        self._mode = GripperMode.FULL
        self._tip_free_folds = cfg.tip_free_folds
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

    def _add_object(self, spec: ObjectSpec) -> None:
        body = pymunk.Body()
        width, height = spec.extent_m
        if spec.shape in ROUND_SHAPES:
            shapes: list[pymunk.Shape] = [pymunk.Circle(body, width / 2.0)]
        elif spec.shape in BOX_SHAPES:
            shapes = [pymunk.Poly.create_box(body, (width, height))]
        else:
            shapes = [pymunk.Poly(body, part) for part in outlines.convex_parts(spec.vertices_m)]
        total_area = sum(s.area for s in shapes)
        for s in shapes:
            s.mass = spec.mass_kg * s.area / total_area
            s.friction = spec.friction / FINGER_FRICTION
            s.filter = pymunk.ShapeFilter(categories=CAT_OBJECT)
        depth = (
            spec.depth_m
            if spec.depth_m is not None
            else self.dims.base_length_m + height / 2.0 + OBJECT_CLEARANCE_M
        )
        body.position = (0.0, -depth)
        top = max(sh.cache_bb().top for sh in shapes)
        if top >= 0.0:
            raise ValueError(
                f"object at depth_m = {depth:.4g} m reaches {top * 1e3:.1f} mm above the palm; "
                "place it deeper"
            )
        body.velocity_func = self._object_velocity
        self.space.add(body, *shapes)
        self._object_m_inv = 1.0 / body.mass
        self.object_body = body
        self.object_shapes = shapes
        self._object_home = (0.0, -depth)
        # Held in place (as if resting on a table) until release_object().
        self._support = [
            pymunk.PivotJoint(self.space.static_body, body, body.position),
            pymunk.GearJoint(self.space.static_body, body, 0.0, 1.0),
        ]
        self.space.add(*self._support)

    def _object_velocity(
        self, body: pymunk.Body, gravity: tuple[float, float], _damping: float, dt: float
    ) -> None:
        """The object's velocity update: undamped (no air drag), plus its external force.

        The force enters as an acceleration here rather than through ``body.force``,
        which Chipmunk clears after every step: setting it per step would need a
        Python ``Space.step`` per step. ``f m_inv`` is what Chipmunk itself adds.
        """
        fx, fy = self._object_force
        m_inv = self._object_m_inv
        pymunk.Body.update_velocity(
            body,
            (gravity[0] + fx * m_inv, gravity[1] + fy * m_inv),
            1.0,
            dt,
        )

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
        return self._mode

    @property
    def locked_folds(self) -> int:
        """Proximal folds the tendon holds straight now."""
        return locked_folds(self.dims.n_folds, self._tip_free_folds, self._mode)

    @property
    def tip_free_folds(self) -> int:
        """Folds left free in tip mode now (:meth:`set_tip_free_folds`)."""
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

    def set_mode(self, mode: GripperMode | str) -> None:
        """``full`` frees every fold; ``tip`` locks the proximal ones straight."""
        try:
            new = GripperMode(mode)
        except ValueError:
            names = tuple(m.value for m in GripperMode)
            raise ValueError(f"mode {mode!r} must be one of {names}") from None
        if new is self._mode:
            return
        self._mode = new
        self._apply_lock()

    def set_tip_free_folds(self, tip_free_folds: int) -> None:
        """Move the lock point: ``tip_free_folds`` distal folds bend in tip mode, the
        rest are locked (at once if tip mode is on). ValueError outside
        ``tip_free_folds_range``, state unchanged."""
        problem = check_tip_free_folds(tip_free_folds, self.dims.n_folds)
        if problem is not None:
            raise ValueError(problem)
        if tip_free_folds != self._tip_free_folds:
            self._tip_free_folds = tip_free_folds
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

    def release_object(self) -> None:
        """Let go of the object's support: from now gravity and the fingers act on it."""
        if self._support:
            self.space.remove(*self._support)
            self._support = []
            self._wake()
            self._enter(self._moving_phase())  # it may fall: resolve the catch from the start

    def set_object_force(self, fx_n: float, fy_n: float) -> None:
        """Constant external force on the object's centre (N), e.g. a pull-out load."""
        if self.object_body is None:
            raise ValueError("the scene has no object to apply a force to")
        if not (math.isfinite(fx_n) and math.isfinite(fy_n)):
            raise ValueError(f"object force ({fx_n!r}, {fy_n!r}) N must be finite")
        force = (float(fx_n), float(fy_n))
        if force != self._object_force:
            self._object_force = force
            self._wake()

    def set_object_shear(self, max_force_n: float) -> None:
        """Area friction on the object: it resists sliding with up to ``max_force_n`` (N).

        The contact-area term of a soft skin (``F_t <= mu N + tau b l_c``), for the
        scenes that need it: a velocity-only pivot (no position bias) between the object
        and the ground, pymunk's idiom for planar friction. Ground-referenced, because
        the fingers are at rest while they hold. 0 removes it.
        """
        if self.object_body is None:
            raise ValueError("the scene has no object to apply a shear to")
        if not (math.isfinite(max_force_n) and max_force_n >= 0.0):
            raise ValueError(f"max_force_n = {max_force_n!r} must be finite and >= 0")
        if float(max_force_n) != self._shear_n:
            self._wake()
        self._shear_n = float(max_force_n)
        if self._shear_n == 0.0:
            if self._shear_joint is not None:
                self.space.remove(self._shear_joint)
                self._shear_joint = None
            return
        if self._shear_joint is None:
            body = self.object_body
            # At the centre of mass, so the object's spin does not load it.
            cog = body.center_of_gravity
            self._shear_joint = pymunk.PivotJoint(
                self.space.static_body, body, body.local_to_world(cog), cog
            )
            self._shear_joint.max_bias = 0.0  # resists velocity only: friction, not a spring
            self.space.add(self._shear_joint)
        self._shear_joint.max_force = self._shear_n

    def face_length_near_object_m(self, gap_m: float) -> tuple[float, float]:
        """Each finger's inner-face length within ``gap_m`` of the object (m), touching
        or not (the proximity measure; ``state()`` reports the touching length)."""
        if self.object_body is None:
            raise ValueError("the scene has no object to measure against")
        left, right = (face_length_near(f, self.object_shapes, gap_m) for f in self.fingers)
        return left, right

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

    # -- the adaptive rule ------------------------------------------------------
    @property
    def phase(self) -> Phase:
        """What the adaptive rule runs the scene at now (:class:`Phase`)."""
        return self._phase

    @property
    def _object_free(self) -> bool:
        return self.object_body is not None and not self._support

    def _moving_phase(self) -> Phase:
        """Dynamic while the object is free (loaded if a force acts on it) or a finger is
        within NEAR_OBJECT_M of it, else quasi-static. Slow is not quasi-static enough in
        contact: at the quasi-static step the pull-out ramp (creeping at 0.2 mm/s) is
        22 % off its reference in mean force, and closing on the supported object 17 %
        (measured)."""
        if self.fidelity is None or self.object_body is None:
            return Phase.QUASI_STATIC
        if self._object_free:
            return Phase.LOADED if self._object_force != (0.0, 0.0) else Phase.DYNAMIC
        box = self.object_shapes[0].cache_bb()
        for shape in self.object_shapes[1:]:
            box = box.merge(shape.cache_bb())
        m = NEAR_OBJECT_M
        box = pymunk.BB(box.left - m, box.bottom - m, box.right + m, box.top + m)
        touching = any(box.intersects(s.cache_bb()) for f in self.fingers for s in f.shapes)
        return Phase.DYNAMIC if touching else Phase.QUASI_STATIC

    def _wake(self) -> None:
        """An input changed: leave rest at once (not at the next check); with the object
        free, a force set or taken off makes it loaded or dynamic at once too."""
        self._woken = True
        if self._adaptive and (self._phase is Phase.REST or self._object_free):
            self._enter(self._moving_phase())

    def _classify(self, state: dict[str, np.ndarray], previous: dict[str, np.ndarray]) -> None:
        """The phase for the next interval, from this check's state (module constants)."""
        if not self._adaptive:
            return
        woken, self._woken = self._woken, False
        n, k = self.dims.n_folds, self._k
        rate, move = 0.0, 0.0
        for name, f in zip(FINGER_NAMES, self.fingers, strict=True):
            q, qd = f.joint_angles(state[name])
            q0 = f.joint_angles(previous[name])[0]
            rate = max(rate, float(np.max(np.abs(qd.reshape(n, k).sum(axis=1)))))
            move = max(move, float(np.max(np.abs((q - q0).reshape(n, k).sum(axis=1)))))
        speed = shift = 0.0
        if self._object_free and self.config.obj is not None:
            row, before = state["object"][0], previous["object"][0]
            # The fastest point of the object: its centre plus its spin at its far edge.
            reach = 0.5 * max(self.config.obj.extent_m)
            speed = math.hypot(row[3], row[4]) + abs(row[5]) * reach
            shift = (
                math.hypot(row[0] - before[0], row[1] - before[1]) + abs(row[2] - before[2]) * reach
            )
        fold_rate, fold_move = (
            (FREE_REST_FOLD_RATE_RAD_S, FREE_REST_FOLD_MOVE_RAD)
            if self.config.obj is None
            else (REST_FOLD_RATE_RAD_S, REST_FOLD_MOVE_RAD)
        )
        at_rest = (
            not woken
            and self._relock is None
            and not self._tendons
            and rate < fold_rate
            and move < fold_move
            and speed < REST_SPEED_M_S
            and shift < REST_MOVE_M
        )
        steady = self._forces_steady()
        self._enter(Phase.REST if at_rest and steady else self._moving_phase())

    def _forces_steady(self) -> bool:
        """Whether each finger's normal force on the object is within REST_FORCE_CHANGE of
        its value at the last check (True without an object). At rest nothing is stepped,
        so the forces stay the rest report's and the scene stays at rest."""
        body = self.object_body
        if body is None or not self._object_free:
            return True
        if self._phase is Phase.REST and self._rest_report is not None:
            return True
        forces = measure_contacts(
            body, self.object_shapes, self.fingers, self._shape_owner, self._last_h
        ).normal_force_n
        self._check_forces.append(forces)
        if len(self._check_forces) < REST_FORCE_CHECKS:
            return False
        window = np.asarray(self._check_forces)  # (checks, fingers)
        spread = window.max(axis=0) - window.min(axis=0)
        scale = np.maximum(np.abs(window).mean(axis=0), REST_FORCE_FLOOR_N)
        return bool(np.all(spread <= REST_FORCE_CHANGE * scale))

    def _enter(self, phase: Phase) -> None:
        """Switch the fidelity to ``phase``'s: inertia, damping, step split, iterations."""
        if phase is self._phase:
            return
        if self._phase is Phase.REST:
            self._check_forces.clear()  # forces from before the wake say nothing of after
        self._phase = phase
        self._rest_report = None
        if phase is Phase.REST:
            # At rest means at rest: the motion left is below the thresholds (their
            # comment), and a caller waiting for the scene to settle sees it settled.
            # The fingers also go back on their pivots: the solver's last pivot error
            # would stand for as long as the rest lasts (0.03-0.2 mm in the free finger
            # at 30-130 kPa, measured), where stepping closes it.
            rows = self._read_all()
            for name, finger in zip(FINGER_NAMES, self.fingers, strict=True):
                finger.snap_to_pivots(rows[name])
            body = self.object_body
            if self._object_free and body is not None:
                body.velocity = (0.0, 0.0)
                body.angular_velocity = 0.0
        fid = self.fidelity
        if fid is None:
            return  # a scene without an object only rests or moves
        dynamic = phase in (Phase.DYNAMIC, Phase.LOADED)
        scale = fid.dynamic_scale if dynamic else self._base_scale
        if scale != self.inertia_scale:
            self.inertia_scale = scale
            for finger in self.fingers:
                finger.set_inertia_scale(scale)
            self._moment_all = np.concatenate([f.moments for f in self.fingers])
            self.damping_rate_per_s = self._damping_rate_per_s(scale)
            self.space.damping = math.exp(-self.damping_rate_per_s)
        if phase is Phase.LOADED:
            substeps, iterations = fid.loaded_substeps, fid.loaded_iterations
        elif dynamic:
            substeps, iterations = fid.dynamic_substeps, fid.dynamic_iterations
        else:
            substeps, iterations = 1, self.resolution.iterations
        self._phase_substeps = substeps
        self.space.iterations = iterations

    def _relax_substeps(self, n_steps: int) -> None:
        """Halve the substeps again after SUBSTEP_RELAX_S of healthy sim time.

        A transient (a pressure step, an impact) should not slow the rest of the
        session; if the coarser step blows up again it is simply refined again.
        """
        if self._substeps == 1:
            return
        self._healthy_steps += n_steps
        if self._healthy_steps * self.resolution.dt_s >= SUBSTEP_RELAX_S:
            self._substeps //= 2
            self._healthy_steps = 0

    def _read_all(self) -> dict[str, np.ndarray]:
        both = read_bodies(self._finger_bodies)
        out = {"left": both[: self._n_seg], "right": both[self._n_seg :]}
        if self.object_body is not None:
            out["object"] = read_bodies([self.object_body])
        return out

    def _init_vector_checks(self) -> None:
        """Both fingers' constants stacked, so a check is a few numpy calls, not a loop."""
        n = len(self.fingers[0].bodies)
        self._n_seg = n
        self._finger_bodies = [b for f in self.fingers for b in f.bodies]
        # Rows of [mount 0, mount 1, every segment]: each joint's parent body.
        self._mount_rows = np.array([[*f.base_xy, f.base_angle] for f in self.fingers])
        parent = []
        for f in range(len(self.fingers)):
            parent += [f, *(2 + f * n + np.arange(n - 1))]
        self._parent_idx = np.array(parent)
        self._anchor_all = np.concatenate([f.anchor_x for f in self.fingers])
        self._mass_all = np.concatenate([f.masses for f in self.fingers])
        self._moment_all = np.concatenate([f.moments for f in self.fingers])

    def _joint_angles_all(self, state: dict[str, np.ndarray]) -> np.ndarray:
        """Joint angles (rad, model sign), both fingers stacked as rows (2, joints)."""
        return np.vstack(
            [
                f.joint_angles(state[name])[0]
                for name, f in zip(FINGER_NAMES, self.fingers, strict=True)
            ]
        )

    def _health(self, state: dict[str, np.ndarray]) -> str | None:
        """None if healthy, else what went wrong (vectorised over both fingers)."""
        for name, arr in state.items():
            if not np.isfinite(arr).all():
                return f"non-finite state in {name}"
        fingers = np.vstack((state["left"], state["right"]))
        ext = np.vstack((self._mount_rows, fingers[:, :3]))
        par = ext[self._parent_idx]
        ax = par[:, 0] + self._anchor_all * np.cos(par[:, 2])
        ay = par[:, 1] + self._anchor_all * np.sin(par[:, 2])
        sep = np.hypot(fingers[:, 0] - ax, fingers[:, 1] - ay)
        # A welded segment has no pivot: the weld places it, nothing holds it there.
        sep.reshape(2, self._n_seg)[:, : self.fingers[0].welded] = 0.0
        worst = int(np.argmax(sep))
        if sep[worst] > JOINT_SEPARATION_TOL_M:
            name = FINGER_NAMES[worst // self._n_seg]
            return f"{name} finger joint separated by {sep[worst] * 1e3:.2f} mm"
        energy = 0.5 * float(
            self._mass_all @ (fingers[:, 3] ** 2 + fingers[:, 4] ** 2)
            + self._moment_all @ fingers[:, 5] ** 2
        )
        if energy > self._energy_bound_j:
            return (
                f"finger kinetic energy {energy:.3g} J exceeds the physical bound "
                f"{self._energy_bound_j:.3g} J"
            )
        return None

    def _recover(self, problem: str) -> None:
        dt = self.resolution.dt_s
        if self.config.on_instability == "raise" or self._substeps >= MAX_SUBSTEPS:
            raise SimulationUnstableError(
                f"simulation blew up at t = {self.time_s:.4f} s ({problem}) with dt = "
                f"{dt / self._substeps:.3g} s ({self._substeps} substeps, "
                f"policy {self.config.on_instability!r}); use a smaller dt_s than "
                f"{dt:.3g} s or the automatic resolution"
            )
        # A fresh space: pymunk warm-starts constraints from the blown-up impulses.
        checkpoint = self._checkpoint()
        substeps = 2 * self._substeps
        self._build()
        self._restore(checkpoint)
        self.instability_events += 1
        self._substeps = substeps

    def _checkpoint(self) -> WorldCheckpoint:
        """The last healthy state and every input, as recovery must carry them over."""
        return WorldCheckpoint(
            snapshot=self._snapshot,
            steps=self._steps,
            health_checks=self._checks,
            instability_events=self.instability_events,
            pressure_pa=self._pressure_pa,
            mode=self._mode,
            tip_free_folds=self._tip_free_folds,
            object_force=self._object_force,
            object_supported=bool(self._support),
            object_shear_n=self._shear_n,
        )

    def _restore(self, cp: WorldCheckpoint) -> None:
        """Put a freshly built space back at ``cp`` (substeps and their relaxation restart)."""
        self._steps, self.instability_events = cp.steps, cp.instability_events
        self._checks = cp.health_checks
        self._healthy_steps = 0
        for name, finger in zip(FINGER_NAMES, self.fingers, strict=True):
            finger.write(cp.snapshot[name])
        if self.object_body is not None:
            _write_body(self.object_body, cp.snapshot["object"][0])
            if not cp.object_supported:
                self.release_object()
        self._object_force = cp.object_force
        if cp.object_shear_n:
            self.set_object_shear(cp.object_shear_n)
        self._tip_free_folds = cp.tip_free_folds
        self.set_mode(cp.mode)  # relocks from the snapshot's pose, as the drive left it
        self._pressure_pa = cp.pressure_pa
        self._snapshot = cp.snapshot
        self._update_springs(all_joints=True)
        if self._adaptive:
            self._enter(self._moving_phase())  # the finest fidelity the inputs call for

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
