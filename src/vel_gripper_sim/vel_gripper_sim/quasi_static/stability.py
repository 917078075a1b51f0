"""Where the quasi-static answer is not unique or does not exist (issue 29 item 5): each
committed load step's record (the converged tangent's lowest eigenvalue, the state's
jump, the contact set, the halvings it took) and the detectors over those records.

Pure functions of what the solver already has: no solving here (the screen that runs
grasps is :mod:`.screen`). Every flag names its value and the threshold it crossed
(docs/quasi-static.md, "Where the quasi-static answer fails": the criteria were fixed
before the map was run).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

SNAP_THROUGH = "snap-through"
NO_EQUILIBRIUM = "no equilibrium"
PATH_DEPENDENT = "path-dependent"
INTERLOCKING = "interlocking"
#: The pull-out limit's types.
FOLD_LIMIT = "stiffness limit (fold)"
FRICTION_LIMIT = "friction limit (stick-slip)"
STALL_LIMIT = "search stall (neither criterion)"

#: An object that moves more than this in one committed load step jumped (m): on the
#: 30 mm pull-outs (measured, before the map) the largest step is 0.36 mm (full mode's
#: release), the tip grasp's stick-slip in its search 0.22 mm.
OBJECT_JUMP_M = 1e-3
#: A joint whose change over a step, per unit of the step's load, is this many times the
#: path's median rate for that load (and at least JOINT_JUMP_MIN_RAD) jumped (the same
#: runs: 0.011-0.014 rad a 10 kPa closing step, at most 0.009 rad a release step).
JOINT_JUMP_RATIO = 10.0
JOINT_JUMP_MIN_RAD = 0.05
#: A pull-out limit is a fold when the scaled tangent's lowest eigenvalue at the last
#: load held is below this fraction of its value when the pull began.
FOLD_FRACTION = 0.1
#: A contact within this distance (m) of a hinge pivot on a box object interlocks (the
#: boxes' corners open a notch there that a block's corner can catch in).
INTERLOCK_M = 1.5e-3


@dataclass(frozen=True)
class Flag:
    """One failure of the quasi-static answer: its kind, why (value and threshold)."""

    kind: str
    reason: str
    value: float
    threshold: float


@dataclass(frozen=True)
class StepRecord:
    """One committed load step: its load (kind, size: Pa, N, or a fraction of the
    release), the failed attempts before it (halvings), the converged tangent's lowest
    eigenvalue (real part, the tangent scaled by its diagonal: unit-free) and its
    determinant's sign, the state's jump, and the contacts (touching, sliding)."""

    kind: str
    load: float
    halvings: int
    lowest_eigenvalue: float
    det_sign: float
    object_jump_m: float
    joint_jump_rad: float
    contacts: int
    sliding: int


def lowest_eigenvalue(tangent: FloatArray) -> tuple[float, float]:
    """The scaled tangent's lowest eigenvalue (real part) and its determinant's sign.
    Scaled by ``|diag|^-1/2`` on both sides: joints (N m/rad) and the object (N/m) mix
    units; a positive scaling keeps the determinant's sign and where it is singular."""
    if tangent.size == 0:
        return float("inf"), 1.0
    d = 1.0 / np.sqrt(np.maximum(np.abs(np.diag(tangent)), 1e-300))
    scaled = tangent * d[:, None] * d[None, :]
    sign, _ = np.linalg.slogdet(scaled)
    return float(np.min(np.linalg.eigvals(scaled).real)), float(sign)


def step_record(
    kind: str,
    load: float,
    halvings: int,
    tangent: FloatArray,
    jumps: tuple[float, float],
    sliding: NDArray[np.bool_],
) -> StepRecord:
    """A :class:`StepRecord` from a converged step's tangent, its (object, joint) jump
    (m, rad) and its contacts' sliding states."""
    low, sign = lowest_eigenvalue(tangent)
    return StepRecord(
        kind, load, halvings, low, sign, jumps[0], jumps[1], len(sliding), int(np.sum(sliding))
    )


def snap_through(history: Sequence[StepRecord]) -> Flag | None:
    """The first committed step across which the lowest eigenvalue changes sign, the
    object jumps more than OBJECT_JUMP_M, or a joint jumps (JOINT_JUMP_RATIO times the
    path's median rate for that load, and JOINT_JUMP_MIN_RAD); None if none does."""
    rates: dict[str, list[float]] = {}
    for r in history:
        if r.load > 0.0:
            rates.setdefault(r.kind, []).append(r.joint_jump_rad / r.load)
    median = {k: float(np.median(v)) for k, v in rates.items()}
    for i, r in enumerate(history):
        before = history[i - 1] if i else None
        if before is not None and np.sign(before.lowest_eigenvalue) != np.sign(r.lowest_eigenvalue):
            return Flag(
                SNAP_THROUGH,
                f"{r.kind} step (record {i}): the tangent's lowest eigenvalue went "
                f"{before.lowest_eigenvalue:.3g} -> {r.lowest_eigenvalue:.3g} (sign change; "
                f"determinant sign {before.det_sign:+.0f} -> {r.det_sign:+.0f}; "
                f"{r.sliding} of {r.contacts} contacts sliding)",
                r.lowest_eigenvalue,
                0.0,
            )
        if r.object_jump_m > OBJECT_JUMP_M:
            return Flag(
                SNAP_THROUGH,
                f"{r.kind} step (record {i}): the object jumped {1e3 * r.object_jump_m:.2f} mm "
                f"> {1e3 * OBJECT_JUMP_M:g} mm",
                r.object_jump_m,
                OBJECT_JUMP_M,
            )
        rate = median.get(r.kind, 0.0) * r.load
        if r.joint_jump_rad > max(JOINT_JUMP_MIN_RAD, JOINT_JUMP_RATIO * rate):
            return Flag(
                SNAP_THROUGH,
                f"{r.kind} step (record {i}): a joint jumped {r.joint_jump_rad:.3f} rad > "
                f"{JOINT_JUMP_RATIO:g} x the path's median {rate:.3g} rad for that load "
                f"(and > {JOINT_JUMP_MIN_RAD} rad)",
                r.joint_jump_rad,
                max(JOINT_JUMP_MIN_RAD, JOINT_JUMP_RATIO * rate),
            )
    return None


