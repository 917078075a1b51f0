"""Tet10 meshes refined at the re-entrant edges against the hex20 grid (issue 27, item 2).

Run with ``nice -n 10 .venv/bin/python benchmarks/fe_tet.py [--cases NAME,...] [--quick]``.
Writes ``fe_tet.json`` and ``fe_tet.png`` to ``benchmarks/results/``. Every case is one FE
curve (tip angle at each pressure, DOFs, Newton iterations, CPU time of this process),
solved one at a time and kept in ``out/fe-tet-cache/<case>.json``, so a rerun solves only
the cases not yet there (``--cases`` picks which to solve; the report uses every cached one).

The hex20 levels (h3w2 free and 1 locked, h2w2, h2w3, h1w3) are solved in the same run, on
the same code path; the README's hex series (its point measure) is kept for the figure.
Besides ``measure.py``'s tip angle (the best-fit rotation of the tip block's mesh points,
which a locally refined mesh weights toward its refined edges) every case records the tip
block's volume-weighted rotation (quadrature points weighted by their volume) at every
pressure, a measure no mesh density biases. Solved cases are never re-solved: delete a
cache file to redo one.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from _common import ROOT, argument_parser, parse_args, write_results
from scipy.optimize import brentq

from vel_gripper_fe.measure import block_rotations_rad, gaps_m
from vel_gripper_fe.mesh import FingerMesh, MeshOptions, finger_mesh
from vel_gripper_fe.solve import (
    STEP_GROWTH,
    SolverOptions,
    _increment,
    _Problem,
)
from vel_gripper_fe.tetmesh import TetMeshOptions, finger_tet_mesh
from vel_gripper_model import NINJAFLEX, FingerGeometry

CACHE = ROOT / "out" / "fe-tet-cache"
PRESSURES_PA = (20e3, 50e3)
#: (name, n_folds, mesh, locked folds, pressures); tet levels scale far and edge size together.
TET_LEVELS = {
    "T1": TetMeshOptions(4e-3, 1.5e-3, 0.5),
    "T2": TetMeshOptions(3e-3, 1.0e-3, 0.5),
    "T3": TetMeshOptions(2e-3, 0.6e-3, 0.5),
    "T4": TetMeshOptions(1.5e-3, 0.4e-3, 0.5),
}
#: One size changed at a time against T3 and T4 (2 folds, 20 kPa, free): which one matters.
SPLIT_LEVELS = {
    "S1": TetMeshOptions(2e-3, 0.4e-3, 0.5),
    "S2": TetMeshOptions(1.5e-3, 0.6e-3, 0.5),
    "S3": TetMeshOptions(1.0e-3, 0.6e-3, 0.5),
    "S4": TetMeshOptions(1.0e-3, 1.0e-3, 0.5),
    # Faster growth: fewer DOFs at the same edge size.
    "G1": TetMeshOptions(3e-3, 0.4e-3, 1.0),
    "G2": TetMeshOptions(3e-3, 0.3e-3, 1.0),
}
#: The finest tet level (2 folds, 20 kPa only: 127k DOFs).
FINEST_TET = TetMeshOptions(2e-3, 0.3e-3, 0.5)
HEX_BASELINE = MeshOptions(3e-3, 2)
#: Finer hex levels solved here for the volume-weighted measure (the README has the other).
HEX_FINER = {
    "h2w2": MeshOptions(2e-3, 2),
    "h2w3": MeshOptions(2e-3, 3),
    "h1w3": MeshOptions(1e-3, 3),
}
#: The FE README's hex20 series, 2 folds, 20 kPa, free (measured 2026-12-25): (DOFs, deg).
HEX_SERIES_README = {
    "h3w2": (16119, 7.325),
    "h2w2": (25593, 7.095),
    "h2w3": (46707, 6.909),
    "h1w3": (100059, 6.688),
}
QUICK_CASES = {"q-T": (1, TetMeshOptions(6e-3, 3e-3, 1.0), 0, (10e3,))}


def _cases() -> dict[str, tuple[int, MeshOptions | TetMeshOptions, int, tuple[float, ...]]]:
    out: dict[str, tuple[int, MeshOptions | TetMeshOptions, int, tuple[float, ...]]] = {}
    out["n2-hex-h3w2-L0"] = (2, HEX_BASELINE, 0, PRESSURES_PA)
    out["n2-hex-h3w2-L1"] = (2, HEX_BASELINE, 1, PRESSURES_PA)
    for label in ("h2w2", "h2w3"):
        out[f"n2-hex-{label}-L0"] = (2, HEX_FINER[label], 0, PRESSURES_PA)
    for name, o in TET_LEVELS.items():
        for locked in (0, 1):
            out[f"n2-{name}-L{locked}"] = (2, o, locked, PRESSURES_PA)
    for name, o in SPLIT_LEVELS.items():
        out[f"n2-{name}-L0"] = (2, o, 0, PRESSURES_PA[:1])
    out["n2-T5-L0"] = (2, FINEST_TET, 0, PRESSURES_PA[:1])
    out["n2-hex-h1w3-L0"] = (2, HEX_FINER["h1w3"], 0, PRESSURES_PA[:1])
    out["n10-T1-L0"] = (10, TET_LEVELS["T1"], 0, PRESSURES_PA)
    out["n10-G2-L0"] = (10, SPLIT_LEVELS["G2"], 0, PRESSURES_PA[:1])
    return out


def _kabsch_rad(ref: np.ndarray, cur: np.ndarray, w: np.ndarray) -> float:
    """Weighted best-fit rotation (model sense, rad) of (x, y) clouds."""
    a = ref[:, :2] - np.average(ref[:, :2], axis=0, weights=w)
    b = cur[:, :2] - np.average(cur[:, :2], axis=0, weights=w)
    h = (a * w[:, None]).T @ b
    return -float(np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1]))


def volume_weighted_tip_rad(prob: _Problem, fm: FingerMesh) -> float:
    """The tip block's rotation from its quadrature points, weighted by their volume."""
    region = prob.field[0].region
    x0 = fm.points_mm[fm.cells]
    x1 = x0 + prob.displacement_mm[fm.cells]
    ref = np.einsum("aqc,cai->qci", region.h, x0).reshape(-1, 3)
    cur = np.einsum("aqc,cai->qci", region.h, x1).reshape(-1, 3)
    dv = np.asarray(region.dV).reshape(-1)
    x_lo, x_hi = fm.points_mm[fm.blocks[-1], 0].min(), fm.points_mm[fm.blocks[-1], 0].max()
    keep = (ref[:, 0] > x_lo) & (ref[:, 0] < x_hi)
    return _kabsch_rad(ref[keep], cur[keep], dv[keep])


