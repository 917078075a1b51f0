"""The adaptive contact fidelity (SceneConfig.adaptive): quasi-static while nothing is
free, physical and finer while a free object moves, finer still while it is pulled, not
stepped at rest."""

import math
from pathlib import Path

import numpy as np
import pytest
from sim_pivots import pivot_separation_m

from vel_gripper_model import FingerModel
from vel_gripper_sim.fidelity import REST_FORCE_CHECKS, Phase
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.resolution import (
    DYNAMIC_DT_FRACTION,
    DYNAMIC_ITERATIONS,
    LOADED_DT_FRACTION,
    LOADED_ITERATIONS,
    Resolution,
    choose_contact_fidelity,
    choose_resolution,
)
from vel_gripper_sim.scenes import (
    GRASP_PLANS,
    close_on,
    plan_scene,
)
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()
LAW = FoldLaw(MODEL)
BOTTLE = next(p for p in GRASP_PLANS if p.obj == "spray_bottle_435g")
HOLD_S = 1.0
BOTTLE_RADIUS_M = plan_scene(MODEL, BOTTLE)[0].min_radius_m


KNIFE = next(p for p in GRASP_PLANS if p.obj == "knife_78g")
KNIFE_RADIUS_M = plan_scene(MODEL, KNIFE)[0].min_radius_m
CHUNK_S = 0.01
BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def plan_world(plan=BOTTLE, **config) -> GripperWorld:
    spec, opening = plan_scene(MODEL, plan)
    config = {"opening_m": opening, **config}
    world = GripperWorld(MODEL, SceneConfig(obj=spec, **config), LAW)
    world.set_mode(plan.mode)
    return world


def held_bottle(**config) -> GripperWorld:
    world = plan_world(**config)
    close_on(world, BOTTLE.pressure_pa)
    world.release_object()
    world.step(HOLD_S)
    return world


def test_the_rule_scales_the_base_step_and_splits_it_while_dynamic():
    dims = finger_dims(MODEL)
    base, fid = choose_contact_fidelity(LAW, dims, BOTTLE_RADIUS_M)
    physical = choose_resolution(LAW, dims, BOTTLE_RADIUS_M)
    assert fid.quasi_static_scale == 32.0 and fid.dynamic_scale == 1.0
    assert base.dt_s > 3.0 * physical.dt_s
    # A dynamic substep is at most DYNAMIC_DT_FRACTION of the physical chain's step.
    assert base.dt_s / fid.dynamic_substeps <= DYNAMIC_DT_FRACTION * physical.dt_s + 1e-12
    assert fid.dynamic_iterations == DYNAMIC_ITERATIONS > base.iterations
    # Loaded: at most LOADED_DT_FRACTION of it, so more substeps than dynamic.
    assert base.dt_s / fid.loaded_substeps <= LOADED_DT_FRACTION * physical.dt_s + 1e-12
    assert fid.loaded_substeps > fid.dynamic_substeps
    assert fid.loaded_iterations == LOADED_ITERATIONS


def test_on_by_default_and_off_with_a_fixed_resolution():
    assert plan_world().fidelity is not None
    assert plan_world(adaptive=False).fidelity is None
    fixed = plan_world(adaptive=True, resolution=Resolution(1, 2.5e-4, 20))
    assert fixed.fidelity is None
    fixed.step(0.2)
    assert fixed.phase is Phase.QUASI_STATIC and fixed.inertia_scale == 1.0


