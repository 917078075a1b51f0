"""The tendon lock: exact under every experiment's load, symmetric grasps, the relock drive,
any lock point, recovery, and the two lock laws' pull-out against full mode."""

import math
from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_common.lock import Lock
from vel_gripper_common.modes import GripperMode
from vel_gripper_model import FingerModel
from vel_gripper_sim import scenes
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab import conformity as conformity_module
from vel_gripper_sim.lab import grasp as grasp_module
from vel_gripper_sim.lab.conformity import conformity
from vel_gripper_sim.lab.grasp import grasp_experiment
from vel_gripper_sim.lab.pull_out import PULL_DIAMETERS_M, pull_out_force
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.resolution import Resolution
from vel_gripper_sim.scenes import FREE_OPENING_M, GRASP_PLANS, pull_out_scene
from vel_gripper_sim.world import RELOCK_RATE_RAD_S, GripperWorld
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()
LAW = FoldLaw(MODEL)
FREE = SceneConfig(opening_m=FREE_OPENING_M, gravity_m_s2=0.0)
N_FOLDS = MODEL.geometry.n_folds
#: The issue's bounds: locked folds within 0.1 deg, object x within 0.1 mm,
#: the two fingers' forces within 5 %.
LOCK_TOL_RAD = math.radians(0.1)
SIDEWAYS_TOL_M = 1e-4
FORCE_SYMMETRY_TOL = 0.05
#: Force averaging window and sample chunk (s): one step's impulses are noisy.
WINDOW_S = 0.1
CHUNK_S = 0.005
SMALL_CYLINDER_M = 0.03
#: The bare tendon's worst give under a slip (0.053 rad measured), with margin.
TENDON_TRANSIENT_RAD = 0.1


class RecordingWorld(GripperWorld):
    """A world that remembers the worst locked-fold angle and the largest finger
    force over every state it reports."""

    worst_locked_rad = 0.0
    largest_force_n = 0.0

    def state(self, with_contacts: bool = True):
        st = super().state(with_contacts)
        n = self.locked_folds
        if n and not self.relocking:
            cls = RecordingWorld
            for f in st.fingers:
                cls.worst_locked_rad = max(
                    cls.worst_locked_rad, float(np.max(np.abs(f.fold_angle_rad[:n])))
                )
                cls.largest_force_n = max(cls.largest_force_n, f.normal_force_n)
        return st


@pytest.fixture
def recording(monkeypatch):
    monkeypatch.setattr(RecordingWorld, "worst_locked_rad", 0.0)
    monkeypatch.setattr(RecordingWorld, "largest_force_n", 0.0)
    # Every module that builds the worlds of these scenes.
    for module in (scenes, conformity_module, grasp_module):
        monkeypatch.setattr(module, "GripperWorld", RecordingWorld)
    return RecordingWorld


def _assert_exact_under_load(rec, min_force_n: float) -> None:
    assert rec.largest_force_n > min_force_n  # the scenes did load the fingers
    assert rec.worst_locked_rad < LOCK_TOL_RAD


def test_lock_exact_under_the_pull_out_loads(recording):
    """Every pull-out cylinder at the highest pressure, through the whole pull.

    Measured: the locked folds read 0.0 exactly (the section is welded), at
    normal forces up to 20 N a finger and a 40 N pull."""
    for d in PULL_DIAMETERS_M:
        pull_out_force(MODEL, d, 130e3, GripperMode.TIP, law=LAW)
    _assert_exact_under_load(recording, 15.0)


def test_lock_exact_under_the_conformity_loads(recording):
    conformity(MODEL, locks=(7,), pressures_pa=(100e3,), depths_frac=(0.75,), fidelity="dynamic")
    _assert_exact_under_load(recording, 5.0)


def test_lock_exact_under_the_grasp_plans_in_tip_mode(recording):
    """The demo's grasp plans (GRASP_PLANS), each in tip mode, under gravity."""
    for plan in GRASP_PLANS:
        grasp_experiment(MODEL, replace(plan, mode=GripperMode.TIP), law=LAW)
    _assert_exact_under_load(recording, 3.0)


def _window_forces(world: GripperWorld) -> tuple[np.ndarray, float]:
    """Mean normal force of each finger over WINDOW_S and the largest |x| of the object."""
    forces, worst_x = [], 0.0
    for _ in range(round(WINDOW_S / CHUNK_S)):
        world.step(CHUNK_S)
        st = world.state()
        forces.append([f.normal_force_n for f in st.fingers])
        assert st.object_pose is not None
        worst_x = max(worst_x, abs(st.object_pose[0]))
    return np.mean(forces, axis=0), worst_x