def solve_case(
    n: int, mesh: MeshOptions | TetMeshOptions, locked: int, p: tuple[float, ...]
) -> dict[str, Any]:
    """One curve on solve.py's own increments (``_increment``: Newton, step cuts), with
    both tip measures at every pressure."""
    g = replace(FingerGeometry(), n_folds=n)
    t0, c0 = time.perf_counter(), time.process_time()
    fm = finger_tet_mesh(g, mesh) if isinstance(mesh, TetMeshOptions) else finger_mesh(g, mesh)
    opts = SolverOptions()  # 10 kPa increments, as the README's hex series
    prob = _Problem(fm, locked, NINJAFLEX, opts)
    tip, tip_vol, its, gaps, status = [], [], [], [], "complete"
    p_done, step = 0.0, opts.max_step_pa
    for target in p:
        its0 = prob.iterations
        while p_done < target and status == "complete":
            dp = _increment(prob, p_done, min(step, target - p_done), opts)
            if dp is None:
                status = f"not converged above {p_done:g} Pa"
                break
            p_done += dp
            step = min(opts.max_step_pa, dp * STEP_GROWTH)
            rot = block_rotations_rad(fm, prob.displacement_mm)
            if np.min(gaps_m(fm, prob.displacement_mm, rot)) <= 0.0:  # as solve.py: stop
                status = f"contact at or below {p_done:g} Pa"
        if status != "complete":
            break
        its.append(prob.iterations - its0)
        tip.append(math.degrees(rot[-1]))
        tip_vol.append(math.degrees(volume_weighted_tip_rad(prob, fm)))
        gaps.append(float(np.min(gaps_m(fm, prob.displacement_mm, rot))) * 1e3)
    return {
        "n_folds": n,
        "mesh_kind": type(mesh).__name__,
        "mesh": asdict(mesh),
        "label": mesh.label,
        "locked": locked,
        "pressures_pa": list(p),
        "tip_angle_deg": tip,
        "volume_weighted_tip_deg": tip_vol,
        "newton_iterations": its,
        "min_gap_mm": gaps,
        "status": status,
        "dofs": fm.dofs,
        "cells": len(fm.cells),
        "cpu_s": time.process_time() - c0,
        "wall_s": time.perf_counter() - t0,
        "linear_solver": prob.solver_name,
        "date_utc": time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
        "loadavg_1min": float(Path("/proc/loadavg").read_text().split()[0]),
    }


