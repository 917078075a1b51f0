"""Speed, and where the equilibrium solvers fail (issue 2).

Run with ``.venv/bin/python benchmarks/model.py``. Writes
``benchmarks/results/model.json`` (every figure below), ``model.png``
(accuracy against time, and error against pressure) and
``model_failures.png`` (stiff and unstable constants).

Three parts, all in one run:

1. The full VEL map (1301 pressures 0..130 kPa x locked folds 0..n_folds)
   by ``FingerModel.angle_map``, by a per-point ``scipy.optimize.brentq``
   loop, and the floor: the forward equation P(l) = V_tt W'(l) / (A d k),
   theta = n_free k (l - 1) evaluated once per point at the known stretches.
2. Accuracy against time for every solver on the per-pressure problem.
3. Where each method fails: poor starts, P near 0, the top of the domain,
   stiff constants and unstable constants. Every number is computed here.
"""

from __future__ import annotations

import json
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import scipy
from numpy.polynomial import polynomial as npoly
from scipy.optimize import brentq

from vel_gripper_model import NINJAFLEX, FingerModel, MooneyRivlin, SolverError
from vel_gripper_model import solvers as sv
from vel_gripper_model.bending import MAX_FOLD_ANGLE_RAD

matplotlib.use("Agg")
import matplotlib.pyplot as plt

RESULTS = Path(__file__).resolve().parent / "results"
N_PRESSURES = 1301
MAP_MAX_PRESSURE_PA = 130e3
FAST_REPEATS = 200
BRENTQ_REPEATS = 5
TABLE_SIZES = (32, 128, 512, 2048, 8192)
GOAL_SPEEDUP = 100.0
GOAL_FLOOR_RATIO = 5.0
GOAL_MAX_ERROR_RAD = 1e-9
#: Plotting floor for errors that are exactly zero.
ERROR_FLOOR = 1e-17
#: A probe point counts as converged once its Newton step is below this (as the library).
PROBE_TOL = sv.NEWTON_STEP_TOL
PROBE_MAX_ITER = sv.NEWTON_MAX_ITER

#: C20 and C02 raised 100-10000x: W' stiffens sharply with stretch.
STIFF = MooneyRivlin(
    {**NINJAFLEX.constants_pa, (2, 0): 20e6, (0, 2): 20e6}, name="stiff (C20 = C02 = 20 MPa)"
)
#: C02 made negative: W'' < 0 from l ~ 1.36, inside the fold-angle limit.
UNSTABLE = MooneyRivlin({**NINJAFLEX.constants_pa, (0, 2): -1.0e6}, name="unstable (C02 = -1 MPa)")


# -- helpers -------------------------------------------------------------------------------
def timed(fn: Callable[[], Any], repeats: int) -> tuple[dict[str, float], Any]:
    """Median and best wall time of ``fn()`` over ``repeats`` calls (s), and its last result."""
    result = fn()  # warm-up (imports, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(times), "best_s": min(times), "repeats": repeats}, result


def machine_info() -> dict[str, Any]:
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }


def n_free_column(model: FingerModel) -> np.ndarray:
    """n_free for locked = 0..n_folds, as a column to broadcast against pressures."""
    n = model.geometry.n_folds
    return (n - np.arange(n + 1, dtype=float))[:, None]


def forward(model: FingerModel, stretch: np.ndarray, n_free: np.ndarray) -> tuple[Any, Any]:
    """The floor: P(l) = V_tt W'(l) / (A d k) and theta = n_free k (l - 1), one pass."""
    pressure = model.energy.rate(stretch) / model.load_per_pa
    return pressure, n_free * model.kinematic_ratio * (stretch - 1.0)


def brentq_stretch(model: FingerModel, pressures: np.ndarray, top: float | None = None) -> Any:
    """Per-point brentq (xtol = solvers.BRENTQ_XTOL) for the stretch at each pressure."""
    hi = model.domain.max_stretch if top is None else top
    return sv.brentq_loop(pressures * model.load_per_pa, model.energy, hi)


def strain_reference(energy: sv.PlanarEnergy, load_pa: np.ndarray, top: float) -> np.ndarray:
    """e = l - 1 to full *relative* precision: brentq on W'(1 + e) written without cancellation.

    With l = 1 + e: s = (e (2 + e) / (1 + e))^2 and ds/dl = 2 e (2 + e)(2 + 2e + e^2) / (1 + e)^3,
    so no difference of nearly equal numbers is formed even for e ~ 1e-10.
    """
    dw_ds = npoly.polyder(energy.coefficients)

    def rate(e: float) -> float:
        s = (e * (2.0 + e) / (1.0 + e)) ** 2
        ds = 2.0 * e * (2.0 + e) * (2.0 + 2.0 * e + e * e) / (1.0 + e) ** 3
        return float(npoly.polyval(s, dw_ds)) * ds

    out = np.zeros_like(load_pa)
    for i, q in enumerate(load_pa):
        if q > 0.0:
            out[i] = brentq(
                lambda e, q=q: rate(e) - q,
                0.0,
                top - 1.0,
                xtol=1e-300,
                rtol=4 * np.finfo(float).eps,
            )
    return out


