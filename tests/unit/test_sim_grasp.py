"""Each of the paper's objects is held at its documented pressure and mode (GRASP_PLANS)."""

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab.grasp import grasp_experiment
from vel_gripper_sim.scenes import GRASP_PLANS, GraspPlan

MODEL = FingerModel()
LAW = FoldLaw(MODEL)


@pytest.mark.parametrize("plan", GRASP_PLANS, ids=lambda p: p.obj)
def test_paper_object_is_held(plan):
    r = grasp_experiment(MODEL, plan, law=LAW)
    assert r["held"], r
    assert r["final_speed_m_s"] < 0.005
    assert r["displacement_mm"] < 25.0  # settles into the grasp, does not slide out
    # The fingers carry the weight: vertical contact force equals m g.
    assert r["grasp_wrench"][1] == pytest.approx(r["weight_n"], rel=0.05)


def test_too_little_pressure_drops_the_bottle():
    plan = GraspPlan("spray_bottle_435g", "full", 10e3, "power", 0.066)
    r = grasp_experiment(MODEL, plan, law=LAW)
    assert not r["held"]
    assert r["displacement_mm"] > 100.0
