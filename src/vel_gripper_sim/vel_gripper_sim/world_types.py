"""The world's value types: what it contains (:class:`SceneConfig`, with its bounds) and
what it reports (:class:`WorldState`, one :class:`FingerState` a finger)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vel_gripper_common import layout
from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS, GripperMode
from vel_gripper_sim.contacts import Contact, FingerContact
from vel_gripper_sim.fold_law import FloatArray
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.resolution import DEFAULT_DAMPING_RATIO, Resolution

INSTABILITY_POLICIES = ("substep", "raise")
#: What the locked tendon does (the README gives the statics): ``rigid`` (the
#: default) welds the locked section to the mount, so it resists bending both
#: ways, as the paper's pull-out result requires; ``tension_only`` is a bare
#: tendon, which keeps a locked fold from closing but lets the load open it
#: outward once that beats the fold's pressure moment.
LOCK_LAWS = ("rigid", "tension_only")
#: ``SceneConfig.inertia_scale`` value selecting the quasi-static rule.
AUTO_INERTIA_SCALE = 0.0
MAX_OPENING_M = 0.3
MAX_GRAVITY_M_S2 = 50.0
MAX_INERTIA_SCALE = 100.0
#: Damping ratios of the first bending mode the scene accepts: below, the
#: fingers ring for many seconds; above, the step response is far too slow.
DAMPING_RATIO_RANGE = (0.05, 5.0)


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
    fidelity by :class:`~vel_gripper_sim.fidelity.Phase` (an object scene) and stop
    stepping a scene at rest (any scene); False keeps one fixed fidelity (the fixed rule).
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
    #: The fingers pressing on each other (any scene, object or not).
    finger_contacts: list[FingerContact] = field(default_factory=list)

    @property
    def finger_contact_force_n(self) -> float:
        """The normal force between the fingers, summed over their contacts (N)."""
        return float(sum(c.normal_force_n for c in self.finger_contacts))
