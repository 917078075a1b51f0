"""The request's validation (:func:`_problem`) and the decision over its scenes
(:func:`_decide`): each lock count rated at its worst placement, the best lock count
kept, ties broken, and the reason given."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike

from ..bending import FingerModel
from ..geometry import PAPER_TIP_FREE_FOLDS
from ._common import (
    BEST_DEPTH,
    CRITERIA,
    CRITERION_UNITS,
    DEPTH_STEP_M,
    HOLD,
    MAX_FRICTION,
    PALM_CLEARANCE_M,
    PLACEMENTS,
    TABLE_TOP_INSET_M,
    Candidate,
    Choice,
    FloatArray,
)
from ._geometry import _Circle, _Outline, _Polygon


# -- validation ---------------------------------------------------------------------------
def _number(name: str, value: float, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise ValueError(f"{name} = {value!r} must be a number ({unit})")
    return float(value)


def _finite_positive(name: str, value: float, unit: str) -> float:
    if not math.isfinite(v := _number(name, value, unit)) or v <= 0.0:
        raise ValueError(f"{name} = {value!r} {unit} must be finite and > 0")
    return v


def _friction(value: float) -> float:
    v = _number("friction", value, "Coulomb coefficient")
    if not (math.isfinite(v) and 0.0 <= v <= MAX_FRICTION):
        raise ValueError(f"friction = {value!r} must be finite and in [0, {MAX_FRICTION:g}]")
    return v


def check_placement_error(value: float) -> float:
    """``value`` as a placement error (m), or ValueError naming it and the limits."""
    v = _number("placement_error_m", value, "m")
    if not (math.isfinite(v) and 0.0 <= v < TABLE_TOP_INSET_M):
        raise ValueError(
            f"placement_error_m = {value!r} m must be finite and in [0, {TABLE_TOP_INSET_M:g}) "
            "(below the table-top inset, the fingertips' clearance over the table)"
        )
    return v


def _contour(contour_m: ArrayLike, opening_m: float) -> FloatArray:
    pts = np.asarray(contour_m, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
        raise ValueError(
            f"contour_m has shape {pts.shape}: it needs at least 3 points (x, y) in m, "
            "shape (n, 2) with n >= 3"
        )
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"contour_m has a non-finite point {pts[~np.isfinite(pts).all(1)][0]}")
    bad_x = pts[:, 0] <= 0.0
    if bad_x.any():
        raise ValueError(
            f"contour point {tuple(pts[bad_x][0])} m is at or above the palm: x must be > 0 "
            "(x runs from the finger base along the straight finger)"
        )
    bad_y = (pts[:, 1] <= 0.0) | (pts[:, 1] >= opening_m)
    if bad_y.any():
        raise ValueError(
            f"contour point {tuple(pts[bad_y][0])} m does not fit between the open fingers: "
            f"y must be in (0, opening_m = {opening_m:.6g}) m"
        )
    return pts


# -- the choice ---------------------------------------------------------------------------
#: Relative difference below which two lock counts' criteria tie (see _best).
TIE_REL: Final = 1e-6


def _value(c: Candidate, criterion: str) -> float:
    return c.hold_n if criterion == HOLD else c.contact_length_m


def _best(candidates: list[Candidate], criterion: str) -> Candidate:
    """The best criterion; ties by the hold, then by fewer locks (less stepper travel).

    Values within TIE_REL of the best tie: a flat segment tangent to a circle gives the
    same contact length whichever lock it belongs to, up to rounding noise.
    """
    top = max(_value(c, criterion) for c in candidates)
    tied = [c for c in candidates if _value(c, criterion) >= top * (1.0 - TIE_REL)]
    return max(tied, key=lambda c: (c.hold_n, -c.locked_folds))


def _worst(placements: list[list[Candidate]], criterion: str) -> list[Candidate]:
    """Per lock count, the candidate of the placement that rates it lowest (a placement
    it does not reach scores 0, like an unreached candidate)."""
    return [
        min(per_lock, key=lambda c: _value(c, criterion) if c.reached else 0.0)
        for per_lock in zip(*placements, strict=True)
    ]


def _combine(left: list[Candidate], right: list[Candidate]) -> list[Candidate]:
    """Two fingers: the weaker one's hold and squeeze, the mean contact length; both must
    reach. A finger's ``hold_n`` is already for two fingers like it, so the grasp's is the
    weaker finger's: the object escapes past the finger that gives first."""
    out = []
    for a, b in zip(left, right, strict=True):
        if not (a.reached and b.reached):
            out.append(a if not a.reached else b)
            continue
        weak = a if a.hold_n <= b.hold_n else b
        out.append(
            Candidate(
                locked_folds=a.locked_folds,
                free_folds=a.free_folds,
                reached=True,
                pressure_pa=weak.pressure_pa,
                contact_angle_rad=max(a.contact_angle_rad, b.contact_angle_rad),
                contact_pressure_pa=max(a.contact_pressure_pa, b.contact_pressure_pa),
                lever_m=weak.lever_m,
                hold_n=weak.hold_n,
                contact_length_m=(a.contact_length_m + b.contact_length_m) / 2.0,
                squeeze_n=min(a.squeeze_n, b.squeeze_n),
                pull_angle_rad=weak.pull_angle_rad,
            )
        )
    return out


