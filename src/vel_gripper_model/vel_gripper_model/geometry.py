"""Fold geometry and the equivalent connector (paper eqs 1-5, 9).

PLACEHOLDER: the paper's cross-section figure is missing, so its dimensions
are unknown. The defaults below are a plausible printed NinjaFlex fold finger
(10 folds, 10 mm pitch, 20 mm wide and tall, ~1 mm walls), chosen so that the
full finger bends about 190 degrees at 130 kPa, enough to wrap a 40-80 mm
object. Calibrate ``alpha`` (and, if your data justify it, more) against your
own finger with :func:`vel_gripper_model.calibration.calibrate`.

Symbols (all lengths in m):

- ``a``: span of the fold's top wall, the clamped plate's short side;
- ``b``: finger width out of the bending plane, the plate's long side;
- ``l_c``: connector length; ``h_1``: connector height;
- ``t_w``: side-wall thickness; ``t_c``: connector-wall thickness;
- ``t_b``: bottom (strain-limiting) layer thickness;
- ``H_1``: fold height; ``alpha``: plate-deflection exponent (fitted);
- ``tip_cap_thickness_m``: the end wall closing the cavity at the fingertip, None for t_w.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

_MM_PER_M = 1e3
#: Folds left free in the paper's tip mode: it locks the tendon at the third-last
#: fold. ``vel_gripper_common.modes.DEFAULT_TIP_FREE_FOLDS`` mirrors it for the
#: nodes; the model stays free of ROS packages, so it keeps its own copy.
PAPER_TIP_FREE_FOLDS = 3


@dataclass(frozen=True)
class FingerGeometry:
    """Validated fold-finger dimensions in SI units (see the module docstring)."""

    n_folds: int = 10
    a: float = 6.0e-3
    b: float = 20.0e-3
    l_c: float = 4.0e-3
    h_1: float = 8.0e-3
    t_w: float = 1.2e-3
    t_c: float = 1.2e-3
    t_b: float = 1.5e-3
    H_1: float = 20.0e-3
    alpha: float = 1.75
    #: The end cap's thickness (m), the wall that closes the cavity at the fingertip; None
    #: is t_w, the mesh every earlier result used. Only the FE mesh reads it: the energy
    #: model (eqs 1-19), the sim and the URDF do not resolve the tip block's walls.
    tip_cap_thickness_m: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.n_folds, bool) or not isinstance(self.n_folds, int):
            raise ValueError(f"n_folds = {self.n_folds!r} must be an int")
        if self.n_folds < 1:
            raise ValueError(f"n_folds = {self.n_folds} must be at least 1")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "n_folds" or (f.name == "tip_cap_thickness_m" and v is None):
                continue
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"{f.name} = {v!r} must be a finite number")
            if v <= 0.0:
                raise ValueError(f"{f.name} = {v!r} must be > 0")
        cap = self.tip_cap_thickness_m
        if cap is not None and self.t_w + cap >= self.a / 2.0:
            raise ValueError(
                f"tip_cap_thickness_m = {cap!r} m: the tip block (a/2 = {self.a / 2.0:.4g} m) "
                f"must hold its wall t_w = {self.t_w!r} m, a chamber and the cap "
                f"(t_w + cap < a/2)"
            )
        if 2 * self.t_w >= self.b:
            raise ValueError(
                f"t_w = {self.t_w!r} m: two side walls must be thinner than "
                f"the width b = {self.b!r} m"
            )
        if self.t_c >= self.h_1:
            raise ValueError(
                f"t_c = {self.t_c!r} m: the wall must be thinner than "
                f"the connector height h_1 = {self.h_1!r} m"
            )
        if self.t_b + self.t_e >= self.h_e:
            raise ValueError(
                f"t_b + t_e = {self.t_b + self.t_e:.4g} m must be below the equivalent "
                f"connector height h_e = {self.h_e:.4g} m (increase h_1 or alpha)"
            )
        if self.h_e >= self.H_1:
            raise ValueError(
                f"h_e = {self.h_e:.4g} m must be below the fold height H_1 = {self.H_1!r} m "
                "(the pressure moment arm d would not be positive)"
            )

    # -- equivalent connector (eqs 1-3) ---------------------------------------
    @property
    def x_e(self) -> float:
        """Eq 1: equivalent connector length, x_e = a/2 + l_c (m)."""
        return self.a / 2.0 + self.l_c

    @property
    def h_e(self) -> float:
        """Eq 2: equivalent connector height, h_e = (a/b) [h_1 + (a/2)^alpha] (m).

        The bracket adds a length to a length raised to a fitted power, so it
        is only consistent in the unit it was fitted in; as in the paper
        (Lotfiani et al.'s conversion) it is evaluated in mm.
        """
        h_1_mm = self.h_1 * _MM_PER_M
        half_a_mm = self.a * _MM_PER_M / 2.0
        return (self.a / self.b) * (h_1_mm + float(half_a_mm**self.alpha)) / _MM_PER_M

    @property
    def t_e(self) -> float:
        """Eq 3: equivalent wall thickness, t_e = (t_w + t_c) / 2 (m)."""
        return (self.t_w + self.t_c) / 2.0

    # -- wall volumes of one connector (eq 4) ----------------------------------
    @property
    def v_s(self) -> float:
        """Volume of one side wall, x_e h_e t_e (m^3)."""
        return self.x_e * self.h_e * self.t_e

    @property
    def v_t(self) -> float:
        """Volume of the top wall, x_e b t_e (m^3)."""
        return self.x_e * self.b * self.t_e

    @property
    def v_b(self) -> float:
        """Volume of the bottom layer, x_e b t_b (m^3)."""
        return self.x_e * self.b * self.t_b

    @property
    def V_tt(self) -> float:  # noqa: N802 - the paper's symbol
        """Eq 4: strained wall volume per connector, 2 v_s + v_t + v_b (m^3)."""
        return 2.0 * self.v_s + self.v_t + self.v_b

    @property
    def h_ee(self) -> float:
        """Eq 5, corrected: height of the energy centroid above the bottom layer (m).

        As printed, eq 5 divides V_tt by itself and is dimensionless. The
        intended quantity is the volume-weighted height of the wall centroids:
        h_ee = (2 v_s h_s + v_t h_t + v_b h_b) / V_tt with h_s = h_e/2,
        h_t = h_e - t_e/2 and h_b = t_b/2.
        """
        h_s = self.h_e / 2.0
        h_t = self.h_e - self.t_e / 2.0
        h_b = self.t_b / 2.0
        return (2.0 * self.v_s * h_s + self.v_t * h_t + self.v_b * h_b) / self.V_tt

    # -- loading (eqs 8-10) ----------------------------------------------------
    @property
    def d(self) -> float:
        """Eq 9: moment arm of the pressure force, d = (H_1 - h_e)/2 (m)."""
        return (self.H_1 - self.h_e) / 2.0

    @property
    def A(self) -> float:  # noqa: N802 - the paper's symbol
        """Chamber area the pressure acts on: the inner fold face above the connector (m^2).

        A = (b - 2 t_w)(H_1 - h_e); the paper gives no formula (placeholder).
        """
        return (self.b - 2.0 * self.t_w) * (self.H_1 - self.h_e)

    @property
    def kinematic_ratio(self) -> float:
        """x_e / h_ee: fold angle per unit wall strain, phi = (x_e/h_ee)(l - 1) (eq 10)."""
        return self.x_e / self.h_ee

    # -- planar layout used by centerline() and the simulation ----------------
    @property
    def fold_pitch(self) -> float:
        """Distance between neighbouring fold joints on the straight finger (m)."""
        return self.a + self.l_c

    @property
    def base_length(self) -> float:
        """Distance from the finger base to the first fold joint (m)."""
        return self.fold_pitch / 2.0

    @property
    def tip_length(self) -> float:
        """Distance from the last fold joint to the tip (m)."""
        return self.fold_pitch / 2.0

    @property
    def length(self) -> float:
        """Straight finger length, base to tip (m)."""
        return self.base_length + (self.n_folds - 1) * self.fold_pitch + self.tip_length
