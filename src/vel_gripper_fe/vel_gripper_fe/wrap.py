"""The wrap criterion for choosing a placeholder geometry (README: "Choosing the placeholder
geometry").

A two-finger power grasp at the sim's table-top placement: the opening is the object's
diameter plus clearance, the object's bottom sits ``inset_m`` above the straight fingertips,
so the straight finger first meets a cylinder of radius R at its side (the equator), R +
inset from the tip. What holds against the pull-out is the contact on the far half, past
the equator. The finger lies on that arc when its last ``R + inset`` turns by at least
``(R + inset) / R``: on average it curls at least as tightly as the object there.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vel_gripper_model import FingerGeometry
from vel_gripper_model.effective_length import TABLE_TOP_INSET_M

FloatArray = NDArray[np.float64]

#: The paper's object range (diameters, m) that the placeholder must wrap.
PAPER_OBJECT_DIAMETERS_M = (0.040, 0.080)


def wrap_arc_m(diameter_m: float, inset_m: float = TABLE_TOP_INSET_M) -> float:
    """Length of finger from the first touch (the object's equator) to the tip (m)."""
    if diameter_m <= 0.0 or inset_m < 0.0:
        raise ValueError(f"diameter_m = {diameter_m!r} must be > 0, inset_m = {inset_m!r} >= 0")
    return diameter_m / 2.0 + inset_m


def required_wrap_rad(diameter_m: float, inset_m: float = TABLE_TOP_INSET_M) -> float:
    """The turn the wrap arc needs to lie on the object: arc length over radius (rad)."""
    return wrap_arc_m(diameter_m, inset_m) / (diameter_m / 2.0)


def distal_bend_rad(
    fold_angles_rad: ArrayLike, geometry: FingerGeometry, arc_m: float
) -> FloatArray:
    """The turn of the finger's last ``arc_m`` (rad), per row of fold angles (..., n_folds).

    Fold j's turn is spread evenly over its own pitch cell [(j-1) p, j p] (the finger is n
    cells of one pitch, base to tip), so a cell partly inside the arc counts in proportion.
    """
    folds = np.asarray(fold_angles_rad, dtype=float)
    n, p = geometry.n_folds, geometry.fold_pitch
    if folds.shape[-1] != n:
        raise ValueError(f"{folds.shape[-1]} fold angles for a {n}-fold finger")
    if not 0.0 < arc_m <= geometry.length:
        raise ValueError(f"arc_m = {arc_m!r} must be in (0, {geometry.length:.4g}] m")
    start = geometry.length - arc_m
    cell_end = p * np.arange(1, n + 1)
    weight = np.clip((cell_end - start) / p, 0.0, 1.0)
    return np.asarray(folds @ weight, dtype=float)


def extend_folds(fold_angles_rad: ArrayLike, n_folds: int) -> FloatArray:
    """A few-fold finger's fold angles (..., m) extended to ``n_folds``: the folds before the
    last kept, the fold before the last repeated as the interior folds, the end fold last.

    FE shows the interior folds of the 10-fold finger within 2 % of the fold beside the end
    one, and the end fold's angle independent of the lock (README), so a short finger's last
    two folds stand for a long one's distal part.
    """
    folds = np.asarray(fold_angles_rad, dtype=float)
    m = folds.shape[-1]
    if m < 2 or n_folds < m:
        raise ValueError(f"cannot extend {m} folds to {n_folds} (need 2 <= m <= n_folds)")
    interior = np.repeat(folds[..., m - 2 : m - 1], n_folds - m, axis=-1)
    return np.concatenate((folds[..., : m - 1], interior, folds[..., m - 1 :]), axis=-1)


def pressure_reaching(pressures_pa: ArrayLike, values: ArrayLike, target: float) -> float | None:
    """The lowest pressure (Pa) at which ``values`` first reach ``target``, linearly
    interpolated between the points (NaN points, past a contact, end the curve); None if
    they never do. The curve starts at (0, 0) when 0 is not among the pressures."""
    p = np.asarray(pressures_pa, dtype=float)
    v = np.asarray(values, dtype=float)
    ok = np.isfinite(v)
    stop = int(np.argmin(ok)) if not ok.all() else len(v)
    p, v = p[:stop], v[:stop]
    if not p.size or p[0] > 0.0:
        p, v = np.concatenate(([0.0], p)), np.concatenate(([0.0], v))
    hit = np.flatnonzero(v >= target)
    if not hit.size:
        return None
    i = int(hit[0])
    if i == 0:
        return float(p[0])
    frac = (target - v[i - 1]) / (v[i] - v[i - 1])
    return float(p[i - 1] + frac * (p[i] - p[i - 1]))
