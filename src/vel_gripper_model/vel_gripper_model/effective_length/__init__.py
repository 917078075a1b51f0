"""Automatic effective length: the lock count and pressure the model expects to grasp best.

:func:`choose_effective_length` takes an object, as a cylinder's diameter or as a contour,
and the gripper's opening and pressure cap. It returns the number of locked folds
(0..n_folds - 1) and the pressure that maximise a stated criterion. It runs no
simulation: two table look-ups, one exact shape per lock count at the touch and
PATH_COARSE + PATH_FINE (48) along its escape path.

The setting, the criteria (``hold``, the pull-out force along the escape path, and
``contact_length``), their derivation from the paper's eqs 8, 10 and 16-19, the
placement error and the assumptions are in ``docs/effective-length.md``.

This facade keeps the public names; the parts are private modules: ``_common`` (the
criteria, placements and constants, :class:`Candidate`, :class:`Choice`), ``_geometry``
(the object as a circle or a polygon, its contact with the face), ``_tables`` (the shape
tables, :func:`tables_for`), ``_decide`` (the request's validation and the decision),
``_search`` (:class:`TableSearch`, :class:`BruteForceSearch`) and ``_oracle`` (the
brute-force reference the benchmark and tests compare with).
"""

from __future__ import annotations

from typing import Any

from numpy.typing import ArrayLike

from ..bending import FingerModel
from ._common import (
    BEST_DEPTH,
    COARSE_STRIDE,
    CONTACT_LENGTH,
    CONTACT_TOLERANCE_M,
    CONTOUR_COARSE_CHUNK,
    CONTOUR_SPACING_M,
    CRITERIA,
    CRITERION_UNITS,
    DEFAULT_FRICTION,
    DEPTH_STEP_M,
    EDGE_BLOCK,
    FACE_SAMPLE_M,
    FINE_STEPS,
    HOLD,
    MAX_FRICTION,
    PALM_CLEARANCE_M,
    PATH_COARSE,
    PATH_FINE,
    PLACEMENT_ERROR_M,
    PLACEMENTS,
    PULL_TOL_M,
    TABLE_TOP,
    TABLE_TOP_INSET_M,
    Candidate,
    Choice,
    FloatArray,
    IntArray,
)
from ._decide import TIE_REL, _decide, _problem, check_placement_error
from ._oracle import BRUTE_FORCE_BISECTIONS, BRUTE_FORCE_PATH_STEPS, BRUTE_FORCE_STEP_PA
from ._search import TABLES, BruteForceSearch, Search, TableSearch
from ._tables import EffectiveLengthTables, tables_for


def choose_effective_length(
    model: FingerModel,
    *,
    opening_m: float,
    max_pressure_pa: float,
    width_m: float | None = None,
    contour_m: ArrayLike | None = None,
    criterion: str = HOLD,
    placement: str = TABLE_TOP,
    tolerance_m: float = CONTACT_TOLERANCE_M,
    friction: float = DEFAULT_FRICTION,
    placement_error_m: float = PLACEMENT_ERROR_M,
    search: Search = TABLES,
) -> Choice:
    """The lock count (0..n_folds - 1) and pressure that maximise ``criterion``.

    Give exactly one of ``width_m`` (a cylinder's diameter, placed by ``placement``) or
    ``contour_m`` (outline points (n, 2), in the frame of the finger at y = 0, which
    carries its own placement). ``docs/effective-length.md`` states the criteria, their
    derivation (paper eqs 8, 10, 16-19) and the assumptions. ``opening_m`` is the gap
    between the straight fingers' faces, and ``max_pressure_pa`` the cap, which must lie
    within the model's domain. ``friction`` is the finger-object Coulomb coefficient of
    ``hold``. Each lock count is rated at its worst placement within
    ``placement_error_m`` of the request's (docs/effective-length.md; 0: the request's alone).
    ``search`` evaluates the lock counts: the tables (default; the first call for a model
    builds them, :func:`tables_for`) or :class:`BruteForceSearch`.

    ValueError names the bad value and its limit: non-finite or non-positive numbers; a
    friction outside [0, MAX_FRICTION]; a placement error outside [0, TABLE_TOP_INSET_M);
    a width not below the opening; a width too large
    for the finger at the placement; a contour that is empty, non-finite, above the palm
    or outside the open fingers; an unknown criterion or placement; an object that no
    lock count reaches within the cap.
    """
    problem = _problem(
        model,
        opening_m,
        max_pressure_pa,
        width_m,
        contour_m,
        criterion,
        placement,
        tolerance_m,
        friction,
        placement_error_m,
    )
    return _decide(model, problem, search.evaluator(model, problem))


def brute_force_choice(
    model: FingerModel, *, pressure_step_pa: float = BRUTE_FORCE_STEP_PA, **request: Any
) -> Choice:
    """:func:`choose_effective_length` with ``search=BruteForceSearch(pressure_step_pa)``:
    the same request, the same criterion and the same validation."""
    return choose_effective_length(model, search=BruteForceSearch(pressure_step_pa), **request)


__all__ = [
    "BEST_DEPTH",
    "BRUTE_FORCE_BISECTIONS",
    "BRUTE_FORCE_PATH_STEPS",
    "BRUTE_FORCE_STEP_PA",
    "COARSE_STRIDE",
    "CONTACT_LENGTH",
    "CONTACT_TOLERANCE_M",
    "CONTOUR_COARSE_CHUNK",
    "CONTOUR_SPACING_M",
    "CRITERIA",
    "CRITERION_UNITS",
    "DEFAULT_FRICTION",
    "DEPTH_STEP_M",
    "EDGE_BLOCK",
    "FACE_SAMPLE_M",
    "FINE_STEPS",
    "HOLD",
    "MAX_FRICTION",
    "PALM_CLEARANCE_M",
    "PATH_COARSE",
    "PATH_FINE",
    "PLACEMENTS",
    "PLACEMENT_ERROR_M",
    "PULL_TOL_M",
    "TABLES",
    "TABLE_TOP",
    "TABLE_TOP_INSET_M",
    "TIE_REL",
    "BruteForceSearch",
    "Candidate",
    "Choice",
    "EffectiveLengthTables",
    "FloatArray",
    "IntArray",
    "Search",
    "TableSearch",
    "brute_force_choice",
    "check_placement_error",
    "choose_effective_length",
    "tables_for",
]
