"""The quasi-static fidelity against statics worked out independently of its solver:
free folds at the model's angle, every free joint's moment balance (the fold law against
the contact forces' moments), the object's force balance, the friction cone, a symmetric
pinch's symmetry."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.quasi_static import QuasiStaticGrasp, QuasiStaticState
from vel_gripper_sim.scenes import PULL_CLEARANCE_M, pull_cylinder, table_top_depth_m
from vel_gripper_sim.world_types import SceneConfig

D = 0.03
P = 100e3


def pull_config(model: FingerModel, friction: float = 0.8) -> SceneConfig:
    """The contact scenes' pull-out ramp: 30 mm cylinder at the table top, D + 1 mm."""
    spec = replace(pull_cylinder(D, friction), depth_m=table_top_depth_m(model, D))
    return SceneConfig(opening_m=D + 2 * PULL_CLEARANCE_M, gravity_m_s2=0.0, obj=spec)


@pytest.fixture(scope="module")
def closed(model: FingerModel, law: FoldLaw) -> QuasiStaticGrasp:
    g = QuasiStaticGrasp(model, pull_config(model), law)
    g.set_mode("tip")
    g.close_on(P)
    return g


@pytest.mark.parametrize("mode", ["full", "tip"])
def test_free_folds_sit_at_the_model_angle(model: FingerModel, law: FoldLaw, mode: str) -> None:
    spec = ObjectSpec("cylinder", 0.1, diameter_m=0.005, depth_m=0.3)  # never reached
    cfg = SceneConfig(opening_m=0.25, gravity_m_s2=0.0, obj=spec)
    g = QuasiStaticGrasp(model, cfg, law)
    g.set_mode(mode)
    g.close_on(P)
    st = g.state()
    free = slice(0, None) if mode == "full" else slice(model.geometry.n_folds - 3, None)
    for folds in st.fold_angle_rad:
        np.testing.assert_allclose(folds[free], float(model.fold_angle(P)), rtol=1e-6)
        if mode == "tip":
            assert np.all(folds[: model.geometry.n_folds - 3] == 0.0)
    assert st.contacts == []


def joint_residuals(g: QuasiStaticGrasp, st: QuasiStaticState, finger: int) -> np.ndarray:
    """Fold law plus the contact forces' moments about each free joint (N m), recomputed
    from the reported contacts and the chain's poses."""
    geom = g.prob.fingers[finger]
    folds = st.fold_angle_rad[finger]
    k = g.prob.k
    phi_all, _ = g.prob.split(g.q)
    phi = phi_all[finger]
    assert np.allclose(phi.reshape(-1, k).sum(axis=1), folds)
    pivots = geom.poses(phi)[:, :2]
    out = []
    name = ("left", "right")[finger]
    for j in range(g.prob.locked, geom.n):
        moment = float(g.law.moment(st.pressure_pa, k * phi[j]))
        for c in st.contacts:
            if c["body"] == name and c["segment"] >= j:
                lever = np.subtract(c["point_m"], pivots[j])
                f = c["force_on_finger_n"]
                moment += geom.sign * (lever[0] * f[1] - lever[1] * f[0])
        out.append(moment)
    return np.array(out)


def test_every_free_joint_balances_the_fold_law(closed: QuasiStaticGrasp) -> None:
    st = closed.state()
    assert min(st.normal_force_n) > 10.0  # a real squeeze, not a graze
    for finger in (0, 1):
        np.testing.assert_allclose(joint_residuals(closed, st, finger), 0.0, atol=1e-6)


def test_friction_stays_in_the_cone(closed: QuasiStaticGrasp) -> None:
    for c in closed.state().contacts:
        assert c["friction_force_n"] <= 0.8 * c["normal_force_n"] * (1 + 1e-9) + 1e-12


def test_symmetric_pinch_is_symmetric(closed: QuasiStaticGrasp) -> None:
    left, right = closed.state().normal_force_n
    assert left == pytest.approx(right, rel=1e-6)


def test_released_object_balances_the_pull(model: FingerModel, law: FoldLaw) -> None:
    g = QuasiStaticGrasp(model, pull_config(model), law)
    g.set_mode("tip")
    g.close_on(P)
    g.release_object()
    g.set_object_force(0.0, -5.0)
    st = g.state()
    on_object = -np.sum([c["force_on_finger_n"] for c in st.contacts], axis=0)
    np.testing.assert_allclose(on_object + np.array([0.0, -5.0]), 0.0, atol=1e-5)
    centre = np.array(st.object_pose[:2])
    torque = 0.0
    for c in st.contacts:
        (rx, ry), (fx, fy) = np.subtract(c["point_m"], centre), c["force_on_finger_n"]
        torque -= rx * fy - ry * fx
    assert abs(torque) < 1e-6
    assert abs(st.object_pose[0]) < 1e-9  # symmetric: no sideways drift
    for folds in st.fold_angle_rad:  # the rigid lock
        assert np.all(folds[: model.geometry.n_folds - 3] == 0.0)


def test_friction_held_grasp_depends_on_the_closing_path(model: FingerModel, law: FoldLaw) -> None:
    """Statically indeterminate: the closed tip grasp's force depends on the closing
    ramp's step (where each contact first touches sets the friction it carries) and
    converges as the step shrinks (measured: 17.229 N at 10 kPa, 16.683 N at 1 and
    0.5 kPa); without friction the step does not matter."""

    def closed_force(step_pa: float, friction: float = 0.8) -> float:
        g = QuasiStaticGrasp(model, pull_config(model, friction), law)
        g.set_mode("tip")
        g.close_on(P, step_pa)
        return float(np.mean(g.state().normal_force_n))

    coarse, fine, finer = closed_force(10e3), closed_force(1e3), closed_force(0.5e3)
    assert fine == pytest.approx(finer, rel=1e-4)
    assert coarse > fine * 1.02
    assert closed_force(10e3, 0.0) == pytest.approx(closed_force(1e3, 0.0), rel=1e-6)
    with pytest.raises(ValueError, match="closing step"):
        QuasiStaticGrasp(model, pull_config(model), law).close_on(P, 0.0)
