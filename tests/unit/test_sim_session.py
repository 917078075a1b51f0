"""SimSession: pacing against a wall clock, inputs kept across rebuilds, fault latch."""

from dataclasses import replace

import pytest

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.objects import PRESETS
from vel_gripper_sim.resolution import Resolution
from vel_gripper_sim.session import Pacing, SimSession
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()
FREE = SceneConfig(opening_m=0.25, gravity_m_s2=0.0)


def test_tick_follows_the_real_time_factor():
    s = SimSession(MODEL, FREE, Pacing(2.0))
    assert s.tick(100.0) == 0.0  # anchors
    for i in range(1, 101):
        s.tick(100.0 + 0.01 * i)
    assert s.sim_time_s == pytest.approx(2.0, abs=s.world.resolution.dt_s)
    assert s.behind_s == 0.0


def test_tick_keeps_to_its_wall_budget_and_reports_falling_behind():
    """Behaviour, not timing (that is the benchmark's job): a budget stops the catch-up."""
    unbounded = SimSession(MODEL, FREE)
    unbounded.tick(0.0)
    assert unbounded.tick(5.0) == pytest.approx(5.0, abs=unbounded.world.resolution.dt_s)
    assert unbounded.behind_s == 0.0
    # The fixed rule steps every step; at rest the adaptive one (the default) would make
    # the catch-up nearly free (it advanced 1.07 s in one CI run).
    s = SimSession(MODEL, replace(FREE, adaptive=False))
    s.tick(0.0)
    advanced = s.tick(5.0, budget_s=0.005)  # a 5 s stall; 5 ms to catch up
    # 5 s of this scene costs ~0.2 s of wall time, 40x the budget.
    assert 0.0 < advanced < 1.0
    assert s.behind_s == pytest.approx(5.0 - advanced, abs=1e-3)
    # Re-anchored: the next tick only owes the time since.
    assert s.tick(5.01) == pytest.approx(0.01, abs=s.world.resolution.dt_s)


def test_inputs_survive_reconfigure_and_time_is_monotonic():
    s = SimSession(MODEL, FREE, Pacing(10.0))
    s.set_pressure(60e3)
    s.set_mode("tip")
    s.tick(0.0)
    s.tick(0.05)
    t = s.sim_time_s
    assert t > 0.0
    s.reconfigure(s.with_changes(opening_m=0.2))
    assert s.world.pressure_pa == 60e3 and s.world.mode == "tip"
    assert s.world.config.opening_m == 0.2
    assert s.sim_time_s == pytest.approx(t)
    with pytest.raises(ValueError, match="outside the model range"):
        s.set_pressure(1e9)
    assert s.world.pressure_pa == 60e3


def test_accepted_sensor_readings_are_counted_across_resets():
    s = SimSession(MODEL, FREE, Pacing(10.0))
    assert s.pressure_readings == 0
    s.set_measured_pressure(-500.0)  # noise about vent: read as 0, accepted
    s.set_measured_pressure(40e3)
    with pytest.raises(ValueError):
        s.set_measured_pressure(float("nan"))
    s.reset()
    assert s.pressure_readings == 2
    assert s.world.pressure_pa == 40e3


def test_a_stale_pressure_stream_relaxes_the_fingers():
    """D13: 3 s after the driver died at 80 kPa the fingers were still fully bent."""
    s = SimSession(MODEL, FREE, Pacing(1.0), pressure_timeout_s=1.0)
    s.tick(0.0)
    assert not s.pressure_stale
    s.tick(5.0)  # never heard the driver: nothing to time out
    assert not s.pressure_stale
    s.set_measured_pressure(80e3, wall_s=5.0)
    s.tick(5.9)
    assert s.world.pressure_pa == 80e3 and not s.pressure_stale
    s.tick(6.1)
    assert s.world.pressure_pa == 0.0 and s.pressure_stale
    s.set_measured_pressure(40e3, wall_s=6.2)  # the driver is back
    s.tick(6.3)
    assert s.world.pressure_pa == 40e3 and not s.pressure_stale
    never = SimSession(MODEL, FREE, pressure_timeout_s=0.0)
    never.set_measured_pressure(80e3, wall_s=0.0)
    never.tick(100.0)
    assert never.world.pressure_pa == 80e3


def test_the_lock_at_any_fold_survives_a_rebuild():
    s = SimSession(MODEL, FREE)
    n = s.world.dims.n_folds
    s.set_lock(Lock(n, 4))
    assert (s.world.mode, s.world.locked_folds) == ("tip", 4)
    s.reconfigure(s.with_changes(opening_m=0.2))
    assert s.world.lock == Lock(n, 4)
    s.set_lock(Lock.full(n))
    assert (s.world.mode, s.world.locked_folds) == ("full", 0)
    with pytest.raises(ValueError, match=r"lock of 12 folds \(2 free, 10 locked of 12\)"):
        s.set_lock(Lock(12, 10))
    assert s.world.locked_folds == 0


def test_a_mode_follows_the_tip_preset_across_a_rebuild():
    s = SimSession(MODEL, FREE)
    s.set_mode("tip")
    assert s.world.locked_folds == 7  # the scene's preset: 3 free
    s.reconfigure(s.with_changes(tip_free_folds=4))
    assert s.world.lock == Lock(10, 6)


def test_the_old_set_locked_folds_warns_and_still_locks():
    s = SimSession(MODEL, FREE)
    with pytest.warns(DeprecationWarning, match=r"set_locked_folds is deprecated; use .*set_lock"):
        s.set_locked_folds(4)
    assert s.world.lock == Lock(10, 4)
    with (
        pytest.warns(DeprecationWarning),
        pytest.raises(ValueError, match=r"locked_folds 10 must be in \[0, 9\] for 10 folds"),
    ):
        s.set_locked_folds(10)


def test_blow_up_latches_a_fault_until_reset():
    cfg = SceneConfig(
        opening_m=0.25,
        gravity_m_s2=0.0,
        resolution=Resolution(1, 1.5e-3, 10),
        on_instability="raise",
    )
    s = SimSession(MODEL, cfg, Pacing(10.0))
    s.set_pressure(130e3)
    s.tick(0.0)
    for i in range(1, 20):
        s.tick(0.01 * i)
    assert "blew up" in s.fault
    frozen = s.sim_time_s
    assert s.tick(1.0) == 0.0 and s.sim_time_s == frozen
    s.reset()
    assert s.fault == ""


def test_pacing_validation():
    with pytest.raises(ValueError, match="real_time_factor = 0"):
        Pacing(0)
    with pytest.raises(ValueError, match="real_time_factor = 5000"):
        Pacing(5000)


def test_check_has_no_side_effects():
    s = SimSession(MODEL, FREE)
    world = s.world
    with pytest.raises(ValueError, match="does not fit"):
        s.check(SceneConfig(opening_m=0.01, obj=PRESETS["block_202g"]))
    assert s.world is world


def test_measured_pressure_noise_about_zero_reads_as_zero():
    s = SimSession(MODEL, FREE)
    s.set_pressure(1e3)
    s.set_measured_pressure(-500.0)
    assert s.world.pressure_pa == 0.0
    with pytest.raises(ValueError, match="-5000"):
        s.set_measured_pressure(-5000.0)
    assert s.world.pressure_pa == 0.0