def probe_newton(energy: sv.PlanarEnergy, load_pa: np.ndarray, start: np.ndarray) -> dict:
    """Plain Newton from an arbitrary start, tracking every point (the library's is global).

    Returns the final stretch, the per-point iteration at which the step fell below
    PROBE_TOL (-1 if never) and the iterates of every point (iteration, point).
    """
    lam = np.array(start, dtype=float)
    done_at = np.full(lam.shape, -1)
    path = [lam.copy()]
    for it in range(1, PROBE_MAX_ITER + 1):
        w1, w2 = energy.rate_and_curvature(lam)
        with np.errstate(all="ignore"):
            nxt = lam - (w1 - load_pa) / w2
            small = np.abs(nxt - lam) <= PROBE_TOL
        done_at = np.where((done_at < 0) & small, it, done_at)
        lam = np.where(np.isfinite(nxt) & (np.abs(nxt) < 1e6), nxt, np.nan)
        path.append(lam.copy())
        if np.all((done_at > 0) | np.isnan(lam)):
            break
    return {"stretch": lam, "done_at": done_at, "path": np.array(path)}


def case(
    name: str,
    method: str,
    *,
    iterations: Any,
    max_error: Any,
    error_kind: str,
    converged: bool,
    explanation: str,
    **extra: Any,
) -> dict[str, Any]:
    """One row of the failure report."""
    row = {
        "case": name,
        "method": method,
        "iterations": iterations,
        "max_error": max_error,
        "error_kind": error_kind,
        "converged": converged,
        "explanation": explanation,
    }
    row.update(extra)
    return row


def max_abs(a: Any, b: Any) -> float:
    return float(np.nanmax(np.abs(np.asarray(a) - np.asarray(b))))


def solve_or_error(fn: Callable[[], Any]) -> tuple[Any, str | None]:
    """(result, None) or (None, "ExceptionType: message")."""
    try:
        return fn(), None
    except (SolverError, ValueError) as exc:
        return None, f"{type(exc).__name__}: {exc}"


# -- 1. the VEL map ----------------------------------------------------------------------------
def vel_map(model: FingerModel) -> dict[str, Any]:
    pressures = np.linspace(0.0, MAP_MAX_PRESSURE_PA, N_PRESSURES)
    n_free = n_free_column(model)
    grid = np.broadcast_to(pressures, (n_free.size, pressures.size))
    t_map, theta_map = timed(lambda: model.angle_map(pressures), FAST_REPEATS)

    def brentq_map() -> Any:  # one brentq per (pressure, locked) point
        return n_free * model.kinematic_ratio * (brentq_stretch(model, grid) - 1.0)

    t_brentq, theta_brentq = timed(brentq_map, BRENTQ_REPEATS)
    stretch_2d = np.broadcast_to(brentq_stretch(model, pressures), grid.shape).copy()
    t_floor, (p_back, _) = timed(lambda: forward(model, stretch_2d, n_free), FAST_REPEATS)
    # The honest view: the solve per pressure alone against 1301 forward evaluations.
    q = pressures * model.load_per_pa
    stretch_1d = stretch_2d[0].copy()
    top = model.domain.max_stretch
    t_solve, (lam, iters) = timed(lambda: sv.newton(q, model.energy, top), FAST_REPEATS)
    t_floor_1d, _ = timed(lambda: forward(model, stretch_1d, np.ones(1)), FAST_REPEATS)
    err = max_abs(theta_map, theta_brentq)
    speedup = t_brentq["median_s"] / t_map["median_s"]
    floor_ratio = t_map["median_s"] / t_floor["median_s"]
    return {
        "what": (
            f"theta for {N_PRESSURES} pressures 0..{MAP_MAX_PRESSURE_PA / 1e3:g} kPa x locked "
            f"folds 0..{model.geometry.n_folds} ({grid.size} points), NinjaFlex, default geometry"
        ),
        "timings": {
            "angle_map": {
                **t_map,
                "what": "FingerModel.angle_map: validates, one safeguarded "
                "Newton solve per pressure (series start), scaled by n_free (eq 19)",
            },
            "brentq_loop": {
                **t_brentq,
                "what": f"scipy brentq per (pressure, locked) point, "
                f"{grid.size} calls, xtol={sv.BRENTQ_XTOL:g}",
            },
            "floor": {
                **t_floor,
                "what": f"forward equation once per point at the known "
                f"stretches: P(l) and theta, vectorized over all {grid.size} points",
            },
        },
        "speedup_vs_brentq": speedup,
        "ratio_to_floor": floor_ratio,
        "max_abs_dtheta_vs_brentq_rad": err,
        "forward_check_max_rel_dP": float(np.max(np.abs(p_back[:, 1:] / grid[:, 1:] - 1.0))),
        "goals": {
            "speedup_vs_brentq_ge_100": speedup >= GOAL_SPEEDUP,
            "within_5x_of_floor": floor_ratio <= GOAL_FLOOR_RATIO,
            "max_abs_dtheta_le_1e-9_rad": err <= GOAL_MAX_ERROR_RAD,
            "per_pressure_solve_within_5x_of_floor_1d": t_solve["median_s"]
            <= GOAL_FLOOR_RATIO * t_floor_1d["median_s"],
        },
        "goals_note": (
            "the first three are the issue's goals, measured on the full map (angle_map against "
            "the 14311-point floor); the fourth is the like-for-like check of the solver alone"
        ),
        "per_pressure_solve_alone": {
            "what": (
                f"solvers.newton on the {N_PRESSURES} loads only (no validation, no n_free "
                f"scaling) against {N_PRESSURES} forward evaluations: the solver's own cost, "
                "not using the eq-19 shortcut that makes the map cheap relative to its floor"
            ),
            "newton": t_solve,
            "newton_iterations": iters,
            "floor_1d": t_floor_1d,
            "ratio_to_floor_1d": t_solve["median_s"] / t_floor_1d["median_s"],
            "max_abs_dstretch_vs_brentq": max_abs(lam, stretch_1d),
        },
        "note": (
            "speedup and ratio_to_floor use medians. The map's floor ratio is small because "
            "the map solves 1301 equations and the floor evaluates 14311; per_pressure_solve_"
            "alone gives the like-for-like ratio."
        ),
    }


