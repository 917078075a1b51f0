"""The quasi-static inertia rule, gravity on the real mass, and the batched health checks."""

import numpy as np
import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.health import SimulationUnstableError
from vel_gripper_sim.objects import PRESETS
from vel_gripper_sim.resolution import (
    INPUT_TAU_S,
    QS_ERROR_MARGIN,
    QS_MODE_RATIO,
    QS_TRAJECTORY_TARGET_PCT,
    Resolution,
    first_mode_rad_s,
    predicted_trajectory_error_pct,
    quasi_static_inertia_scale,
)
from vel_gripper_sim.scenes import FREE_OPENING_M
from vel_gripper_sim.world import CHECK_INTERVAL_S, GripperWorld
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()
LAW = FoldLaw(MODEL)
DIMS = finger_dims(MODEL)


def test_rule_picks_the_largest_scale_within_its_bounds():
    scale = quasi_static_inertia_scale(LAW, DIMS)
    assert scale == 32.0
    omega_1 = first_mode_rad_s(LAW, DIMS)
    omega_s = first_mode_rad_s(LAW, DIMS, 1, scale)
    assert omega_1 == pytest.approx(99.9, abs=0.1)
    assert omega_s == pytest.approx(79.5, abs=0.1)
    # The scaled first mode stays a decade above the regulator's corner 1/tau...
    assert omega_s * INPUT_TAU_S >= QS_MODE_RATIO
    # ...and its predicted trajectory error inside the margin; the next scale is not.
    predicted = predicted_trajectory_error_pct(omega_1, omega_s)
    assert predicted == pytest.approx(0.48, abs=0.01)
    assert predicted <= QS_ERROR_MARGIN * QS_TRAJECTORY_TARGET_PCT
    nxt = predicted_trajectory_error_pct(omega_1, first_mode_rad_s(LAW, DIMS, 1, 48.0))
    assert nxt > QS_ERROR_MARGIN * QS_TRAJECTORY_TARGET_PCT


def test_prediction_grows_with_the_scale_and_vanishes_at_one():
    omega_1 = first_mode_rad_s(LAW, DIMS)
    errs = [
        predicted_trajectory_error_pct(omega_1, first_mode_rad_s(LAW, DIMS, 1, s))
        for s in (1.0, 4.0, 16.0, 32.0)
    ]
    assert errs[0] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(errs) > 0)
    # A slower regulator makes the same scale more quasi-static.
    assert predicted_trajectory_error_pct(omega_1, 79.5, input_tau_s=0.5) < 0.6 * errs[-1]


def test_auto_scale_only_without_object_and_with_the_automatic_resolution():
    assert GripperWorld(MODEL, SceneConfig(), LAW).inertia_scale == 32.0
    block = SceneConfig(obj=PRESETS["block_202g"], adaptive=False)
    assert GripperWorld(MODEL, block, LAW).inertia_scale == 1.0
    fixed = SceneConfig(resolution=Resolution(1, 2e-4, 10))
    assert GripperWorld(MODEL, fixed, LAW).inertia_scale == 1.0
    assert GripperWorld(MODEL, SceneConfig(inertia_scale=4.0), LAW).inertia_scale == 4.0
    auto = GripperWorld(MODEL, SceneConfig(), LAW).resolution
    physical = GripperWorld(MODEL, SceneConfig(inertia_scale=1.0), LAW).resolution
    assert auto.dt_s / physical.dt_s == pytest.approx(3.2, abs=0.05)
    assert auto.iterations == 5


def test_scaling_keeps_the_mass_and_scales_only_the_moment():
    w1 = GripperWorld(MODEL, SceneConfig(inertia_scale=1.0), LAW)
    w32 = GripperWorld(MODEL, SceneConfig(inertia_scale=32.0), LAW)
    for b1, b32 in zip(w1.fingers[0].bodies, w32.fingers[0].bodies, strict=True):
        assert b32.mass == b1.mass
        assert b32.moment == pytest.approx(32.0 * b1.moment, rel=1e-12)
    # 11.4 g a finger, of which the mount (on the palm) is the rest.
    assert sum(b.mass for b in w1.fingers[0].bodies) == pytest.approx(10.8e-3, abs=0.05e-3)


def test_gravity_acts_on_the_real_mass():
    """Tip mode at 60 kPa under gravity: the curled tips sag by their real weight.

    Gravity loads the free folds off their model equilibrium; the settled angles
    are statics, so physical and scaled inertia must agree (they would not if
    gravity acted on a scaled mass).
    """
    angles = []
    for scale in (1.0, 32.0):
        world = GripperWorld(MODEL, SceneConfig(opening_m=0.25, inertia_scale=scale), LAW)
        world.set_mode("tip")
        world.set_pressure(60e3)
        assert world.settle(timeout_s=4.0, tol_rad_s=1e-4)
        angles.append(world.state(with_contacts=False).fingers[0].fold_angle_rad)
    sag = angles[0] - float(LAW.equilibrium_angle(60e3))
    assert np.max(np.abs(sag[-3:])) > 1e-4  # gravity does bend the free folds
    np.testing.assert_allclose(angles[1], angles[0], atol=2e-5)


def test_blow_up_still_fires_on_the_scaled_chain():
    cfg = SceneConfig(
        opening_m=FREE_OPENING_M,
        gravity_m_s2=0.0,
        inertia_scale=32.0,
        resolution=Resolution(1, 4e-3, 5),
        on_instability="raise",
    )
    world = GripperWorld(MODEL, cfg, LAW)
    world.set_pressure(130e3)
    with pytest.raises(SimulationUnstableError, match=r"blew up .* dt = 0.004 s"):
        world.step(0.5)


def test_state_between_checks_never_reports_a_blown_up_world():
    cfg = SceneConfig(
        opening_m=FREE_OPENING_M,
        gravity_m_s2=0.0,
        resolution=Resolution(1, 1.5e-3, 10),
        on_instability="raise",
    )
    world = GripperWorld(MODEL, cfg, LAW)
    world.set_pressure(130e3)
    world.step(0.045)  # 30 steps, short of the 33-step check interval
    assert world.steps_since_check == 30
    with pytest.raises(SimulationUnstableError):
        world.state()


def test_checks_keep_their_cadence_when_stepped_in_slices():
    world = GripperWorld(MODEL, SceneConfig(), LAW)
    world.set_pressure(100e3)
    calls = []
    dt = world.resolution.dt_s
    n_steps = round(0.5 / dt)
    per_check = round(CHECK_INTERVAL_S / dt)
    for _ in range(n_steps):
        before = world.health_checks
        world.step(dt)  # one step at a time, as a slow caller would
        if world.health_checks > before:
            calls.append(world.time_s)
    assert world.health_checks == len(calls) == n_steps // per_check == 9
    assert np.diff(calls) == pytest.approx(per_check * dt)