@pytest.mark.parametrize("mode", list(GripperMode))
def test_no_sideways_rattle_on_a_symmetric_grasp(mode):
    """The 30 mm cylinder of the pull-out, released and pulled with 10 N (held in
    both modes). Measured: |x| <= 0.006 mm in tip mode (the soft lock rattled +-4 mm)."""
    world = pull_out_scene(MODEL, SMALL_CYLINDER_M, 100e3, mode, law=LAW)
    world.release_object()
    world.set_object_force(0.0, -10.0)
    worst_x = 0.0
    for _ in range(5):
        forces, x = _window_forces(world)
        worst_x = max(worst_x, x)
    assert np.all(forces > 1.0)  # still gripping
    assert worst_x < SIDEWAYS_TOL_M


@pytest.mark.parametrize("mode", list(GripperMode))
@pytest.mark.parametrize("diameter_m", [0.02, SMALL_CYLINDER_M])
def test_finger_forces_agree_on_symmetric_grasps(mode, diameter_m):
    """The pull-out grasps before the pull. Measured worst: 3.0 % (30 mm, 100 kPa,
    tip; the 20-iteration solver and the 0.1 mm contact slop against the stiff tip)."""
    for p in (40e3, 100e3, 130e3):
        world = pull_out_scene(MODEL, diameter_m, p, mode, law=LAW)
        forces, _ = _window_forces(world)
        assert np.all(forces > 0.1), (p, forces)
        assert abs(forces[0] - forces[1]) <= FORCE_SYMMETRY_TOL * np.mean(forces), (p, forces)


@pytest.fixture(scope="module")
def small_cylinder_pull_n():
    """Pull-out force (N) of the 30 mm cylinder by (mode, lock law, kPa)."""
    out = {}
    for p in (40e3, 100e3):
        for mode in GripperMode:
            r = pull_out_force(MODEL, SMALL_CYLINDER_M, p, mode, law=LAW)
            out[(mode, "rigid", p)] = r["pull_out_force_n"]
    r = pull_out_force(MODEL, SMALL_CYLINDER_M, 100e3, "tip", law=LAW, lock_law="tension_only")
    out[("tip", "tension_only", 100e3)] = r["pull_out_force_n"]
    return out


@pytest.mark.parametrize("p", [40e3, 100e3])
def test_tip_mode_holds_the_small_cylinder_harder(small_cylinder_pull_n, p):
    """The paper's finding (2a), with the default (rigid) lock. Measured: tip/full =
    8.4/4.0 N (2.1x) at 40 kPa and 32.5/14.7 N (2.2x) at 100 kPa."""
    tip = small_cylinder_pull_n[("tip", "rigid", p)]
    full = small_cylinder_pull_n[("full", "rigid", p)]
    assert tip is not None and full is not None  # neither reached the 40 N cap
    assert tip > 1.5 * full


def test_a_bare_tendon_loses_to_full_mode(small_cylinder_pull_n):
    """lock_law tension_only: the statics say 0.75-0.85x at a fingertip contact.
    Measured: 10.8 N against full mode's 14.7 N (0.73x) at 100 kPa."""
    tip = small_cylinder_pull_n[("tip", "tension_only", 100e3)]
    full = small_cylinder_pull_n[("full", "rigid", 100e3)]
    assert tip is not None and full is not None
    assert 0.5 * full < tip < full


def test_a_bare_tendon_lets_the_load_open_the_locked_folds_but_not_close_them():
    """Under the grasp reaction (the cylinder still in place) the limits hold exactly.
    Let go and pulled, the cylinder creeps in stick-slip and each slip closes the distal
    locked folds for tens of ms, by up to 0.053 rad (measured; README, the tendon lock):
    bounded well below a free fold's bend at 100 kPa, which a missing tendon would give."""
    world = pull_out_scene(MODEL, SMALL_CYLINDER_M, 100e3, "tip", law=LAW, lock_law="tension_only")
    locked = world.locked_folds
    for f in world.state().fingers:
        folds = f.fold_angle_rad[:locked]
        assert np.max(folds) < LOCK_TOL_RAD  # the tendon keeps them from closing
        assert np.min(folds) < -LOCK_TOL_RAD  # the grasp reaction opens them outward
    free_bend_rad = float(MODEL.fold_angle(100e3))
    world.release_object()
    world.set_object_force(0.0, -5.0)
    worst_rad = 0.0
    for _ in range(round(0.5 / CHUNK_S)):
        world.step(CHUNK_S)
        worst_rad = max(
            worst_rad, *(np.max(f.fold_angle_rad[:locked]) for f in world.state().fingers)
        )
    assert worst_rad < TENDON_TRANSIENT_RAD < 0.5 * free_bend_rad


def test_default_lock_law_is_rigid_and_others_are_refused():
    assert SceneConfig().lock_law == "rigid"
    with pytest.raises(ValueError, match=r"lock_law = 'elastic' must be one of"):
        SceneConfig(lock_law="elastic")


