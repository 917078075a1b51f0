"""The FE twin of the finger against the model (issue 27, items 2-3).

Run with ``OMP_NUM_THREADS=2 .venv/bin/python benchmarks/fe.py [--quick] [--levels ...]``
(``make bench`` does). Writes ``fe.json`` and ``fe.png`` to ``benchmarks/results/``
(``out/bench-quick/`` with ``--quick``). The FE solves go through
``vel_gripper_fe.sweep.run_sweep`` (an embedded LocalCluster, one worker) with its cache in
``out/fe-cache/``, so a rerun with the same inputs solves nothing.

For each mesh level and each lock count (default geometry, the model's placeholder):

1. the FE curve at 10-130 kPa in 10 kPa steps, stopping where two fold walls touch
   (self-contact is only detected) or Newton fails, with DOFs, iterations, wall and CPU
   time and the linear solver;
2. the model at the geometry's alpha (the paper's 1.75) and the model calibrated to the
   finest level's FE points through ``vel_gripper_model.calibration.calibrate``, with the
   max and RMS error of each against the FE;
3. the per-fold distribution of the finest level against the model's uniform 1/n_free;
4. mesh convergence: the tip angle's largest relative change between consecutive levels
   (the issue's criterion is under 2 %), and FE time against FE error.

``--reference`` instead writes ``tests/physics/data/fe_two_fold_reference.json``, the stored
answer the CI-sized test checks (the 2-fold finger at 20 kPa on the CI mesh and a fine one).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import resource
import time
from dataclasses import asdict, replace
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from _common import ROOT, argument_parser, parse_args, write_results

from vel_gripper_fe.mesh import MeshOptions
from vel_gripper_fe.solve import FEResult, SolverOptions
from vel_gripper_fe.sweep import ResultCache, SweepCase, case_key, run_sweep
from vel_gripper_model import UNIFORM_FOLDS, FingerGeometry, FingerModel, FoldWeights
from vel_gripper_model.calibration import angle_errors_pct, calibrate

#: The committed run's pressures and largest increment (20 kPa: about 25 % fewer Newton
#: iterations than 10 kPa, and no cut at 100-130 kPa on these meshes).
PRESSURES_PA = tuple(float(p) * 1e3 for p in (10, 20, 30, 50, 70, 100, 130))
MAX_STEP_PA = 20e3
LOCKED = (0, 3, 7)
#: Mesh levels as "h<mm>w<walls>", coarse to fine (README: what each costs).
LEVELS = ("h3w1", "h3w2", "h2w2")
#: The lock counts solved at every level (the issue's convergence study); the others only
#: at TABLE_LEVEL, for the model-against-FE table (a full-finger curve at h2w2 is about
#: an hour of CPU).
CONVERGENCE_LOCKED = (0, 7)
TABLE_LEVEL = "h3w2"
#: A cheap partial check, read from the cache only (never solved here): a finer level at the
#: lowest pressures, against the same pressures of the levels' curves.
LOW_PRESSURE_CHECK = ("h2w2", (10e3, 20e3))
#: Linear-solver timing: (n_folds, mesh) of the tangent factorised by SuperLU and PARDISO.
SOLVER_TIMING_CASES = ((2, "h3w2"), (10, "h3w1"))
QUICK_SOLVER_TIMING_CASES = ((1, "h4w1"),)
QUICK_PRESSURES_PA = (10e3, 20e3)
QUICK_LOCKED = (0, 1)
QUICK_LEVELS = ("h4w1", "h3w1")
CONVERGED_PCT = 2.0
CACHE = ROOT / "out" / "fe-cache"
REFERENCE = ROOT / "tests" / "physics" / "data" / "fe_two_fold_reference.json"
#: The CI-sized case and its fine answer (tests/physics/test_fe_solve.py).
CI_MESH, FINE_MESH, CI_PRESSURE_PA = "h3w2", "h1w3", 20e3


def mesh_of(label: str) -> MeshOptions:
    """``h3w2`` -> 3 mm, 2 through the wall; ``h3w2g1`` adds grading 1."""
    h, rest = label[1:].split("w")
    w, _, g = rest.partition("g")
    return MeshOptions(float(h) * 1e-3, int(w), float(g) if g else 0.0)


def _curve(r: FEResult) -> dict[str, Any]:
    return {
        "mesh": r.mesh.label,
        "locked_folds": r.locked_folds,
        "dofs": r.dofs,
        "status": r.status,
        "message": r.message,
        "contact_pressure_kpa": None
        if r.contact_pressure_pa is None
        else r.contact_pressure_pa / 1e3,
        "contact_fold": r.contact_fold,
        "last_converged_kpa": r.last_converged_pressure_pa / 1e3,
        "pressure_kpa": (r.pressures_pa / 1e3).tolist(),
        "tip_deg": np.degrees(r.tip_angle_rad).tolist(),
        "fold_deg": np.degrees(r.fold_angles_rad).tolist(),
        "min_gap_mm": (r.min_gap_m * 1e3).tolist(),
        "newton_iterations": r.newton_iterations.tolist(),
        "wall_s": r.wall_s,
        "cpu_s": r.cpu_s,
        "linear_solver": r.linear_solver,
    }


def _errors(model: FingerModel, r: FEResult) -> dict[str, float] | None:
    """Max and RMS error over the FE's converged points inside the model's domain."""
    ok = r.converged & (r.pressures_pa > 0) & (r.pressures_pa <= model.domain.max_pressure_pa)
    if not ok.any():
        return None
    mx, rms = angle_errors_pct(model, r.pressures_pa[ok], r.tip_angle_rad[ok], r.locked_folds)
    return {"max_pct": mx, "rms_pct": rms, "n_points": int(ok.sum())}


def _model_deg(model: FingerModel, r: FEResult) -> list[float]:
    """The model's tip angle at the FE's pressures; NaN beyond the model's domain (a
    candidate geometry at the paper's alpha can end below 130 kPa)."""
    top = model.domain.max_pressure_pa
    return [math.degrees(model.angle(q, r.locked_folds)) if q <= top else math.nan
            for q in r.pressures_pa]  # fmt: skip