def test_phases_follow_the_object_and_the_inputs():
    wide = plan_world(adaptive=True, opening_m=0.12)
    wide.set_pressure(20e3)  # the fingers swing in, far from the supported object
    wide.step(0.1)
    assert wide.phase is Phase.QUASI_STATIC
    assert wide.fidelity is not None and wide.inertia_scale == wide.fidelity.quasi_static_scale
    world = plan_world(adaptive=True)  # the plan's 66 mm: 3 mm a side, near from the start
    fid = world.fidelity
    assert fid is not None and world.inertia_scale == fid.quasi_static_scale
    world.set_pressure(20e3)
    world.step(0.1)
    assert world.phase is Phase.DYNAMIC and world.inertia_scale == 1.0
    close_on(world, BOTTLE.pressure_pa)  # they press on it, then come to rest
    assert world.phase is Phase.REST  # close_on settles
    world.set_pressure(BOTTLE.pressure_pa - 5e3)  # in contact, an input wakes it dynamic
    assert world.phase is Phase.DYNAMIC
    world.set_pressure(BOTTLE.pressure_pa)
    world.settle()
    assert world.phase is Phase.REST
    world.release_object()  # wakes at once, physical and finer
    assert world.phase is Phase.DYNAMIC
    assert world.inertia_scale == 1.0 and world.space.iterations == fid.dynamic_iterations
    world.step(HOLD_S)
    assert world.phase is Phase.REST
    # At rest the space is not stepped: the pose is bit-identical, time passes.
    before = world.state()
    t0 = world.time_s
    world.step(0.5)
    after = world.state()
    assert world.time_s == pytest.approx(t0 + 0.5, abs=world.resolution.dt_s)
    assert after.object_pose == before.object_pose
    assert [f.normal_force_n for f in after.fingers] == [f.normal_force_n for f in before.fingers]
    assert min(f.normal_force_n for f in after.fingers) > 1.0  # still held, forces reported
    # Any input change wakes it before the next step; a force on it makes it loaded.
    world.set_object_force(0.0, -1.0)
    assert world.phase is Phase.LOADED
    assert world.inertia_scale == 1.0 and world.space.iterations == fid.loaded_iterations
    world.step(0.05)
    assert world.state().object_pose != before.object_pose
    world.set_object_force(0.0, 0.0)  # the load taken off: dynamic again, at once
    assert world.phase is Phase.DYNAMIC and world.space.iterations == fid.dynamic_iterations


def test_the_same_pressure_does_not_wake_a_scene_at_rest():
    world = held_bottle(adaptive=True)
    assert world.phase is Phase.REST
    world.set_pressure(world.pressure_pa)
    world.set_object_force(0.0, 0.0)
    assert world.phase is Phase.REST


@pytest.mark.parametrize("obj", [None, "bottle"])
def test_a_scene_at_rest_sits_on_its_pivots(obj):
    """Rest stops the solver that closes the pivots' position error: frozen, it stood at
    0.2 mm in the free finger at 130 kPa (measured), so the bodies are put back on them."""
    if obj is None:
        world = GripperWorld(MODEL, SceneConfig(adaptive=True), LAW)
        world.set_pressure(130e3)
        world.step(HOLD_S)
    else:
        world = held_bottle(adaptive=True)
    assert world.phase is Phase.REST
    assert pivot_separation_m(world) < 1e-9


def test_the_held_bottle_matches_a_fine_reference():
    """The adaptive hold against the same chain at a quarter of the physical step and
    40 iterations, within the errors the rule claims (measured by benchmarks/sim.py)."""
    adaptive = held_bottle(adaptive=True)
    k = adaptive.resolution.segments_per_fold
    physical = choose_resolution(LAW, finger_dims(MODEL), BOTTLE_RADIUS_M)
    fine = held_bottle(resolution=Resolution(k, physical.dt_s / 4.0, 40))
    a, f = adaptive.state(), fine.state()
    force = [np.mean([x.normal_force_n for x in s.fingers]) for s in (a, f)]
    fid = adaptive.fidelity
    assert fid is not None
    assert force[0] == pytest.approx(force[1], rel=fid.expected_force_error_pct / 100.0)
    assert 1e3 * math.dist(a.object_pose[:2], f.object_pose[:2]) < fid.expected_position_error_mm


@pytest.fixture(scope="module")
def scenes():
    # benchmarks/_scenes.py: the contact scenes benchmarks/sim.py scores, as it scores them.
    with pytest.MonkeyPatch.context() as patch:
        patch.syspath_prepend(str(BENCHMARKS))
        import _scenes  # noqa: PLC0415

        yield _scenes