# -- 2. accuracy against time ------------------------------------------------------------------
def methods(model: FingerModel, pressures: np.ndarray) -> dict[str, Callable[[], Any]]:
    """Every method as a zero-argument call returning (stretch, iterations or None)."""
    energy, top = model.energy, model.domain.max_stretch
    q = pressures * model.load_per_pa
    out: dict[str, Callable[[], Any]] = {}
    for start in ("series", "linear", "one"):
        out[f"newton safeguarded, {start} start"] = lambda s=start: sv.newton(
            q, energy, top, start=s
        )
    out["newton plain, series start"] = lambda: sv.newton(q, energy, top, safeguard=False)
    out["newton plain, one start"] = lambda: sv.newton(q, energy, top, "one", safeguard=False)
    out["bisection"] = lambda: sv.bisection(q, energy, top)
    out["brentq loop"] = lambda: (sv.brentq_loop(q, energy, top), None)
    out["series start alone"] = lambda: (sv.series_start(q, energy), 0)
    for size in TABLE_SIZES:
        for cubic in (False, True):
            table = sv.LookupTable(energy, top, size, cubic=cubic)
            name = f"lookup {'cubic' if cubic else 'linear'} {size}"
            out[name] = lambda t=table: (t(q), None)
    return out


def accuracy_vs_time(model: FingerModel) -> list[dict[str, Any]]:
    pressures = np.linspace(0.0, MAP_MAX_PRESSURE_PA, N_PRESSURES)
    q = pressures * model.load_per_pa
    n = model.geometry.n_folds
    theta_ref = n * model.kinematic_ratio * strain_reference(model.energy, q, 2.0)
    rows = []
    for name, fn in methods(model, pressures).items():
        repeats = BRENTQ_REPEATS if "brentq" in name else FAST_REPEATS
        t, (lam, iters) = timed(fn, repeats)
        theta = n * model.kinematic_ratio * (lam - 1.0)
        rows.append(
            {
                "method": name,
                **t,
                "iterations": iters,
                "max_abs_dtheta_rad": max_abs(theta, theta_ref),
            }
        )
        if name.startswith("lookup"):
            size = int(name.split()[-1])
            build, _ = timed(
                lambda s=size, c="cubic" in name: sv.LookupTable(
                    model.energy, model.domain.max_stretch, s, c
                ),
                5,
            )
            rows[-1]["build_median_s"] = build["median_s"]
    return rows


# -- 3. where methods fail ---------------------------------------------------------------------
def theta_error(model: FingerModel, lam: Any, ref: Any) -> float:
    """max |dtheta| in rad with every fold free (the largest theta of the VEL map)."""
    return model.geometry.n_folds * model.kinematic_ratio * max_abs(lam, ref)