def fold_weights_from_fe(finest: list[FEResult]) -> dict[str, Any] | None:
    """The FoldWeights variant's weights, read off the finest FE curves.

    ``end``: the fold beside the tip block over the interior folds' median (folds 3 to
    n-2, away from both ends) of the free finger; ``after_lock``: the first free fold of
    the most-locked curve over the free interior median at the same pressure. Each is the
    median over the converged pressures. None without a free curve.
    """
    free = next((r for r in finest if r.locked_folds == 0), None)
    if free is None or free.geometry.n_folds < 5:
        return None
    ok = free.converged & (free.pressures_pa > 0)
    f = free.fold_angles_rad[ok]
    interior = np.median(f[:, 2:-2], axis=1)
    out: dict[str, Any] = {"end": float(np.median(f[:, -1] / interior)), "after_lock": 1.0}
    locked = [r for r in finest if 0 < r.locked_folds < r.geometry.n_folds - 1]
    if locked:
        r = max(locked, key=lambda x: x.locked_folds)
        both = ok & r.converged
        ratio = r.fold_angles_rad[both, r.locked_folds] / np.median(
            free.fold_angles_rad[both, 2:-2], axis=1
        )
        out["after_lock"] = float(np.median(ratio))
        out["after_lock_from_locked_folds"] = r.locked_folds
    out["pressure_kpa"] = (free.pressures_pa[ok] / 1e3).tolist()
    return out


def _fit_all(
    geometry: FingerGeometry, finest: list[FEResult], weights: FoldWeights
) -> tuple[Any, str | None]:
    p, th, lk = [], [], []
    for r in finest:
        ok = r.converged & (r.pressures_pa > 0)
        p += r.pressures_pa[ok].tolist()
        th += r.tip_angle_rad[ok].tolist()
        lk += [r.locked_folds] * int(ok.sum())
    try:
        fit = calibrate(
            np.array(p), np.array(th), np.array(lk), geometry=geometry, fold_weights=weights
        )
    except ValueError as exc:
        return None, str(exc)
    return fit, None


