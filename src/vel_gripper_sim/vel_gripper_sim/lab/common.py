"""What the lab's experiments share: the default model, one fold law per model and
process, and a sweep's worker pool."""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw

KPA = 1e3


def default_model() -> FingerModel:
    return FingerModel()


@functools.lru_cache(maxsize=4)
def cached_law(model: FingerModel) -> FoldLaw:
    """One FoldLaw per model and process (a sweep's workers each build their own)."""
    return FoldLaw(model)


def parallel_map(func: Callable[[Any], Any], cases: Sequence[Any], jobs: int = 1) -> list[Any]:
    """``func`` over ``cases`` in order, in ``jobs`` processes (1: in this one)."""
    if jobs <= 1:
        return [func(c) for c in cases]
    with ProcessPoolExecutor(jobs) as pool:
        return list(pool.map(func, cases))