def no_equilibrium(error: Exception, phase: str, history: Sequence[StepRecord]) -> Flag:
    """The flag of a NoEquilibriumError met in ``phase`` (the lab falls back already; the
    reason kept), with the phase's lowest eigenvalue at its last step held over its
    first (below FOLD_FRACTION: the load passed a fold)."""
    steps = [r for r in history if r.kind == phase]
    ratio = float("nan")
    if len(steps) > 1 and steps[0].lowest_eigenvalue:
        ratio = steps[-1].lowest_eigenvalue / steps[0].lowest_eigenvalue
    fold = "a fold" if ratio < FOLD_FRACTION else "not a fold"
    return Flag(
        NO_EQUILIBRIUM,
        f"in the {phase}: NoEquilibriumError: {error}; the lowest eigenvalue at the last "
        f"step held {ratio:.3g} of the {phase}'s first ({fold}: below {FOLD_FRACTION:g})",
        ratio,
        FOLD_FRACTION,
    )


def pull_limit_type(
    pull: Sequence[StepRecord], failed: tuple[int, int] = (0, 0)
) -> tuple[str, str]:
    """The pull-out limit's type from the pull's committed steps (the first is the pull's
    start, the last the last load held) and the failed attempt above it (its last
    iterate's touching and sliding contacts), and why: a friction limit when every
    contact slides at the last load held or in the failed attempt; a fold when the
    lowest eigenvalue fell below FOLD_FRACTION of its start with a contact sticking;
    else the search's stall."""
    if not pull:
        return STALL_LIMIT, "no pull step held"
    first, last = pull[0], pull[-1]
    if last.contacts and last.sliding == last.contacts:
        return FRICTION_LIMIT, f"all {last.contacts} contacts sliding at the last load held"
    ratio = last.lowest_eigenvalue / first.lowest_eigenvalue if first.lowest_eigenvalue else 1.0
    why = (
        f"lowest eigenvalue {first.lowest_eigenvalue:.3g} -> {last.lowest_eigenvalue:.3g} "
        f"({ratio:.3f} of the start; fold below {FOLD_FRACTION:g}), "
        f"{last.contacts - last.sliding} of {last.contacts} contacts sticking"
    )
    if ratio < FOLD_FRACTION:
        return FOLD_LIMIT, why
    if failed[0] and failed[1] == failed[0]:
        return FRICTION_LIMIT, f"{why}; all {failed[0]} sliding in the failed attempt above"
    return STALL_LIMIT, f"{why}; {failed[1]} of {failed[0]} sliding in the failed attempt"


def path_dependent(force_n: float, finer_force_n: float, threshold_pct: float) -> Flag | None:
    """Flag when the answer closing in the scene's steps and in finer ones differ by
    more than ``threshold_pct`` (the choice's expected error) of the finer one."""
    spread = 100.0 * abs(force_n - finer_force_n) / max(abs(finer_force_n), 1e-12)
    if spread <= threshold_pct:
        return None
    return Flag(
        PATH_DEPENDENT,
        f"closing-path spread {spread:.2f} % ({force_n:.3f} vs {finer_force_n:.3f} N with a "
        f"finer step) > the expected error {threshold_pct:g} %",
        spread,
        threshold_pct,
    )


def nearest_pivot_m(contact_points_m: FloatArray, pivots_m: FloatArray) -> float:
    """The distance (m) from the nearest contact to its nearest hinge pivot (inf: none)."""
    if len(contact_points_m) == 0 or len(pivots_m) == 0:
        return float("inf")
    dist = np.linalg.norm(contact_points_m[:, None, :] - pivots_m[None, :, :], axis=2)
    return float(np.min(dist))


def interlocking(
    contact_points_m: FloatArray, pivots_m: FloatArray, radius_m: float = INTERLOCK_M
) -> Flag | None:
    """Flag when a contact on a box object lies within ``radius_m`` of a hinge pivot."""
    nearest = nearest_pivot_m(contact_points_m, pivots_m)
    if nearest > radius_m:
        return None
    return Flag(
        INTERLOCKING,
        f"a contact {1e3 * nearest:.2f} mm from a hinge pivot (< {1e3 * radius_m:g} mm)",
        nearest,
        radius_m,
    )