def compare(geometry: FingerGeometry, finest: list[FEResult]) -> dict[str, Any]:
    """Model at the geometry's alpha, FE-calibrated, and the fold-weights variant, against FE.

    The variant (``FoldWeights``, weights read off the FE) is calibrated to the same FE
    points through the same API, so its errors compare with the uniform fit's.
    """
    paper = FingerModel(geometry)
    out: dict[str, Any] = {"alpha_paper": geometry.alpha}
    fit, err = _fit_all(geometry, finest, UNIFORM_FOLDS)
    if err:
        out["calibration_error"] = err
    w = fold_weights_from_fe(finest)
    out["fold_weights"] = w
    wfit = None
    if w is not None:
        weights = FoldWeights(end=w["end"], after_lock=w["after_lock"])
        wfit, err = _fit_all(geometry, finest, weights)
        if err:
            out["weighted_calibration_error"] = err
    rows = []
    for r in finest:
        row: dict[str, Any] = {"locked_folds": r.locked_folds}
        row["model_paper_deg"] = _model_deg(paper, r)
        row["errors_paper"] = _errors(paper, r)
        if fit is not None:
            m = fit.model()
            row["model_fit_deg"] = _model_deg(m, r)
            row["errors_fit"] = _errors(m, r)
        if wfit is not None:
            m = wfit.model()
            row["model_weighted_fit_deg"] = _model_deg(m, r)
            row["errors_weighted_fit"] = _errors(m, r)
        rows.append(row)
    out["curves"] = rows
    for key, f in (("fit", fit), ("weighted_fit", wfit)):
        if f is not None:
            out[key] = {"fitted": f.fitted, "max_pct": f.max_error_pct, "rms_pct": f.rms_error_pct}
    return out


def distribution(r: FEResult) -> dict[str, Any] | None:
    """Each free fold's share of the bend at the highest converged pressure, and uniform."""
    idx = np.flatnonzero(r.converged & (r.pressures_pa > 0))
    if not idx.size:
        return None
    i = int(idx[-1])
    folds = r.fold_angles_rad[i]
    n_free = r.geometry.n_folds - r.locked_folds
    share = folds / folds.sum()
    return {
        "locked_folds": r.locked_folds,
        "pressure_kpa": r.pressures_pa[i] / 1e3,
        "share": share.tolist(),
        "uniform_share": 1.0 / n_free,
        "locked_max_abs_deg": float(np.degrees(np.abs(folds[: r.locked_folds])).max())
        if r.locked_folds
        else 0.0,
    }


def convergence(
    by_level: dict[str, dict[int, FEResult]], levels: tuple[str, ...]
) -> dict[str, Any]:
    """Largest relative tip-angle change between consecutive levels, per lock count."""
    out: dict[str, Any] = {"criterion_pct": CONVERGED_PCT, "pairs": []}
    for a, b in itertools.pairwise(levels):
        for k in sorted(set(by_level[a]) & set(by_level[b])):
            ra, rb = by_level[a][k], by_level[b][k]
            both = ra.converged & rb.converged & (ra.pressures_pa > 0)
            tb = np.abs(rb.tip_angle_rad[both])
            rel = np.abs(ra.tip_angle_rad[both] - rb.tip_angle_rad[both]) / tb
            worst = float(100 * rel.max()) if rel.size else math.nan
            out["pairs"].append(
                {
                    "coarse": mesh_of(a).label,
                    "fine": mesh_of(b).label,
                    "coarse_dofs": ra.dofs,
                    "fine_dofs": rb.dofs,
                    "locked_folds": k,
                    "max_change_pct": worst,
                    "up_to_kpa": float(ra.pressures_pa[both].max() / 1e3) if rel.size else None,
                    "converged": bool(rel.size and worst < CONVERGED_PCT),
                    "pressure_kpa": (ra.pressures_pa[both] / 1e3).tolist(),
                    "change_pct": (100 * (ra.tip_angle_rad[both] - rb.tip_angle_rad[both]) / tb)
                    .round(3)
                    .tolist(),
                }
            )
    return out


