"""The quasi-static pull-out in full mode against the stored dynamic figure (the lab's
``pull_out_force``, 5 N/s, escape at 10 mm: 14.6 N for the 30 mm cylinder at 100 kPa,
pymunk, 2026-12-25). Its own file: the full-mode closing and release are the slowest
quasi-static scene (~5-10 s under load)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.quasi_static import QuasiStaticGrasp
from vel_gripper_sim.scenes import PULL_CLEARANCE_M, pull_cylinder, table_top_depth_m
from vel_gripper_sim.world_types import SceneConfig

D, P = 0.03, 100e3
PULL_OUT_FULL_N = 14.6
#: As the tip-mode pull-out's (test_sim_qs_reference.py): measured +3.8 %.
PULL_OUT_RTOL = 0.05


def test_full_mode_pull_out_passes_the_hinge(model: FingerModel, law: FoldLaw) -> None:
    """In full mode the contact passes from one segment to the next under the pull; it
    keeps its stick force there (without that the search stopped at a spurious 10.5 N
    limit, 28 % short)."""
    spec = replace(pull_cylinder(D, 0.8), depth_m=table_top_depth_m(model, D))
    cfg = SceneConfig(opening_m=D + 2 * PULL_CLEARANCE_M, gravity_m_s2=0.0, obj=spec)
    g = QuasiStaticGrasp(model, cfg, law)
    g.close_on(P)
    g.release_object()
    force = g.pull_out_force(40.0)
    assert force is not None
    assert force == pytest.approx(PULL_OUT_FULL_N, rel=PULL_OUT_RTOL)
