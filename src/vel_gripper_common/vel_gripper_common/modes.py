"""The gripper's two modes and how many folds each one locks.

In **full** mode the tendon is free and every fold bends. In **tip** mode the tendon
is locked so that only the last ``tip_free_folds`` folds bend; the paper locks at the
third-last fold, hence :data:`DEFAULT_TIP_FREE_FOLDS`. The lock itself, and every sum
between free and locked folds, is :class:`vel_gripper_common.lock.Lock`.
"""

from __future__ import annotations

import importlib
import warnings
from enum import StrEnum
from typing import Any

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


# Deprecated spellings: the lock is :class:`vel_gripper_common.lock.Lock` now. They are
# looked up lazily (PEP 562) because ``lock`` imports this module; see docs/ros-api.md.
_DEPRECATED = {
    "tip_free_folds_range": 'vel_gripper_common.lock.fold_range(n_folds, "tip_free_folds")',
    "check_tip_free_folds": 'vel_gripper_common.lock.Lock.check(n_folds, value, "tip_free_folds")',
    "locked_folds": "vel_gripper_common.lock.Lock.for_mode(n_folds, mode, tip_free_folds)"
    ".locked_folds",
}


def _tip_free_folds_range(n_folds: int) -> tuple[int, int]:
    return _lock().fold_range(n_folds, "tip_free_folds")  # type: ignore[no-any-return]


def _check_tip_free_folds(tip_free_folds: int, n_folds: int) -> str | None:
    return _lock().Lock.check(n_folds, tip_free_folds, "tip_free_folds")  # type: ignore[no-any-return]


def _locked_folds(n_folds: int, tip_free_folds: int, mode: GripperMode | str) -> int:
    return _lock().Lock.for_mode(n_folds, mode, tip_free_folds).locked_folds  # type: ignore[no-any-return]


def _lock() -> Any:
    return importlib.import_module("vel_gripper_common.lock")


def __getattr__(name: str) -> Any:
    if name in _DEPRECATED:
        warnings.warn(
            f"vel_gripper_common.modes.{name} is deprecated; use {_DEPRECATED[name]}",
            DeprecationWarning,
            stacklevel=2,
        )
        return globals()[f"_{name}"]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
