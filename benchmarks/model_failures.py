"""Where each equilibrium solver fails, and why: the failure catalogue.

Run with ``.venv/bin/python benchmarks/model_failures.py [--quick]``. Writes
``model_failures.json`` (one row per case and method) and ``model_failures.png`` (stiff and
unstable constants) to ``benchmarks/results/`` (``out/bench-quick/`` with ``--quick``).

The cases: poor starts, P near 0, the top of the domain, stiff constants and unstable
constants. Every number is computed here; the words that explain each row are the ``WHY``
table, filled in with the row's measured numbers, so the code reads as what is measured.
The methods, references and sizes are ``model.py``'s.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from _common import parse_args, write_results
from model import (
    ERROR_FLOOR,
    FULL,
    MAP_MAX_PRESSURE_PA,
    QUICK,
    brentq_stretch,
    map_pressures,
    max_abs,
    methods,
    near_zero_errors,
)

from vel_gripper_model import NINJAFLEX, FingerModel, MooneyRivlin, SolverError
from vel_gripper_model import solvers as sv
from vel_gripper_model.bending import MAX_FOLD_ANGLE_RAD

#: A probe point counts as converged once its Newton step is below this (as the library).
PROBE_TOL = sv.NEWTON_STEP_TOL
PROBE_MAX_ITER = sv.NEWTON_MAX_ITER
#: Points of the 0.9..1.0 P_max sweep at the top of the domain (the last one is dropped).
TOP_POINTS = 201

#: C20 and C02 raised 100-10000x: W' stiffens sharply with stretch.
STIFF = MooneyRivlin(
    {**NINJAFLEX.constants_pa, (2, 0): 20e6, (0, 2): 20e6}, name="stiff (C20 = C02 = 20 MPa)"
)
#: C02 made negative: W'' < 0 from l ~ 1.36, inside the fold-angle limit.
UNSTABLE = MooneyRivlin({**NINJAFLEX.constants_pa, (0, 2): -1.0e6}, name="unstable (C02 = -1 MPa)")
#: C10 + C01 < 0: W' falls from l = 1, so there is no stable equilibrium at all.
NO_EQUILIBRIUM = MooneyRivlin({(1, 0): -1e6, (0, 1): 0.5e6}, name="soft")

#: Why each row comes out as it does: ``str.format`` templates over the row's measured
#: numbers. Keys are "<case>/<variant>"; a row's explanation may join several.
WHY: dict[str, str] = {
    # plain Newton from a fixed start (poor starts, and unstable constants near P_max)
    "probe/counts": (
        "of {n} points {right_root} reach the right root, {wrong_root} converge to another "
        "root, {diverged} diverge, {not_converged} do not converge in {max_iter}; worst "
        "{worst_iterations} iterations. "
    ),
    "probe/wrong roots": (
        "The wrong roots lie in l = [{lo:.4g}, {hi:.4g}] where W'' is in [{w2_lo:.3g}, "
        "{w2_hi:.3g}] Pa (unstable or l < 0); plain Newton returns them without any error."
    ),
    "probe/convex path": (
        "W'' > 0 between the start and the roots (min {w2_min:.3g} Pa), so Newton cannot turn "
        "to another root: a poor start only costs iterations."
    ),
    # P near 0
    "near zero/head": (
        "rel {rel_0:.2g} at 1e-3 Pa ({ulps_0:.2g} ulp of l), {rel_1pa:.2g} at 1 Pa, "
        "{rel_1kpa:.2g} at 1 kPa. "
    ),
    "near zero/coarse table": (
        "The table interpolates l(q) between q = 0 and its first node, so its relative error "
        "tends to a constant set by the node spacing as P -> 0 instead of vanishing."
    ),
    "near zero/fine table": (
        "At this size the spline's constant relative error is below the ulp floor."
    ),
    "near zero/bisection": (
        "Bisection stops at an absolute width of 1e-14 in l, i.e. rel ~1e-14 / (l - 1)."
    ),
    "near zero/series": (
        "Exact as P -> 0: the truncation error is ~e^3 relative (visible at 1 kPa); below ~1 Pa "
        "only the ulp of l is left, like the iterative solvers."
    ),
    "near zero/newton": (
        "At the ulp floor: solving in l rather than l - 1 leaves ~eps/(l - 1) relative error "
        "(l - 1 ~ 7e-10 at 1e-3 Pa); the absolute theta error stays ~1e-16 rad."
    ),
    # the top of the domain
    "top/newton": (
        "converges; {it} iterations here against {its_130} over 0..130 kPa, since the series "
        "start is off by {series_err:.2g} in l at the top"
    ),
    "top/series": (
        "third-order reversion: its error grows like e^4 with the strain, {series_err:.2g} in l "
        "at the top of the domain"
    ),
    "top/table": "the table spans [1, stretch_max], so the top is tabulated too",
    "at top/round trip": (
        "q(P_max) - W'(stretch_max) = {slack:.3g} Pa after the round trip "
        "P_max = W'(l_max) / load_per_pa, q = P_max * load_per_pa. "
    ),
    "at top/newton beyond": (
        "The root lies just outside [1, stretch_max], so each Newton step leaves the bracket "
        "and is replaced by a bisection: {it} iterations; the answer is stretch_max."
    ),
    "at top/newton inside": "The bracket holds; {it} iteration(s).",
    "at top/brentq": "brentq needs a sign change across [1, stretch_max]; ",
    "at top/brentq beyond": "there is none by one rounding, so it raises.",
    "at top/brentq inside": "there is one.",
    "above top": "refused with a ValueError naming the value and the limit, never a number",
    # stiff constants
    "stiff/series": (
        "the cubic reversion coefficient (2 a2^2 - a1 a3)/a1^2 is large and negative, so e "
        "turns negative and is clipped to 0 (start l = 1) for {collapsed}/{n} pressures: the "
        "'good' start degrades to the poorest one"
    ),
    "stiff/newton": (
        "converges in {it} iterations (NinjaFlex: 3-5). The series start costs as much as l = 1 "
        "({its_one}) because it collapses to l = 1; the linear start ({its_linear}) overshoots "
        "and is clipped to stretch_max, above the root, and does best. No safeguard is needed: "
        "W'' > 0 on the domain (min {w2_min:.3g} Pa)"
    ),
    "stiff/bisection": "needs only W' increasing: {it} halvings whatever the constants",
    "stiff/table": "interpolation error, worst at {worst_kpa:.0f} kPa where W' bends most",
    # unstable constants
    "unstable/domain": (
        "W'' < 0 from l = {max_stretch:.4f}, before the fold-angle limit l = {angle_limit:.4f}: "
        "the domain shrinks to {domain} (NinjaFlex: 470 kPa)"
    ),
    "unstable/bracketed newton": (
        "the bracket [1, domain.max_stretch] holds only the stable branch: every point converges "
        "to the stable root inside it, in {it} iterations (NinjaFlex: 3) because W'' -> 0 at "
        "the top, where the root becomes a double root"
    ),
    "unstable/bracket to fold-angle limit": (
        "as if the domain check were skipped: W'(limit) = {w_limit:.3g} Pa < q for "
        "{no_sign}/{n} loads, so the bracket has no sign change there; {wrong} points end on a "
        "wrong root. Getting the stable root is then luck of the iteration path, not a "
        "guarantee: the domain check is what makes the bracket valid"
    ),
    "unstable/table refused": "refuses with SolverError: W' is not increasing on the table",
    "unstable/table works": (
        "works on the stable branch the domain keeps; worst at {worst:.3f} P_max, where "
        "W'' -> 0 and l(q) has a vertical tangent"
    ),
    "unstable/no equilibrium": "no stable equilibrium at all: the model refuses to build",
}


def why(*keys: str, **numbers: Any) -> str:
    """The explanation of a row: the ``WHY`` templates for ``keys``, joined, filled in."""
    return "".join(WHY[k] for k in keys).format(**numbers)


# -- helpers -------------------------------------------------------------------------------
def case(
    name: str,
    method: str,
    *,
    iterations: Any,
    max_error: Any,
    error_kind: str,
    converged: bool | None,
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


def solve_or_error(fn: Callable[[], Any]) -> tuple[Any, str | None]:
    """(result, None) or (None, "ExceptionType: message")."""
    try:
        return fn(), None
    except (SolverError, ValueError) as exc:
        return None, f"{type(exc).__name__}: {exc}"


def theta_error(model: FingerModel, lam: Any, ref: Any) -> float:
    """max |dtheta| in rad with every fold free (the largest theta of the VEL map)."""
    return model.geometry.n_folds * model.kinematic_ratio * max_abs(lam, ref)


THETA_ABS = "abs theta rad, all folds free"


# -- plain Newton probes -------------------------------------------------------------------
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
    keys, numbers = ["probe/counts"], {"n": q.size, "max_iter": PROBE_MAX_ITER, **counts}
    if wrong.any():
        _, w2 = model.energy.rate_and_curvature(fin[wrong])
        keys.append("probe/wrong roots")
        numbers |= {"lo": fin[wrong].min(), "hi": fin[wrong].max()}
        numbers |= {"w2_lo": w2.min(), "w2_hi": w2.max()}
    elif w2_path.min() > 0.0:
        keys.append("probe/convex path")
        numbers["w2_min"] = w2_path.min()
    row = case(
        name,
        f"newton plain from l0 = {l0:.6g} (probe)",
        iterations=counts["worst_iterations"],
        max_error=theta_error(model, fin, ref),
        error_kind=THETA_ABS,
        converged=counts["right_root"] == q.size,
        explanation=why(*keys, **numbers),
        **counts,
    )
    return row, probe


# -- the cases -----------------------------------------------------------------------------
def poor_starts(model: FingerModel, n_pressures: int) -> list[dict[str, Any]]:
    """Plain Newton from starts below, at, and above the roots, on NinjaFlex."""
    pressures = map_pressures(n_pressures)
    q = pressures * model.load_per_pa
    ref = brentq_stretch(model, pressures)
    _, series_its = sv.newton(q, model.energy, model.domain.max_stretch)
    starts = (0.3, 1.0, model.domain.max_stretch, 2.0, 4.0)
    rows = [probe_case("poor start, NinjaFlex, 0..130 kPa", model, q, ref, l0)[0] for l0 in starts]
    for row in rows:
        row["series_start_iterations"] = series_its
    return rows


def _near_zero_kind(name: str, rel: np.ndarray, ulp_floor: np.ndarray) -> str:
    if name.startswith("lookup"):
        return "near zero/coarse table" if rel[0] > 10.0 * ulp_floor[0] else "near zero/fine table"
    if name == "bisection":
        return "near zero/bisection"
    if name == "series start alone":
        return "near zero/series"
    return "near zero/newton"


def near_zero(model: FingerModel) -> list[dict[str, Any]]:
    """Relative error of theta for P in 1e-3..1e3 Pa, against a cancellation-free reference."""
    errors = near_zero_errors(model)
    ulp, e_ref = errors["ulp_bound"], errors["strain_ref"]
    rows = []
    for name, rel in errors["rel"].items():
        at = {"rel_0": rel[0], "ulps_0": rel[0] / ulp[0], "rel_1pa": rel[30], "rel_1kpa": rel[-1]}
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
                abs_theta_error_max_rad=theta_error(model, errors["strain"][name], e_ref),
                explanation=why("near zero/head", _near_zero_kind(name, rel, ulp), **at),
            )
        )
    return rows


#: The methods shown at the top of the domain, and their explanation.
TOP_METHODS = {
    "newton safeguarded, series start": "top/newton",
    "series start alone": "top/series",
    "lookup cubic 512": "top/table",
}


def domain_top(model: FingerModel, label: str, n_pressures: int) -> list[dict[str, Any]]:
    """Pressures 0.9..1.0 of the domain's maximum, the maximum itself, and just above it."""
    energy, top, p_max = model.energy, model.domain.max_stretch, model.domain.max_pressure_pa
    pressures = np.linspace(0.9 * p_max, p_max, TOP_POINTS)[:-1]
    ref = brentq_stretch(model, pressures)
    q_130 = np.linspace(0.0, min(MAP_MAX_PRESSURE_PA, p_max), n_pressures) * model.load_per_pa
    _, its_130 = sv.newton(q_130, energy, top)
    series_err = max_abs(sv.series_start(pressures * model.load_per_pa, energy), ref)
    rows = []
    for name, fn in methods(model, pressures).items():
        if name not in TOP_METHODS:
            continue
        lam, it = fn()
        rows.append(
            case(
                f"top of domain, {label}: 0.9..1.0 x {p_max / 1e3:.1f} kPa",
                name,
                iterations=it,
                max_error=theta_error(model, lam, ref),
                error_kind=THETA_ABS,
                converged=True,
                explanation=why(TOP_METHODS[name], it=it, its_130=its_130, series_err=series_err),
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
    side = "beyond" if slack > 0.0 else "inside"
    newton_row = case(
        where,
        "newton safeguarded, series start",
        iterations=it,
        max_error=float(abs(lam[0] - top)),
        error_kind="abs stretch vs stretch_max",
        converged=True,
        q_minus_w_prime_at_top=slack,
        explanation=why("at top/round trip", f"at top/newton {side}", slack=slack, it=it),
    )
    brentq_row = case(
        where,
        "brentq loop",
        iterations=None,
        max_error=None,
        error_kind="none",
        converged=brentq_err is None,
        error=brentq_err,
        explanation=why("at top/brentq", f"at top/brentq {side}"),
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
        explanation=why("above top"),
    )
    return [newton_row, brentq_row, above_row]


def _stiff_kind(name: str) -> str:
    if name == "series start alone":
        return "stiff/series"
    if name.startswith("newton"):
        return "stiff/newton"
    return "stiff/bisection" if name == "bisection" else "stiff/table"


def stiff(material: MooneyRivlin, n_pressures: int) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """All methods on the whole domain of a material whose W' stiffens sharply."""
    model = FingerModel(material=material)
    pressures = np.linspace(0.0, model.domain.max_pressure_pa, n_pressures)[:-1]
    q = pressures * model.load_per_pa
    ref = brentq_stretch(model, pressures)
    results = {
        name: fn()
        for name, fn in methods(model, pressures).items()
        if "brentq" not in name and (not name.startswith("lookup") or name.endswith(" 512"))
    }
    e = sv.series_start(q, model.energy) - 1.0
    _, w2 = model.energy.rate_and_curvature(np.linspace(1.0, model.domain.max_stretch, 400))
    numbers = {
        "collapsed": int(np.sum((e == 0.0) & (q > 0.0))),
        "n": q.size,
        "its_one": results["newton safeguarded, one start"][1],
        "its_linear": results["newton safeguarded, linear start"][1],
        "w2_min": w2.min(),
    }
    rows, curves = [], {"pressures_pa": pressures, "err": {}}
    for name, (lam, it) in results.items():
        err = np.abs(lam - ref)
        curves["err"][name] = err
        worst_kpa = float(pressures[int(np.argmax(err))] / 1e3)
        rows.append(
            case(
                f"stiff: {material.name}, 0..{model.domain.max_pressure_pa / 1e3:.0f} kPa",
                name,
                iterations=it,
                max_error=theta_error(model, lam, ref),
                error_kind=THETA_ABS,
                converged=bool(err.max() < 1e-12) if it else None,
                worst_at_kpa=worst_kpa,
                explanation=why(_stiff_kind(name), it=it, worst_kpa=worst_kpa, **numbers),
            )
        )
    return rows, curves


def unstable(
    material: MooneyRivlin, n_pressures: int
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Constants with W'' < 0 inside the fold-angle limit: what each method does there."""
    model = FingerModel(material=material)
    energy, dom = model.energy, model.domain
    angle_limit = 1.0 + MAX_FOLD_ANGLE_RAD / model.kinematic_ratio
    name = f"unstable: {material.name}"
    rows = [
        case(
            name,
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
            explanation=why(
                "unstable/domain", max_stretch=dom.max_stretch, angle_limit=angle_limit, domain=dom
            ),
        )
    ]
    pressures = np.linspace(0.0, dom.max_pressure_pa, n_pressures)[:-1]
    q = pressures * model.load_per_pa
    ref = brentq_stretch(model, pressures)
    lam, it = sv.newton(q, energy, dom.max_stretch)
    rows.append(
        case(
            f"{name}, 0..P_max",
            "newton safeguarded, bracket [1, domain.max_stretch]",
            iterations=it,
            max_error=theta_error(model, lam, ref),
            error_kind=THETA_ABS,
            converged=True,
            inside_bracket=bool(np.all((lam >= 1.0) & (lam <= dom.max_stretch))),
            explanation=why("unstable/bracketed newton", it=it),
        )
    )
    upper = q > 0.5 * q[-1]
    q_up, ref_up = q[upper], ref[upper]
    # Plain Newton near P_max from four starts; the chart draws the top load's iterates.
    paths = {}
    starts = {"1": 1.0, "just below the peak": dom.max_stretch - 0.004}
    starts |= {"fold-angle limit": angle_limit, "2.0": 2.0}
    for label, l0 in starts.items():
        row, probe = probe_case(f"{name}, 0.5..1.0 P_max", model, q_up, ref_up, l0)
        rows.append(row)
        paths[label] = probe["path"][:, -1]
    rows += _unstable_wide_bracket(model, name, q_up, ref_up, angle_limit)
    rows += _unstable_tables(model, name, pressures, ref, angle_limit)
    _, msg = solve_or_error(lambda: FingerModel(material=NO_EQUILIBRIUM))
    rows.append(
        case(
            "unstable: C10 + C01 < 0 (W' falls from l = 1)",
            "FingerModel()",
            iterations=None,
            max_error=None,
            error_kind="none",
            converged=False,
            error=msg,
            explanation=why("unstable/no equilibrium"),
        )
    )
    return rows, {"model": model, "angle_limit": angle_limit, "paths": paths, "q_top": q_up[-1]}


def _unstable_wide_bracket(
    model: FingerModel, name: str, q: np.ndarray, ref: np.ndarray, angle_limit: float
) -> list[dict[str, Any]]:
    """Bracketed solvers on [1, fold-angle limit], as if the domain check were skipped."""
    energy = model.energy
    w_limit = float(energy.rate(angle_limit))
    no_sign = int(np.sum(q > w_limit))
    rows = []
    for method, solve in (
        ("newton safeguarded", lambda: sv.newton(q, energy, angle_limit)),
        ("bisection", lambda: sv.bisection(q, energy, angle_limit)),
    ):
        lam, it = solve()
        wrong = int(np.sum(np.abs(lam - ref) > 1e-9))
        rows.append(
            case(
                f"{name}, 0.5..1.0 P_max, bracket [1, fold-angle limit]",
                method,
                iterations=it,
                max_error=theta_error(model, lam, ref),
                error_kind=THETA_ABS,
                converged=wrong == 0,
                wrong_root=wrong,
                no_sign_change=no_sign,
                explanation=why(
                    "unstable/bracket to fold-angle limit",
                    w_limit=w_limit,
                    no_sign=no_sign,
                    n=q.size,
                    wrong=wrong,
                ),
            )
        )
    return rows


def _unstable_tables(
    model: FingerModel, name: str, pressures: np.ndarray, ref: np.ndarray, angle_limit: float
) -> list[dict[str, Any]]:
    """A cubic table over the fold-angle limit (refused) and over the domain (works)."""
    energy, dom = model.energy, model.domain
    q = pressures * model.load_per_pa
    rows = []
    for top, label in ((angle_limit, "fold-angle limit"), (dom.max_stretch, "domain")):
        table, msg = solve_or_error(lambda t=top: sv.LookupTable(energy, t, 512))
        lam = None if table is None else table(q)
        if lam is None:
            explanation = why("unstable/table refused")
        else:
            worst = pressures[int(np.argmax(np.abs(lam - ref)))] / dom.max_pressure_pa
            explanation = why("unstable/table works", worst=worst)
        rows.append(
            case(
                f"{name}, table on [1, {label}]",
                "lookup cubic 512",
                iterations=None,
                max_error=None if lam is None else theta_error(model, lam, ref),
                error_kind=THETA_ABS,
                converged=table is not None,
                error=msg,
                explanation=explanation,
            )
        )
    return rows


# -- chart ---------------------------------------------------------------------------------
def plot_failures(stiff_curves: dict[str, Any], unstable_info: dict[str, Any]) -> plt.Figure:
    """Left: each method's error over the stiff domain. Right: Newton's path, unstable W'."""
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
    return fig


def main(argv: list[str] | None = None) -> int:
    t0 = time.perf_counter()
    args = parse_args(__doc__, argv)
    n = (QUICK if args.quick else FULL).n_pressures
    model = FingerModel()
    stiff_rows, stiff_curves = stiff(STIFF, n)
    unstable_rows, unstable_info = unstable(UNSTABLE, n)
    stiff_model = FingerModel(material=STIFF)
    report: dict[str, Any] = {"model": str(model.domain), "n_pressures": n}
    report["failures"] = {
        "poor_starts": poor_starts(model, n),
        "near_zero": near_zero(model),
        "domain_top": domain_top(model, "NinjaFlex", n) + domain_top(stiff_model, "stiff", n),
        "stiff": stiff_rows,
        "unstable": unstable_rows,
    }
    report["runtime_s"] = time.perf_counter() - t0
    fig = plot_failures(stiff_curves, unstable_info)
    write_results("model_failures", report, fig, args.out, quick=args.quick)
    failing = [
        f"{r['case']} / {r['method']}"
        for rows in report["failures"].values()
        for r in rows
        if r["converged"] is False
    ]
    print(f"{len(failing)} rows where a method fails or refuses, as catalogued:")
    print("\n".join(f"  {f}" for f in failing))
    print(f"done in {report['runtime_s']:.1f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
