"""vel_gripper_fe.solve_bending: the CI-sized finger against a stored fine-mesh answer, the
tendon lock, wall-contact detection and a forced non-convergence (about a minute in all)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vel_gripper_fe.mesh import MeshOptions
from vel_gripper_fe.solve import (
    STATUS_CONTACT,
    STATUS_NOT_CONVERGED,
    FEConvergenceError,
    SolverOptions,
    solve_bending,
)
from vel_gripper_model import FingerGeometry

REFERENCE = json.loads((Path(__file__).parent / "data" / "fe_two_fold_reference.json").read_text())
TWO_FOLDS = replace(FingerGeometry(), n_folds=2)
COARSE = MeshOptions(element_size_m=4e-3, wall_elements=1)
#: The CI mesh (2 folds, 3 mm, 2 elements through each wall) may be this much above the fine
#: answer (h = 1 mm, 3 through the wall): its measured discretisation error is +9.5 %, and
#: every refinement so far lowered the angle (the reference file lists the levels).
CI_TOLERANCE_PCT = 12.0
#: It must reproduce its own stored answer this closely (a regression check).
REGRESSION_TOLERANCE_PCT = 0.5
#: A locked fold may turn at most this much (deg) while the free fold turns 8-21 deg.
LOCKED_FOLD_MAX_DEG = 0.5

#: FE tests take 5-60 s on a quiet machine and a few times that on a loaded one: more
#: than the suite's 120 s default, so that a busy CI machine cannot fail them.
FE_TIMEOUT_S = 600


@pytest.fixture(scope="module")
def ci_result():
    ci = REFERENCE["ci"]
    mesh = MeshOptions(ci["element_size_m"], ci["wall_elements"])
    # One 20 kPa increment (7 Newton iterations): the hyperelastic answer does not depend
    # on the load path, so it matches the stored two-increment one to Newton's tolerance.
    opts = SolverOptions(max_step_pa=ci["pressure_pa"])
    return solve_bending(TWO_FOLDS, [ci["pressure_pa"]], 0, mesh=mesh, options=opts)


@pytest.mark.timeout(FE_TIMEOUT_S)
def test_ci_finger_is_within_the_stated_percent_of_the_fine_mesh(ci_result):
    r = ci_result.check()
    tip_deg = math.degrees(r.tip_angle_rad[0])
    fine = REFERENCE["fine"]["tip_angle_deg"]
    assert 0.0 < (tip_deg - fine) / fine * 100.0 < CI_TOLERANCE_PCT, (tip_deg, fine)
    own = REFERENCE["ci"]["tip_angle_deg"]
    assert abs(tip_deg - own) / own * 100.0 < REGRESSION_TOLERANCE_PCT, (tip_deg, own)
    # The fold beside the short tip block carries most of a 2-fold finger's bend.
    folds = np.degrees(r.fold_angles_rad[0])
    assert folds.sum() == pytest.approx(tip_deg, rel=0.05)
    assert 0.0 < folds[0] < folds[1]
    assert np.all(r.min_gap_m[0] < TWO_FOLDS.l_c)  # the walls bulge into the gaps
    assert r.dofs == REFERENCE["ci"]["dofs"] and r.newton_iterations[0] > 0


@pytest.mark.timeout(FE_TIMEOUT_S)
def test_lock_holds_the_locked_fold_and_contact_stops_the_solve():
    r = solve_bending(
        TWO_FOLDS, [20e3, 50e3, 150e3], 1, mesh=COARSE, options=SolverOptions(max_step_pa=30e3)
    )
    folds = np.degrees(r.fold_angles_rad)
    assert r.converged.tolist() == [True, True, False]
    assert np.all(np.abs(folds[:2, 0]) < LOCKED_FOLD_MAX_DEG), folds
    assert np.all(folds[:2, 1] > 5.0), folds
    # With its top held, fold 1's walls bulge into their gap until they touch: the solve
    # stops there, says so, and leaves 150 kPa unanswered.
    assert r.status == STATUS_CONTACT and r.contact_fold == 1
    assert 50e3 < r.contact_pressure_pa < 150e3
    assert 50e3 <= r.last_converged_pressure_pa < r.contact_pressure_pa
    assert np.isnan(r.tip_angle_rad[2]) and "touch" in r.message
    with pytest.raises(FEConvergenceError, match="touch"):
        r.check()


def test_forced_non_convergence_reports_the_last_converged_pressure():
    one_fold = replace(FingerGeometry(), n_folds=1)
    # No step cuts allowed and Newton capped at 8 iterations: the increments grow by 1.5x
    # after each success until one fails, and the solve must stop there and say so.
    opts = SolverOptions(max_step_pa=250e3, max_cuts=0, max_newton_iterations=8)
    r = solve_bending(one_fold, [10e3, 250e3], 0, mesh=COARSE, options=opts)
    assert r.status == STATUS_NOT_CONVERGED
    assert r.converged.tolist() == [True, False]
    last = r.last_converged_pressure_pa
    assert 10e3 <= last < 250e3
    assert np.isfinite(r.tip_angle_rad[0]) and np.isnan(r.tip_angle_rad[1])
    assert f"{last:.6g} Pa (last converged)" in r.message and "250000 Pa" in r.message
    assert r.newton_iterations[1] > 0
    with pytest.raises(FEConvergenceError, match="last converged"):
        r.check()
