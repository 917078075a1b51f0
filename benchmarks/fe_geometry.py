"""Choosing the placeholder geometry with FE (issue 27, item 4).

Run with ``OMP_NUM_THREADS=1 nice -n 10 .venv/bin/python benchmarks/fe_geometry.py``.
Writes ``fe_candidates.json`` and ``fe_candidates.png`` to ``benchmarks/results/``. Every
solve goes through ``vel_gripper_fe.sweep.run_sweep`` with ``benchmarks/fe.py``'s cache
(``out/fe-cache/``), so a rerun solves nothing. The criterion (``vel_gripper_fe.wrap``,
FE README "Choosing the placeholder geometry"): the free finger's last R + 5 mm turns by at
least (R + 5 mm) / R for the 40 and 80 mm objects, at <= 130 kPa, before any wall contact.

1. screen: every candidate as a 4-fold finger on SCREEN_LEVEL, its fold angles extended to
   10 folds (``wrap.extend_folds``), the pressure at which it meets the criterion; the
   FINER ones again on FINER_LEVEL;
2. final: the FULL_LENGTH runners-up at full length (free); the CHOSEN candidate, full
   length, free, in tip mode (n - 3 locked) and 3 locked on FINAL_LEVELS, the model
   calibrated to those curves (``fe.compare``: uniform and fold-weights), the fold shares,
   and what a convergence study on it would cost (DOFs from the meshes, CPU from the runs);
   SHORT_BLOCKS at full length in tip mode and 3 locked (``locked``: each locked fold's
   largest angle against LOCK_BOUND_DEG).
3. diagnose (``--stage diagnose``, not cached, about 20 CPU-min): why DIAGNOSED stops
   converging, from the tangent's lowest modes along its path (``vel_gripper_fe.stability``);
   writes ``fe_instability.json`` and ``.png``.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict, replace
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from _common import argument_parser, parse_args, write_results
from fe import CACHE, MAX_STEP_PA, PRESSURES_PA, _curve, compare, distribution, mesh_of

from vel_gripper_fe.mesh import finger_mesh
from vel_gripper_fe.solve import FEResult, SolverOptions
from vel_gripper_fe.stability import PathProbe, probe_path
from vel_gripper_fe.sweep import ResultCache, SweepCase, case_key, run_sweep
from vel_gripper_fe.wrap import (
    PAPER_OBJECT_DIAMETERS_M,
    distal_bend_rad,
    extend_folds,
    pressure_reaching,
    required_wrap_rad,
    wrap_arc_m,
)
from vel_gripper_model import FingerGeometry
from vel_gripper_model.geometry import PAPER_TIP_FREE_FOLDS

MAX_PRESSURE_PA = 130e3
SCREEN_FOLDS = 4
SCREEN_LEVEL = "h3w1"
#: The chosen candidate's mesh levels (h3w1 only: on this session's shared machine a free
#: h3w2 curve of the placeholder took 25 CPU-min, README) and lock counts: free, the tip
#: mode (n - 3 locked: the paper's three free folds), and 3 locked.
FINAL_LEVELS = ("h3w1",)
#: Mesh levels whose DOFs are reported for a later convergence study on the chosen one.
STUDY_LEVELS = ("h3w2", "h2w2", "h2w3")
#: Candidates: FingerGeometry fields changed from the placeholder, in mm (n_folds a count,
#: alpha unitless).
#: Walls >= 0.8 mm, t_b >= 1.0 mm, length about 100 mm (README: printable limits).
CANDIDATES: dict[str, dict[str, float]] = {
    "placeholder": {},
    "walls 0.9": {"t_w": 0.9, "t_c": 0.9},
    "h_1 6": {"h_1": 6.0},
    "gap 5": {"a": 5.0, "l_c": 5.0},
    "t_b 1.0": {"t_b": 1.0},
    "gap 5, h_1 6": {"a": 5.0, "l_c": 5.0, "h_1": 6.0},
    "gap 5, h_1 6, t_b 1.0": {"a": 5.0, "l_c": 5.0, "h_1": 6.0, "t_b": 1.0},
    "H_1 25": {"H_1": 25.0},
    # second round, after the first: the gap and the band are what moved the bend
    "gap 5, h_1 5, t_b 1.0": {"a": 5.0, "l_c": 5.0, "h_1": 5.0, "t_b": 1.0},
    "9 folds, gap 6, h_1 6": {"n_folds": 9, "a": 5.0, "l_c": 6.0, "h_1": 6.0},
    "9 folds, gap 6, h_1 6, walls 1.0": {
        "n_folds": 9,
        "a": 5.0,
        "l_c": 6.0,
        "h_1": 6.0,
        "t_w": 1.0,
        "t_c": 1.0,
    },
    # third round (README "Third round"): the hinge's extensible flange is t_c, the walls
    # that bulge across the gap are t_w, so thin t_c alone and keep t_w at 1.2
    "9 folds, gap 6, h_1 6, t_c 0.8": {"n_folds": 9, "a": 5.0, "l_c": 6.0, "h_1": 6.0, "t_c": 0.8},
    # fourth round: the low band of "gap 5, h_1 5, t_b 1.0" (most bend at 100 kPa) with the
    # 6 mm gap's room for the bulge; walls kept at 1.2 (1.0 bifurcates, README)
    "9 folds, gap 6, h_1 5, t_b 1.0": {"n_folds": 9, "a": 5.0, "l_c": 6.0, "h_1": 5.0, "t_b": 1.0},
    # it stops above 93 kPa (fold 3 stalls while the end fold levels off), h_1 6 is smooth
    # to 130: the band between them (t_w 1.4 does not fit: a/2 > 2 t_w at a 5)
    "9 folds, gap 6, h_1 5.5, t_b 1.0": {
        "n_folds": 9,
        "a": 5.0,
        "l_c": 6.0,
        "h_1": 5.5,
        "t_b": 1.0,
    },
    # h_1 5.5 is smooth to 130 kPa at 94 % of the 40 mm row: does 5.25 reach it first?
    "9 folds, gap 6, h_1 5.25, t_b 1.0": {
        "n_folds": 9,
        "a": 5.0,
        "l_c": 6.0,
        "h_1": 5.25,
        "t_b": 1.0,
    },
    # sixth round: its end fold's plateau holds the 40 mm row; the end cap (t_w 1.2 until
    # now) thinned to the printable 0.8 mm (README "Sixth round")
    "9 folds, gap 6, h_1 5.25, t_b 1.0, cap 0.8": {
        "n_folds": 9,
        "a": 5.0,
        "l_c": 6.0,
        "h_1": 5.25,
        "t_b": 1.0,
        "tip_cap_thickness_m": 0.8,
    },
    # 0.8 mm moved the end fold up at 10-50 kPa, not at 130: the value between
    "9 folds, gap 6, h_1 5.25, t_b 1.0, cap 1.0": {
        "n_folds": 9,
        "a": 5.0,
        "l_c": 6.0,
        "h_1": 5.25,
        "t_b": 1.0,
        "tip_cap_thickness_m": 1.0,
    },
    # seventh round: shorter blocks put more hinges in the last 25 mm; a/2 > 2 t_w forces a
    # thinner t_w (t_c, the hinge's flange, stays 1.2); alpha (unitless, read only by the
    # energy model's eq. 2, not the mesh) is raised so FingerGeometry accepts a < 5 (README)
    "10 folds, a 4, gap 6, h_1 5.25, t_b 1.0, t_w 0.9": {
        "n_folds": 10,
        "a": 4.0,
        "l_c": 6.0,
        "h_1": 5.25,
        "t_b": 1.0,
        "t_w": 0.9,
        "alpha": 2.68,
    },
    "10 folds, a 3.5, gap 6, h_1 5.25, t_b 1.0, t_w 0.8": {
        "n_folds": 10,
        "a": 3.5,
        "l_c": 6.0,
        "h_1": 5.25,
        "t_b": 1.0,
        "t_w": 0.8,
        "alpha": 3.3,
    },
    # the control: t_w 0.9 alone, at the fourth round's a 5
    "9 folds, gap 6, h_1 5.25, t_b 1.0, t_w 0.9": {
        "n_folds": 9,
        "a": 5.0,
        "l_c": 6.0,
        "h_1": 5.25,
        "t_b": 1.0,
        "t_w": 0.9,
    },
}
#: CANDIDATES fields that are not lengths in mm.
UNSCALED = {"n_folds": int, "alpha": float}
#: Where the screen's best stopped (README: Newton failed above 64.1 kPa at full length),
#: probed on the 4-fold screen finger (which passed) and at full length: the pressures of
#: the probe (kPa), finer across the 50-70 kPa kink.
DIAGNOSED = "9 folds, gap 6, h_1 6, walls 1.0"
PROBE_KPA = (10, 20, 30, 40, 50, 55, 60, 62, 64, 66, 70, 80, 100)
#: The screen's smooth runners-up, checked at full length (free, SCREEN_LEVEL); the fifth
#: round adds the fourth's best, the seventh its a 4 (the first to meet both rows).
SHORT_BLOCKS = "10 folds, a 4, gap 6, h_1 5.25, t_b 1.0, t_w 0.9"
FULL_LENGTH = (
    "9 folds, gap 6, h_1 6",
    "gap 5, h_1 6",
    "9 folds, gap 6, h_1 5.25, t_b 1.0",
    SHORT_BLOCKS,
)
#: A locked fold stays below this (README "The tendon lock"; test_fe_solve.py's bound).
LOCK_BOUND_DEG = 0.5
#: The screen's best, screened again on a finer mesh (h3w1 is 6-12 % too flexible, README):
#: does its share of the 40 mm row survive the refinement?
FINER_LEVEL = "h3w2"
FINER = ("9 folds, gap 6, h_1 5.25, t_b 1.0", SHORT_BLOCKS)
#: The screen's choice (README: the best 40 mm wrap without contact up to 130 kPa).
CHOSEN: str | None = "9 folds, gap 6, h_1 6, walls 1.0"


def geometry_of(name: str, n_folds: int | None = None) -> FingerGeometry:
    changes: dict[str, Any] = {
        k: UNSCALED[k](v) if k in UNSCALED else v * 1e-3 for k, v in CANDIDATES[name].items()
    }
    g = replace(FingerGeometry(), **changes)
    return replace(g, n_folds=n_folds) if n_folds is not None else g


def _case(name: str, n_folds: int | None, level: str, locked: int = 0) -> SweepCase:
    g = geometry_of(name, n_folds)
    return SweepCase(g, PRESSURES_PA, locked, mesh_of(level), SolverOptions(MAX_STEP_PA))


def assess(r: FEResult, g10: FingerGeometry) -> dict[str, Any]:
    """The criterion on one free curve (its folds extended to g10's count if fewer)."""
    # measure.py's block rotations are atan2's, in (-pi, pi]: past a 180 deg tip the last
    # fold reads 2 pi low; a fold's own angle is within (-pi, pi], so wrap it back
    folds = extend_folds(np.angle(np.exp(1j * r.fold_angles_rad)), g10.n_folds)
    out: dict[str, Any] = {"objects": []}
    needed = []
    for d in PAPER_OBJECT_DIAMETERS_M:
        bend = distal_bend_rad(folds, g10, wrap_arc_m(d))
        req = required_wrap_rad(d)
        p = pressure_reaching(r.pressures_pa, bend, req)
        needed.append(p)
        out["objects"].append(
            {
                "diameter_mm": d * 1e3,
                "arc_mm": wrap_arc_m(d) * 1e3,
                "required_deg": math.degrees(req),
                "bend_deg": np.degrees(bend).tolist(),
                "pressure_needed_kpa": None if p is None else p / 1e3,
            }
        )
    both = None if None in needed else max(p for p in needed if p is not None)
    contact = r.contact_pressure_pa
    out["pressure_needed_kpa"] = None if both is None else both / 1e3
    out["contact_kpa"] = None if contact is None else contact / 1e3
    out["contact_fold"] = r.contact_fold
    out["meets"] = bool(
        both is not None and both <= MAX_PRESSURE_PA and (contact is None or contact > both)
    )
    return out


def _solve(cases: list[SweepCase], args: argparse.Namespace) -> list[FEResult | None]:
    if args.only_cached:
        cache = ResultCache(CACHE)
        return [cache.get(case_key(c)) for c in cases]
    return list(run_sweep(cases, cache_dir=CACHE, progress=not args.quiet).results)


def _row(name: str, r: FEResult | None, g10: FingerGeometry) -> dict[str, Any]:
    if r is None:
        return {"name": name, "not_run": True}
    return {"name": name, "changes_mm": CANDIDATES[name], **_curve(r), **assess(r, g10)}


def lock_row(name: str, locked: int, r: FEResult | None) -> dict[str, Any]:
    """One locked curve (full length): its largest locked-fold angle against LOCK_BOUND_DEG,
    its free folds at the last converged pressure, its smallest gap and Newton total."""
    if r is None:
        return {"name": name, "locked_folds": locked, "not_run": True}
    folds = np.degrees(r.fold_angles_rad)
    ok = np.isfinite(folds).all(axis=1)
    if not ok.any():
        return {"name": name, **_curve(r), "no_converged_pressure": True}
    locked_max = float(np.abs(folds[ok, :locked]).max())
    return {
        "name": name,
        **_curve(r),
        "locked_fold_max_deg": locked_max,
        "locked_below_bound": locked_max < LOCK_BOUND_DEG,
        "lock_bound_deg": LOCK_BOUND_DEG,
        "free_fold_deg_at_last_converged": folds[ok][-1, locked:].tolist(),
        "smallest_gap_mm": float(np.nanmin(r.min_gap_m)) * 1e3,
        "newton_iterations_total": int(r.newton_iterations.sum()),
    }


def locked_curves(args: argparse.Namespace) -> list[dict[str, Any]]:
    """SHORT_BLOCKS at full length on SCREEN_LEVEL in tip mode (n - 3 locked) and 3 locked:
    the curves a switch of the default geometry to it needs (issue 27)."""
    locks = (geometry_of(SHORT_BLOCKS).n_folds - PAPER_TIP_FREE_FOLDS, 3)
    got = _solve([_case(SHORT_BLOCKS, None, SCREEN_LEVEL, k) for k in locks], args)
    return [lock_row(SHORT_BLOCKS, k, r) for k, r in zip(locks, got, strict=True)]


def study_cost(g: FingerGeometry, final: list[FEResult]) -> dict[str, Any]:
    """DOFs of the convergence study's meshes; CPU per curve scaled from the final runs as
    DOFs^1.5 (the README's scaling of PARDISO's cost per iteration)."""
    free = next((r for r in final if r.locked_folds == 0), None)
    rows = []
    for level in STUDY_LEVELS:
        dofs = finger_mesh(g, mesh_of(level)).dofs
        row: dict[str, Any] = {"mesh": mesh_of(level).label, "dofs": dofs}
        if free is not None:
            row["free_curve_cpu_min_est"] = free.cpu_s / 60 * (dofs / free.dofs) ** 1.5
        rows.append(row)
    return {"levels": rows, "scaled_from": None if free is None else _curve(free)["mesh"]}


def final_level(level: str, locked: tuple[int, ...], args: argparse.Namespace) -> dict[str, Any]:
    """The chosen candidate on one mesh level: curves, criterion, model fits, fold shares."""
    assert CHOSEN is not None
    g = geometry_of(CHOSEN)
    got = _solve([_case(CHOSEN, None, level, k) for k in locked], args)
    final = [r for r in got if r is not None]
    free = next((r for r in final if r.locked_folds == 0), None)
    return {
        "name": CHOSEN,
        "geometry": asdict(g),
        "mesh": mesh_of(level).label,
        "not_run_locked": [k for k, r in zip(locked, got, strict=True) if r is None],
        "fe": [_curve(r) for r in final],
        "free": None if free is None else {**_row(CHOSEN, free, g), "n_folds": g.n_folds},
        "model": compare(g, final) if final else None,
        "distribution": [distribution(r) for r in final],
        "study_cost": study_cost(g, final),
    }


def _probe_doc(name: str, n_folds: int | None, probe: PathProbe) -> dict[str, Any]:
    rest, stop = probe.rest_eigenvalues, probe.stopped_above_pa
    return {
        "name": name,
        "n_folds": geometry_of(name, n_folds).n_folds,
        "mesh": SCREEN_LEVEL,
        "dofs": probe.dofs,
        "rest_eigenvalues_n_per_mm": rest,
        "stopped_above_kpa": None if stop is None else stop / 1e3,
        "failed_relative_residuals": probe.failed_residuals,
        "states": [
            {
                "pressure_kpa": s.pressure_pa / 1e3,
                "newton_iterations": s.newton_iterations,
                "step_cuts": s.step_cuts,
                "fold_deg": np.degrees(s.fold_angles_rad),
                "min_gap_mm": s.min_gap_m * 1e3,
                "min_volume_ratio": s.min_volume_ratio,
                "eigenvalues_n_per_mm": s.eigenvalues,
                "lowest_over_rest": s.eigenvalues[0] / rest[0],
                "mode_share_blocks_then_hinges": s.mode_share,
                "mode_peak_rest_mm": s.mode_peak_mm,
                "cpu_s": s.cpu_s,
            }
            for s in probe.states
        ],
    }


def diagnose(args: argparse.Namespace) -> None:
    """Probe DIAGNOSED's path (4 folds, then full length) and write fe_instability.json;
    with --only-cached, redraw the figure from the committed JSON."""
    path = args.out / "fe_instability.json"
    if args.only_cached:
        cases = json.loads(path.read_text())["probes"]
    else:
        cases = []
        for n_folds in (SCREEN_FOLDS, None):
            g = geometry_of(DIAGNOSED, n_folds)
            probe = probe_path(
                g, [p * 1e3 for p in PROBE_KPA], mesh=mesh_of(SCREEN_LEVEL),
                options=SolverOptions(MAX_STEP_PA),
            )  # fmt: skip
            cases.append(_probe_doc(DIAGNOSED, n_folds, probe))
            print(cases[-1]["n_folds"], "folds stopped above", cases[-1]["stopped_above_kpa"])
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
    for c in cases:
        p = [s["pressure_kpa"] for s in c["states"]]
        eig = np.array([s["eigenvalues_n_per_mm"] for s in c["states"]]) * 1e6
        # mode 0 is the finger's global bending (it stiffens); the local modes follow
        (line,) = ax[0].plot(p, eig[:, 1], "-o", ms=3, label=f"{c['n_folds']} folds")
        ax[0].plot(p, eig[:, 2], "--", color=line.get_color())
        ax[1].plot(p, [min(s["min_gap_mm"]) for s in c["states"]], "-o", ms=3,
                   label=f"{c['n_folds']} folds")  # fmt: skip
    ax[0].set(xlabel="pressure (kPa)", ylabel="tangent eigenvalues 2 (-o) and 3 (--), 1e-6 N/mm",
              title=f"{DIAGNOSED}, {SCREEN_LEVEL}")  # fmt: skip
    ax[1].set(xlabel="pressure (kPa)", ylabel="smallest fold-wall gap (mm)")
    for a in ax:
        a.legend()
    path = write_results("fe_instability", {"probes": cases}, fig, args.out, quick=False)
    print(f"wrote {path}")


def figure(report: dict[str, Any]) -> Any:
    fig, ax = plt.subplots(1, 3, figsize=(17, 5.5))
    for i, d in enumerate(PAPER_OBJECT_DIAMETERS_M):
        req = math.degrees(required_wrap_rad(d))
        finals = [f["free"] for f in report.get("final", []) if f["free"]]
        rows = report["screen"] + report.get("screen_finer", []) + report["placeholder_full"]
        rows += report.get("full_length", [])
        rows += finals
        for j, c in enumerate(rows):
            if c.get("not_run"):
                continue
            full = c["n_folds"] != SCREEN_FOLDS
            ax[i].plot(
                c["pressure_kpa"],
                c["objects"][i]["bend_deg"],
                "-o" if full else ":",
                ms=3,
                color=plt.get_cmap("tab20")(j % 20),
                label=f"{c['name']} ({c['n_folds']} folds, {c['mesh']})",
            )
        ax[i].axhline(req, color="k", lw=1.5)
        ax[i].axvline(MAX_PRESSURE_PA / 1e3, color="0.5", lw=1)
        ax[i].set(
            xlabel="pressure (kPa)",
            ylabel=f"turn of the last {wrap_arc_m(d) * 1e3:.0f} mm (deg)",
            title=f"{d * 1e3:.0f} mm object: needs {req:.1f} deg (black)",
        )
    ax[0].legend(fontsize=6)
    for final in report.get("final", []):
        if not final["fe"]:
            continue
        for c, row in zip(final["fe"], final["model"]["curves"], strict=True):
            (line,) = ax[2].plot(
                c["pressure_kpa"],
                c["tip_deg"],
                "-o" if c["mesh"] == "h3.0w2" else "-s",
                ms=3,
                label=f"FE {c['mesh']} {c['locked_folds']} locked",
            )
            for key, style in (("model_fit_deg", "-."), ("model_weighted_fit_deg", "--")):
                if key in row and final is report["final"][-1]:
                    fe = np.array(c["tip_deg"], dtype=float)  # the fit only where FE is
                    fit = np.where(np.isfinite(fe), np.array(row[key], dtype=float), np.nan)
                    ax[2].plot(c["pressure_kpa"], fit, style, color=line.get_color())
        ax[2].set(
            xlabel="pressure (kPa)",
            ylabel="tip angle (deg)",
            title=f"{final['name']}\nmodel fits: -. uniform, -- fold weights",
        )
        ax[2].legend(fontsize=7)
    for row in report.get("locked", []):
        if not row.get("not_run"):
            label = f"{row['name']}, {row['locked_folds']} locked, {row['mesh']}"
            ax[2].plot(row["pressure_kpa"], row["tip_deg"], "-^", ms=3, label=label)
            ax[2].legend(fontsize=7)
    fig.tight_layout()
    return fig


def main() -> None:
    ap = argument_parser(__doc__)
    ap.add_argument("--only-cached", action="store_true", help="report only the cached solves")
    ap.add_argument("--stage", choices=("screen", "final", "diagnose"), default="final",
                    help="solve up to this stage")  # fmt: skip
    ap.add_argument("--quiet", action="store_true")
    args = parse_args(ap)
    if args.quick:
        ap.error("no quick mode: the screen is the cheap stage (--stage screen)")
    if args.stage == "diagnose":
        diagnose(args)
        return
    names = list(CANDIDATES)
    cache = ResultCache(CACHE)
    # the screen's check: the placeholder's full-length curves from fe.py (cache only)
    checks = [cache.get(case_key(_case("placeholder", None, lv))) for lv in ("h3w1", "h3w2")]
    screen = _solve([_case(n, SCREEN_FOLDS, SCREEN_LEVEL) for n in names], args)
    report: dict[str, Any] = {
        "criterion": "the free finger's last R + inset turns by >= (R + inset) / R for each "
        "object, at <= 130 kPa, before any fold-wall contact (FE README)",
        "max_pressure_kpa": MAX_PRESSURE_PA / 1e3,
        "placeholder": asdict(FingerGeometry()),
        "placeholder_full": [
            {**_row("placeholder", r, FingerGeometry()), "n_folds": r.geometry.n_folds}
            for r in checks
            if r is not None
        ],
        "screen": [
            {**_row(n, r, geometry_of(n)), "n_folds": SCREEN_FOLDS}
            for n, r in zip(names, screen, strict=True)
        ],
    }
    finer = _solve([_case(n, SCREEN_FOLDS, FINER_LEVEL) for n in FINER], args)
    report["screen_finer"] = [
        {**_row(n, r, geometry_of(n)), "n_folds": SCREEN_FOLDS}
        for n, r in zip(FINER, finer, strict=True)
    ]
    if args.stage == "final":
        full = _solve([_case(n, None, SCREEN_LEVEL) for n in FULL_LENGTH], args)
        report["full_length"] = [
            {**_row(n, r, geometry_of(n)), "n_folds": geometry_of(n).n_folds}
            for n, r in zip(FULL_LENGTH, full, strict=True)
        ]
        report["locked"] = locked_curves(args)
    if args.stage == "final" and CHOSEN is not None:
        n = geometry_of(CHOSEN).n_folds
        locked = (0, n - PAPER_TIP_FREE_FOLDS, 3)
        report["final"] = [final_level(level, locked, args) for level in FINAL_LEVELS]
    path = write_results("fe_candidates", report, figure(report), args.out, quick=False)
    print(f"wrote {path}")
    finals = [f["free"] for f in report.get("final", []) if f["free"]]
    rows = report["screen"] + report["screen_finer"] + report.get("full_length", []) + finals
    for c in rows:
        if not c.get("not_run"):
            need = [o["pressure_needed_kpa"] for o in c["objects"]]
            print(c["name"], c["n_folds"], "needed kPa", need, "contact", c["contact_kpa"],
                  "meets", c["meets"])  # fmt: skip


if __name__ == "__main__":
    main()
