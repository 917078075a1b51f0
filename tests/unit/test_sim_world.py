"""The pymunk world: calibration, tendon lock, inputs, contacts, blow-up handling."""

import math

import numpy as np
import pytest

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.health import SimulationUnstableError
from vel_gripper_sim.lab.bending import bending_sweep
from vel_gripper_sim.objects import PRESETS, ObjectSpec
from vel_gripper_sim.resolution import (
    Resolution,
    chain_layout,
    chain_modes,
    choose_resolution,
    max_joint_stiffness,
    segments_for_curvature,
    stable_dt_s,
)
from vel_gripper_sim.scenes import FREE_OPENING_M, close_on, lock_setting
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()
LAW = FoldLaw(MODEL)
FREE = SceneConfig(opening_m=FREE_OPENING_M, gravity_m_s2=0.0)


@pytest.fixture(scope="module")
def sweep():
    return bending_sweep(MODEL, law=LAW)


def test_free_bending_matches_model_within_1pct_both_modes(sweep):
    rows = sweep["rows"]
    assert {r["mode"] for r in rows} == {"full", "tip"}
    assert len(rows) == 2 * 14
    assert sweep["all_settled"]
    for r in rows:
        assert abs(r["error_pct"]) < 1.0, r
    # The sweep really bends: 130 kPa full mode is well past 90 degrees.
    full_130 = next(r for r in rows if r["mode"] == "full" and r["pressure_kpa"] == 130)
    assert full_130["sim_angle_deg"] > 90.0


def test_locked_folds_straight_in_free_bending(sweep):
    for r in sweep["rows"]:
        if r["mode"] == "tip":
            assert r["locked_max_abs_deg"] < 0.05, r


def test_locked_folds_stay_straight_under_contact():
    """The tendon holds the proximal folds straight while a block pushes on the fingers.

    The locked section is welded to the mount, so it gives nothing: measured 0.0
    exactly holding 202 g at 130 kPa (the old iterative lock gave 0.003 rad).
    """
    world = GripperWorld(MODEL, SceneConfig(opening_m=0.055, obj=PRESETS["block_202g"]), LAW)
    world.set_mode("tip")
    close_on(world, 130e3)
    world.release_object()
    world.step(0.5)
    st = world.state()
    locked = world.locked_folds
    assert locked == MODEL.geometry.n_folds - 3
    for f in st.fingers:
        assert np.all(f.fold_angle_rad[:locked] == 0.0)
        assert np.all(f.fold_angle_rad[locked:] > 0.05)  # the tip folds do bend


def test_mode_switch_back_to_full_frees_the_folds():
    world = GripperWorld(MODEL, FREE, LAW)
    world.set_mode("tip")
    world.set_pressure(80e3)
    world.settle()
    tip = world.state().fingers[0].bend_angle_rad
    world.set_mode("full")
    world.settle()
    full = world.state().fingers[0].bend_angle_rad
    assert tip == pytest.approx(float(MODEL.angle(80e3, 7)), rel=0.01)
    assert full == pytest.approx(float(MODEL.angle(80e3, 0)), rel=0.01)


def test_bad_inputs_leave_state_unchanged():
    world = GripperWorld(MODEL, FREE, LAW)
    world.set_pressure(50e3)
    with pytest.raises(ValueError, match="outside the model range"):
        world.set_pressure(-5.0)
    with pytest.raises(ValueError, match="mode 'half'"):
        world.set_mode("half")
    assert world.pressure_pa == 50e3
    assert world.mode == "full"
    with pytest.raises(ValueError, match="duration_s"):
        world.step(float("nan"))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"opening_m": 0.0}, "opening_m = 0.0"),
        ({"gravity_m_s2": -1.0}, "gravity_m_s2 = -1.0"),
        ({"on_instability": "ignore"}, "on_instability = 'ignore'"),
        ({"inertia_scale": 0.5}, "inertia_scale = 0.5"),
    ],
)
def test_scene_config_validation_names_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SceneConfig(**kwargs)


