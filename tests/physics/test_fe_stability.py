"""vel_gripper_fe.stability.probe_path: the probed path is solve_bending's, its tangent modes
are well formed, and a forced failure is reported (a 2-fold coarse finger, seconds)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_fe.mesh import MeshOptions
from vel_gripper_fe.solve import SolverOptions, solve_bending
from vel_gripper_fe.stability import probe_path
from vel_gripper_model import FingerGeometry

TWO_FOLDS = replace(FingerGeometry(), n_folds=2)
COARSE = MeshOptions(element_size_m=4e-3, wall_elements=1)
PRESSURES_PA = (10e3, 20e3)
FE_TIMEOUT_S = 600


@pytest.fixture(scope="module")
def probe():
    return probe_path(TWO_FOLDS, PRESSURES_PA, mesh=COARSE, n_modes=3)


@pytest.mark.timeout(FE_TIMEOUT_S)
def test_probe_follows_the_solvers_path(probe):
    r = solve_bending(TWO_FOLDS, PRESSURES_PA, mesh=COARSE)
    assert probe.stopped_above_pa is None
    got = np.array([s.fold_angles_rad for s in probe.states])
    np.testing.assert_allclose(got, r.fold_angles_rad, rtol=1e-6)
    assert [s.newton_iterations for s in probe.states] == r.newton_iterations.tolist()


@pytest.mark.timeout(FE_TIMEOUT_S)
def test_modes_are_well_formed(probe):
    for s in probe.states:
        assert s.eigenvalues.shape == (3,)
        assert np.all(np.diff(s.eigenvalues) >= 0.0)
        assert s.eigenvalues[0] > 0.0  # a stable state, far from any limit point
        # shares over the blocks and the hinge points between them cover the whole mode
        np.testing.assert_allclose(s.mode_share.sum(axis=1), 1.0, rtol=1e-9)
        assert 0.5 < s.min_volume_ratio <= 1.5


@pytest.mark.timeout(FE_TIMEOUT_S)
def test_a_failed_increment_is_reported():
    opts = SolverOptions(max_newton_iterations=1, max_cuts=0)
    p = probe_path(TWO_FOLDS, PRESSURES_PA, mesh=COARSE, options=opts, n_modes=2)
    assert p.stopped_above_pa == 0.0
    assert p.states == ()
    assert len(p.failed_residuals) == 1
