"""vel_gripper_fe.sweep: a tiny sweep on a LocalCluster, then the same sweep from the cache."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_fe.mesh import MeshOptions
from vel_gripper_fe.solve import SolverOptions
from vel_gripper_fe.sweep import (
    SweepCase,
    case_key,
    geometry_doc,
    result_from_json,
    result_to_json,
    run_sweep,
)
from vel_gripper_model import FingerGeometry

#: One fold, 4 mm elements, one through the wall: about 3k DOFs, a few seconds a solve.
TINY = MeshOptions(element_size_m=4e-3, wall_elements=1)
ONE_FOLD = replace(FingerGeometry(), n_folds=1)

#: FE tests take 5-60 s on a quiet machine and a few times that on a loaded one: more
#: than the suite's 120 s default, so that a busy CI machine cannot fail them.
FE_TIMEOUT_S = 600


def test_key_changes_with_every_input():
    base = SweepCase(ONE_FOLD, (10e3,), 0, TINY)
    variants = [
        replace(base, geometry=replace(ONE_FOLD, t_w=1.1e-3)),
        replace(base, pressures_pa=(11e3,)),
        replace(base, mesh=MeshOptions(3e-3, 1)),
        replace(base, mesh=replace(TINY, grading=0.5)),
        replace(base, options=SolverOptions(max_step_pa=5e3)),
        replace(base, geometry=replace(ONE_FOLD, n_folds=2), locked_folds=1),
        replace(base, geometry=replace(ONE_FOLD, tip_cap_thickness_m=0.8e-3)),
    ]
    keys = {case_key(c) for c in variants}
    assert case_key(base) not in keys and len(keys) == len(variants)
    assert case_key(base) == case_key(SweepCase(ONE_FOLD, (10e3,), 0, TINY))
    # no cap of its own: the key of a result cached before the field existed
    assert "tip_cap_thickness_m" not in geometry_doc(ONE_FOLD)


@pytest.mark.timeout(FE_TIMEOUT_S)
def test_sweep_runs_on_a_local_cluster_and_reruns_from_the_cache(tmp_path):
    cases = [
        SweepCase(ONE_FOLD, (10e3,), 0, TINY),
        SweepCase(replace(ONE_FOLD, t_w=1.0e-3), (10e3,), 0, TINY),
    ]
    first = run_sweep(cases, cache_dir=tmp_path, n_workers=1, progress=True)
    assert (first.computed, first.cached) == (2, 0)
    assert all(r.ok for r in first.results)
    thin, thick = first.results[1].tip_angle_rad[0], first.results[0].tip_angle_rad[0]
    assert thin > thick > 0.0  # thinner walls bend more: the cases were not swapped
    assert len(list(tmp_path.glob("*.json"))) == 2
    again = run_sweep(cases, cache_dir=tmp_path, scheduler_address="tcp://127.0.0.1:1")
    # All cached: no cluster is contacted (the address above would fail), nothing solved.
    assert (again.computed, again.cached) == (0, 2)
    for a, b in zip(first.results, again.results, strict=True):
        assert np.array_equal(a.tip_angle_rad, b.tip_angle_rad)
        assert a.message == b.message


def test_result_json_round_trip_keeps_nan_and_flags():
    from vel_gripper_fe.solve import solve_bending  # noqa: PLC0415

    r = solve_bending(ONE_FOLD, [0.0], 0, mesh=TINY)
    d = result_to_json(r)
    d["tip_angle_rad"] = [None]
    back = result_from_json(d)
    assert np.isnan(back.tip_angle_rad[0]) and back.status == r.status


def test_bad_sweep_arguments():
    with pytest.raises(ValueError, match="n_workers"):
        run_sweep([], n_workers=0)
    with pytest.raises(TypeError, match="SweepCase"):
        run_sweep([(ONE_FOLD, (1e3,))])  # type: ignore[list-item]
