"""Hyperelastic material: the general (polynomial) Mooney-Rivlin model.

Strain energy density (paper eq 13), in Pa::

    W = sum_{p,q} C_pq (I1 - 3)^p (I2 - 3)^q + sum_m (1/D_m) (J - 1)^(2m)

NinjaFlex is taken as incompressible (J = 1, paper: D = 0), so the volumetric
sum drops out and every deformation is isochoric. A deformation mode is then
a one-parameter path of principal stretches, and the nominal (engineering)
stress is the derivative of W along that path:

=============  ==========================  ===========================
mode           stretches                   nominal stress T
=============  ==========================  ===========================
uniaxial       (l, l^-1/2, l^-1/2)         dW/dl
planar         (l, 1, 1/l)                 dW/dl
equibiaxial    (l, l, l^-2)                (1/2) dW/dl
=============  ==========================  ===========================

Planar-strain collapse (used by the bending model, eqs 14-18): with
l1 = l, l2 = 1/l, l3 = 1 both invariants equal ``l^2 + l^-2 + 1``, so with
``s = l^2 + l^-2 - 2`` every term C_pq becomes C_pq s^(p+q) and

    W(s) = sum_k c_k s^k,    c_k = sum_{p+q=k} C_pq.

For the paper's five-term table that is ``(C10 + C01) s + (C11 + C20 + C02) s^2``;
eq 18 writes these sums as "C10" and "C20" (and "C30" for k = 3).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: Central-difference step for stress tangents (relative to stretch).
_TANGENT_STEP = 1e-6


class LoadCase(StrEnum):
    """Homogeneous load cases (test deformations) of an incompressible material.

    Not the gripper's full/tip mode: that is ``vel_gripper_common.modes.GripperMode``.
    """

    UNIAXIAL = "uniaxial"
    PLANAR = "planar"
    EQUIBIAXIAL = "equibiaxial"


def _invariants(mode: LoadCase, stretch: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(I1, I2) along the load case's path (their stretch derivatives: _invariant_rates)."""
    lam = stretch
    if mode is LoadCase.UNIAXIAL:
        return lam**2 + 2.0 / lam, 2.0 * lam + lam**-2
    if mode is LoadCase.PLANAR:
        i = lam**2 + lam**-2 + 1.0
        return i, i.copy()
    return 2.0 * lam**2 + lam**-4, lam**4 + 2.0 * lam**-2


def _invariant_rates(mode: LoadCase, stretch: FloatArray) -> tuple[FloatArray, FloatArray]:
    """dI1/dl, dI2/dl along the mode's path."""
    lam = stretch
    if mode is LoadCase.UNIAXIAL:
        return 2.0 * lam - 2.0 * lam**-2, 2.0 - 2.0 * lam**-3
    if mode is LoadCase.PLANAR:
        r = 2.0 * lam - 2.0 * lam**-3
        return r, r.copy()
    return 4.0 * lam - 4.0 * lam**-5, 4.0 * lam**3 - 4.0 * lam**-3


#: The nominal stress is dW/dl divided by this (two stretches move in equibiaxial).
_PATH_FACTOR = {LoadCase.UNIAXIAL: 1.0, LoadCase.PLANAR: 1.0, LoadCase.EQUIBIAXIAL: 2.0}


def _term_rate(
    a: FloatArray, b: FloatArray, da: FloatArray, db: FloatArray, p: int, q: int
) -> FloatArray:
    """d/dl of a^p b^q, written so that p = 0 or q = 0 never forms 0^-1."""
    out = np.zeros_like(a)
    if p:
        out += p * a ** (p - 1) * b**q * da
    if q:
        out += q * a**p * b ** (q - 1) * db
    return out


@dataclass(frozen=True)
class StabilityReport:
    """Result of a Drucker check over a stretch range."""

    stable: bool
    first_unstable_stretch: float | None = None
    mode: LoadCase | None = None
    stretch_range: tuple[float, float] = (0.0, 0.0)

    def __str__(self) -> str:
        lo, hi = self.stretch_range
        if self.stable:
            return f"stable for stretch in [{lo:g}, {hi:g}] in all modes"
        return (
            f"unstable in {self.mode.value if self.mode else '?'} mode "
            f"at stretch {self.first_unstable_stretch:.4g}"
        )


