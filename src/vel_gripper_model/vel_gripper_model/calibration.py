"""Calibrate the model to a user's own measured (pressure, angle) data.

The paper fitted the plate-deflection exponent ``alpha`` to its experiment
and reports a maximum error of 6.3 %. :func:`calibrate` does the same: it
fits ``alpha`` by bounded least squares on the angle, and with
``fit="auto"`` it also tries a stiffness scale on the material constants,
keeping it only if the data justify the extra parameter: both parameters
must be identified (standard error below 25 % of the value; alpha and the
scale trade off closely) and the Akaike criterion AIC = n ln(RSS/n) + 2k
must drop by more than :data:`AIC_MARGIN`.
Results save to and load from YAML.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from .bending import UNIFORM_FOLDS, FingerModel, FoldWeights
from .geometry import FingerGeometry
from .material import MooneyRivlin

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int_]

#: Search range for alpha; candidates that make the geometry invalid are skipped.
ALPHA_RANGE = (0.05, 6.0)
#: Grid points of the coarse alpha scan that brackets the bounded refinement.
_ALPHA_GRID = 240
#: An extra parameter must lower the AIC by more than this to be kept.
AIC_MARGIN = 2.0
#: A parameter whose standard error exceeds this fraction of its value is not identified.
MAX_RELATIVE_STD_ERROR = 0.25
#: The stiffness scale is searched in [e^-3, e^3].
_MAX_LN_SCALE = 3.0
#: Residual (rad) standing in for a parameter value that breaks the geometry.
_INVALID_RESIDUAL_RAD = 10.0
#: File format tag and version written to YAML.
FORMAT_KEY = "vel_gripper_calibration"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class CalibrationResult:
    """A calibrated geometry and material with the fit's error figures."""

    geometry: FingerGeometry
    material: MooneyRivlin
    fitted: dict[str, float]
    max_error_pct: float
    rms_error_pct: float
    n_points: int
    #: The fold weights the fit was made with (the paper's uniform folds by default).
    fold_weights: FoldWeights = UNIFORM_FOLDS

    def model(self) -> FingerModel:
        """The calibrated FingerModel."""
        return FingerModel(self.geometry, self.material, fold_weights=self.fold_weights)


def angle_errors_pct(
    model: FingerModel, pressure_pa: ArrayLike, angle_rad: ArrayLike, locked_folds: ArrayLike = 0
) -> tuple[float, float]:
    """(max, RMS) of |theta_model - theta| / theta in percent, over points with theta > 0."""
    p, theta, locked = _data(pressure_pa, angle_rad, locked_folds)
    pred = _predict(model, p, locked)
    sel = theta > 0.0
    if not sel.any():
        raise ValueError("no measured angle above 0 rad: percent errors are undefined")
    rel = 100.0 * np.abs(pred[sel] - theta[sel]) / theta[sel]
    return float(rel.max()), float(np.sqrt(np.mean(rel**2)))