def richardson(dofs: list[int], f: list[float]) -> dict[str, float]:
    """Observed order p and extrapolated value of f = f_inf + C h^p through three levels,
    h = DOFs^(-1/3) (the levels' ratios need not be equal); NaN if not monotonic."""
    h = [d ** (-1.0 / 3.0) for d in dofs]
    d1, d2 = f[0] - f[1], f[1] - f[2]
    if d1 * d2 <= 0:
        return {"order": math.nan, "extrapolated": math.nan}

    def gap(p: float) -> float:
        return (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - d1 / d2

    try:
        order = float(brentq(gap, 0.05, 12.0))
    except ValueError:
        return {"order": math.nan, "extrapolated": math.nan}
    c = d2 / (h[1] ** order - h[2] ** order)
    return {"order": order, "extrapolated": f[2] - c * h[2] ** order}


def _summary(results: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Per series (mesh kind, lock, measure, pressure): levels by DOFs and Richardson."""
    out: dict[str, Any] = {}
    for kind, prefix in (("tet", "n2-T"), ("hex", "n2-hex-")):
        for locked in (0, 1):
            rs = sorted(
                (r for k, r in results.items() if k.startswith(prefix) and r["locked"] == locked),
                key=lambda r: r["dofs"],
            )
            for measure in ("tip_angle_deg", "volume_weighted_tip_deg"):
                for i, p in enumerate(PRESSURES_PA):
                    pts = [(r["dofs"], r[measure][i]) for r in rs if len(r[measure]) > i]
                    if not pts:
                        continue
                    row: dict[str, Any] = {"levels": pts}
                    if len(pts) >= 3:
                        row["richardson_finest_three"] = richardson(
                            [d for d, _ in pts[-3:]], [v for _, v in pts[-3:]]
                        )
                    out[f"{kind}-L{locked}-{measure}-{p / 1e3:g}kPa"] = row
    return out


def _figure(results: dict[str, dict[str, Any]]) -> Any:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, locked in zip(axes, (0, 1), strict=True):
        if locked == 0:
            dofs, deg = zip(*HEX_SERIES_README.values(), strict=True)
            ax.semilogx(dofs, deg, "s:", color="C0", alpha=0.5, label="hex20, points (README)")
        for n, (kind, prefix) in enumerate((("hex20", "n2-hex-"), ("tet10", "n2-T"))):
            for measure, style, what in (
                ("tip_angle_deg", "-", "points"),
                ("volume_weighted_tip_deg", "--", "volume"),
            ):
                pts = sorted(
                    (r["dofs"], r[measure][0])
                    for k, r in results.items()
                    if k.startswith(prefix) and r["locked"] == locked and r[measure]
                )
                if pts:
                    ax.semilogx(
                        *zip(*pts, strict=True), "o" + style, color=f"C{n}", label=f"{kind}, {what}"
                    )
        ax.set_xlabel("DOFs")
        ax.set_ylabel("tip angle at 20 kPa (deg)")
        ax.set_title(f"2 folds, {locked} locked")
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # the quick case has no 2-fold series
            ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def main() -> None:
    parser: argparse.ArgumentParser = argument_parser(__doc__)
    parser.add_argument("--cases", default="", help="comma-separated case names to solve")
    args = parse_args(parser)
    cases = QUICK_CASES if args.quick else _cases()
    cache = CACHE / ("quick" if args.quick else "")
    cache.mkdir(parents=True, exist_ok=True)
    wanted = [c for c in args.cases.split(",") if c] or list(cases)
    for name in wanted:
        path = cache / f"{name}.json"
        if not path.exists():
            path.write_text(json.dumps(solve_case(*cases[name]), indent=2) + "\n")
            print(name, "done", flush=True)
    results = {
        n: json.loads((cache / f"{n}.json").read_text())
        for n in cases
        if (cache / f"{n}.json").exists()
    }
    report = {
        "results": results,
        "summary": _summary(results),
        "hex_series_readme": HEX_SERIES_README,
    }
    write_results("fe_tet", report, _figure(results), args.out, quick=args.quick)


if __name__ == "__main__":
    main()