def test_object_wider_than_opening_rejected():
    with pytest.raises(ValueError, match="does not fit the opening"):
        GripperWorld(MODEL, SceneConfig(opening_m=0.03, obj=PRESETS["block_202g"]), LAW)


@pytest.mark.parametrize("free", [0, 10, 11])
def test_tip_free_folds_out_of_range_rejected(free):
    """The driver's range, [1, n_folds - 1]: tip mode must lock at least one fold."""
    with pytest.raises(ValueError, match=rf"tip_free_folds {free} must be in \[1, 9\]"):
        GripperWorld(MODEL, SceneConfig(tip_free_folds=free), LAW)


def test_the_old_set_tip_free_folds_warns_and_moves_the_preset():
    world = GripperWorld(MODEL, SceneConfig(), LAW)
    with pytest.warns(DeprecationWarning, match=r"set_tip_free_folds is deprecated; .*set_lock"):
        world.set_tip_free_folds(4)
    assert (world.tip_free_folds, world.locked_folds) == (4, 0)  # full mode: only the preset
    world.set_mode("tip")
    assert world.lock == Lock(10, 6)
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match=r"\[1, 9\]"):
        world.set_tip_free_folds(0)
    assert world.lock == Lock(10, 6)


def test_the_old_lock_setting_warns_and_gives_mode_and_free_folds():
    with pytest.warns(DeprecationWarning, match="lock_setting is deprecated"):
        assert lock_setting(MODEL, 4) == ("tip", 6)
    with pytest.warns(DeprecationWarning):
        assert lock_setting(MODEL, 0) == ("full", 3)


def test_all_but_one_fold_free_is_accepted_and_locks_one():
    world = GripperWorld(MODEL, SceneConfig(tip_free_folds=9), LAW)
    world.set_mode("tip")
    assert world.locked_folds == 1


def test_grasp_wrench_carries_the_weight():
    """Once held and at rest, the finger contact forces balance gravity on the object."""
    spec = PRESETS["block_207g"]
    world = GripperWorld(MODEL, SceneConfig(opening_m=0.055, obj=spec), LAW)
    close_on(world, 100e3)
    world.release_object()
    world.step(1.0)
    st = world.state()
    fx, fy, _tz = st.grasp_wrench
    weight = spec.mass_kg * 9.81
    assert fy == pytest.approx(weight, rel=0.05)
    assert abs(fx) < 0.05 * weight
    for f in st.fingers:
        assert f.normal_force_n > 0.5
        assert f.contact_length_m > 0.0
    assert st.contacts and {c.finger for c in st.contacts} == {"left", "right"}
    # Symmetric scene, symmetric squeeze.
    left, right = st.fingers
    assert left.normal_force_n == pytest.approx(right.normal_force_n, rel=0.1)


def test_dropped_without_pressure():
    spec = PRESETS["block_202g"]
    world = GripperWorld(MODEL, SceneConfig(opening_m=0.06, obj=spec), LAW)
    world.release_object()
    world.step(0.5)
    pose = world.state().object_pose
    assert pose is not None
    # Free fall: y = y0 - g t^2 / 2 (no contact on the way down).
    y0 = -(finger_dims(MODEL).base_length_m + spec.extent_m[1] / 2 + 0.002)
    assert pose[1] == pytest.approx(y0 - 0.5 * 9.81 * 0.25, abs=0.01)


def test_reset_restores_straight_fingers():
    world = GripperWorld(MODEL, FREE, LAW)
    world.set_mode("tip")
    world.set_pressure(100e3)
    world.step(0.3)
    world.reset()
    st = world.state()
    assert world.time_s == 0.0 and world.pressure_pa == 0.0 and world.mode == "full"
    assert np.allclose(st.fingers[0].fold_angle_rad, 0.0)


