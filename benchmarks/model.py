"""Speed and accuracy of the equilibrium solvers.

Run with ``.venv/bin/python benchmarks/model.py [--quick]``. Writes ``model.json`` (every
figure below) and ``model.png`` (accuracy against time, and error against pressure near 0)
to ``benchmarks/results/`` (``out/bench-quick/`` with ``--quick``).

Two parts, in one run:

1. The full VEL map (1301 pressures 0..130 kPa x locked folds 0..n_folds)
   by ``FingerModel.angle_map``, by a per-point ``scipy.optimize.brentq``
   loop, and the floor: the forward equation P(l) = V_tt W'(l) / (A d k),
   theta = n_free k (l - 1) evaluated once per point at the known stretches.
2. Accuracy against time for every solver on the per-pressure problem, and
   the relative error of each near P = 0.

Where each method fails (poor starts, P near 0, the top of the domain, stiff and
unstable constants) is ``model_failures.py``, which reuses the methods and references
defined here.
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from _common import jsonable, parse_args, write_results
from numpy.polynomial import polynomial as npoly
from scipy.optimize import brentq

from vel_gripper_model import FingerModel
from vel_gripper_model import solvers as sv

MAP_MAX_PRESSURE_PA = 130e3
TABLE_SIZES = (32, 128, 512, 2048, 8192)
GOAL_SPEEDUP = 100.0
GOAL_FLOOR_RATIO = 5.0
GOAL_MAX_ERROR_RAD = 1e-9
#: Plotting floor for errors that are exactly zero.
ERROR_FLOOR = 1e-17
#: The near-zero sweep: 61 pressures, so index 30 is 1 Pa.
NEAR_ZERO_PRESSURES_PA = np.geomspace(1e-3, 1e3, 61)
#: The lookup sizes shown near zero: one coarse, one fine.
NEAR_ZERO_TABLES = (" 32", " 2048")


@dataclass(frozen=True)
class Sizes:
    """How big a run is; ``--quick`` shrinks the counts, never the code paths."""

    n_pressures: int  # pressures 0..130 kPa for the map and the per-pressure problem
    fast_repeats: int  # timing repeats of the fast methods
    brentq_repeats: int  # timing repeats of the brentq loops (1301 x 11 calls each)
    build_repeats: int  # timing repeats of a lookup table's build


FULL = Sizes(n_pressures=1301, fast_repeats=200, brentq_repeats=5, build_repeats=5)
QUICK = Sizes(n_pressures=131, fast_repeats=2, brentq_repeats=1, build_repeats=1)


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


def max_abs(a: Any, b: Any) -> float:
    return float(np.nanmax(np.abs(np.asarray(a) - np.asarray(b))))


# -- 1. the VEL map ----------------------------------------------------------------------------
def map_pressures(n: int) -> np.ndarray:
    """The benchmark's pressure grid: n points over 0..130 kPa."""
    return np.linspace(0.0, MAP_MAX_PRESSURE_PA, n)