def low_pressure_check(
    g: FingerGeometry, opts: SolverOptions, by_level: dict[str, dict[int, FEResult]]
) -> list[dict[str, Any]]:
    """LOW_PRESSURE_CHECK's cached curves against every level at the same pressures."""
    label, pressures = LOW_PRESSURE_CHECK
    cache = ResultCache(CACHE)
    rows = []
    for k in CONVERGENCE_LOCKED:
        fine = cache.get(case_key(SweepCase(g, pressures, k, mesh_of(label), opts)))
        if fine is None or not fine.ok:
            continue
        for curves in by_level.values():
            r = curves.get(k)
            if r is None or not all(np.isclose(r.pressures_pa, q).any() for q in pressures):
                continue
            idx = [int(np.flatnonzero(np.isclose(r.pressures_pa, q))[0]) for q in pressures]
            coarse = r.tip_angle_rad[idx]
            rows.append(
                {
                    "locked_folds": k,
                    "coarse": r.mesh.label,
                    "fine": fine.mesh.label,
                    "fine_dofs": fine.dofs,
                    "fine_cpu_s": fine.cpu_s,
                    "pressure_kpa": [q / 1e3 for q in pressures],
                    "fine_tip_deg": np.degrees(fine.tip_angle_rad).tolist(),
                    "change_pct": (100 * (coarse - fine.tip_angle_rad) / fine.tip_angle_rad)
                    .round(3)
                    .tolist(),
                }
            )
    return rows


def solver_timing(cases: tuple[tuple[int, str], ...]) -> list[dict[str, Any]]:
    """CPU (all threads) and wall time of one factorise-and-solve of the rest tangent.

    The baseline is SciPy's SuperLU (always there), timed in the same run as MKL PARDISO
    (``pypardiso``, the optional extra ``make bench`` installs); without pypardiso the
    row says so. Each is the best of two solves (of the matrix scaled by 1 + 1e-9, so
    that no solver reuses a factorisation). CPU time counts every thread; on a loaded
    machine the wall time is the one that misleads.
    """
    from vel_gripper_fe.mesh import finger_mesh  # noqa: PLC0415
    from vel_gripper_fe.solve import _Problem, linear_solver  # noqa: PLC0415
    from vel_gripper_model import NINJAFLEX  # noqa: PLC0415

    rows = []
    for n, label in cases:
        fm = finger_mesh(replace(FingerGeometry(), n_folds=n), mesh_of(label))
        prob = _Problem(fm, 0, NINJAFLEX, SolverOptions())
        mat = prob.solid.assemble.matrix().tocsr()
        kk = mat[prob.dof1][:, prob.dof1].tocsr()
        rhs = np.ones(kk.shape[0])
        row: dict[str, Any] = {"n_folds": n, "mesh": mesh_of(label).label, "free_dofs": kk.shape[0]}
        for name in ("superlu", "pardiso"):
            try:
                used, solve = linear_solver(name)
            except ValueError as exc:
                row[f"{name}_cpu_s"] = None
                row[f"{name}_note"] = str(exc)
                continue
            best, best_wall = math.inf, math.inf
            for trial in range(2):
                # a new matrix each time: pypardiso reuses the factors of an identical one
                mat_t = kk.copy()
                mat_t.data *= 1.0 + 1e-9 * (trial + 1)
                c0, t0 = time.process_time(), time.perf_counter()
                x = solve(mat_t, rhs)
                best = min(best, time.process_time() - c0)
                best_wall = min(best_wall, time.perf_counter() - t0)
            row[f"{used}_cpu_s"] = best
            row[f"{used}_wall_s"] = best_wall
            row[f"{used}_residual"] = float(np.linalg.norm(mat_t @ x - rhs) / np.linalg.norm(rhs))
        if row.get("superlu_cpu_s") and row.get("pardiso_cpu_s"):
            row["speedup"] = row["superlu_cpu_s"] / row["pardiso_cpu_s"]
        rows.append(row)
    return rows


