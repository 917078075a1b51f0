"""Energy-based bending of a fold finger (paper eqs 6-19).

Per connector the total potential is ``W_str - W_air`` (eq 6; the paper's
sign is loose, the equilibrium is stationarity of the difference):

- air work (eqs 7-11): a constant moment ``M_p = P A d`` (eq 8) turns the
  connector through ``phi = (x_e/h_ee)(l - 1)`` (eq 10), so
  ``W_air = P A d (x_e/h_ee)(l - 1)`` (eq 11);
- strain energy (eqs 12-15): ``W_str = V_tt W(l)`` with W the planar-strain
  Mooney-Rivlin energy (``material``), since the walls stretch by l along
  the finger, 1/l through the thickness and not at all across it.

Setting d(W_str - W_air)/dl = 0 (eqs 16-18) gives

    V_tt W'(l) = P A d x_e / h_ee,    i.e.    W'(l) = q(P) = P A d k / V_tt,

with ``k = x_e/h_ee``. Each free fold then bends by phi(P) = k (l - 1) and
the finger by theta = n_free phi (eq 19): the tendon lock constrains the
proximal folds, so ``n_free = n_folds - locked_folds``.

Variant (not the paper's): :class:`FoldWeights` lets the folds at the ends of
the free segment bend by a multiple of phi, theta = n_eff phi, where the
finite-element twin (``vel_gripper_fe``) shows the fold beside the short tip
block bending about 5x an interior fold and the first fold after the lock
about 2x. The default, :data:`UNIFORM_FOLDS`, is the paper's eq 19.

Units: Pa, m, rad throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import FingerGeometry
from .material import NINJAFLEX, MooneyRivlin
from .solvers import PlanarEnergy, newton

FloatArray = NDArray[np.float64]

#: Default geometric limit on one fold's angle: beyond a right angle the folds
#: of a printed finger run into each other, and the plate model is meaningless.
MAX_FOLD_ANGLE_RAD = math.pi / 2
#: Pressures the paper tested the model on (0-130 kPa in 10 kPa steps).
PAPER_TESTED_MAX_PRESSURE_PA = 130e3
#: Upper end of the search for a material instability (stretch).
_STABILITY_SEARCH_MAX_STRETCH = 10.0


#: Fold weights above this are refused: a fold bending 20x its neighbours is not a fold law.
MAX_FOLD_WEIGHT = 20.0


@dataclass(frozen=True)
class FoldWeights:
    """Each free fold's bend as a multiple of an interior fold's phi (1: the paper's).

    ``end``: the fold beside the tip block (fold n); ``after_lock``: the first free
    fold beyond a locked segment (fold k + 1 with k >= 1 locked), unless it is the end
    fold. The boundary effect: these folds border a block that is short (the tip block
    is a/2 long) or held (the lock holds the locked blocks' tops), not another fold.
    """

    end: float = 1.0
    after_lock: float = 1.0

    def __post_init__(self) -> None:
        for name in ("end", "after_lock"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"FoldWeights.{name} = {v!r} must be a finite number")
            if not 0.0 < v <= MAX_FOLD_WEIGHT:
                raise ValueError(f"FoldWeights.{name} = {v!r} is outside (0, {MAX_FOLD_WEIGHT}]")

    def per_fold(self, n_folds: int, locked_folds: int) -> FloatArray:
        """Weights of folds 1..n (base to tip): 0 for the locked ones."""
        w = np.zeros(n_folds)
        w[locked_folds:] = 1.0
        if locked_folds >= 1 and locked_folds < n_folds - 1:
            w[locked_folds] = self.after_lock
        if locked_folds < n_folds:
            w[-1] = self.end
        return w

    @property
    def uniform(self) -> bool:
        return self.end == 1.0 and self.after_lock == 1.0


#: The paper's eq 19: every free fold bends by the same phi.
UNIFORM_FOLDS = FoldWeights()


@dataclass(frozen=True)
class ModelDomain:
    """Where the equilibrium exists, is unique and is physical."""

    max_pressure_pa: float
    max_stretch: float
    limited_by: str  # "fold angle" or "material stability"

    def __str__(self) -> str:
        return (
            f"0 <= P <= {self.max_pressure_pa / 1e3:.1f} kPa "
            f"(stretch <= {self.max_stretch:.4f}, limited by {self.limited_by})"
        )


@overload
def _out(x: float, arr: FloatArray) -> float: ...
@overload
def _out(x: ArrayLike, arr: FloatArray) -> float | FloatArray: ...
def _out(x: ArrayLike, arr: FloatArray) -> float | FloatArray:
    """Scalars in, scalars out; arrays keep their shape."""
    return float(arr) if np.ndim(x) == 0 else arr


class FingerModel:
    """Pressure -> fold angle -> finger angle, and back, for one finger."""

    def __init__(
        self,
        geometry: FingerGeometry | None = None,
        material: MooneyRivlin = NINJAFLEX,
        max_fold_angle_rad: float = MAX_FOLD_ANGLE_RAD,
        fold_weights: FoldWeights = UNIFORM_FOLDS,
    ) -> None:
        if not (math.isfinite(max_fold_angle_rad) and max_fold_angle_rad > 0.0):
            raise ValueError(f"max_fold_angle_rad = {max_fold_angle_rad!r} must be > 0")
        if not isinstance(fold_weights, FoldWeights):
            raise ValueError(f"fold_weights = {fold_weights!r} must be a FoldWeights")
        self.fold_weights = fold_weights
        self.geometry = geometry if geometry is not None else FingerGeometry()
        self.material = material
        self.energy = PlanarEnergy(material.planar_coefficients())
        g = self.geometry
        self.kinematic_ratio = g.kinematic_ratio
        #: q / P: the load per unit wall volume per pascal (dimensionless).
        self.load_per_pa = g.A * g.d * self.kinematic_ratio / g.V_tt
        self.domain = self._find_domain(max_fold_angle_rad)

    def __repr__(self) -> str:
        return f"FingerModel(n_folds={self.geometry.n_folds}, material={self.material.name!r})"

    def _find_domain(self, max_fold_angle_rad: float) -> ModelDomain:
        angle_limit = 1.0 + max_fold_angle_rad / self.kinematic_ratio
        unstable = self.energy.first_unstable_stretch(_STABILITY_SEARCH_MAX_STRETCH)
        if unstable is not None and unstable < angle_limit:
            # Stop just short of the turning point, where the root is still simple.
            lam_max, why = 1.0 + (unstable - 1.0) * (1.0 - 1e-6), "material stability"
        else:
            lam_max, why = angle_limit, "fold angle"
        q_max = float(self.energy.rate(lam_max))
        p_max = q_max / self.load_per_pa
        # Round down so that load(p_max) never lands above W'(lam_max), outside the bracket.
        while p_max * self.load_per_pa > q_max:
            p_max = math.nextafter(p_max, 0.0)
        if not p_max > 0.0:
            raise ValueError(
                f"material {self.material.name!r} gives no stable equilibrium under pressure "
                f"(W'(l) does not rise from l = 1); check its constants"
            )
        return ModelDomain(p_max, lam_max, why)

    # -- validation ---------------------------------------------------------------
    def check_pressure(self, pressure_pa: ArrayLike) -> FloatArray:
        """The pressure as an array, or ValueError naming the bad value and the limit."""
        p = np.asarray(pressure_pa, dtype=float)
        ok = np.isfinite(p) & (p >= 0.0) & (p <= self.domain.max_pressure_pa)
        if not np.all(ok):
            bad = float(p[~ok].ravel()[0])
            if not math.isfinite(bad):
                raise ValueError(f"pressure {bad!r} Pa is not finite")
            if bad < 0.0:
                raise ValueError(f"pressure {bad!r} Pa is negative; the limit is 0 Pa")
            raise ValueError(
                f"pressure {bad!r} Pa is above the model's domain limit "
                f"{self.domain.max_pressure_pa:.6g} Pa ({self.domain})"
            )
        return p

    def free_folds(self, locked_folds: int) -> int:
        """n_free = n_folds - locked_folds, or ValueError if the count is impossible."""
        n = self.geometry.n_folds
        if isinstance(locked_folds, bool) or not isinstance(locked_folds, int | np.integer):
            raise ValueError(f"locked_folds = {locked_folds!r} must be an int")
        if not 0 <= locked_folds <= n:
            raise ValueError(f"locked_folds = {locked_folds} must be in [0, n_folds = {n}]")
        return n - int(locked_folds)

    def effective_folds(self, locked_folds: int) -> float:
        """n_eff with theta = n_eff phi: n_free under the paper's uniform folds (eq 19)."""
        n_free = self.free_folds(locked_folds)
        if self.fold_weights.uniform:
            return float(n_free)
        return float(self.fold_weights.per_fold(self.geometry.n_folds, int(locked_folds)).sum())

    # -- forward map ----------------------------------------------------------------
    def load(self, pressure_pa: ArrayLike) -> FloatArray:
        """q(P) = P A d (x_e/h_ee) / V_tt in Pa: the right-hand side of eqs 16-18."""
        return self.check_pressure(pressure_pa) * self.load_per_pa

    @overload
    def stretch(self, pressure_pa: float) -> float: ...
    @overload
    def stretch(self, pressure_pa: ArrayLike) -> float | FloatArray: ...
    def stretch(self, pressure_pa: ArrayLike) -> float | FloatArray:
        """Equilibrium wall stretch l(P) (eqs 16-18), solved by safeguarded Newton."""
        lam, _ = newton(self.load(pressure_pa), self.energy, self.domain.max_stretch)
        return _out(pressure_pa, lam)

    @overload
    def fold_angle(self, pressure_pa: float) -> float: ...
    @overload
    def fold_angle(self, pressure_pa: ArrayLike) -> float | FloatArray: ...
    def fold_angle(self, pressure_pa: ArrayLike) -> float | FloatArray:
        """phi(P) = (x_e/h_ee)(l - 1), rad, one free fold (eq 10), at l = stretch(P)."""
        lam = np.asarray(self.stretch(pressure_pa), dtype=float)
        return _out(pressure_pa, self.kinematic_ratio * (lam - 1.0))

    @overload
    def angle(self, pressure_pa: float, locked_folds: int = 0) -> float: ...
    @overload
    def angle(self, pressure_pa: ArrayLike, locked_folds: int = 0) -> float | FloatArray: ...
    def angle(self, pressure_pa: ArrayLike, locked_folds: int = 0) -> float | FloatArray:
        """theta(P) = n_free phi(P), rad, the whole finger (eq 19; n_eff with fold weights)."""
        n_eff = self.effective_folds(locked_folds)
        phi = np.asarray(self.fold_angle(pressure_pa))
        return _out(pressure_pa, n_eff * phi)

    def angle_map(
        self, pressures_pa: ArrayLike, locked_folds: ArrayLike | None = None
    ) -> FloatArray:
        """The VEL maps: theta for every (locked_folds, pressure) pair, rad.

        Returns shape (len(locked_folds), len(pressures)); the default is
        every count 0..n_folds. Since phi does not depend on the lock, the
        equilibrium is solved once per pressure and scaled by n_free (eq 19).
        """
        n = self.geometry.n_folds
        locked = np.arange(n + 1) if locked_folds is None else np.atleast_1d(locked_folds)
        n_free = np.array([self.effective_folds(int(k)) for k in locked], dtype=float)
        phi = np.atleast_1d(np.asarray(self.fold_angle(pressures_pa), dtype=float))
        return np.outer(n_free, phi)

    # -- inverse map ----------------------------------------------------------------
    @overload
    def pressure_for_angle(self, angle_rad: float, locked_folds: int = 0) -> float: ...
    @overload
    def pressure_for_angle(
        self, angle_rad: ArrayLike, locked_folds: int = 0
    ) -> float | FloatArray: ...
    def pressure_for_angle(self, angle_rad: ArrayLike, locked_folds: int = 0) -> float | FloatArray:
        """P(theta): the forward equation itself, P = V_tt W'(l) / (A d k), l = 1 + phi/k.

        ValueError if the angle is negative, not finite, or beyond what the
        domain's top pressure reaches with ``n_free`` folds.
        """
        n_free = self.effective_folds(locked_folds)
        theta = np.asarray(angle_rad, dtype=float)
        theta_max = n_free * self.kinematic_ratio * (self.domain.max_stretch - 1.0)
        ok = np.isfinite(theta) & (theta >= 0.0) & (theta <= theta_max)
        if not np.all(ok):
            bad = float(theta[~ok].ravel()[0])
            raise ValueError(
                f"angle {bad!r} rad is outside [0, {theta_max:.6g}] rad, the range "
                f"{n_free:g} free folds reach within the model's domain"
            )
        if n_free == 0:
            return _out(angle_rad, np.zeros_like(theta))
        lam = 1.0 + theta / (n_free * self.kinematic_ratio)
        return _out(angle_rad, self.energy.rate(lam) / self.load_per_pa)

    # -- statics for the simulation -------------------------------------------------
    def _stretch_of_fold_angle(self, fold_angle_rad: ArrayLike) -> FloatArray:
        phi = np.asarray(fold_angle_rad, dtype=float)
        lam = 1.0 + phi / self.kinematic_ratio
        if not np.all(np.isfinite(lam) & (lam > 0.0)):
            raise ValueError(
                f"fold angle {fold_angle_rad!r} rad must be finite and above "
                f"{-self.kinematic_ratio:.4g} rad (zero wall stretch)"
            )
        return lam

    def fold_moment(self, pressure_pa: ArrayLike, fold_angle_rad: ArrayLike) -> float | FloatArray:
        """Net moment on one fold at angle phi, N*m: dW_air/dphi - dW_str/dphi.

        dW_air/dphi = P A d (eq 8) and dW_str/dphi = V_tt W'(l) / k (eq 18 with
        dl/dphi = 1/k). Zero at phi = fold_angle(P); positive bends further.
        """
        p = self.check_pressure(pressure_pa)
        lam = self._stretch_of_fold_angle(fold_angle_rad)
        g = self.geometry
        m = p * g.A * g.d - g.V_tt * self.energy.rate(lam) / self.kinematic_ratio
        return float(m) if np.ndim(m) == 0 else m

    def fold_stiffness(self, fold_angle_rad: ArrayLike) -> float | FloatArray:
        """Wall stiffness -d(fold_moment)/dphi = V_tt W''(l) / k^2, N*m/rad."""
        lam = self._stretch_of_fold_angle(fold_angle_rad)
        _, w2 = self.energy.rate_and_curvature(lam)
        k = self.kinematic_ratio
        return _out(fold_angle_rad, self.geometry.V_tt * w2 / (k * k))

    # -- shape ----------------------------------------------------------------------
    def centerline(self, pressure_pa: float, locked_folds: int = 0) -> FloatArray:
        """Planar shape at pressure P: (n_folds + 2, 2) points [base, fold_1..n, tip], m.

        Finger frame: base at the origin, the straight finger along +x,
        bending toward +y. The locked folds are the proximal ones and stay
        straight; each free fold turns the rest of the finger by phi.
        """
        if np.ndim(pressure_pa) != 0:
            raise ValueError(f"centerline takes one pressure, got shape {np.shape(pressure_pa)}")
        g = self.geometry
        n_free = self.free_folds(locked_folds)
        phi = float(self.fold_angle(float(pressure_pa)))
        turns = np.zeros(g.n_folds + 1)  # turn at each fold joint (index 0: none at the base)
        turns[1:] = phi * self.fold_weights.per_fold(g.n_folds, g.n_folds - n_free)
        heading = np.cumsum(turns)  # segment j runs from joint j (0: the base) to joint j + 1
        lengths = np.full(g.n_folds + 1, g.fold_pitch)
        lengths[0], lengths[-1] = g.base_length, g.tip_length
        steps = lengths[:, None] * np.column_stack((np.cos(heading), np.sin(heading)))
        return np.vstack((np.zeros((1, 2)), np.cumsum(steps, axis=0)))
