"""The model's Mooney-Rivlin as a nearly incompressible felupe material (one source).

The constants come from ``vel_gripper_model.MooneyRivlin`` (Pa, converted to MPa here, the
mesh being in mm). Its energy is written on the isochoric invariants
I1' = J^(-2/3) I1 and I2' = J^(-4/3) I2, so W(I1', I2') is the distortional part only;
felupe's ``SolidBodyNearlyIncompressible`` adds U(J~) = K (J~ - 1)^2 / 2 on cell-constant
pressure and volume ratio (a three-field u/p/J formulation, p and J condensed per cell).
It stands in for the paper's D = 0 and Abaqus's hybrid elements.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from vel_gripper_model import NINJAFLEX, MooneyRivlin

MPA_PER_PA = 1e-6
#: Bulk modulus as a multiple of the initial shear modulus mu_0: K = 350 mu_0 (nu = 0.4986
#: for NinjaFlex, K = 2.0 GPa), the feasibility study's choice. README: its sensitivity.
DEFAULT_BULK_RATIO = 350.0
#: Below this ratio the material is visibly compressible (nu < 0.45); refused.
MIN_BULK_RATIO = 10.0


def bulk_modulus_pa(material: MooneyRivlin, bulk_ratio: float = DEFAULT_BULK_RATIO) -> float:
    """K = bulk_ratio * mu_0 in Pa; ValueError for a ratio below MIN_BULK_RATIO or mu_0 <= 0."""
    if not math.isfinite(bulk_ratio) or bulk_ratio < MIN_BULK_RATIO:
        raise ValueError(f"bulk_ratio = {bulk_ratio!r} must be finite and >= {MIN_BULK_RATIO}")
    mu0 = material.initial_shear_modulus_pa
    if not mu0 > 0.0:
        raise ValueError(f"{material.name}: initial shear modulus {mu0!r} Pa must be > 0")
    return bulk_ratio * mu0


def isochoric_energy(material: MooneyRivlin) -> Callable[[Any], Any]:
    """W(C) in MPa as a tensortrax function of the right Cauchy-Green tensor C."""
    from tensortrax.math import trace  # noqa: PLC0415 - optional heavy import
    from tensortrax.math.linalg import det  # noqa: PLC0415

    terms = tuple((p, q, c * MPA_PER_PA) for (p, q), c in material.constants_pa.items())

    def energy(c_tensor: Any) -> Any:
        j23 = det(c_tensor) ** (-1.0 / 3.0)
        i1 = j23 * trace(c_tensor)
        i2 = (i1**2 - j23**2 * trace(c_tensor @ c_tensor)) / 2.0
        w: Any = 0.0
        for p, q, c in terms:
            term: Any = c
            # A zero power is left out: d(x^0)/dx = 0 * x^-1 is NaN at the undeformed x = 0.
            if p:
                term = term * (i1 - 3.0) ** p
            if q:
                term = term * (i2 - 3.0) ** q
            w = w + term
        return w

    return energy


def felupe_material(material: MooneyRivlin = NINJAFLEX) -> Any:
    """The isochoric part as a ``felupe.Hyperelastic`` umat (MPa)."""
    import felupe as fem  # noqa: PLC0415

    return fem.Hyperelastic(isochoric_energy(material))