def figure(report: dict[str, Any]) -> Any:
    fig, ax = plt.subplots(2, 3, figsize=(17, 9))
    colors = {
        k: c
        for k, c in zip(sorted({c["locked_folds"] for c in report["fe"]}), "bgrcmk", strict=False)
    }
    for c in report["fe"]:
        fine = c["finest"]
        ax[0, 0].plot(
            c["pressure_kpa"],
            c["tip_deg"],
            "-o" if fine else ":",
            ms=3,
            color=colors[c["locked_folds"]],
            label=f"FE {c['mesh']}, {c['locked_folds']} locked",
        )
        if fine:
            ax[1, 0].plot(
                c["pressure_kpa"],
                np.nanmin(np.array(c["min_gap_mm"], dtype=float), axis=1),
                "-o",
                ms=3,
                color=colors[c["locked_folds"]],
                label=f"{c['locked_folds']} locked",
            )
    p = report["fe"][0]["pressure_kpa"]
    for row in report["model"]["curves"]:
        col = colors[row["locked_folds"]]
        ax[0, 0].plot(p, row["model_paper_deg"], "--", color=col, alpha=0.6)
        if "model_fit_deg" in row:
            ax[0, 0].plot(p, row["model_fit_deg"], "-.", color=col, alpha=0.6)
        if "model_weighted_fit_deg" in row:
            ax[0, 0].plot(p, row["model_weighted_fit_deg"], "-", lw=3, color=col, alpha=0.3)
    ax[0, 0].set(
        xlabel="pressure (kPa)",
        ylabel="tip angle (deg)",
        title="FE (o finest, : coarser), model a=1.75 (--), fitted (-.), fold-weights fit (wide)",
    )
    ax[0, 0].legend(fontsize=7)
    for d in report["distribution"]:
        if d is not None:
            ax[0, 1].plot(
                range(1, len(d["share"]) + 1),
                d["share"],
                "-o",
                color=colors[d["locked_folds"]],
                label=f"{d['locked_folds']} locked at {d['pressure_kpa']:.0f} kPa "
                f"(uniform {d['uniform_share']:.3f})",
            )
    ax[0, 1].set(
        xlabel="fold (base to tip)",
        ylabel="share of the tip angle",
        title="per-fold distribution (finest)",
    )
    ax[0, 1].legend(fontsize=7)
    ax[1, 0].set(
        xlabel="pressure (kPa)", ylabel="smallest fold-wall gap (mm)", title="wall closure (finest)"
    )
    ax[1, 0].legend(fontsize=7)
    fine_by_lock = {c["locked_folds"]: c for c in report["fe"] if c["finest"]}
    for c in report["fe"]:
        ref = fine_by_lock[c["locked_folds"]]
        a, b = np.array(c["tip_deg"], dtype=float), np.array(ref["tip_deg"], dtype=float)
        ok = np.isfinite(a) & np.isfinite(b) & (b > 0)
        if ok.any() and c is not ref:
            err = 100 * np.max(np.abs(a[ok] - b[ok]) / b[ok])
            ax[1, 1].loglog(c["cpu_s"], err, "o", color=colors[c["locked_folds"]])
            ax[1, 1].annotate(c["mesh"], (c["cpu_s"], err), fontsize=7)
    ax[1, 1].set(
        xlabel="FE CPU time per curve (s)",
        ylabel="max change against the finest level (%)",
        title="FE time against FE error",
    )
    _convergence_and_errors(ax, report, colors, p)
    fig.tight_layout()
    return fig