def test_relocking_while_bent_drives_straight_at_the_relock_rate_then_welds():
    world = GripperWorld(MODEL, FREE, LAW)
    world.set_pressure(80e3)
    world.settle()
    peak_rad = float(np.max(world.state().fingers[0].fold_angle_rad))
    world.set_mode("tip")
    locked = world.locked_folds
    assert world.relocking
    start, fastest = world.time_s, 0.0
    while world.relocking:
        world.step(CHUNK_S)
        rates = np.concatenate([f.fold_velocity_rad_s[:locked] for f in world.state().fingers])
        fastest = max(fastest, float(np.max(np.abs(rates))))
    took_s = world.time_s - start
    # Straight at the relock rate, not at once: peak / rate, to within a chunk.
    assert took_s == pytest.approx(peak_rad / RELOCK_RATE_RAD_S, abs=2 * CHUNK_S)
    assert fastest <= RELOCK_RATE_RAD_S * 1.01
    world.settle()
    for f in world.state().fingers:
        assert np.all(f.fold_angle_rad[:locked] == 0.0)  # welded: exact
        assert np.sum(f.fold_angle_rad[locked:]) == pytest.approx(
            float(MODEL.angle(80e3, locked)), rel=0.01
        )


def test_unlocking_frees_the_segments_without_a_jump():
    world = GripperWorld(MODEL, FREE, LAW)
    world.set_mode("tip")
    world.set_pressure(100e3)
    world.settle()
    before = world.state().fingers[0].fold_angle_rad
    world.set_mode("full")
    world.step(1e-3)
    after = world.state().fingers[0].fold_angle_rad
    assert np.max(np.abs(after - before)) < 1e-3  # the freed folds start from rest
    world.settle()
    assert world.state().fingers[0].bend_angle_rad == pytest.approx(
        float(MODEL.angle(100e3, 0)), rel=0.01
    )


def test_the_lock_point_moves_to_any_fold_at_run_time():
    world = GripperWorld(MODEL, FREE, LAW)
    world.set_mode("tip")
    world.set_pressure(80e3)
    for free in (N_FOLDS - 1, 1, 5, 2, 8):  # lock more and fewer folds, both ways
        world.set_lock(Lock.from_free(N_FOLDS, free))
        world.settle()
        locked = N_FOLDS - free
        assert world.locked_folds == locked and world.lock.free_folds == free
        for f in world.state().fingers:
            assert np.all(f.fold_angle_rad[:locked] == 0.0)
            assert f.bend_angle_rad == pytest.approx(float(MODEL.angle(80e3, locked)), rel=0.01)
    with pytest.raises(ValueError, match=r"does not fit a finger of 10 folds"):
        world.set_lock(Lock(N_FOLDS + 1, 2))
    assert world.lock == Lock(N_FOLDS, 2)
    assert world.tip_free_folds == 3  # the tip preset stays the scene's


def test_recovery_keeps_the_lock_and_the_lock_point():
    """A blow-up while relocking from a bent pose: the fresh space gets the lock back."""
    cfg = replace(FREE, resolution=Resolution(1, 1.5e-3, 10))
    world = GripperWorld(MODEL, cfg, LAW)
    world.set_pressure(130e3)
    world.step(0.1)
    assert world.instability_events >= 1
    world.set_lock(Lock.from_free(N_FOLDS, 4))
    world.step(2.5)
    locked = N_FOLDS - 4
    assert world.locked_folds == locked and not world.relocking
    for f in world.state().fingers:
        assert np.all(f.fold_angle_rad[:locked] == 0.0)
        assert f.bend_angle_rad == pytest.approx(float(MODEL.angle(130e3, locked)), rel=0.01)


def test_the_welded_section_stops_an_object_pushed_into_it():
    """A cylinder pushed sideways against the straight locked section stops at its face."""
    radius_m, opening_m = 0.01, 0.06
    spec = ObjectSpec("cylinder", 0.1, diameter_m=2 * radius_m, depth_m=0.03)
    world = GripperWorld(MODEL, SceneConfig(opening_m=opening_m, gravity_m_s2=0.0, obj=spec), LAW)
    world.set_mode("tip")
    world.release_object()
    world.set_object_force(5.0, 0.0)  # toward the right finger
    world.step(0.3)
    st = world.state()
    locked_segments = world.locked_folds * world.resolution.segments_per_fold
    assert st.object_pose is not None
    assert st.object_pose[0] == pytest.approx(opening_m / 2 - radius_m, abs=2e-4)
    pressing = [c for c in st.contacts if c.finger == "right"]
    assert pressing and all(c.segment < locked_segments for c in pressing)
    assert sum(c.normal_force_n for c in pressing) == pytest.approx(5.0, rel=0.05)