def vel_map(model: FingerModel, sizes: Sizes) -> dict[str, Any]:
    """angle_map against a brentq loop and against the forward-equation floor."""
    n_p, fast = sizes.n_pressures, sizes.fast_repeats
    pressures = map_pressures(n_p)
    n_free = n_free_column(model)
    grid = np.broadcast_to(pressures, (n_free.size, pressures.size))
    t_map, theta_map = timed(lambda: model.angle_map(pressures), fast)

    def brentq_map() -> Any:  # one brentq per (pressure, locked) point
        return n_free * model.kinematic_ratio * (brentq_stretch(model, grid) - 1.0)

    t_brentq, theta_brentq = timed(brentq_map, sizes.brentq_repeats)
    stretch_2d = np.broadcast_to(brentq_stretch(model, pressures), grid.shape).copy()
    t_floor, (p_back, _) = timed(lambda: forward(model, stretch_2d, n_free), fast)
    # The honest view: the solve per pressure alone against n_p forward evaluations.
    q = pressures * model.load_per_pa
    stretch_1d = stretch_2d[0].copy()
    top = model.domain.max_stretch
    t_solve, (lam, iters) = timed(lambda: sv.newton(q, model.energy, top), fast)
    t_floor_1d, _ = timed(lambda: forward(model, stretch_1d, np.ones(1)), fast)
    err = max_abs(theta_map, theta_brentq)
    speedup = t_brentq["median_s"] / t_map["median_s"]
    floor_ratio = t_map["median_s"] / t_floor["median_s"]
    return {
        "what": (
            f"theta for {n_p} pressures 0..{MAP_MAX_PRESSURE_PA / 1e3:g} kPa x locked "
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
            f"the {grid.size}-point floor); the fourth is the like-for-like check of the solver "
            "alone"
        ),
        "per_pressure_solve_alone": {
            "what": (
                f"solvers.newton on the {n_p} loads only (no validation, no n_free "
                f"scaling) against {n_p} forward evaluations: the solver's own cost, "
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
            f"the map solves {n_p} equations and the floor evaluates {grid.size}; "
            "per_pressure_solve_"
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


def accuracy_vs_time(model: FingerModel, sizes: Sizes) -> list[dict[str, Any]]:
    """Every method on the per-pressure problem: time, iterations, worst theta error."""
    pressures = map_pressures(sizes.n_pressures)
    q = pressures * model.load_per_pa
    n = model.geometry.n_folds
    theta_ref = n * model.kinematic_ratio * strain_reference(model.energy, q, 2.0)
    rows = []
    for name, fn in methods(model, pressures).items():
        repeats = sizes.brentq_repeats if "brentq" in name else sizes.fast_repeats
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
                sizes.build_repeats,
            )
            rows[-1]["build_median_s"] = build["median_s"]
    return rows


def near_zero_errors(model: FingerModel) -> dict[str, Any]:
    """Strain l - 1 and relative error of theta for P in 1e-3..1e3 Pa, method by method.

    Against a cancellation-free reference; the chart's right panel here, and the near-zero
    rows of the failure catalogue (``model_failures.py``) with their explanations.
    """
    pressures = NEAR_ZERO_PRESSURES_PA
    e_ref = strain_reference(model.energy, pressures * model.load_per_pa, 2.0)
    strain, rel = {}, {}
    for name, fn in methods(model, pressures).items():
        if name.startswith("lookup") and not name.endswith(NEAR_ZERO_TABLES):
            continue
        lam, _ = fn()
        strain[name] = lam - 1.0
        rel[name] = np.abs(strain[name] / e_ref - 1.0)
    # One ulp of l, relative to l - 1: the floor of any solver that works in l.
    ulp_bound = np.finfo(float).eps / e_ref
    return {
        "pressures_pa": pressures,
        "strain_ref": e_ref,
        "strain": strain,
        "rel": rel,
        "ulp_bound": ulp_bound,
    }


# -- charts ------------------------------------------------------------------------------------
def plot_main(
    rows: list[dict[str, Any]], curves: dict[str, Any], model: FingerModel, n_pressures: int
) -> plt.Figure:
    """Left: accuracy against time. Right: relative error near P = 0."""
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
        xlabel=f"median time for {n_pressures} pressures (s)",
        ylabel=f"max |dtheta| (rad), all {model.geometry.n_folds} folds free",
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
    return fig


def main(argv: list[str] | None = None) -> int:
    t0 = time.perf_counter()
    args = parse_args(__doc__, argv)
    sizes = QUICK if args.quick else FULL
    model = FingerModel()
    report: dict[str, Any] = {"model": str(model.domain), "sizes": vars(sizes)}
    report["vel_map"] = vel_map(model, sizes)
    report["accuracy_vs_time"] = {
        "what": (
            f"each method on {sizes.n_pressures} pressures 0..130 kPa; max |dtheta| with all "
            f"{model.geometry.n_folds} folds free against e = l - 1 solved without "
            "cancellation (strain_reference); lookup times are queries on a prebuilt table "
            "over [1, domain.max_stretch], build_median_s apart"
        ),
        "rows": accuracy_vs_time(model, sizes),
    }
    fig = plot_main(
        report["accuracy_vs_time"]["rows"], near_zero_errors(model), model, sizes.n_pressures
    )
    report["runtime_s"] = time.perf_counter() - t0
    write_results("model", report, fig, args.out, quick=args.quick)
    vm = report["vel_map"]
    keys = ("speedup_vs_brentq", "ratio_to_floor", "max_abs_dtheta_vs_brentq_rad", "goals")
    print(json.dumps(jsonable({k: vm[k] for k in keys}), indent=2))
    print(f"done in {report['runtime_s']:.1f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
