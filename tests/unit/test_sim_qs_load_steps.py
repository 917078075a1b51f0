"""The quasi-static load stepping: a size that keeps failing is retried ever more rarely,
and a released round object's failing Newton runs end early (the full-mode hold's
evaluations, its answer pinned)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.quasi_static import QuasiStaticGrasp
from vel_gripper_sim.scenes import PULL_CLEARANCE_M, pull_cylinder, table_top_depth_m
from vel_gripper_sim.world_types import SceneConfig

D = 0.03
P = 100e3
#: The full-mode hold's answer (the 10:22 run of benchmarks/quasi_static.py, N a finger).
HOLD_FULL_N = 3.703753700019793


class _Stub:
    """Only what ``QuasiStaticGrasp._load`` touches: a step holds if it is at most
    ``limit`` of the load."""

    def __init__(self, limit: float) -> None:
        self.limit = limit
        self.tried: list[tuple[float, bool]] = []

    def _try(self, load: tuple[str, float]) -> bool:
        held = load[1] <= self.limit
        self.tried.append((load[1], held))
        return held


def test_a_size_that_keeps_failing_is_retried_after_twice_as_many_steps() -> None:
    stub = _Stub(limit=1.0 / 16.0)
    QuasiStaticGrasp._load(stub, lambda a: None, "release", 1.0)  # type: ignore[arg-type]
    failed = [size for size, held in stub.tried if not held]
    # 1, 1/2, 1/4, 1/8 from the start; then 1/8 after 2, 4 and 8 held steps of 1/16 (2**f
    # after its f-th failure); retried after every 2 it would fail 11 times, not 7.
    assert failed == [1.0, 0.5, 0.25, 0.125, 0.125, 0.125, 0.125]
    assert sum(size for size, held in stub.tried if held) == pytest.approx(1.0)


def test_a_size_that_holds_again_is_grown_to_after_two_steps() -> None:
    class Once(_Stub):
        def _try(self, load: tuple[str, float]) -> bool:
            held = not (load[1] == 1.0 and not self.tried)  # only the first try fails
            self.tried.append((load[1], held))
            return held

    stub = Once(limit=1.0)
    QuasiStaticGrasp._load(stub, lambda a: None, "pressure", 1.0)  # type: ignore[arg-type]
    assert stub.tried == [(1.0, False), (0.5, True), (0.5, True)]


def _full_hold(model: FingerModel, law: FoldLaw) -> Any:
    spec = replace(pull_cylinder(D, 0.8), depth_m=table_top_depth_m(model, D), mass_kg=0.3)
    cfg = SceneConfig(opening_m=D + 2 * PULL_CLEARANCE_M, gravity_m_s2=9.81, obj=spec)
    g = QuasiStaticGrasp(model, cfg, law)
    g.set_mode("full")
    g.close_on(P)
    g.release_object()
    return g


def test_the_full_mode_hold_takes_fewer_evaluations_to_the_same_answer(
    model: FingerModel, law: FoldLaw
) -> None:
    g = _full_hold(model, law)
    # 207 before its release's failing runs ended early (47 -> 11 evaluations), 171 after.
    assert g.evaluations <= 180
    for force in g.state().normal_force_n:
        assert force == pytest.approx(HOLD_FULL_N, rel=1e-6)
