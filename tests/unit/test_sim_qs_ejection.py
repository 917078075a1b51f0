"""The snapping release followed quasi-statically (quasi_static/ejection.py, issue 29
item 3): the cylinder the fingers shoot into the palm, its pull-out found by
displacement control, and displacement control where nothing jumps."""

from __future__ import annotations

import numpy as np
import pytest

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab.fidelity import closed_grasp
from vel_gripper_sim.quasi_static import NoEquilibriumError
from vel_gripper_sim.quasi_static.choice import EXPECTED_ERROR_PULL_OUT_PCT
from vel_gripper_sim.quasi_static.ejection import (
    PALM_GAP_M,
    descend,
    ejected_pull_out,
    is_ejection,
)
from vel_gripper_sim.quasi_static.grasp import ESCAPE_M, PULL_TOL_N, QuasiStaticGrasp
from vel_gripper_sim.quasi_static.screen import assess
from vel_gripper_sim.quasi_static.stability import lowest_eigenvalue
from vel_gripper_sim.scenes import FIXED_OPENING_M, PullSetup, pull_cylinder, pull_out_config
from vel_gripper_sim.world import PALM_RADIUS_M

#: The dynamic world's pull-out of the 20 mm cylinder at the 62 mm opening, full mode,
#: 70 kPa (benchmarks/results/sim_paper_dynamic.json).
DYNAMIC_PULL_OUT_N = 6.95


def _failed_release(
    model: FingerModel, law: FoldLaw, diameter_m: float, pressure_pa: float, setup: PullSetup
) -> tuple[QuasiStaticGrasp, NoEquilibriumError]:
    config = pull_out_config(model, pull_cylinder(diameter_m), setup)
    grasp = closed_grasp(model, config, Lock(model.geometry.n_folds, 0), pressure_pa, law)
    with pytest.raises(NoEquilibriumError) as caught:
        grasp.release_object()
    return grasp, caught.value


def test_the_snapping_release_is_followed_into_the_palm(model: FingerModel, law: FoldLaw) -> None:
    """The fingertips push the released 20 mm cylinder up past a limit point; from the
    palm its descent's peak is the pull-out, within the pull-out's expected error of the
    dynamic world's (measured -2.9 %), at a stable hand equilibrium."""
    setup = PullSetup(opening_m=FIXED_OPENING_M, law=law)
    grasp, error = _failed_release(model, law, 0.02, 70e3, setup)
    assert is_ejection(grasp)
    start_y = float(grasp.prob.support[1])
    palm, found = ejected_pull_out(grasp, error, 40.0)
    assert found.pull_out_n == pytest.approx(
        DYNAMIC_PULL_OUT_N, rel=EXPECTED_ERROR_PULL_OUT_PCT / 100
    )
    assert start_y - ESCAPE_M < found.peak_y_m < -(PALM_RADIUS_M + 0.01 + PALM_GAP_M)
    assert palm.prob.support[1] == pytest.approx(found.peak_y_m)
    hand = palm._solve(palm.q, patient=True)
    assert hand.converged and lowest_eigenvalue(hand.tangent)[0] > 0.0


def test_a_release_past_the_validated_pressures_is_not_followed(
    model: FingerModel, law: FoldLaw
) -> None:
    """The 30 mm cylinder on the table-top opening at 130 kPa also ejects, but above
    EJECTION_MAX_PRESSURE_PA: the release's error comes back (the lab falls back)."""
    grasp, error = _failed_release(model, law, 0.03, 130e3, PullSetup(law=law))
    assert is_ejection(grasp)
    with pytest.raises(NoEquilibriumError) as caught:
        ejected_pull_out(grasp, error, 40.0)
    assert caught.value is error


@pytest.mark.parametrize(("diameter_m", "pressure_pa"), [(0.03, 100e3), (0.02, 40e3)])
def test_without_a_jump_the_descent_gives_the_load_controlled_limit(
    model: FingerModel, law: FoldLaw, diameter_m: float, pressure_pa: float
) -> None:
    """From the released equilibrium, the object held where it settled and lowered reads
    the load-controlled pull's limit within twice its search resolution (measured:
    15.10 vs 15.16 N, 3.42 vs 3.47 N)."""
    config = pull_out_config(model, pull_cylinder(diameter_m), PullSetup(law=law))
    lock = Lock(model.geometry.n_folds, 0)
    loaded = closed_grasp(model, config, lock, pressure_pa, law)
    loaded.release_object()
    held = closed_grasp(model, config, lock, pressure_pa, law)
    held.release_object()
    limit = loaded.pull_out_force(40.0)
    start_y, nf = float(held.prob.support[1]), held.prob.n_free
    pose = held.q[2 * nf :].copy()
    held.prob.released, held.prob.support, held.q = False, pose, held.q[: 2 * nf].copy()
    found = descend(held, start_y - ESCAPE_M, 40.0)
    assert limit is not None and found.pull_out_n is not None
    assert found.pull_out_n == pytest.approx(limit, abs=2.0 * PULL_TOL_N)
    assert np.isfinite(found.peak_y_m) and found.peak_y_m < float(pose[1])


def test_the_screen_follows_an_ejection_without_a_flag(model: FingerModel, law: FoldLaw) -> None:
    """The same scene through the stability screen: the release ejects the cylinder in
    both closings (10 and 2.5 kPa steps), the descent is the answer, nothing is flagged,
    so the lab keeps it quasi-static."""
    config = pull_out_config(model, pull_cylinder(0.02), PullSetup(opening_m=FIXED_OPENING_M))
    found = assess(model, config, "full", 70e3, law, threshold_pct=0.4, pull_out=True)
    assert found.scene_step.ejected and found.finer_step.ejected
    assert found.flags == [] and found.unique
    assert found.scene_step.pull_out_n == pytest.approx(
        DYNAMIC_PULL_OUT_N, rel=EXPECTED_ERROR_PULL_OUT_PCT / 100
    )