def _why(best: Candidate, candidates: list[Candidate], criterion: str, within: str) -> str:
    scale, unit = (1.0, "N") if criterion == HOLD else (1e3, "mm")
    n = len(candidates)
    name = "hold (pull-out)" if criterion == HOLD else criterion
    head = (
        f"{best.locked_folds} locked ({best.free_folds} free): {name} "
        f"{_value(best, criterion) * scale:.3g} {unit} at {best.pressure_pa / 1e3:.4g} kPa"
    )
    others = [("full", candidates[0])]
    if n > PAPER_TIP_FREE_FOLDS:
        others.append((f"tip ({PAPER_TIP_FREE_FOLDS} free)", candidates[n - PAPER_TIP_FREE_FOLDS]))
    refs = [f"{name} {_value(c, criterion) * scale:.3g} {unit}" for name, c in others if c != best]
    why = head + (f", against {', '.join(refs)}" if refs else "")
    missing = [c.locked_folds for c in candidates if not c.reached]
    if missing:
        why += f"; {_spans(missing)} locked do not reach it {within}"
    return why


def _spans(counts: list[int]) -> str:
    """Ascending counts as runs, ``0, 2-9``: a gap is never spanned (one range over the
    chosen count had read "0-9 locked do not reach it" after choosing 1 locked)."""
    runs: list[list[int]] = []
    for k in counts:
        if runs and k == runs[-1][-1] + 1:
            runs[-1].append(k)
        else:
            runs.append([k])
    return ", ".join(f"{r[0]}" if len(r) == 1 else f"{r[0]}-{r[-1]}" for r in runs)


#: One placement of the object: its outline as each finger sees it.
_Placement = tuple[_Outline, ...]


@dataclass(frozen=True)
class _Problem:
    """A validated request: the scenes to try, each a depth and its placements within the
    placement error (each the outline per finger)."""

    cap_pa: float
    tolerance_m: float
    friction: float
    criterion: str
    scenes: list[tuple[float | None, list[_Placement]]]
    what: str
    opening_m: float
    placement_error_m: float

    def within(self) -> str:
        """Where "reach" is asked: within the cap, at every placement of the error."""
        cap = f"within the cap {self.cap_pa / 1e3:.6g} kPa"
        if self.placement_error_m == 0.0:
            return cap
        return f"{cap} at every placement within +-{self.placement_error_m * 1e3:.3g} mm"


