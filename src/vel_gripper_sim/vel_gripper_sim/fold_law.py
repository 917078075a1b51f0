"""Fold torque law: the model's fold moment turned into pymunk joint springs.

Each fold of the finger is driven by the net moment of vel_gripper_model,
``M(P, phi) = P A d - R(phi)``: the air moment minus the wall restoring moment
``R(phi) = dW_str/dphi``. The model's contract gives the wall stiffness
``K(phi) = -dM/dphi`` as a function of ``phi`` alone, so the law separates:
``M(P, phi) = -(R(phi) - R(phi_eq(P)))`` with ``M(P, phi_eq(P)) = 0``. That is
checked numerically when a :class:`FoldLaw` is built.

pymunk's step loop cannot call Python per joint per step at useful speed, so
each joint is a ``DampedRotarySpring`` whose rest angle is the model
equilibrium ``phi_eq(P)`` exactly and whose stiffness is the *secant* of the
model law between that equilibrium and the joint's current angle. The spring
torque therefore equals the model moment at the linearisation point and is zero
at the model equilibrium, so free bending settles on ``FingerModel.angle``
exactly; under contact the secant is refreshed whenever a joint moves more
than a tolerance (see :mod:`vel_gripper_sim.world`).

This module imports no ROS and no pymunk.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vel_gripper_model import FingerModel

FloatArray = NDArray[np.float64]

#: NinjaFlex density (kg/m^3), NinjaTek data sheet: 1.19 g/cm^3.
NINJAFLEX_DENSITY_KG_M3 = 1190.0
#: Pressure table spacing for phi_eq(P) (Pa); linear interpolation error is
#: far below the 1 % calibration target (checked in the tests).
PRESSURE_TABLE_STEP_PA = 500.0
#: Fold-angle table spacing for the wall moment R(phi) (rad).
ANGLE_TABLE_STEP_RAD = 0.002
#: Fold angles the wall-moment table covers, as multiples of phi_eq(P_max).
ANGLE_TABLE_SPAN = (-1.5, 2.5)
#: Relative tolerance of the separability check M(P, phi) = f(P) - R(phi).
SEPARABILITY_RTOL = 1e-6
#: Below this deviation from equilibrium (rad) the tangent replaces the secant.
SECANT_MIN_DEVIATION_RAD = 1e-6


@dataclass(frozen=True)
class FingerDims:
    """Finger dimensions the world needs, read from the model geometry (SI units)."""

    n_folds: int
    fold_pitch_m: float
    base_length_m: float
    tip_length_m: float
    width_m: float
    height_m: float
    wall_area_m2: float

    @property
    def mass_per_length_kg_m(self) -> float:
        """Printed NinjaFlex mass per unit finger length (kg/m)."""
        return NINJAFLEX_DENSITY_KG_M3 * self.wall_area_m2

    @property
    def length_m(self) -> float:
        """Straight finger length from the mount to the tip (m)."""
        return self.base_length_m + (self.n_folds - 1) * self.fold_pitch_m + self.tip_length_m


def finger_dims(model: FingerModel) -> FingerDims:
    """Read the dimensions from ``model.geometry``.

    The mass uses the hollow rectangular cross-section: outer ``b x H_1`` minus
    the air channel ``(b - 2 t_w) x (H_1 - t_b - t_c)``.
    """
    g = model.geometry
    channel_m2 = (g.b - 2.0 * g.t_w) * (g.H_1 - g.t_b - g.t_c)
    return FingerDims(
        n_folds=int(g.n_folds),
        fold_pitch_m=float(g.fold_pitch),
        base_length_m=float(g.base_length),
        tip_length_m=float(g.tip_length),
        width_m=float(g.b),
        height_m=float(g.H_1),
        wall_area_m2=float(g.b * g.H_1 - channel_m2),
    )


class FoldLaw:
    """Tabulated, vectorised fold law of one :class:`FingerModel` (see module doc)."""

    def __init__(self, model: FingerModel, stiffness_scale: float = 1.0) -> None:
        """``stiffness_scale`` multiplies every moment (the equilibria stay); for
        stability studies only, 1 is the model."""
        if not (np.isfinite(stiffness_scale) and stiffness_scale > 0.0):
            raise ValueError(f"stiffness_scale = {stiffness_scale!r} must be > 0")
        self.model = model
        self.stiffness_scale = float(stiffness_scale)
        self.max_pressure_pa = float(model.domain.max_pressure_pa)
        n_p = round(self.max_pressure_pa / PRESSURE_TABLE_STEP_PA)
        self._p_grid = np.linspace(0.0, self.max_pressure_pa, n_p + 1)
        self._phi_eq = np.asarray(model.fold_angle(self._p_grid), dtype=float)
        phi_max = float(self._phi_eq[-1])
        lo, hi = (s * max(phi_max, 0.1) for s in ANGLE_TABLE_SPAN)
        self._phi_grid = np.arange(lo, hi + ANGLE_TABLE_STEP_RAD, ANGLE_TABLE_STEP_RAD)
        # R(phi) = -M(0, phi): the wall moment with no air moment.
        self._r_grid = -stiffness_scale * np.asarray(
            model.fold_moment(0.0, self._phi_grid), dtype=float
        )
        self._k_grid = stiffness_scale * np.asarray(
            model.fold_stiffness(self._phi_grid), dtype=float
        )
        self._check_separable()

    def _check_separable(self) -> None:
        p = np.array([0.3, 0.7, 1.0]) * self.max_pressure_pa
        phi = np.interp(p, self._p_grid, self._phi_eq)
        for p_i, phi_i in zip(p, phi, strict=True):
            probe = np.array([0.0, 0.5 * phi_i, phi_i, 1.5 * phi_i])
            direct = np.asarray(self.model.fold_moment(p_i, probe), dtype=float)
            air = float(self.model.fold_moment(p_i, 0.0))
            separated = air + np.asarray(self.model.fold_moment(0.0, probe), dtype=float)
            scale = max(abs(air), 1e-12)
            if np.max(np.abs(direct - separated)) > SEPARABILITY_RTOL * scale:
                raise ValueError(
                    "FingerModel.fold_moment is not of the form f(P) - R(phi) at "
                    f"P = {p_i:.0f} Pa; the secant spring law needs it"
                )

    # -- equilibrium ---------------------------------------------------------
    def check_pressure(self, p_pa: float) -> float:
        """Return ``p_pa`` as float or raise ValueError naming the value and the limit."""
        p = float(p_pa)
        if not np.isfinite(p) or p < 0.0 or p > self.max_pressure_pa:
            raise ValueError(
                f"pressure {p_pa!r} Pa is outside the model range "
                f"[0, {self.max_pressure_pa:.0f}] Pa"
            )
        return p

    def equilibrium_angle(self, p_pa: float) -> float:
        """Free fold angle phi_eq(P) (rad), from the model's table."""
        return float(np.interp(self.check_pressure(p_pa), self._p_grid, self._phi_eq))

    # -- wall law ------------------------------------------------------------
    def wall_moment(self, phi_rad: FloatArray | float) -> FloatArray:
        """Wall restoring moment R(phi) (N m), linear beyond the table with end slope."""
        phi = np.asarray(phi_rad, dtype=float)
        r = np.interp(phi, self._phi_grid, self._r_grid)
        lo, hi = self._phi_grid[0], self._phi_grid[-1]
        r = np.where(phi < lo, self._r_grid[0] + self._k_grid[0] * (phi - lo), r)
        return np.where(phi > hi, self._r_grid[-1] + self._k_grid[-1] * (phi - hi), r)

    @property
    def wall_table(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The tables :meth:`wall_moment` and :meth:`stiffness` interpolate: angle
        grid (rad), R (N m), K (N m/rad), for a compiled evaluation of the same law."""
        return self._phi_grid, self._r_grid, self._k_grid

    def stiffness(self, phi_rad: FloatArray | float) -> FloatArray:
        """Wall stiffness K(phi) = dR/dphi (N m/rad), clamped to the table ends."""
        return np.interp(np.asarray(phi_rad, dtype=float), self._phi_grid, self._k_grid)

    def moment(self, p_pa: float, phi_rad: FloatArray | float) -> FloatArray:
        """Net fold moment M(P, phi) (N m): zero at phi_eq(P), positive drives bending."""
        phi_eq = self.equilibrium_angle(p_pa)
        return -(self.wall_moment(phi_rad) - self.wall_moment(phi_eq))

    def secant_stiffness(self, p_pa: float, phi_rad: FloatArray) -> FloatArray:
        """Stiffness (N m/rad) of the spring through (phi_eq, 0) and (phi, M(P, phi))."""
        phi = np.asarray(phi_rad, dtype=float)
        phi_eq = self.equilibrium_angle(p_pa)
        dev = phi - phi_eq
        tangent = self.stiffness(phi_eq) * np.ones_like(phi)
        safe = np.where(np.abs(dev) > SECANT_MIN_DEVIATION_RAD, dev, 1.0)
        secant = (self.wall_moment(phi) - self.wall_moment(phi_eq)) / safe
        return np.where(np.abs(dev) > SECANT_MIN_DEVIATION_RAD, secant, tangent)

    def max_stiffness(self) -> float:
        """Largest wall stiffness over the operating range 0..phi_eq(P_max) (N m/rad)."""
        phi = np.linspace(0.0, float(self._phi_eq[-1]), 64)
        return float(np.max(self.stiffness(phi)))

    def stored_energy_j(self) -> float:
        """Energy one fold releases bending freely at P_max (J): bounds kinetic energy."""
        phi_max = float(self._phi_eq[-1])
        phi = np.linspace(0.0, phi_max, 129)
        m = self.moment(self.max_pressure_pa, phi)
        return float(np.sum(0.5 * (m[1:] + m[:-1]) * np.diff(phi)))