def outcome(probe: dict[str, Any], ref: np.ndarray, tol: float = 1e-9) -> dict[str, int]:
    """Count where the probe's points ended: the right root, another root, nowhere."""
    fin, done = probe["stretch"], probe["done_at"] > 0
    right = done & (np.abs(fin - ref) <= tol)
    diverged = np.isnan(fin)
    return {
        "right_root": int(right.sum()),
        "wrong_root": int((done & ~right).sum()),
        "diverged": int(diverged.sum()),
        "not_converged": int((~done & ~diverged).sum()),
        "worst_iterations": int(probe["done_at"].max()),
    }


def probe_case(
    name: str, model: FingerModel, q: np.ndarray, ref: np.ndarray, l0: float
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Plain Newton from l0 for every load, as a failure-report row (and the probe)."""
    probe = probe_newton(model.energy, q, np.full_like(q, l0))
    counts = outcome(probe, ref)
    fin = probe["stretch"]
    wrong = (probe["done_at"] > 0) & (np.abs(fin - ref) > 1e-9)
    lo, hi = sorted((l0, float(ref.max())))
    _, w2_path = model.energy.rate_and_curvature(np.linspace(max(lo, 1e-3), hi, 400))
    why = (
        f"of {q.size} points {counts['right_root']} reach the right root, "
        f"{counts['wrong_root']} converge to another root, {counts['diverged']} diverge, "
        f"{counts['not_converged']} do not converge in {PROBE_MAX_ITER}; worst "
        f"{counts['worst_iterations']} iterations. "
    )
    if wrong.any():
        _, w2 = model.energy.rate_and_curvature(fin[wrong])
        why += (
            f"The wrong roots lie in l = [{fin[wrong].min():.4g}, {fin[wrong].max():.4g}] where "
            f"W'' is in [{w2.min():.3g}, {w2.max():.3g}] Pa (unstable or l < 0); plain Newton "
            "returns them without any error."
        )
    elif w2_path.min() > 0.0:
        why += (
            f"W'' > 0 between the start and the roots (min {w2_path.min():.3g} Pa), so Newton "
            "cannot turn to another root: a poor start only costs iterations."
        )
    row = case(
        name,
        f"newton plain from l0 = {l0:.6g} (probe)",
        iterations=counts["worst_iterations"],
        max_error=theta_error(model, fin, ref),
        error_kind="abs theta rad, all folds free",
        converged=counts["right_root"] == q.size,
        explanation=why,
        **counts,
    )
    return row, probe


def poor_starts(model: FingerModel) -> list[dict[str, Any]]:
    pressures = np.linspace(0.0, MAP_MAX_PRESSURE_PA, N_PRESSURES)
    q = pressures * model.load_per_pa
    ref = brentq_stretch(model, pressures)
    _, series_its = sv.newton(q, model.energy, model.domain.max_stretch)
    starts = (0.3, 1.0, model.domain.max_stretch, 2.0, 4.0)
    rows = [probe_case("poor start, NinjaFlex, 0..130 kPa", model, q, ref, l0)[0] for l0 in starts]
    for row in rows:
        row["series_start_iterations"] = series_its
    return rows


def near_zero(model: FingerModel) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Relative error of theta for P in 1e-3..1e3 Pa, against a cancellation-free reference."""
    pressures = np.geomspace(1e-3, 1e3, 61)
    q = pressures * model.load_per_pa
    e_ref = strain_reference(model.energy, q, 2.0)
    ulp_floor = np.finfo(float).eps / e_ref  # one ulp of l, relative to l - 1
    rows, rel_curves = [], {}
    for name, fn in methods(model, pressures).items():
        if name.startswith("lookup") and not name.endswith((" 32", " 2048")):
            continue
        lam, _ = fn()
        rel = np.abs((lam - 1.0) / e_ref - 1.0)
        rel_curves[name] = rel
        rows.append(
            case(
                "P near 0 (1e-3..1e3 Pa), NinjaFlex",
                name,
                iterations=None,
                max_error=float(rel.max()),
                error_kind="rel theta",
                converged=True,
                rel_at_1mpa=float(rel[0]),
                rel_at_1pa=float(rel[30]),
                rel_at_1kpa=float(rel[-1]),
                abs_theta_error_max_rad=theta_error(model, lam - 1.0, e_ref),
                explanation=_near_zero_why(name, rel, ulp_floor),
            )
        )
    return rows, {"pressures_pa": pressures, "rel": rel_curves, "ulp_bound": ulp_floor}


def _near_zero_why(name: str, rel: np.ndarray, ulp_floor: np.ndarray) -> str:
    head = (
        f"rel {rel[0]:.2g} at 1e-3 Pa ({rel[0] / ulp_floor[0]:.2g} ulp of l), {rel[30]:.2g} at "
        f"1 Pa, {rel[-1]:.2g} at 1 kPa. "
    )
    if name.startswith("lookup") and rel[0] > 10.0 * ulp_floor[0]:
        return head + (
            "The table interpolates l(q) between q = 0 and its first node, so its relative "
            "error tends to a constant set by the node spacing as P -> 0 instead of vanishing."
        )
    if name.startswith("lookup"):
        return head + "At this size the spline's constant relative error is below the ulp floor."
    if name == "bisection":
        return head + (
            "Bisection stops at an absolute width of 1e-14 in l, i.e. rel ~1e-14 / (l - 1)."
        )
    if name == "series start alone":
        return head + (
            "Exact as P -> 0: the truncation error is ~e^3 relative (visible at 1 kPa); below "
            "~1 Pa only the ulp of l is left, like the iterative solvers."
        )
    return head + (
        "At the ulp floor: solving in l rather than l - 1 leaves ~eps/(l - 1) relative error "
        "(l - 1 ~ 7e-10 at 1e-3 Pa); the absolute theta error stays ~1e-16 rad."
    )


def domain_top(model: FingerModel, label: str) -> list[dict[str, Any]]:
    """Pressures 0.9..1.0 of the domain's maximum, the maximum itself, and just above it."""
    energy, top, p_max = model.energy, model.domain.max_stretch, model.domain.max_pressure_pa
    pressures = np.linspace(0.9 * p_max, p_max, 201)[:-1]
    ref = brentq_stretch(model, pressures)
    q_130 = np.linspace(0.0, min(MAP_MAX_PRESSURE_PA, p_max), N_PRESSURES) * model.load_per_pa
    _, its_130 = sv.newton(q_130, energy, top)
    series_err = max_abs(sv.series_start(pressures * model.load_per_pa, energy), ref)
    why = {
        "newton safeguarded, series start": (
            f"converges; {{it}} iterations here against {its_130} over 0..130 kPa, since the "
            f"series start is off by {series_err:.2g} in l at the top"
        ),
        "series start alone": (
            f"third-order reversion: its error grows like e^4 with the strain, {series_err:.2g} "
            "in l at the top of the domain"
        ),
        "lookup cubic 512": "the table spans [1, stretch_max], so the top is tabulated too",
    }
    rows = []
    for name, fn in methods(model, pressures).items():
        if name not in why:
            continue
        lam, it = fn()
        rows.append(
            case(
                f"top of domain, {label}: 0.9..1.0 x {p_max / 1e3:.1f} kPa",
                name,
                iterations=it,
                max_error=theta_error(model, lam, ref),
                error_kind="abs theta rad, all folds free",
                converged=True,
                explanation=why[name].format(it=it),
            )
        )
    return rows + _at_and_above_top(model, label)


def _at_and_above_top(model: FingerModel, label: str) -> list[dict[str, Any]]:
    energy, top, p_max = model.energy, model.domain.max_stretch, model.domain.max_pressure_pa
    q = np.array([p_max * model.load_per_pa])
    slack = float(q[0] - energy.rate(top))
    lam, it = sv.newton(q, energy, top)
    _, brentq_err = solve_or_error(lambda: sv.brentq_loop(q, energy, top))
    where = f"P = domain.max_pressure_pa = {p_max:.10g} Pa exactly, {label}"
    round_trip = (
        f"q(P_max) - W'(stretch_max) = {slack:.3g} Pa after the round trip "
        "P_max = W'(l_max) / load_per_pa, q = P_max * load_per_pa. "
    )
    beyond = slack > 0.0
    newton_row = case(
        where,
        "newton safeguarded, series start",
        iterations=it,
        max_error=float(abs(lam[0] - top)),
        error_kind="abs stretch vs stretch_max",
        converged=True,
        q_minus_w_prime_at_top=slack,
        explanation=round_trip
        + (
            "The root lies just outside [1, stretch_max], so each Newton step leaves the "
            f"bracket and is replaced by a bisection: {it} iterations; the answer is stretch_max."
            if beyond
            else f"The bracket holds; {it} iteration(s)."
        ),
    )
    brentq_row = case(
        where,
        "brentq loop",
        iterations=None,
        max_error=None,
        error_kind="none",
        converged=brentq_err is None,
        error=brentq_err,
        explanation="brentq needs a sign change across [1, stretch_max]; "
        + ("there is none by one rounding, so it raises." if beyond else "there is one."),
    )
    _, msg = solve_or_error(lambda: model.angle(p_max * (1.0 + 1e-9)))
    above_row = case(
        f"P = (1 + 1e-9) P_max, {label}",
        "FingerModel.angle",
        iterations=None,
        max_error=None,
        error_kind="none",
        converged=False,
        error=msg,
        explanation="refused with a ValueError naming the value and the limit, never a number",
    )
    return [newton_row, brentq_row, above_row]


def stiff(material: MooneyRivlin) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """All methods on the whole domain of a material whose W' stiffens sharply."""
    model = FingerModel(material=material)
    pressures = np.linspace(0.0, model.domain.max_pressure_pa, N_PRESSURES)[:-1]
    q = pressures * model.load_per_pa
    ref = brentq_stretch(model, pressures)
    results = {
        name: fn()
        for name, fn in methods(model, pressures).items()
        if "brentq" not in name and (not name.startswith("lookup") or name.endswith(" 512"))
    }
    e = sv.series_start(q, model.energy) - 1.0
    collapsed = int(np.sum((e == 0.0) & (q > 0.0)))
    iters = {name: it for name, (_, it) in results.items()}
    _, w2 = model.energy.rate_and_curvature(np.linspace(1.0, model.domain.max_stretch, 400))
    rows, curves = [], {"pressures_pa": pressures, "err": {}}
    for name, (lam, it) in results.items():
        err = np.abs(lam - ref)
        curves["err"][name] = err
        worst_kpa = float(pressures[int(np.argmax(err))] / 1e3)
        if name == "series start alone":
            why = (
                "the cubic reversion coefficient (2 a2^2 - a1 a3)/a1^2 is large and negative, "
                f"so e turns negative and is clipped to 0 (start l = 1) for {collapsed}/"
                f"{q.size} pressures: the 'good' start degrades to the poorest one"
            )
        elif name.startswith("newton"):
            why = (
                f"converges in {it} iterations (NinjaFlex: 3-5). The series start costs as much "
                f"as l = 1 ({iters['newton safeguarded, one start']}) because it collapses to "
                f"l = 1; the linear start ({iters['newton safeguarded, linear start']}) "
                "overshoots and is clipped to stretch_max, above the root, and does best. "
                f"No safeguard is needed: W'' > 0 on the domain (min {w2.min():.3g} Pa)"
            )
        elif name == "bisection":
            why = f"needs only W' increasing: {it} halvings whatever the constants"
        else:
            why = f"interpolation error, worst at {worst_kpa:.0f} kPa where W' bends most"
        rows.append(
            case(
                f"stiff: {material.name}, 0..{model.domain.max_pressure_pa / 1e3:.0f} kPa",
                name,
                iterations=it,
                max_error=theta_error(model, lam, ref),
                error_kind="abs theta rad, all folds free",
                converged=bool(err.max() < 1e-12) if it else None,
                worst_at_kpa=worst_kpa,
                explanation=why,
            )
        )
    return rows, curves


def unstable(material: MooneyRivlin) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Constants with W'' < 0 inside the fold-angle limit."""
    model = FingerModel(material=material)
    energy, dom = model.energy, model.domain
    angle_limit = 1.0 + MAX_FOLD_ANGLE_RAD / model.kinematic_ratio
    rows = [
        case(
            f"unstable: {material.name}",
            "FingerModel domain",
            iterations=None,
            max_error=None,
            error_kind="none",
            converged=dom.limited_by == "material stability",
            limited_by=dom.limited_by,
            max_stretch=dom.max_stretch,
            max_pressure_pa=dom.max_pressure_pa,
            fold_angle_limit_stretch=angle_limit,
            drucker=str(material.drucker_stability()),
            explanation=(
                f"W'' < 0 from l = {dom.max_stretch:.4f}, before the fold-angle limit "
                f"l = {angle_limit:.4f}: the domain shrinks to {dom} (NinjaFlex: 470 kPa)"
            ),
        )
    ]
    pressures = np.linspace(0.0, dom.max_pressure_pa, N_PRESSURES)[:-1]
    q = pressures * model.load_per_pa
    ref = brentq_stretch(model, pressures)
    lam, it = sv.newton(q, energy, dom.max_stretch)
    rows.append(
        case(
            f"unstable: {material.name}, 0..P_max",
            "newton safeguarded, bracket [1, domain.max_stretch]",
            iterations=it,
            max_error=theta_error(model, lam, ref),
            error_kind="abs theta rad, all folds free",
            converged=True,
            inside_bracket=bool(np.all((lam >= 1.0) & (lam <= dom.max_stretch))),
            explanation=(
                "the bracket [1, domain.max_stretch] holds only the stable branch: every point "
                f"converges to the stable root inside it, in {it} iterations (NinjaFlex: 3) "
                "because W'' -> 0 at the top, where the root becomes a double root"
            ),
        )
    )
    upper = q > 0.5 * q[-1]
    q_up, ref_up = q[upper], ref[upper]
    paths = {}
    starts = {"1": 1.0, "just below the peak": dom.max_stretch - 0.004}
    starts |= {"fold-angle limit": angle_limit, "2.0": 2.0}
    for label, l0 in starts.items():
        row, probe = probe_case(
            f"unstable: {material.name}, 0.5..1.0 P_max", model, q_up, ref_up, l0
        )
        rows.append(row)
        paths[label] = probe["path"][:, -1]
    no_sign = int(np.sum(q_up > energy.rate(angle_limit)))
    for name, solve in (
        ("newton safeguarded", lambda: sv.newton(q_up, energy, angle_limit)),
        ("bisection", lambda: sv.bisection(q_up, energy, angle_limit)),
    ):
        lam, it = solve()
        wrong = int(np.sum(np.abs(lam - ref_up) > 1e-9))
        rows.append(
            case(
                f"unstable: {material.name}, 0.5..1.0 P_max, bracket [1, fold-angle limit]",
                name,
                iterations=it,
                max_error=theta_error(model, lam, ref_up),
                error_kind="abs theta rad, all folds free",
                converged=wrong == 0,
                wrong_root=wrong,
                no_sign_change=no_sign,
                explanation=(
                    "as if the domain check were skipped: W'(limit) = "
                    f"{float(energy.rate(angle_limit)):.3g} Pa < q for {no_sign}/{q_up.size} "
                    f"loads, so the bracket has no sign change there; {wrong} points end on a "
                    "wrong root. Getting the stable root is then luck of the iteration path, "
                    "not a guarantee: the domain check is what makes the bracket valid"
                ),
            )
        )
    for top, label in ((angle_limit, "fold-angle limit"), (dom.max_stretch, "domain")):
        table, msg = solve_or_error(lambda t=top: sv.LookupTable(energy, t, 512))
        lam = None if table is None else table(q)
        rows.append(
            case(
                f"unstable: {material.name}, table on [1, {label}]",
                "lookup cubic 512",
                iterations=None,
                max_error=None if lam is None else theta_error(model, lam, ref),
                error_kind="abs theta rad, all folds free",
                converged=table is not None,
                error=msg,
                explanation="refuses with SolverError: W' is not increasing on the table"
                if lam is None
                else (
                    "works on the stable branch the domain keeps; worst at "
                    f"{pressures[int(np.argmax(np.abs(lam - ref)))] / dom.max_pressure_pa:.3f}"
                    " P_max, where W'' -> 0 and l(q) has a vertical tangent"
                ),
            )
        )
    _, msg = solve_or_error(
        lambda: FingerModel(material=MooneyRivlin({(1, 0): -1e6, (0, 1): 0.5e6}, name="soft"))
    )
    rows.append(
        case(
            "unstable: C10 + C01 < 0 (W' falls from l = 1)",
            "FingerModel()",
            iterations=None,
            max_error=None,
            error_kind="none",
            converged=False,
            error=msg,
            explanation="no stable equilibrium at all: the model refuses to build",
        )
    )
    return rows, {"model": model, "angle_limit": angle_limit, "paths": paths, "q_top": q_up[-1]}


# -- charts ------------------------------------------------------------------------------------
def plot_main(rows: list[dict[str, Any]], curves: dict[str, Any], path: Path) -> None:
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(16, 7))
    markers = {"newton": "o", "lookup": "s", "bisection": "^", "brentq": "D"}
    n_newton = 0
    for row in rows:
        y = max(row["max_abs_dtheta_rad"], ERROR_FLOOR)
        family = row["method"].split()[0]
        ax.loglog(row["median_s"], y, markers.get(family, "*"), ms=7)
        offset = (4, 2)
        if family == "newton":  # a tight cluster: fan the labels out upwards
            offset, n_newton = (-60 + 25 * n_newton, 30 + 22 * n_newton), n_newton + 1
        ax.annotate(
            row["method"],
            (row["median_s"], y),
            fontsize=7,
            xytext=offset,
            textcoords="offset points",
            arrowprops={"arrowstyle": "-", "lw": 0.4} if family == "newton" else None,
        )
    ax.axhline(GOAL_MAX_ERROR_RAD, color="grey", ls="--", lw=0.8, label="goal 1e-9 rad")
    ax.set(
        xlabel="median time for 1301 pressures (s)",
        ylabel="max |dtheta| (rad), all 10 folds free",
        title="Accuracy vs time, 0..130 kPa (lookup: query only, table prebuilt)",
    )
    ax.legend(fontsize=7, loc="center right")
    p = curves["pressures_pa"]
    groups: dict[bytes, list[str]] = {}
    for name, rel in curves["rel"].items():
        groups.setdefault(rel.tobytes(), []).append(name)
    for names in groups.values():
        rel = curves["rel"][names[0]]
        style = "--" if names[0].startswith("lookup") else "-"
        label = names[0] if len(names) == 1 else f"{names[0]} (= {len(names) - 1} others*)"
        bx.loglog(p, np.maximum(rel, ERROR_FLOOR), style, label=label, lw=1)
    bx.loglog(p, curves["ulp_bound"], "k:", label="1 ulp of l / (l - 1)")
    bx.set(
        xlabel="pressure (Pa)",
        ylabel="relative error of theta",
        title="Where methods fail: P near 0 (reference solved in l - 1)\n"
        "* the five Newton variants (plain, safeguarded, every start) are identical",
    )
    bx.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_failures(stiff_curves: dict[str, Any], unstable_info: dict[str, Any], path: Path) -> None:
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(16, 6.5))
    p = stiff_curves["pressures_pa"] / 1e3
    for name, err in stiff_curves["err"].items():
        if name.startswith("newton") and "safeguarded, series" not in name:
            continue  # every Newton variant lands on the same roots
        ax.semilogy(p, np.maximum(err, ERROR_FLOOR), label=name, lw=0.8)
    ax.set(
        xlabel="pressure (kPa)",
        ylabel="|dl| vs brentq (floored at 1e-17)",
        title=f"Stiff: {STIFF.name}, whole domain",
    )
    ax.legend(fontsize=7)
    model = unstable_info["model"]
    lam = np.linspace(0.9, 2.1, 400)
    rate_mpa = model.energy.rate(lam) / 1e6
    bx.plot(lam, rate_mpa, "k", lw=1.5, label="W'(l)")
    bx.axhline(unstable_info["q_top"] / 1e6, color="grey", ls="--", label="q near P_max")
    bx.axvline(model.domain.max_stretch, color="g", ls=":", label="domain.max_stretch (W''=0)")
    bx.axvline(unstable_info["angle_limit"], color="r", ls=":", label="fold-angle limit")
    for label, path_l in unstable_info["paths"].items():
        pts = path_l[np.isfinite(path_l) & (lam[0] <= path_l) & (path_l <= lam[-1])][:15]
        bx.plot(pts, model.energy.rate(pts) / 1e6, "o-", ms=3, lw=0.6, label=f"from {label}")
    bx.set(
        xlabel="stretch l",
        ylabel="W' (MPa)",
        ylim=(-0.5, 1.2 * rate_mpa.max()),
        title=f"Unstable: {UNSTABLE.name}; plain Newton iterates at the top load",
    )
    bx.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return x


def main() -> None:
    t0 = time.perf_counter()
    RESULTS.mkdir(parents=True, exist_ok=True)
    model = FingerModel()
    report: dict[str, Any] = {"machine": machine_info(), "model": str(model.domain)}
    report["vel_map"] = vel_map(model)
    report["accuracy_vs_time"] = {
        "what": (
            "each method on 1301 pressures 0..130 kPa; max |dtheta| with all 10 folds free "
            "against e = l - 1 solved without cancellation (strain_reference); lookup times "
            "are queries on a prebuilt table over [1, domain.max_stretch], build_median_s apart"
        ),
        "rows": accuracy_vs_time(model),
    }
    zero_rows, zero_curves = near_zero(model)
    stiff_rows, stiff_curves = stiff(STIFF)
    unstable_rows, unstable_info = unstable(UNSTABLE)
    stiff_model = FingerModel(material=STIFF)
    report["failures"] = {
        "poor_starts": poor_starts(model),
        "near_zero": zero_rows,
        "domain_top": domain_top(model, "NinjaFlex") + domain_top(stiff_model, "stiff"),
        "stiff": stiff_rows,
        "unstable": unstable_rows,
    }
    plot_main(report["accuracy_vs_time"]["rows"], zero_curves, RESULTS / "model.png")
    plot_failures(stiff_curves, unstable_info, RESULTS / "model_failures.png")
    report["runtime_s"] = time.perf_counter() - t0
    (RESULTS / "model.json").write_text(json.dumps(jsonable(report), indent=2) + "\n")
    vm = report["vel_map"]
    print(
        json.dumps(
            jsonable(
                {
                    k: vm[k]
                    for k in (
                        "speedup_vs_brentq",
                        "ratio_to_floor",
                        "max_abs_dtheta_vs_brentq_rad",
                        "goals",
                    )
                }
            ),
            indent=2,
        )
    )
    print(f"done in {report['runtime_s']:.1f} s")


if __name__ == "__main__":
    main()