def _convergence_and_errors(
    ax: Any, report: dict[str, Any], colors: dict[int, str], p: list[float]
) -> None:
    """The right-hand panels: level-to-level change, and the models' errors against FE."""
    for pair in report["convergence"]["pairs"]:
        ax[0, 2].plot(
            pair["pressure_kpa"],
            pair["change_pct"],
            "-o",
            ms=3,
            color=colors[pair["locked_folds"]],
            label=f"{pair['coarse']} vs {pair['fine']}, {pair['locked_folds']} locked",
        )
    ax[0, 2].axhspan(-CONVERGED_PCT, CONVERGED_PCT, color="0.9")
    ax[0, 2].set(
        xlabel="pressure (kPa)",
        ylabel="tip angle, coarse against fine (%)",
        title=f"mesh convergence (grey: within {CONVERGED_PCT:g} %)",
    )
    ax[0, 2].legend(fontsize=7)
    fe_by_lock = {c["locked_folds"]: c for c in report["fe"] if c["finest"]}
    for row in report["model"]["curves"]:
        fe = np.array(fe_by_lock[row["locked_folds"]]["tip_deg"], dtype=float)
        for key, style in (
            ("model_paper_deg", "--"),
            ("model_fit_deg", "-."),
            ("model_weighted_fit_deg", "-"),
        ):
            if key in row:
                err = 100 * (np.array(row[key]) - fe) / fe
                ax[1, 2].plot(p, err, style, color=colors[row["locked_folds"]])
    ax[1, 2].axhline(0.0, color="k", lw=0.5)
    ax[1, 2].set(
        xlabel="pressure (kPa)",
        ylabel="model against finest FE (%)",
        title="errors: alpha 1.75 (--), fitted (-.), fold-weights fit (-)",
    )


def reference(args: argparse.Namespace) -> None:
    g = replace(FingerGeometry(), n_folds=2)
    cases = [SweepCase(g, (CI_PRESSURE_PA,), 0, mesh_of(m)) for m in (CI_MESH, FINE_MESH)]
    ci, fine = run_sweep(cases, cache_dir=CACHE, progress=not args.quiet).results
    doc = {
        "note": "produced by `python benchmarks/fe.py --reference` (vel_gripper_fe.solve_bending, "
        "default SolverOptions): the default FingerGeometry with n_folds = 2, no lock, 20 kPa; "
        "'fine' is the reference answer, 'ci' the CI mesh's own answer for regression",
        "ci": {
            "element_size_m": ci.mesh.element_size_m,
            "wall_elements": ci.mesh.wall_elements,
            "pressure_pa": CI_PRESSURE_PA,
            "dofs": ci.dofs,
            "tip_angle_deg": math.degrees(float(ci.check().tip_angle_rad[0])),
        },
        "fine": {
            "mesh": fine.mesh.label,
            "dofs": fine.dofs,
            "pressure_pa": CI_PRESSURE_PA,
            "tip_angle_deg": math.degrees(float(fine.check().tip_angle_rad[0])),
            "fold_angles_deg": np.degrees(fine.fold_angles_rad[0]).tolist(),
            "wall_s": fine.wall_s,
            "cpu_s": fine.cpu_s,
            "linear_solver": fine.linear_solver,
        },
    }
    REFERENCE.write_text(json.dumps(doc, indent=1) + "\n")
    print(json.dumps(doc, indent=1))


def _cases(args: argparse.Namespace, g: FingerGeometry) -> tuple[list[SweepCase], tuple[str, ...]]:
    """The sweep's cases: every level for CONVERGENCE_LOCKED, TABLE_LEVEL for the rest."""
    levels = (
        tuple(args.levels.split(",")) if args.levels else (QUICK_LEVELS if args.quick else LEVELS)
    )
    locked = (
        tuple(int(k) for k in args.locked.split(","))
        if args.locked
        else (QUICK_LOCKED if args.quick else LOCKED)
    )
    pressures = QUICK_PRESSURES_PA if args.quick else PRESSURES_PA
    if args.pressures_kpa:
        pressures = tuple(float(p) * 1e3 for p in args.pressures_kpa.split(","))
    opts = SolverOptions(MAX_STEP_PA if args.max_step_kpa is None else args.max_step_kpa * 1e3)
    every_level = set(locked) if args.quick else set(CONVERGENCE_LOCKED)
    table = args.table_level or (TABLE_LEVEL if TABLE_LEVEL in levels else levels[-1])
    cases = [
        SweepCase(g, pressures, k, mesh_of(m), opts)
        for m in levels
        for k in locked
        if k in every_level or m == table
    ]
    return cases, levels


