"""One command from a geometry YAML to an FE-calibrated model and the sim's fold law.

    python -m vel_gripper_fe.calibrate GEOMETRY.yaml --out DIR [options]
    vel-gripper-fe-calibrate GEOMETRY.yaml --out DIR [options]

GEOMETRY.yaml maps ``FingerGeometry`` field names to values in SI units (m); fields left out
keep the model's defaults (placeholders). The command runs the FE curves (one per lock
count, through :func:`vel_gripper_fe.sweep.run_sweep`, so a rerun reads the cache), fits the
model with ``vel_gripper_model.calibration.calibrate`` on every converged FE point, and
writes into DIR:

- ``calibration.yaml``: the fitted model (``vel_gripper_model.calibration.load_calibration``
  reads it; ``load_calibration(path).model()`` is the model the sim's ``FoldLaw`` takes);
- ``fold_law.yaml``: the fitted model's fold law as tables, phi_eq(P) per fold and the wall
  moment R(phi), the two tables ``vel_gripper_sim.fold_law.FoldLaw`` builds from a model;
- ``fe_curves.json``: the FE answers the fit used.

It prints the fit's max and RMS error against the FE. Exit status 0 on success, 2 on bad
input, 1 when the FE or the fit fails (the message says why).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vel_gripper_model import FingerGeometry, FingerModel
from vel_gripper_model.calibration import CalibrationResult, calibrate, save_calibration

from .mesh import MeshOptions
from .solve import FEResult, SolverOptions
from .sweep import SweepCase, default_cache_dir, result_to_json, run_sweep

#: The paper's test protocol: 10 kPa steps to 130 kPa.
DEFAULT_PRESSURES_KPA = tuple(float(p) for p in range(10, 131, 10))
#: Full finger and the paper's tip mode (locked at the third-last fold) of a 10-fold finger.
DEFAULT_LOCKED = (0, 7)
#: Fold-law tables: pressure step (Pa) and fold-angle step (rad), the sim's own spacing.
FOLD_LAW_PRESSURE_STEP_PA = 500.0
FOLD_LAW_ANGLE_STEP_RAD = 0.002
PA_PER_KPA = 1e3
MM_PER_M = 1e3


class UsageError(ValueError):
    """Bad input from the command line or the YAML (exit status 2)."""


def load_geometry(path: Path) -> FingerGeometry:
    """FingerGeometry from a YAML mapping of its field names (SI); UsageError if malformed."""
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise UsageError(f"{path}: cannot read a YAML file ({exc})") from exc
    if not isinstance(doc, dict):
        raise UsageError(f"{path}: expected a mapping of FingerGeometry fields, got {doc!r}")
    known = {f.name for f in fields(FingerGeometry)}
    if unknown := sorted(set(doc) - known):
        raise UsageError(f"{path}: unknown geometry fields {unknown}; known: {sorted(known)}")
    try:
        return FingerGeometry(**doc)
    except (TypeError, ValueError) as exc:
        raise UsageError(f"{path}: {exc}") from exc


def fe_points(results: Sequence[FEResult]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pressure Pa, tip angle rad, locked folds) of every converged point above 0 Pa."""
    p, theta, locked = [], [], []
    for r in results:
        ok = r.converged & (r.pressures_pa > 0.0)
        p += r.pressures_pa[ok].tolist()
        theta += r.tip_angle_rad[ok].tolist()
        locked += [r.locked_folds] * int(ok.sum())
    return np.array(p), np.array(theta), np.array(locked, dtype=int)


def fold_law_tables(model: FingerModel, max_pressure_pa: float) -> dict[str, Any]:
    """phi_eq(P) and R(phi) = -M(0, phi) of ``model`` (SI), the tables FoldLaw builds."""
    n_p = max(1, round(max_pressure_pa / FOLD_LAW_PRESSURE_STEP_PA))
    p = np.linspace(0.0, max_pressure_pa, n_p + 1)
    phi_eq = np.asarray(model.fold_angle(p), dtype=float)
    hi = 2.5 * max(float(phi_eq[-1]), 0.1)
    phi = np.arange(-0.6 * hi, hi + FOLD_LAW_ANGLE_STEP_RAD, FOLD_LAW_ANGLE_STEP_RAD)
    r = -np.asarray(model.fold_moment(0.0, phi), dtype=float)
    return {
        "note": "vel_gripper_fe.calibrate: the fitted model's fold law (per fold); "
        "vel_gripper_sim.fold_law.FoldLaw(load_calibration('calibration.yaml').model()) "
        "builds the same tables",
        "pressure_pa": p.tolist(),
        "fold_angle_eq_rad": phi_eq.tolist(),
        "fold_angle_rad": phi.tolist(),
        "wall_moment_nm": r.tolist(),
    }