def _problem(
    model: FingerModel,
    opening_m: float,
    max_pressure_pa: float,
    width_m: float | None,
    contour_m: ArrayLike | None,
    criterion: str,
    placement: str,
    tolerance_m: float,
    friction: float,
    placement_error_m: float,
) -> _Problem:
    """Validate a request (choose_effective_length's arguments) into the scenes to try."""
    if criterion not in CRITERIA:
        raise ValueError(f"criterion {criterion!r} must be one of {list(CRITERIA)}")
    if placement not in PLACEMENTS:
        raise ValueError(f"placement {placement!r} must be one of {list(PLACEMENTS)}")
    if (width_m is None) == (contour_m is None):
        raise ValueError("give exactly one of width_m (a cylinder) or contour_m (an outline)")
    opening = _finite_positive("opening_m", opening_m, "m")
    cap = _finite_positive("max_pressure_pa", max_pressure_pa, "Pa")
    tol = _finite_positive("tolerance_m", tolerance_m, "m")
    mu = _friction(friction)
    error = check_placement_error(placement_error_m)
    top = model.domain.max_pressure_pa
    if cap > top:
        raise ValueError(
            f"max_pressure_pa = {cap:.6g} Pa is above the model's domain limit {top:.6g} Pa"
        )
    if contour_m is not None:
        pts = _contour(contour_m, opening)
        # The other finger sees the outline mirrored (reversed to keep its orientation).
        mirrored = (pts * np.array([1.0, -1.0]) + np.array([0.0, opening]))[::-1]
        headroom = float(pts[:, 0].min()) - PALM_CLEARANCE_M
        placements: list[_Placement] = [
            (_Polygon(pts + move), _Polygon(mirrored + move))
            for move in (np.array([dx, 0.0]) for dx in _shifts(error, headroom))
        ]
        return _Problem(
            cap,
            tol,
            mu,
            criterion,
            [(None, placements)],
            f"the contour ({len(pts)} points)",
            opening,
            error,
        )
    assert width_m is not None  # exactly one of the two was given
    width = _finite_positive("width_m", width_m, "m")
    if width >= opening:
        raise ValueError(
            f"width_m = {width:.6g} m does not fit between the open fingers: it must be "
            f"below opening_m = {opening:.6g} m"
        )
    radius = width / 2.0
    length = model.geometry.length
    table_top = length - radius - TABLE_TOP_INSET_M
    highest = radius + PALM_CLEARANCE_M
    if table_top < highest:
        limit = length - TABLE_TOP_INSET_M - PALM_CLEARANCE_M
        raise ValueError(
            f"width_m = {width:.6g} m is too large for a {length:.4g} m finger: resting on "
            f"the table it would reach above the palm (limit {limit:.6g} m)"
        )
    depths = [table_top]
    if placement == BEST_DEPTH:
        depths = np.arange(table_top, highest - 1e-12, -DEPTH_STEP_M).tolist()
    scenes: list[tuple[float | None, list[_Placement]]] = [
        (
            z,
            [
                (_Circle(np.array([z + dx, opening / 2.0]), radius),)
                for dx in _shifts(error, z - highest)
            ],
        )
        for z in depths
    ]
    return _Problem(cap, tol, mu, criterion, scenes, f"width {width:.6g} m", opening, error)


def _shifts(error_m: float, headroom_m: float) -> list[float]:
    """The placements' moves along x (m): toward the palm by error_m but at most the
    headroom left under the palm's clearance, none, and away by error_m."""
    return sorted({-min(error_m, max(headroom_m, 0.0)), 0.0, error_m})


def _decide(
    model: FingerModel, problem: _Problem, evaluate: Callable[[_Outline], list[Candidate]]
) -> Choice:
    """Evaluate every scene (a circle: one finger, by symmetry; a contour: both)."""
    criterion = problem.criterion

    def placed(outlines: _Placement) -> list[Candidate]:
        per_finger = [evaluate(o) for o in outlines]
        return per_finger[0] if len(per_finger) == 1 else _combine(*per_finger)

    scenes = []
    for z, placements in problem.scenes:
        cands = _worst([placed(p) for p in placements], criterion)
        scenes.append((_best(cands, criterion), cands, z))
    best = _best([b for b, _, _ in scenes], criterion)
    _, candidates, depth = next(s for s in scenes if s[0] is best)
    if not best.reached:
        reach = float(np.max(model.centerline(problem.cap_pa, 0)[:, 1]))
        raise ValueError(
            f"{problem.what} at opening_m = {problem.opening_m:.6g} m: no lock count "
            f"0..{len(candidates) - 1} reaches it {problem.within()} "
            f"(the full finger's tip reaches {reach * 1e3:.3g} mm inward)"
        )
    return Choice(
        locked_folds=best.locked_folds,
        free_folds=best.free_folds,
        pressure_pa=best.pressure_pa,
        criterion=criterion,
        value=_value(best, criterion),
        unit=CRITERION_UNITS[criterion],
        hold_n=best.hold_n,
        contact_length_m=best.contact_length_m,
        contact_pressure_pa=best.contact_pressure_pa,
        depth_m=depth,
        why=_why(best, candidates, criterion, problem.within()),
        candidates=tuple(candidates),
    )