def calibrate(
    pressure_pa: ArrayLike,
    angle_rad: ArrayLike,
    locked_folds: ArrayLike = 0,
    geometry: FingerGeometry | None = None,
    material: MooneyRivlin | None = None,
    fit: str | tuple[str, ...] = "auto",
    fold_weights: FoldWeights = UNIFORM_FOLDS,
) -> CalibrationResult:
    """Fit the model to measured bending angles.

    ``locked_folds`` is one count for all points or one per point, so full-
    and tip-mode data fit together. ``fit`` is ``("alpha",)``,
    ``("alpha", "stiffness_scale")`` or ``"auto"`` (alpha, plus the scale
    only if the AIC says the data justify it). ``fold_weights`` (fixed, not fitted)
    selects the model variant whose end folds bend more (:class:`FoldWeights`).
    """
    base = (
        FingerModel(geometry, material, fold_weights=fold_weights)
        if material
        else FingerModel(geometry, fold_weights=fold_weights)
    )
    p, theta, locked = _data(pressure_pa, angle_rad, locked_folds)
    for k in np.unique(locked):
        base.free_folds(int(k))
    if fit == "auto":
        candidates: list[tuple[str, ...]] = [("alpha",), ("alpha", "stiffness_scale")]
    elif fit in (("alpha",), ("alpha", "stiffness_scale")):
        candidates = [tuple(fit)]
    else:
        raise ValueError(
            f"fit = {fit!r}: expected 'auto', ('alpha',) or ('alpha', 'stiffness_scale')"
        )
    if p.size < 2 * len(candidates[-1]):
        raise ValueError(f"{p.size} points are too few to fit {candidates[-1]}")

    best: tuple[float, FingerModel, dict[str, float]] | None = None
    for params in candidates:
        found = _fit(base, p, theta, locked, params)
        if found is None:
            continue
        model, values, rss = found
        aic = p.size * math.log(max(rss, 1e-300) / p.size) + 2 * len(params)
        if best is None or aic < best[0] - AIC_MARGIN:
            best = (aic, model, values)
    if best is None:
        raise ValueError(f"the data cannot identify {candidates[0]}: the fit is degenerate")
    _, model, values = best
    max_pct, rms_pct = angle_errors_pct(model, p, theta, locked)
    return CalibrationResult(
        model.geometry, model.material, values, max_pct, rms_pct, p.size, fold_weights
    )


def _fit(
    base: FingerModel,
    p: FloatArray,
    theta: FloatArray,
    locked: IntArray,
    params: tuple[str, ...],
) -> tuple[FingerModel, dict[str, float], float] | None:
    """Least-squares fit of ``params``; None if the data cannot identify them.

    Parameters are (alpha, ln stiffness_scale). A fit is identifiable when
    every parameter's standard error (from the Jacobian at the optimum) is
    below :data:`MAX_RELATIVE_STD_ERROR` of its value (of the scale, for ln).
    """

    def build(x: FloatArray) -> FingerModel | None:
        try:
            scale = math.exp(x[1]) if x.size > 1 else 1.0
            model = FingerModel(
                replace(base.geometry, alpha=float(x[0])),
                _scaled(base.material, scale),
                fold_weights=base.fold_weights,
            )
            model.check_pressure(p)
        except ValueError:
            return None
        return model

    def residuals(x: FloatArray) -> FloatArray:
        model = build(x)
        if model is None:
            return np.full(p.size, _INVALID_RESIDUAL_RAD)
        return _predict(model, p, locked) - theta

    grid = np.linspace(*ALPHA_RANGE, _ALPHA_GRID)
    costs = np.array([np.sum(residuals(np.array([a])) ** 2) for a in grid])
    if not np.any(costs < p.size * _INVALID_RESIDUAL_RAD**2):
        raise ValueError(
            f"no alpha in {ALPHA_RANGE} gives a valid geometry covering the measured pressures"
        )
    x0 = np.array([grid[int(np.argmin(costs))], 0.0][: len(params)])
    lower = [ALPHA_RANGE[0], -_MAX_LN_SCALE][: len(params)]
    upper = [ALPHA_RANGE[1], _MAX_LN_SCALE][: len(params)]
    res = least_squares(residuals, x0, bounds=(lower, upper), x_scale=1.0)
    model = build(res.x)
    if model is None:
        return None
    rss = float(np.sum(res.fun**2))
    dof = p.size - len(params)
    if len(params) > 1:
        try:
            jac = np.asarray(res.jac, dtype=float)
            cov = np.linalg.inv(jac.T @ jac) * rss / max(dof, 1)
        except np.linalg.LinAlgError:
            return None
        std = np.sqrt(np.abs(np.diag(cov)))
        if std[0] > MAX_RELATIVE_STD_ERROR * abs(res.x[0]) or std[1] > MAX_RELATIVE_STD_ERROR:
            return None
    values = {"alpha": float(res.x[0])}
    if len(params) > 1:
        values["stiffness_scale"] = math.exp(float(res.x[1]))
    return model, values, rss