def _floats(text: str, what: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise UsageError(f"{what} = {text!r}: expected comma-separated numbers") from None


def _locked(text: str | None, g: FingerGeometry) -> tuple[int, ...]:
    if text is None:
        return tuple(k for k in DEFAULT_LOCKED if k < g.n_folds) or (0,)
    values = _floats(text, "--locked")
    if any(v != int(v) or not 0 <= v <= g.n_folds - 1 for v in values):
        raise UsageError(f"--locked = {text!r}: each must be an int in 0..{g.n_folds - 1}")
    return tuple(sorted({int(v) for v in values}))


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="vel-gripper-fe-calibrate", description=__doc__.split("\n")[0] if __doc__ else None
    )
    ap.add_argument("geometry", type=Path, help="YAML of FingerGeometry fields (SI units)")
    ap.add_argument("--out", type=Path, required=True, help="directory for the outputs")
    ap.add_argument("--pressures-kpa", default=",".join(f"{p:g}" for p in DEFAULT_PRESSURES_KPA))
    ap.add_argument("--locked", default=None, help="lock counts, default 0 and 7 (if < n_folds)")
    ap.add_argument("--element-size-mm", type=float, default=3.0)
    ap.add_argument("--wall-elements", type=int, default=2)
    ap.add_argument("--fit", choices=("auto", "alpha"), default="auto")
    ap.add_argument("--scheduler", default=None, help="dask scheduler address (default: local)")
    ap.add_argument("--workers", type=int, default=1, help="LocalCluster workers")
    ap.add_argument("--cache", type=Path, default=None, help=f"default {default_cache_dir()}")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap


def _cases(args: argparse.Namespace, g: FingerGeometry) -> list[SweepCase]:
    pressures = tuple(p * PA_PER_KPA for p in _floats(args.pressures_kpa, "--pressures-kpa"))
    try:
        mesh = MeshOptions(args.element_size_mm / MM_PER_M, args.wall_elements)
        from .solve import check_pressures  # noqa: PLC0415 - the same check as the solver's

        check_pressures(list(pressures))
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    return [SweepCase(g, pressures, k, mesh, SolverOptions()) for k in _locked(args.locked, g)]


def _report(fit: CalibrationResult, p: np.ndarray, theta: np.ndarray, locked: np.ndarray) -> str:
    model = fit.model()
    lines = [" P kPa  locked   FE deg  fit deg  error %"]
    for pi, ti, ki in zip(p, theta, locked, strict=True):
        m = float(model.angle(float(pi), int(ki)))
        err = 100.0 * (m - ti) / ti if ti > 0 else math.nan
        fe_deg, fit_deg = math.degrees(ti), math.degrees(m)
        lines.append(f"{pi / PA_PER_KPA:6.1f}  {ki:6d}  {fe_deg:7.2f}  {fit_deg:7.2f}  {err:7.2f}")
    fitted = ", ".join(f"{k} = {v:.4g}" for k, v in fit.fitted.items())
    lines.append(
        f"fit ({fitted}) over {fit.n_points} FE points: max error {fit.max_error_pct:.2f} %, "
        f"RMS {fit.rms_error_pct:.2f} %"
    )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    g = load_geometry(args.geometry)
    cases = _cases(args, g)
    report = run_sweep(
        cases, cache_dir=args.cache, scheduler_address=args.scheduler,
        n_workers=args.workers, progress=not args.quiet,
    )  # fmt: skip
    for r in report.results:
        if not r.ok:
            print(f"FE, {r.locked_folds} locked: {r.status}: {r.message}", file=sys.stderr)
    p, theta, locked = fe_points(report.results)
    fit_kind: Any = ("alpha",) if args.fit == "alpha" else "auto"
    try:
        fit = calibrate(p, theta, locked, geometry=g, fit=fit_kind)
    except ValueError as exc:
        print(f"vel-gripper-fe-calibrate: the fit failed: {exc}", file=sys.stderr)
        return 1
    args.out.mkdir(parents=True, exist_ok=True)
    save_calibration(fit, args.out / "calibration.yaml")
    tables = fold_law_tables(fit.model(), float(np.max(p)))
    (args.out / "fold_law.yaml").write_text(yaml.safe_dump(tables, sort_keys=False))
    curves = {"cases": [result_to_json(r) for r in report.results]}
    (args.out / "fe_curves.json").write_text(json.dumps(curves, indent=1))
    print(_report(fit, p, theta, locked))
    print(f"wrote {args.out}/calibration.yaml, fold_law.yaml, fe_curves.json "
          f"({report.computed} FE solves, {report.cached} from the cache)")  # fmt: skip
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return run(args)
    except UsageError as exc:
        print(f"vel-gripper-fe-calibrate: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
