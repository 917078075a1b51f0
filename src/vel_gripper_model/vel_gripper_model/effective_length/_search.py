"""How a choice evaluates the lock counts for one outline: :class:`TableSearch` (the fast
default, on the cached tables) or :class:`BruteForceSearch` (the reference)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Final, Protocol

from ..bending import FingerModel
from ._common import Candidate
from ._decide import _finite_positive, _Problem
from ._geometry import _Outline
from ._oracle import BRUTE_FORCE_STEP_PA, _brute_evaluate
from ._tables import tables_for


class Search(Protocol):
    """How a choice evaluates the lock counts for one outline: :class:`TableSearch` (the
    fast default) or :class:`BruteForceSearch` (the reference)."""

    def evaluator(
        self, model: FingerModel, problem: _Problem
    ) -> Callable[[_Outline], list[Candidate]]: ...


@dataclass(frozen=True)
class TableSearch:
    """The fast search: the cached shape tables of :func:`tables_for`, the touch angle
    bracketed on them, the escape path in PATH_COARSE + PATH_FINE steps."""

    def evaluator(
        self, model: FingerModel, problem: _Problem
    ) -> Callable[[_Outline], list[Candidate]]:
        tables = tables_for(model)
        phi_cap = tables.phi_at(problem.cap_pa)
        return lambda o: tables.evaluate(
            o, phi_cap, problem.cap_pa, problem.tolerance_m, problem.friction
        )


@dataclass(frozen=True)
class BruteForceSearch:
    """The reference: every lock x a pressure grid of ``pressure_step_pa``, one
    :meth:`FingerModel.centerline` per point and per escape-path step, maximised over the
    grid rather than relying on the hold's monotonicity in P. Slow (about 10^4 solves):
    for the benchmark and the tests."""

    pressure_step_pa: float = BRUTE_FORCE_STEP_PA

    def __post_init__(self) -> None:
        _finite_positive("pressure_step_pa", self.pressure_step_pa, "Pa")

    def evaluator(
        self, model: FingerModel, problem: _Problem
    ) -> Callable[[_Outline], list[Candidate]]:
        return lambda o: _brute_evaluate(
            model, o, problem.cap_pa, problem.tolerance_m, problem.friction,
            self.pressure_step_pa,
        )  # fmt: skip


TABLES: Final = TableSearch()