def _scaled(material: MooneyRivlin, scale: float) -> MooneyRivlin:
    if scale == 1.0:
        return material
    return MooneyRivlin(
        {pq: c * scale for pq, c in material.constants_pa.items()},
        material.d_inv_pa,
        f"{material.name} x{scale:.4g}",
    )


def _predict(model: FingerModel, p: FloatArray, locked: IntArray) -> FloatArray:
    n_free = np.array([model.effective_folds(int(k)) for k in locked], dtype=float)
    phi = np.asarray(model.fold_angle(p), dtype=float)
    out: FloatArray = n_free * phi
    return out


def _data(
    pressure_pa: ArrayLike, angle_rad: ArrayLike, locked_folds: ArrayLike
) -> tuple[FloatArray, FloatArray, IntArray]:
    p = np.atleast_1d(np.asarray(pressure_pa, dtype=float))
    theta = np.atleast_1d(np.asarray(angle_rad, dtype=float))
    if p.ndim != 1 or p.shape != theta.shape:
        raise ValueError(
            f"pressure and angle must be 1-D and of equal length, got {p.shape}, {theta.shape}"
        )
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(theta))):
        raise ValueError("pressure and angle data must be finite")
    locked = np.broadcast_to(np.asarray(locked_folds), p.shape).astype(int)
    return p, theta, locked


# -- YAML ---------------------------------------------------------------------------
def _pq_key(pq: tuple[int, int]) -> str:
    return f"C{pq[0]}{pq[1]}"


def save_calibration(result: CalibrationResult, path: str | Path) -> None:
    """Write the calibration to a YAML file."""
    doc: dict[str, Any] = {
        FORMAT_KEY: FORMAT_VERSION,
        "geometry": asdict(result.geometry),
        "material": {
            "name": result.material.name,
            "constants_pa": {_pq_key(pq): c for pq, c in result.material.constants_pa.items()},
        },
        "fitted": dict(result.fitted),
        **({} if result.fold_weights.uniform else {"fold_weights": asdict(result.fold_weights)}),
        "errors": {
            "max_pct": result.max_error_pct,
            "rms_pct": result.rms_error_pct,
            "n_points": result.n_points,
        },
    }
    Path(path).write_text(yaml.safe_dump(doc, sort_keys=False))


def load_calibration(path: str | Path) -> CalibrationResult:
    """Read a calibration written by :func:`save_calibration`; ValueError if malformed."""
    doc = yaml.safe_load(Path(path).read_text())
    if not isinstance(doc, dict) or doc.get(FORMAT_KEY) != FORMAT_VERSION:
        raise ValueError(f"{path}: not a {FORMAT_KEY} version {FORMAT_VERSION} file")
    try:
        geo = doc["geometry"]
        known = {f.name for f in fields(FingerGeometry)}
        unknown = set(geo) - known
        if unknown:
            raise ValueError(f"{path}: unknown geometry fields {sorted(unknown)}")
        geometry = FingerGeometry(**geo)
        mat = doc["material"]
        constants = {}
        for key, value in mat["constants_pa"].items():
            if len(key) != 3 or key[0] != "C" or not key[1:].isdigit():
                raise ValueError(f"{path}: material constant name {key!r} is not Cpq")
            constants[(int(key[1]), int(key[2]))] = float(value)
        material = MooneyRivlin(constants, name=str(mat["name"]))
        err = doc["errors"]
        weights = FoldWeights(**doc.get("fold_weights", {}))
        return CalibrationResult(
            geometry,
            material,
            {str(k): float(v) for k, v in doc["fitted"].items()},
            float(err["max_pct"]),
            float(err["rms_pct"]),
            int(err["n_points"]),
            weights,
        )
    except (KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{path}: malformed calibration file ({exc!r})") from exc