def main() -> None:
    ap = argument_parser(__doc__)
    ap.add_argument("--levels", default=None, help="comma-separated mesh levels, coarse to fine")
    ap.add_argument("--locked", default=None, help="comma-separated lock counts")
    ap.add_argument("--pressures-kpa", default=None, help="comma-separated kPa")
    ap.add_argument("--max-step-kpa", type=float, default=None, help="largest load increment")
    ap.add_argument("--table-level", default=None, help=f"level of the other locks ({TABLE_LEVEL})")
    ap.add_argument("--workers", type=int, default=1, help="LocalCluster workers (one core each)")
    ap.add_argument("--reference", action="store_true", help="write the CI test's stored answer")
    ap.add_argument("--only-cached", action="store_true", help="report only the cached solves")
    ap.add_argument("--quiet", action="store_true")
    args = parse_args(ap)
    if args.reference:
        reference(args)
        return
    g = replace(FingerGeometry(), n_folds=2) if args.quick else FingerGeometry()
    cases, levels = _cases(args, g)
    locked = sorted({c.locked_folds for c in cases})
    not_run = []
    if args.only_cached:
        cache = ResultCache(CACHE)
        not_run = [(c.mesh.label, c.locked_folds) for c in cases if cache.get(case_key(c)) is None]
        cases = [c for c in cases if (c.mesh.label, c.locked_folds) not in not_run]
    sweep = run_sweep(cases, cache_dir=CACHE, n_workers=args.workers, progress=not args.quiet)
    by_level: dict[str, dict[int, FEResult]] = {m: {} for m in levels}
    for c, r in zip(cases, sweep.results, strict=True):
        by_level[next(m for m in levels if mesh_of(m) == c.mesh)][c.locked_folds] = r
    finest = [
        next(by_level[m][k] for m in reversed(levels) if k in by_level[m])
        for k in locked
        if any(k in by_level[m] for m in levels)
    ]
    report = {
        "geometry": asdict(g),
        "geometry_note": "the model's default FingerGeometry: a PLACEHOLDER "
        "(the paper prints no dimensions)",
        "levels": [mesh_of(m).label for m in levels],
        "locked": list(locked),
        "solver_options": asdict(cases[0].options) if cases else None,
        "fe": [
            {**_curve(r), "finest": any(r is f for f in finest)}
            for m in levels
            for r in by_level[m].values()
        ],
        "not_run": [{"mesh": m, "locked_folds": k} for m, k in not_run],
        "model": compare(g, finest),
        "distribution": [distribution(r) for r in finest],
        "convergence": convergence(by_level, levels),
        "low_pressure_check": []
        if args.quick or not cases
        else low_pressure_check(g, cases[0].options, by_level),
        "linear_solvers": solver_timing(
            QUICK_SOLVER_TIMING_CASES if args.quick else SOLVER_TIMING_CASES
        ),
        "sweep": {
            "computed": sweep.computed,
            "cached": sweep.cached,
            "wall_s": sweep.wall_s,
            "client_max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        },
    }
    path = write_results("fe", report, figure(report), args.out, quick=args.quick)
    print(f"wrote {path}")
    for pair in report["convergence"]["pairs"]:
        print({k: v for k, v in pair.items() if k not in ("pressure_kpa",)})
    for row in report["model"]["curves"]:
        print(row["locked_folds"], "paper", row["errors_paper"], "fit", row.get("errors_fit"))
    for row in report["linear_solvers"]:
        print(row)


if __name__ == "__main__":
    main()
