"""The gripper's two modes and how many folds each one locks.

In **full** mode the tendon is free and every fold bends. In **tip** mode the tendon
is locked so that only the last ``tip_free_folds`` folds bend; the paper locks at the
third-last fold, hence :data:`DEFAULT_TIP_FREE_FOLDS`.
"""

from __future__ import annotations

from enum import StrEnum

#: Folds left free in tip mode by default: the paper locks at the third-last fold.
DEFAULT_TIP_FREE_FOLDS = 3
#: Folds per finger of the model's default (placeholder) geometry.
DEFAULT_N_FOLDS = 10
#: The most folds a finger may have (bounds the read-only ``n_folds`` parameter).
MAX_N_FOLDS = 30
#: The fewest folds a finger may have: tip mode must lock at least one.
MIN_N_FOLDS = 2


class GripperMode(StrEnum):
    """Which folds bend: all of them (``full``) or the distal ones only (``tip``)."""

    FULL = "full"
    TIP = "tip"


def tip_free_folds_range(n_folds: int) -> tuple[int, int]:
    """Valid ``tip_free_folds`` for a finger of ``n_folds`` folds: tip mode locks at least one."""
    return 1, n_folds - 1


def check_tip_free_folds(tip_free_folds: int, n_folds: int) -> str | None:
    """None if valid, else the reason naming the value and the range."""
    low, high = tip_free_folds_range(n_folds)
    if isinstance(tip_free_folds, bool) or not isinstance(tip_free_folds, int):
        return f"tip_free_folds {tip_free_folds!r} must be an integer"
    if not low <= tip_free_folds <= high:
        return f"tip_free_folds {tip_free_folds} must be in [{low}, {high}] for {n_folds} folds"
    return None


def locked_folds(n_folds: int, tip_free_folds: int, mode: GripperMode | str) -> int:
    """Proximal folds held straight by the tendon in ``mode`` (0 in full mode)."""
    return n_folds - tip_free_folds if GripperMode(mode) is GripperMode.TIP else 0