@dataclass(frozen=True)
class MooneyRivlin:
    """General incompressible Mooney-Rivlin material.

    ``constants_pa`` maps (p, q) to C_pq in Pa; ``d_inv_pa`` holds D_m in 1/Pa
    (all zero means incompressible, which is what this package models).
    """

    constants_pa: Mapping[tuple[int, int], float]
    d_inv_pa: tuple[float, ...] = field(default=())
    name: str = "mooney-rivlin"

    def __post_init__(self) -> None:
        if not self.constants_pa:
            raise ValueError("constants_pa must hold at least one C_pq")
        for (p, q), c in self.constants_pa.items():
            if p < 0 or q < 0 or p + q == 0:
                raise ValueError(f"C{p}{q}: exponents must be >= 0 and not both 0")
            if not math.isfinite(c):
                raise ValueError(f"C{p}{q} = {c!r} is not finite")
        if any(d != 0.0 for d in self.d_inv_pa):
            raise ValueError(
                f"d_inv_pa = {self.d_inv_pa!r}: only the incompressible case (D = 0) is modelled"
            )

    # -- energy -----------------------------------------------------------------
    def strain_energy(self, i1: ArrayLike, i2: ArrayLike, j: ArrayLike = 1.0) -> FloatArray:
        """W(I1, I2, J) in Pa (J/m^3), paper eq 13."""
        a = np.asarray(i1, dtype=float) - 3.0
        b = np.asarray(i2, dtype=float) - 3.0
        w = np.zeros(np.broadcast(a, b).shape)
        for (p, q), c in self.constants_pa.items():
            w = w + c * a**p * b**q
        j_minus_1 = np.asarray(j, dtype=float) - 1.0
        for m, d in enumerate(self.d_inv_pa, start=1):
            if d:
                w = w + j_minus_1 ** (2 * m) / d
        return w

    def planar_coefficients(self) -> FloatArray:
        """Coefficients c_k of W(s) = sum_k c_k s^k under planar strain (index = k).

        The derivation is in the module docstring; c_0 = 0.
        """
        order = max(p + q for p, q in self.constants_pa)
        c = np.zeros(order + 1)
        for (p, q), value in self.constants_pa.items():
            c[p + q] += value
        return c

    @property
    def initial_shear_modulus_pa(self) -> float:
        """mu_0 = 2 (C10 + C01): the small-strain shear modulus."""
        return 2.0 * (self.constants_pa.get((1, 0), 0.0) + self.constants_pa.get((0, 1), 0.0))

    # -- stress -----------------------------------------------------------------
    def nominal_stress(self, mode: LoadCase | str, stretch: ArrayLike) -> FloatArray:
        """Nominal (engineering) stress in Pa for homogeneous ``mode`` at ``stretch``."""
        m = LoadCase(mode)
        lam = _positive_stretch(stretch)
        i1, i2 = _invariants(m, lam)
        di1, di2 = _invariant_rates(m, lam)
        a, b = i1 - 3.0, i2 - 3.0
        rate = np.zeros_like(lam)
        for (p, q), c in self.constants_pa.items():
            rate += c * _term_rate(a, b, di1, di2, p, q)
        return rate / _PATH_FACTOR[m]

    def tangent(self, mode: LoadCase | str, stretch: ArrayLike) -> FloatArray:
        """dT/dl in Pa: positive means the material is stable there (Drucker)."""
        lam = _positive_stretch(stretch)
        h = _TANGENT_STEP * lam
        return (self.nominal_stress(mode, lam + h) - self.nominal_stress(mode, lam - h)) / (2 * h)

    def drucker_stability(
        self, stretch_min: float = 0.1, stretch_max: float = 10.0, samples: int = 4001
    ) -> StabilityReport:
        """Check dT/dl > 0 in uniaxial, planar and equibiaxial tension and compression.

        This is the check Abaqus reports when it evaluates a hyperelastic fit.
        The first unstable stretch is the one nearest to the undeformed state
        (l = 1), searched outwards on a log-spaced grid.
        """
        if not 0.0 < stretch_min < 1.0 < stretch_max:
            raise ValueError(
                f"need 0 < stretch_min < 1 < stretch_max, got {stretch_min!r}, {stretch_max!r}"
            )
        tension = np.geomspace(1.0, stretch_max, samples)
        compression = np.geomspace(1.0, stretch_min, samples)
        worst: tuple[float, float, LoadCase] | None = None  # (log distance from 1, stretch, mode)
        for mode in LoadCase:
            for grid in (tension, compression):
                bad = np.flatnonzero(self.tangent(mode, grid) <= 0.0)
                if bad.size:
                    lam = float(grid[bad[0]])
                    dist = abs(math.log(lam))
                    if worst is None or dist < worst[0]:
                        worst = (dist, lam, mode)
        rng = (stretch_min, stretch_max)
        if worst is None:
            return StabilityReport(True, stretch_range=rng)
        return StabilityReport(False, worst[1], worst[2], rng)

    # -- fitting ----------------------------------------------------------------
    @classmethod
    def fit(
        cls,
        stretch: ArrayLike,
        nominal_stress_pa: ArrayLike,
        mode: LoadCase | str | ArrayLike = LoadCase.UNIAXIAL,
        terms: tuple[tuple[int, int], ...] = ((1, 0), (0, 1), (1, 1), (2, 0), (0, 2)),
        name: str = "fitted",
    ) -> MooneyRivlin:
        """Least-squares fit of C_pq to stress-stretch data.

        T is linear in the constants, so this is an ordinary linear least
        squares on the basis d/dl[(I1-3)^p (I2-3)^q]. ``mode`` is one mode for
        all points or one per point, so mixed uniaxial/planar/biaxial data fit
        together.
        """
        lam = _positive_stretch(stretch)
        t = np.asarray(nominal_stress_pa, dtype=float)
        if t.shape != lam.shape or lam.ndim != 1:
            raise ValueError(
                f"stretch and stress must be 1-D and equal length, got {lam.shape}, {t.shape}"
            )
        if lam.size < len(terms):
            raise ValueError(f"{lam.size} points cannot fit {len(terms)} constants")
        if not np.all(np.isfinite(t)):
            raise ValueError("nominal_stress_pa holds non-finite values")
        modes = np.broadcast_to(np.asarray(mode, dtype=object), lam.shape)
        basis = np.zeros((lam.size, len(terms)))
        for m in LoadCase:
            sel = np.array([LoadCase(x) is m for x in modes])
            if not sel.any():
                continue
            i1, i2 = _invariants(m, lam[sel])
            di1, di2 = _invariant_rates(m, lam[sel])
            for col, (p, q) in enumerate(terms):
                basis[sel, col] = _term_rate(i1 - 3, i2 - 3, di1, di2, p, q) / _PATH_FACTOR[m]
        coef, *_ = np.linalg.lstsq(basis, t, rcond=None)
        return cls(dict(zip(terms, (float(c) for c in coef), strict=True)), name=name)


def _positive_stretch(stretch: ArrayLike) -> FloatArray:
    lam = np.asarray(stretch, dtype=float)
    if not np.all(np.isfinite(lam)) or np.any(lam <= 0.0):
        bad = lam[~(np.isfinite(lam) & (lam > 0.0))].ravel()[0]
        raise ValueError(f"stretch {bad!r} is invalid: it must be finite and > 0")
    return lam


#: NinjaFlex, five-term Mooney-Rivlin fit from the paper's Table I (Pa).
NINJAFLEX = MooneyRivlin(
    {
        (0, 1): 2.898e6,
        (1, 0): -0.0450e6,
        (1, 1): -0.017e6,
        (2, 0): 0.00226e6,
        (0, 2): 0.183e6,
    },
    name="NinjaFlex (paper Table I)",
)
