"""The tet10 finger (tetmesh.py, edge-refined) against the hex20 CI answer (about 30 s)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from vel_gripper_fe.solve import SolverOptions, solve_bending
from vel_gripper_fe.tetmesh import TetMeshOptions
from vel_gripper_model import FingerGeometry

REFERENCE = json.loads((Path(__file__).parent / "data" / "fe_two_fold_reference.json").read_text())
TWO_FOLDS = replace(FingerGeometry(), n_folds=2)
#: The coarsest level of the README's tet series (18k DOFs, near the hex CI mesh's 16k).
COARSE_TET = TetMeshOptions(element_size_m=4e-3, edge_size_m=1.5e-3, growth=0.5)
#: The tet answer lies this far below the hex CI mesh's (h3w2) at most. Chosen after seeing
#: it (README "Tetrahedral meshes": -3.2 %): the hex CI mesh is the more flexible one, and
#: the two meshes weight the tip block's points differently (the measure's share of it).
BELOW_HEX_CI_MAX_PCT = 5.0
FE_TIMEOUT_S = 600


@pytest.mark.timeout(FE_TIMEOUT_S)
def test_coarse_tet10_finger_agrees_with_the_hex20_ci_answer():
    ci = REFERENCE["ci"]
    opts = SolverOptions(max_step_pa=ci["pressure_pa"])
    r = solve_bending(TWO_FOLDS, [ci["pressure_pa"]], 0, mesh=COARSE_TET, options=opts).check()
    tip_deg = math.degrees(r.tip_angle_rad[0])
    below_pct = (ci["tip_angle_deg"] - tip_deg) / ci["tip_angle_deg"] * 100.0
    assert 0.0 < below_pct < BELOW_HEX_CI_MAX_PCT, (tip_deg, ci["tip_angle_deg"])
    folds = np.degrees(r.fold_angles_rad[0])
    assert folds.sum() == pytest.approx(tip_deg, rel=0.05)
    assert 0.0 < folds[0] < folds[1]  # the fold beside the short tip block bends most
    assert np.all(r.min_gap_m[0] < TWO_FOLDS.l_c)  # the walls bulge into the gaps
