"""The vocabulary of a choice: criteria, placements, tolerances and steps, and what a
choice answers (:class:`Candidate`, :class:`Choice`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

HOLD: Final = "hold"
CONTACT_LENGTH: Final = "contact_length"
CRITERIA: Final = (HOLD, CONTACT_LENGTH)
#: The unit of each criterion's value.
CRITERION_UNITS: Final = {HOLD: "N", CONTACT_LENGTH: "m"}
TABLE_TOP: Final = "table-top"
BEST_DEPTH: Final = "best-depth"
PLACEMENTS: Final = (TABLE_TOP, BEST_DEPTH)

#: Table-top placement: the object's bottom sits this far above the straight fingertips
#: (the fingertips' clearance over the table; the sim's ``scenes.PULL_TIP_INSET_M`` takes it).
TABLE_TOP_INSET_M: Final = 5e-3
#: Least gap between the palm and the top of the object (the sim's ``OBJECT_CLEARANCE_M``
#: takes it).
PALM_CLEARANCE_M: Final = 2e-3
#: How far (m) along the finger the object may sit from where the request places it;
#: a choice is rated at its worst placement within it (docs/effective-length.md,
#: **Placement error**).
#: A placeholder assumption (a gripper lowered on to a table meets the object to about a
#: millimetre), not a measured figure.
PLACEMENT_ERROR_M: Final = 1e-3
#: Step of the centre depths tried by the ``best-depth`` placement (the review's sweep).
DEPTH_STEP_M: Final = 5e-3
#: Default contact tolerance: below the sim's 0.5 mm start clearance, so that a straight
#: finger resting at its clearance is not counted as contact (physics-review.md §5).
CONTACT_TOLERANCE_M: Final = 0.25e-3
#: A contour is resampled to this spacing for the touch test (the error of phi_c is
#: about this much tip travel).
CONTOUR_SPACING_M: Final = 0.5e-3
#: The contact face is sampled this finely for a contour's contact length (a circle's is
#: exact).
FACE_SAMPLE_M: Final = 0.25e-3
#: A contour's edges are measured against the face samples this many at a time (the
#: arrays then fit the cache).
EDGE_BLOCK: Final = 16
#: Fold angles tabulated per lock count, over 0..phi(domain top). Linear interpolation
#: of the gap on this grid (step about 1.5 mrad) puts phi_c within ~1e-6 rad.
FINE_STEPS: Final = 1024
#: The coarse scan takes every COARSE_STRIDE-th fine angle. The fine angles are then
#: evaluated only within the bracket, which costs 2 x 64 shapes per lock count, not 1024.
COARSE_STRIDE: Final = 16
#: A contour's coarse scan takes this many angles at a time, so that a lock count stops
#: at its first touch (most touch within the first few). A circle's gap is cheap enough
#: to take them all at once.
CONTOUR_COARSE_CHUNK: Final = 8
#: Coulomb friction between the finger and the object that ``hold`` assumes by default:
#: the sim's (finger 1.0 x object 0.8). Not measured on a printed finger.
DEFAULT_FRICTION: Final = 0.8
#: Largest friction coefficient accepted (rubber on rubber is about 1-2).
MAX_FRICTION: Final = 2.0
#: The escape path (``hold``): the free folds open from phi_c to straight, phi = s phi_c
#: with s from 1 to 0. PATH_COARSE steps of s, then PATH_FINE steps across the coarse
#: peak's two neighbouring intervals: the peak is placed to 2 / (PATH_COARSE PATH_FINE).
PATH_COARSE: Final = 32
PATH_FINE: Final = 16
#: A pull contact up to this far (m) behind the start still counts: phi_c is interpolated,
#: so the touching shape may sit a hair inside the outline.
PULL_TOL_M: Final = 1e-6


@dataclass(frozen=True)
class Candidate:
    """One lock count: whether it reaches the object within the cap, and its criteria.

    ``contact_angle_rad`` is phi_c, the fold angle at first touch, and
    ``contact_pressure_pa`` is the free-bending pressure that reaches it. ``lever_m`` is
    the moment arm of the touch's normal force about the proximal free fold and
    ``squeeze_n`` that fold's normal force at ``pressure_pa`` (one finger). ``hold_n`` is
    the criterion ``hold``: the pull-out force of the two-finger grasp (N) at
    ``pressure_pa``, the pressure that maximises it (the cap, unless a brute-force grid
    says otherwise); ``pull_angle_rad`` is the angle of the contact normal against the
    pull where the escape path peaks (theta of docs/effective-length.md).
    ``contact_length_m`` is the face within the tolerance at touch. A lock that does not
    reach gives NaN angles, pressure and lever, and 0 for the forces and the length.
    """

    locked_folds: int
    free_folds: int
    reached: bool
    pressure_pa: float
    contact_angle_rad: float
    contact_pressure_pa: float
    lever_m: float
    hold_n: float
    contact_length_m: float
    squeeze_n: float = 0.0
    pull_angle_rad: float = math.nan


@dataclass(frozen=True)
class Choice:
    """The chosen effective length, and why.

    The command to send is ``locked_folds`` (``free_folds = n_folds - locked_folds``) and
    ``pressure_pa``. ``value`` is the criterion's value, in ``unit`` (N for ``hold``, m for
    ``contact_length``). ``contact_pressure_pa`` is where the model expects the finger to
    touch, which a contact detector can check. ``depth_m`` is the object's centre depth
    below the palm (None for a contour, which carries its own placement). ``candidates``
    holds every lock count 0..n_folds - 1, so full (index 0) and tip can be compared.
    """

    locked_folds: int
    free_folds: int
    pressure_pa: float
    criterion: str
    value: float
    unit: str
    hold_n: float
    contact_length_m: float
    contact_pressure_pa: float
    depth_m: float | None
    why: str
    candidates: tuple[Candidate, ...]
