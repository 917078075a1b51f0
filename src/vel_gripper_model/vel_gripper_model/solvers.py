"""Root finders for the equilibrium stretch, all vectorized over numpy arrays.

The bending equilibrium (eqs 16-18) reduces to one scalar equation per
pressure: find the wall stretch ``l >= 1`` with

    W'(l) = q,    W(s) = sum_k c_k s^k,   s = l^2 + l^-2 - 2,

where ``q = P A d (x_e/h_ee) / V_tt`` is the pressure's load per unit wall
volume (Pa) and W' = dW/dl. :class:`PlanarEnergy` evaluates W' and W''.

The production solver is :func:`newton` with a series start and a bracket
safeguard. The others exist so the benchmark can show, in the same run,
what each method costs and where it fails (``benchmarks/model.py``).
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as npoly
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

FloatArray = NDArray[np.float64]

#: Newton stops once every step is below this (stretch is ~1, so ~1e-13 rad of angle).
NEWTON_STEP_TOL = 1e-14
#: ... or once every step is below this and shrank quadratically (step <= C prev^2),
#: since the error left after such a step is ~C step^2 < 1e-13: this saves the last,
#: confirming iteration.
NEWTON_QUADRATIC_STEP = 1e-7
_NEWTON_QUADRATIC_C = 10.0
#: Enough for quadratic convergence from any start inside the bracket; hitting it is an error.
NEWTON_MAX_ITER = 60
#: brentq tolerance for the reference solution.
BRENTQ_XTOL = 1e-15


class SolverError(RuntimeError):
    """A root finder did not converge; the result would be wrong, so none is given."""


class PlanarEnergy:
    """Collapsed planar-strain energy W(s) = sum_k c_k s^k (Pa), see ``material``."""

    def __init__(self, coefficients: ArrayLike) -> None:
        self.coefficients: FloatArray = np.asarray(coefficients, dtype=float)
        self._dw_ds = np.asarray(npoly.polyder(self.coefficients, 1), dtype=float)
        self._d2w_ds2 = np.asarray(
            npoly.polyder(self.coefficients, 2) if self.coefficients.size > 2 else [0.0],
            dtype=float,
        )

    def rate(self, stretch: ArrayLike) -> FloatArray:
        """W'(l) = dW/ds * ds/dl with ds/dl = 2(l - l^-3) (eq 18), Pa."""
        lam = np.asarray(stretch, dtype=float)
        s = lam * lam + 1.0 / (lam * lam) - 2.0
        out: FloatArray = npoly.polyval(s, self._dw_ds) * 2.0 * (lam - lam**-3)
        return out

    def rate_and_curvature(self, stretch: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """(W'(l), W''(l)) in one pass; W'' > 0 is the stability of the equilibrium."""
        lam = np.asarray(stretch, dtype=float)
        inv2 = 1.0 / (lam * lam)
        s = lam * lam + inv2 - 2.0
        ds = 2.0 * (lam - lam * inv2 * inv2)
        d2s = 2.0 + 6.0 * inv2 * inv2
        w1 = npoly.polyval(s, self._dw_ds)
        w2 = npoly.polyval(s, self._d2w_ds2)
        return w1 * ds, w2 * ds * ds + w1 * d2s

    def small_strain_series(self) -> tuple[float, float, float]:
        """(a1, a2, a3) with W'(1 + e) = a1 e + a2 e^2 + a3 e^3 + O(e^4).

        From s = 4e^2 - 4e^3 + ..., ds/dl = 4e - 6e^2 + 10e^3 + ...:
        a1 = 8 c1, a2 = -12 c1, a3 = 20 c1 + 64 c2.
        """
        c = self.coefficients
        c1 = float(c[1]) if c.size > 1 else 0.0
        c2 = float(c[2]) if c.size > 2 else 0.0
        return 8.0 * c1, -12.0 * c1, 20.0 * c1 + 64.0 * c2

    def first_unstable_stretch(self, stretch_max: float, samples: int = 2001) -> float | None:
        """Smallest l in (1, stretch_max] where W''(l) <= 0, else None.

        Beyond it W' stops rising, so a pressure has several or no
        equilibria and the model loses its meaning.
        """
        grid = np.linspace(1.0, stretch_max, samples)[1:]
        _, w2 = self.rate_and_curvature(grid)
        bad = np.flatnonzero(w2 <= 0.0)
        if not bad.size:
            return None
        i = int(bad[0])
        if i == 0:
            return float(grid[0])
        lo, hi = float(grid[i - 1]), float(grid[i])
        return float(brentq(lambda x: float(self.rate_and_curvature(x)[1]), lo, hi))


def series_start(load_pa: FloatArray, energy: PlanarEnergy) -> FloatArray:
    """Third-order series reversion of W'(1 + e) = q: a closed-form first guess.

    e = y/a1 - a2 y^2/a1^3 + (2 a2^2 - a1 a3) y^3/a1^5, with y = q. Exact as
    q -> 0 and good to a few 1e-4 of strain at the top of the range for
    NinjaFlex; poor for stiffening or softening constants (see the benchmark).
    """
    a1, a2, a3 = energy.small_strain_series()
    if a1 <= 0.0:
        return np.ones_like(load_pa)
    y = load_pa / a1
    e = y - a2 * y * y / a1 + (2.0 * a2 * a2 - a1 * a3) * y**3 / (a1 * a1)
    return 1.0 + np.maximum(e, 0.0)


def newton(
    load_pa: ArrayLike,
    energy: PlanarEnergy,
    stretch_max: float,
    start: str | float = "series",
    safeguard: bool = True,
    max_iter: int = NEWTON_MAX_ITER,
) -> tuple[FloatArray, int]:
    """Vectorized Newton on W'(l) = q for l in [1, stretch_max]; returns (l, iterations).

    With ``safeguard`` each point keeps a bracket [lo, hi] (W' - q changes
    sign across it, since q is checked against W'(stretch_max)), and a step
    that leaves it becomes a bisection, so the iteration cannot diverge.
    ``start`` is "series" (:func:`series_start`), "linear" (first term only),
    "one" (l = 1) or a stretch to start every point from.
    Raises SolverError if it has not converged after ``max_iter`` steps.
    """
    q = np.asarray(load_pa, dtype=float)
    if start == "series":
        lam = series_start(q, energy)
    elif start == "linear":
        a1 = energy.small_strain_series()[0]
        lam = 1.0 + q / a1 if a1 > 0 else np.ones_like(q)
    elif start == "one":
        lam = np.ones_like(q)
    elif isinstance(start, float | int) and not isinstance(start, bool):
        lam = np.full_like(q, float(start))
    else:
        raise ValueError(f"start = {start!r}: expected 'series', 'linear', 'one' or a stretch")
    lo = np.ones_like(q)
    hi = np.full_like(q, stretch_max)
    lam = np.clip(lam, lo, hi)
    prev_step = np.full_like(q, np.inf)
    top_tried = np.zeros_like(q, dtype=bool)
    for iteration in range(1, max_iter + 1):
        w1, w2 = energy.rate_and_curvature(lam)
        f = w1 - q
        with np.errstate(divide="ignore", invalid="ignore"):
            nxt = lam - f / w2
        newton_step = np.ones_like(q, dtype=bool)
        if safeguard:
            lo = np.where(f < 0.0, lam, lo)
            hi = np.where(f > 0.0, lam, hi)
            newton_step = (nxt >= lo) & (nxt <= hi)
            # The first overshoot past the top goes to the top itself: the root may sit
            # there (P at the domain's limit), where bisection would only creep up on it.
            to_top = (nxt > hi) & ~top_tried
            top_tried |= to_top
            nxt = np.where(newton_step, nxt, np.where(to_top, hi, 0.5 * (lo + hi)))
        step = np.abs(nxt - lam)
        lam = nxt
        if not np.all(np.isfinite(lam)):
            raise SolverError(f"Newton diverged to a non-finite stretch at iteration {iteration}")
        quadratic = (
            newton_step
            & (step <= NEWTON_QUADRATIC_STEP)
            & (step <= _NEWTON_QUADRATIC_C * prev_step * prev_step)
        )
        if np.all((step <= NEWTON_STEP_TOL) | quadratic):
            return lam, iteration
        prev_step = step
    raise SolverError(f"Newton did not converge in {max_iter} iterations")


def bisection(
    load_pa: ArrayLike, energy: PlanarEnergy, stretch_max: float, tol: float = NEWTON_STEP_TOL
) -> tuple[FloatArray, int]:
    """Vectorized bisection on [1, stretch_max]: slow but needs only W' to rise."""
    q = np.asarray(load_pa, dtype=float)
    lo = np.ones_like(q)
    hi = np.full_like(q, stretch_max)
    iterations = int(np.ceil(np.log2((stretch_max - 1.0) / tol)))
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        below = energy.rate(mid) < q
        lo = np.where(below, mid, lo)
        hi = np.where(below, hi, mid)
    return 0.5 * (lo + hi), iterations


def brentq_loop(load_pa: ArrayLike, energy: PlanarEnergy, stretch_max: float) -> FloatArray:
    """Reference: scipy's brentq, one call per point."""
    q = np.atleast_1d(np.asarray(load_pa, dtype=float))
    out = np.empty_like(q)
    for i, qi in enumerate(q.ravel()):
        if qi == 0.0:
            out.flat[i] = 1.0
            continue
        out.flat[i] = brentq(
            lambda x, qi=qi: float(energy.rate(x)) - qi, 1.0, stretch_max, xtol=BRENTQ_XTOL
        )
    return out.reshape(np.shape(load_pa))


class LookupTable:
    """Tabulate q = W'(l) once, then invert by interpolation (linear or cubic).

    Cheap per call, but its error is set by the table size and it needs W'
    monotonic on the whole table.
    """

    def __init__(
        self, energy: PlanarEnergy, stretch_max: float, size: int = 1024, cubic: bool = True
    ) -> None:
        self.stretch = np.linspace(1.0, stretch_max, size)
        self.load = energy.rate(self.stretch)
        if np.any(np.diff(self.load) <= 0.0):
            raise SolverError("W' is not increasing on the table: the inverse is not unique")
        self._spline = CubicSpline(self.load, self.stretch) if cubic else None

    def __call__(self, load_pa: ArrayLike) -> FloatArray:
        q = np.asarray(load_pa, dtype=float)
        inside = (q >= self.load[0]) & (q <= self.load[-1])
        if not np.all(inside):
            bad = float(q[~inside].ravel()[0])
            raise ValueError(
                f"load {bad!r} Pa is outside the table [{self.load[0]:.6g}, {self.load[-1]:.6g}] Pa"
            )
        if self._spline is not None:
            out: FloatArray = self._spline(q)
            return out
        linear: FloatArray = np.interp(q, self.load, self.stretch)
        return linear
