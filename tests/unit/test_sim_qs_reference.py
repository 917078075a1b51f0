"""The quasi-static fidelity against stored dynamic-reference figures, and the scenes it
declines (the caller falls back to the dynamic world).

Stored figures (pymunk, 2026-12-25, the contact scenes' fine reference: k = 2, a quarter
of the fixed step = 0.030 ms, 40 iterations; ``benchmarks/quasi_static.py`` recomputes
them in its run): the pull-out ramp's grasp (30 mm cylinder, tip, 100 kPa) closed on
with friction 0 gives 16.134 / 16.040 N and fold angles 7-9 of 0.1058 / 0.2401 /
0.2429 rad; with the scene's friction 0.8 the fold angles are 0.1058 / 0.2403 / 0.2429
rad; the lab's pull-out of that grasp (5 N/s, escape at 10 mm) is 33.2 N.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.objects import PRESETS
from vel_gripper_sim.quasi_static import QuasiStaticGrasp, UnsupportedSceneError
from vel_gripper_sim.scenes import (
    GRASP_PLANS,
    PULL_CLEARANCE_M,
    plan_scene,
    pull_cylinder,
    table_top_depth_m,
)
from vel_gripper_sim.world_types import SceneConfig

D, P = 0.03, 100e3
#: Stored dynamic figures (module doc).
FRICTIONLESS_FORCES_N = (16.134, 16.040)
FRICTIONLESS_FOLDS_RAD = (0.1058, 0.2401, 0.2429)
FRICTION_FOLDS_RAD = (0.1058, 0.2403, 0.2429)
PULL_OUT_N = 33.2
#: Tolerances: the frictionless grasp is statically determinate, so the two fidelities
#: must agree to the 1 % goal and better (measured 0.02 %); the fold angles to 1 mrad
#: (measured 0.4 mrad); the pull-out, friction-dominated and escaping dynamically only
#: after the limit load, to 5 % (measured 3.6 %, the quasi-static limit load lower).
FORCE_RTOL = 0.005
ANGLE_ATOL_RAD = 1e-3
PULL_OUT_RTOL = 0.05


def ramp_grasp(model: FingerModel, law: FoldLaw, friction: float) -> QuasiStaticGrasp:
    spec = replace(pull_cylinder(D, friction), depth_m=table_top_depth_m(model, D))
    cfg = SceneConfig(opening_m=D + 2 * PULL_CLEARANCE_M, gravity_m_s2=0.0, obj=spec)
    g = QuasiStaticGrasp(model, cfg, law)
    g.set_mode("tip")
    g.close_on(P)
    return g


def test_frictionless_grasp_matches_the_dynamic_reference(model: FingerModel, law: FoldLaw) -> None:
    st = ramp_grasp(model, law, 0.0).state()
    mean_ref = float(np.mean(FRICTIONLESS_FORCES_N))
    for f in st.normal_force_n:
        assert f == pytest.approx(mean_ref, rel=FORCE_RTOL)
    np.testing.assert_allclose(
        st.fold_angle_rad[0][7:], FRICTIONLESS_FOLDS_RAD, atol=ANGLE_ATOL_RAD
    )


def test_grasp_with_friction_bends_as_the_dynamic_reference(
    model: FingerModel, law: FoldLaw
) -> None:
    st = ramp_grasp(model, law, 0.8).state()
    for folds in st.fold_angle_rad:
        np.testing.assert_allclose(folds[7:], FRICTION_FOLDS_RAD, atol=ANGLE_ATOL_RAD)


def test_pull_out_matches_the_dynamic_pull_out(model: FingerModel, law: FoldLaw) -> None:
    g = ramp_grasp(model, law, 0.8)
    g.release_object()
    force = g.pull_out_force(40.0)
    assert force is not None
    assert force == pytest.approx(PULL_OUT_N, rel=PULL_OUT_RTOL)


def test_the_tension_only_lock_is_declined(model: FingerModel, law: FoldLaw) -> None:
    cfg = SceneConfig(obj=PRESETS["block_202g"], lock_law="tension_only")
    with pytest.raises(UnsupportedSceneError, match="only the rigid tendon lock"):
        QuasiStaticGrasp(model, cfg, law)


def test_fingers_touching_each_other_are_declined(model: FingerModel, law: FoldLaw) -> None:
    """The bottle's power grasp: the fingertips meet under the bottle while it is still
    on its support (the dynamic reference shows no finger-object force then)."""
    plan = next(p for p in GRASP_PLANS if p.obj == "spray_bottle_435g")
    spec, opening = plan_scene(model, plan)
    g = QuasiStaticGrasp(model, SceneConfig(opening_m=opening, obj=spec), law)
    g.set_mode(plan.mode)
    with pytest.raises(UnsupportedSceneError, match="fingers touch each other"):
        g.close_on(plan.pressure_pa)
