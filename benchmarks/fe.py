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
from dataclasses import asdict, replace
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from _common import ROOT, argument_parser, parse_args, write_results

from vel_gripper_fe.mesh import MeshOptions
from vel_gripper_fe.solve import FEResult, SolverOptions
from vel_gripper_fe.sweep import ResultCache, SweepCase, case_key, run_sweep
from vel_gripper_model import FingerGeometry, FingerModel
from vel_gripper_model.calibration import angle_errors_pct, calibrate

PRESSURES_PA = tuple(float(p) * 1e3 for p in range(10, 131, 10))
LOCKED = (0, 3, 7)
#: Mesh levels as "h<mm>w<walls>", coarse to fine (README: what each costs).
LEVELS = ("h3w1", "h3w2")
QUICK_PRESSURES_PA = (10e3, 20e3)
QUICK_LOCKED = (0, 1)
QUICK_LEVELS = ("h4w1", "h3w1")
CONVERGED_PCT = 2.0
CACHE = ROOT / "out" / "fe-cache"
REFERENCE = ROOT / "tests" / "physics" / "data" / "fe_two_fold_reference.json"
#: The CI-sized case and its fine answer (tests/physics/test_fe_solve.py).
CI_MESH, FINE_MESH, CI_PRESSURE_PA = "h3w2", "h1w3", 20e3


def mesh_of(label: str) -> MeshOptions:
    h, w = label[1:].split("w")
    return MeshOptions(float(h) * 1e-3, int(w))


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
    ok = r.converged & (r.pressures_pa > 0)
    if not ok.any():
        return None
    mx, rms = angle_errors_pct(model, r.pressures_pa[ok], r.tip_angle_rad[ok], r.locked_folds)
    return {"max_pct": mx, "rms_pct": rms, "n_points": int(ok.sum())}


def compare(geometry: FingerGeometry, finest: list[FEResult]) -> dict[str, Any]:
    """Model at the geometry's alpha and the FE-calibrated model against the finest FE."""
    paper = FingerModel(geometry)
    p, th, lk = [], [], []
    for r in finest:
        ok = r.converged & (r.pressures_pa > 0)
        p += r.pressures_pa[ok].tolist()
        th += r.tip_angle_rad[ok].tolist()
        lk += [r.locked_folds] * int(ok.sum())
    out: dict[str, Any] = {"alpha_paper": geometry.alpha}
    try:
        fit = calibrate(np.array(p), np.array(th), np.array(lk), geometry=geometry)
    except ValueError as exc:
        fit = None
        out["calibration_error"] = str(exc)
    rows = []
    for r in finest:
        row: dict[str, Any] = {"locked_folds": r.locked_folds}
        row["model_paper_deg"] = [
            math.degrees(paper.angle(q, r.locked_folds)) for q in r.pressures_pa
        ]
        row["errors_paper"] = _errors(paper, r)
        if fit is not None:
            m = fit.model()
            row["model_fit_deg"] = [
                math.degrees(m.angle(q, r.locked_folds)) for q in r.pressures_pa
            ]
            row["errors_fit"] = _errors(m, r)
        rows.append(row)
    out["curves"] = rows
    if fit is not None:
        out["fit"] = {
            "fitted": fit.fitted,
            "max_pct": fit.max_error_pct,
            "rms_pct": fit.rms_error_pct,
        }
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
                    "locked_folds": k,
                    "max_change_pct": worst,
                    "up_to_kpa": float(ra.pressures_pa[both].max() / 1e3) if rel.size else None,
                    "converged": bool(rel.size and worst < CONVERGED_PCT),
                }
            )
    return out


def figure(report: dict[str, Any]) -> Any:
    fig, ax = plt.subplots(2, 2, figsize=(12, 9))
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
    ax[0, 0].set(
        xlabel="pressure (kPa)",
        ylabel="tip angle (deg)",
        title="FE (o fine, : coarse), model alpha 1.75 (--), FE-calibrated (-.)",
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
    fig.tight_layout()
    return fig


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


def main() -> None:
    ap = argument_parser(__doc__)
    ap.add_argument("--levels", default=None, help="comma-separated mesh levels, coarse to fine")
    ap.add_argument("--locked", default=None, help="comma-separated lock counts")
    ap.add_argument("--pressures-kpa", default=None, help="comma-separated, default 10-130 by 10")
    ap.add_argument("--max-step-kpa", type=float, default=None, help="largest load increment")
    ap.add_argument("--reference", action="store_true", help="write the CI test's stored answer")
    ap.add_argument("--only-cached", action="store_true", help="report only the cached solves")
    ap.add_argument("--quiet", action="store_true")
    args = parse_args(ap)
    if args.reference:
        reference(args)
        return
    g = replace(FingerGeometry(), n_folds=2) if args.quick else FingerGeometry()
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
    opts = SolverOptions() if args.max_step_kpa is None else SolverOptions(args.max_step_kpa * 1e3)
    cases = [SweepCase(g, pressures, k, mesh_of(m), opts) for m in levels for k in locked]
    not_run = []
    if args.only_cached:
        cache = ResultCache(CACHE)
        not_run = [(c.mesh.label, c.locked_folds) for c in cases if cache.get(case_key(c)) is None]
        cases = [c for c in cases if (c.mesh.label, c.locked_folds) not in not_run]
    sweep = run_sweep(cases, cache_dir=CACHE, progress=not args.quiet)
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
        "solver_options": asdict(opts),
        "fe": [
            {**_curve(r), "finest": any(r is f for f in finest)}
            for m in levels
            for r in by_level[m].values()
        ],
        "not_run": [{"mesh": m, "locked_folds": k} for m, k in not_run],
        "model": compare(g, finest),
        "distribution": [distribution(r) for r in finest],
        "convergence": convergence(by_level, levels),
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
        print(pair)
    for row in report["model"]["curves"]:
        print(row["locked_folds"], "paper", row["errors_paper"], "fit", row.get("errors_fit"))


if __name__ == "__main__":
    main()