def test_blow_up_raises_with_a_clear_message():
    cfg = SceneConfig(
        opening_m=FREE_OPENING_M,
        gravity_m_s2=0.0,
        resolution=Resolution(1, 1.5e-3, 10),
        on_instability="raise",
    )
    world = GripperWorld(MODEL, cfg, LAW)
    world.set_pressure(130e3)
    with pytest.raises(SimulationUnstableError, match=r"blew up .* dt = 0.0015 s"):
        world.step(0.3)


def test_blow_up_recovers_by_substepping():
    cfg = SceneConfig(
        opening_m=FREE_OPENING_M, gravity_m_s2=0.0, resolution=Resolution(1, 1.5e-3, 10)
    )
    world = GripperWorld(MODEL, cfg, LAW)
    world.set_pressure(130e3)
    world.step(0.1)
    assert world.instability_events >= 1 and world.substeps >= 4
    world.step(2.5)
    st = world.state()
    # The substeps relax after a healthy second; this step is too coarse, so
    # the world blows up again and refines again instead of running garbage.
    assert st.instability_events >= 2
    assert np.all(np.isfinite(st.fingers[0].fold_angle_rad))
    assert st.fingers[0].bend_angle_rad == pytest.approx(float(MODEL.angle(130e3)), rel=0.01)


def test_substeps_relax_after_a_transient():
    """A violent step at a marginal dt substeps once, then returns to the base step."""
    cfg = SceneConfig(
        opening_m=FREE_OPENING_M, gravity_m_s2=0.0, resolution=Resolution(1, 0.4e-3, 10)
    )
    world = GripperWorld(MODEL, cfg, LAW)
    world.set_pressure(130e3)  # 0 -> 130 kPa at once: the free tips whip
    world.step(0.2)
    assert world.instability_events >= 1
    world.step(2.5)
    assert world.substeps == 1
    assert world.state().fingers[0].bend_angle_rad == pytest.approx(
        float(MODEL.angle(130e3)), rel=0.01
    )


def test_resolution_rule():
    dims = finger_dims(MODEL)
    assert segments_for_curvature(dims, math.inf) == 1
    assert segments_for_curvature(dims, 0.04) == 1
    assert segments_for_curvature(dims, 0.015) == 2
    assert segments_for_curvature(dims, 0.002) == 4  # capped
    free = choose_resolution(LAW, dims, None)
    contact = choose_resolution(LAW, dims, 0.015)
    assert free.segments_per_fold == 1 and contact.segments_per_fold == 2
    assert contact.iterations > free.iterations
    for res in (free, contact):
        layout = chain_layout(dims, res.segments_per_fold)
        omega = chain_modes(
            dims,
            layout,
            np.full(len(layout.joint_s_m), max_joint_stiffness(LAW, res.segments_per_fold)),
        )
        assert res.dt_s < stable_dt_s(omega, 0.7)


def test_concave_polygon_object_is_decomposed_and_collides():
    # An L-shaped contour (concave).
    verts = ((-0.02, -0.02), (0.02, -0.02), (0.02, 0.0), (0.0, 0.0), (0.0, 0.02), (-0.02, 0.02))
    spec = ObjectSpec("polygon", 0.1, vertices_m=verts, depth_m=0.07)
    world = GripperWorld(MODEL, SceneConfig(opening_m=0.05, obj=spec), LAW)
    assert len(world.object_shapes) >= 2
    assert sum(s.mass for s in world.object_shapes) == pytest.approx(0.1)
    close_on(world, 100e3)
    assert all(f.normal_force_n > 0.0 for f in world.state().fingers)


def test_object_overlapping_the_palm_rejected():
    spec = ObjectSpec("knife", 0.078, width_m=0.012, height_m=0.2, depth_m=0.09)
    with pytest.raises(ValueError, match="above the palm"):
        GripperWorld(MODEL, SceneConfig(opening_m=0.05, obj=spec), LAW)
