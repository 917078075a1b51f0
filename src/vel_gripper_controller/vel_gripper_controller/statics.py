"""Position and effort of a soft pneumatic finger, and the model-based joint-state estimate.

**Position** (rad): a finger's tip (bend) angle, the sum of its fold angles. In free
bending it is ``theta(P) = n_free phi(P)`` (paper eq 19), so a position goal maps to one
pressure for the current lock through the inverse model
``FingerModel.pressure_for_angle(theta, locked_folds)``. The reachable range for a lock
is ``0 .. theta(P_cap)``, with ``P_cap`` the controller's pressure cap (within the
model's domain).

**Effort** (N*m): the *contact moment* at the proximal free fold,
``M(P, phi) = P A d - V_tt W'(l(phi)) / k`` (``FingerModel.fold_moment``): the part of
the air moment the wall does not take up, which the object must supply to hold that fold
at its measured angle ``phi``. It is 0 in free bending (``phi = phi(P)``) and largest,
``P A d``, when contact holds the fold straight (``phi = 0``, ``W'(1) = 0``): the
*blocked moment*. The proximal free fold has the longest lever arm to any contact on the
finger, so its moment is the largest the finger applies.

**max_effort** (N*m) limits the pressure to the one whose blocked moment equals it,
``P = max_effort / (A d)``. Since ``W'(l) >= 0`` for ``l >= 1`` inside the model's
domain, ``M(P, phi) <= P A d`` for every ``phi >= 0``: no fold at any angle presses
harder than ``max_effort``. ``max_effort = 0`` means no limit (the cap applies), as
MoveIt sends when unset.

Pressures here are kPa (the ROS parameters' unit); the model takes Pa.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from vel_gripper_common.names import FINGERS, joint_names, parse_joint_name
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_model import FingerModel


@dataclass(frozen=True)
class Rejection:
    """Why a goal was refused: the field and a reason naming the value and the limit."""

    field: str
    reason: str

    def __str__(self) -> str:
        return f"{self.field}: {self.reason}"


def _finite(value: float) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def blocked_moment_per_pa(model: FingerModel) -> float:
    """``A d`` (m^3): the blocked moment of one fold held straight, per pascal."""
    return float(model.fold_moment(1.0, 0.0))


def blocked_moment_nm(model: FingerModel, pressure_kpa: float) -> float:
    """Moment of a fold held straight at ``pressure_kpa``: ``P A d`` (N*m)."""
    return pressure_kpa * PA_PER_KPA * blocked_moment_per_pa(model)


def pressure_for_effort_kpa(model: FingerModel, max_effort_nm: float) -> float:
    """The pressure whose blocked moment equals ``max_effort_nm`` (kPa); inf for 0 (no limit)."""
    if max_effort_nm == 0.0:
        return math.inf
    return max_effort_nm / blocked_moment_per_pa(model) / PA_PER_KPA


def contact_moment_nm(model: FingerModel, pressure_kpa: float, fold_angle_rad: float) -> float:
    """Effort of a fold at ``fold_angle_rad`` under ``pressure_kpa`` (N*m), see the module.

    The pressure is clamped into the model's domain (sensor noise around 0 or above the
    top). Positive: the fold presses on something; negative: it is bent further than the
    pressure holds it (deflating, or pulled open).
    """
    p_pa = clamp_pressure_pa(model, pressure_kpa)
    return float(model.fold_moment(p_pa, fold_angle_rad))


def clamp_pressure_pa(model: FingerModel, pressure_kpa: float) -> float:
    """``pressure_kpa`` in Pa, clamped into ``[0, domain max]``; ValueError if not finite."""
    if not _finite(pressure_kpa):
        raise ValueError(f"pressure {pressure_kpa!r} kPa is not finite")
    return min(max(pressure_kpa * PA_PER_KPA, 0.0), model.domain.max_pressure_pa)


def free_angle_rad(model: FingerModel, pressure_kpa: float, locked_folds: int) -> float:
    """Tip angle of a free finger (no contact) at ``pressure_kpa`` for the lock (rad)."""
    return float(model.angle(clamp_pressure_pa(model, pressure_kpa), locked_folds))


def reachable_range_rad(
    model: FingerModel, locked_folds: int, cap_kpa: float
) -> tuple[float, float]:
    """``(0, theta(P_cap))``: the tip angles a goal may ask for with this lock (rad)."""
    cap_pa = min(cap_kpa * PA_PER_KPA, model.domain.max_pressure_pa)
    return 0.0, float(model.angle(cap_pa, locked_folds))


def check_position(
    model: FingerModel, position_rad: float, locked_folds: int, cap_kpa: float
) -> Rejection | None:
    """None if ``position_rad`` is reachable with this lock under the cap, else the reason."""
    low, high = reachable_range_rad(model, locked_folds, cap_kpa)
    free = model.free_folds(locked_folds)
    if not _finite(position_rad):
        return Rejection("position", f"position {position_rad!r} rad is not finite")
    if not low <= position_rad <= high:
        return Rejection(
            "position",
            f"position {position_rad!r} rad is outside the reachable range "
            f"[{low:g}, {high:.6g}] rad ({free} free folds, cap {cap_kpa:g} kPa)",
        )
    return None


def check_max_effort(max_effort_nm: float) -> Rejection | None:
    """None if ``max_effort_nm`` is finite and >= 0 (0: no limit), else the reason."""
    if not _finite(max_effort_nm):
        return Rejection("max_effort", f"max_effort {max_effort_nm!r} N*m is not finite")
    if max_effort_nm < 0.0:
        return Rejection(
            "max_effort", f"max_effort {max_effort_nm!r} N*m is negative; the limit is 0 (none)"
        )
    return None


def pressure_for_position_kpa(model: FingerModel, position_rad: float, locked_folds: int) -> float:
    """The free-bending pressure that bends a finger to ``position_rad`` (kPa)."""
    return float(model.pressure_for_angle(position_rad, locked_folds)) / PA_PER_KPA


def estimate_joint_positions(
    model: FingerModel, pressure_kpa: float, locked_folds: int
) -> dict[str, float]:
    """Per-fold angles (rad) for hardware without angle sensors: free bending at the pressure.

    Keys are ``vel_gripper_common.names.joint_names(n_folds)`` in that order (left finger,
    then right, proximal first). The locked (proximal) folds read 0, every free fold
    ``phi(P)``. The pressure is clamped into the model's domain; ValueError if not finite
    or if ``locked_folds`` is impossible. It knows nothing of contact: a finger pressing
    on an object reads as if it bent freely.
    """
    n = model.geometry.n_folds
    model.free_folds(locked_folds)  # ValueError names a bad count
    phi = float(model.fold_angle(clamp_pressure_pa(model, pressure_kpa)))
    out: dict[str, float] = {}
    for name in joint_names(n):
        parsed = parse_joint_name(name)
        assert parsed is not None
        out[name] = phi if parsed[1] > locked_folds else 0.0
    return out


def fold_angles_from_joint_state(
    names: Sequence[str], positions: Sequence[float], n_folds: int
) -> dict[str, tuple[float, ...] | None]:
    """Each finger's fold angles (proximal first) from a JointState's names and positions.

    A finger is None unless all its ``n_folds`` folds are present with finite positions;
    names that are not fold joints are ignored.
    """
    found: dict[str, dict[int, float]] = {f: {} for f in FINGERS}
    for name, pos in zip(names, positions, strict=False):
        parsed = parse_joint_name(name)
        if parsed is not None and parsed[1] <= n_folds and _finite(pos):
            found[parsed[0]][parsed[1]] = float(pos)
    out: dict[str, tuple[float, ...] | None] = {}
    for finger, folds in found.items():
        complete = len(folds) == n_folds
        out[finger] = tuple(folds[i + 1] for i in range(n_folds)) if complete else None
    return out