def mean_force_n(scenes, scene) -> tuple[float, GripperWorld]:
    """``scene`` closed on, let go and run: the mean finger normal force over its chunks
    (``_scenes.timed_contact_scene``), and its world."""
    world = scenes.scene_world(MODEL, LAW, scene)
    run = scenes.timed_contact_scene(world, scene.pressure_pa, scene.chunks, scene.object_force_n)
    return run["normal_force_n"], world


def test_a_ringing_contact_rests_only_once_its_forces_are_steady(scenes):
    """The held knife's contact force rings at about 1 Hz after the catch while its motion
    is already below the rest thresholds: resting on motion alone froze a trough, 1.73 %
    off the reference's mean; resting once the forces hold steady is within the claim."""
    adaptive, world = mean_force_n(scenes, scenes.hold_scene(MODEL, KNIFE.obj, None, True))
    assert world.phase is Phase.REST  # it still comes to rest within the hold
    k = world.resolution.segments_per_fold
    physical = choose_resolution(LAW, finger_dims(MODEL), KNIFE_RADIUS_M)
    fine_res = Resolution(k, physical.dt_s / 4.0, 40)
    fine, _ = mean_force_n(scenes, scenes.hold_scene(MODEL, KNIFE.obj, fine_res))
    assert world.fidelity is not None
    assert adaptive == pytest.approx(fine, rel=world.fidelity.expected_force_error_pct / 100.0)


def test_a_pulled_object_runs_loaded_and_matches_a_fine_reference(scenes):
    """A pull makes the contacts slip, which converges with the step: at the dynamic
    phase's step (a third, 30 iterations) the ramp was 1.23 % off its reference, outside
    the claim; loaded (a quarter, 20 iterations) it is within it (benchmarks/sim.py)."""
    adaptive, world = mean_force_n(scenes, scenes.ramp_scene(MODEL, None, adaptive=True))
    assert world.phase is Phase.LOADED
    assert world.fidelity is not None
    k = world.resolution.segments_per_fold
    physical = choose_resolution(LAW, finger_dims(MODEL), scenes.RAMP_CYLINDER_M / 2.0)
    fine, _ = mean_force_n(scenes, scenes.ramp_scene(MODEL, Resolution(k, physical.dt_s / 4.0, 40)))
    assert adaptive == pytest.approx(fine, rel=world.fidelity.expected_force_error_pct / 100.0)


def test_after_a_wake_the_forces_must_hold_steady_over_a_full_window_again():
    """The force window is emptied when rest ends: forces from before the wake say
    nothing about the contact after it, so rest needs REST_FORCE_CHECKS new checks."""
    world = held_bottle(adaptive=True)
    assert world.phase is Phase.REST
    world.set_object_force(0.0, -1e-3)  # a change too small to move the forces 0.5 %
    assert world.phase is Phase.LOADED
    woken_at = world.health_checks
    while world.phase is not Phase.REST:
        world.step(CHUNK_S)
        assert world.health_checks - woken_at < 100, "never came back to rest"
    assert world.health_checks - woken_at >= REST_FORCE_CHECKS


def test_fingertips_pressed_together_rest_where_the_fixed_rule_ends(scenes):
    """The default scene (no object; the tips press on each other from ~70 kPa) creeps for
    seconds: with the object scenes' fold thresholds rest froze it 3.6e-3 rad a fold from
    the fixed rule's end state (measured)."""
    ends = []
    for adaptive in (False, True):
        world = GripperWorld(MODEL, SceneConfig(adaptive=adaptive), LAW)
        scenes.default_scene_ramp(world, 5.0)  # benchmarks/sim.py's default scene, full run
        ends.append(np.concatenate([f.fold_angle_rad for f in world.state().fingers]))
    assert world.phase is Phase.REST
    assert np.max(np.abs(ends[1] - ends[0])) < 5e-4
