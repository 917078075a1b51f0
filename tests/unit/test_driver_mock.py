"""Sim backend physics and fault injection, with a fake clock."""

import math
import statistics

import pytest
from harness import FakeClock

from vel_gripper_driver.backends import make_backend
from vel_gripper_driver.hal import CommError, LimitError, SensorError
from vel_gripper_driver.mock import MockBackend, MockConfig, MockFault, parse_faults


def sim(**cfg):
    clock = FakeClock(0.0)
    cfg.setdefault("device_watchdog_s", 0.0)
    return MockBackend(MockConfig(**cfg), clock=clock), clock


def test_first_order_lag_reaches_63_percent_after_tau():
    backend, clock = sim(tau_s=0.2, slew_kpa_per_s=1e6)
    backend.regulator.set_target_kpa(100.0)
    clock.t = 0.2
    assert backend.device.true_pressure_kpa() == pytest.approx(100 * (1 - math.exp(-1)), rel=1e-3)
    clock.t = 2.0
    assert backend.regulator.read_pressure_kpa() == pytest.approx(100.0 * (1 - math.exp(-10)))


def test_slew_limit_bounds_the_rise():
    backend, clock = sim(tau_s=0.01, slew_kpa_per_s=100.0)
    backend.regulator.set_target_kpa(100.0)
    clock.t = 0.1
    assert backend.device.true_pressure_kpa() == pytest.approx(10.0, abs=0.01)


def test_supply_limit_caps_the_output():
    backend, clock = sim(supply_kpa=50.0)
    backend.regulator.set_target_kpa(120.0)
    clock.t = 3.0
    assert backend.device.true_pressure_kpa() == pytest.approx(50.0, abs=1e-3)


def test_noise_is_seeded_and_has_the_configured_spread():
    a, _ = sim(noise_kpa=0.5, seed=7)
    b, _ = sim(noise_kpa=0.5, seed=7)
    ra = [a.regulator.read_pressure_kpa() for _ in range(2000)]
    rb = [b.regulator.read_pressure_kpa() for _ in range(2000)]
    assert ra == rb
    assert statistics.pstdev(ra) == pytest.approx(0.5, rel=0.1)


@pytest.mark.parametrize("bad", [130.01, -0.1, math.nan, math.inf])
def test_hal_cap_rejects_and_keeps_the_target(bad):
    backend, clock = sim(max_pressure_kpa=130.0)
    backend.regulator.set_target_kpa(40.0)
    with pytest.raises(LimitError, match=r"outside \[0, 130.0\] kPa"):
        backend.regulator.set_target_kpa(bad)
    clock.t = 2.0
    assert backend.device.true_pressure_kpa() == pytest.approx(40.0, abs=1e-3)


def test_stepper_homing_move_and_engage_take_time():
    backend, clock = sim(
        speed_mm_per_s=50.0, homing_speed_mm_per_s=20.0, initial_position_mm=4.0, engage_time_s=0.2
    )
    lock = backend.tendon_lock
    with pytest.raises(LimitError, match="not homed"):
        lock.lock(7)
    lock.home()
    clock.t = 0.19
    assert not lock.status().homed
    clock.t = 0.21
    assert lock.status().homed and lock.status().position_mm == 0.0
    lock.lock(7)  # 42 mm at 50 mm/s
    clock.t += 0.5
    assert lock.status().moving and lock.status().position_mm == pytest.approx(25.0)
    clock.t += 0.4
    s = lock.status()
    assert not s.moving and s.position_mm == s.encoder_mm == pytest.approx(42.0)
    lock.engage()
    clock.t += 0.1
    assert lock.status().moving and not lock.status().engaged
    clock.t += 0.11
    assert lock.status().engaged
    with pytest.raises(LimitError, match="clamp is closed"):
        lock.lock(3)


def test_positions_are_quantised_to_steps():
    backend, clock = sim(steps_per_mm=3.0, travel_per_fold_mm=1.1)
    backend.tendon_lock.home()
    clock.t = 5.0
    backend.tendon_lock.lock(1)
    clock.t = 10.0
    assert backend.tendon_lock.status().target_mm == pytest.approx(1.0)  # round(3.3) / 3


def test_faults_change_the_behaviour():
    backend, clock = sim(tau_s=0.05, leak_rate_per_s=8.0)
    dev, reg, lock = backend.device, backend.regulator, backend.tendon_lock
    reg.set_target_kpa(100.0)
    dev.inject(MockFault.LEAK)
    clock.t = 2.0
    assert dev.true_pressure_kpa() == pytest.approx(100.0 / 1.4, rel=1e-3)
    dev.clear(MockFault.LEAK)
    dev.inject(MockFault.STUCK_VALVE)
    clock.t = 3.0
    reg.vent()
    clock.t = 4.0
    assert dev.true_pressure_kpa() == pytest.approx(100.0, abs=0.1)
    assert "stuck valve" in reg.self_test().problems[0]
    dev.set_faults([MockFault.SENSOR_NAN])
    assert math.isnan(reg.read_pressure_kpa())
    dev.set_faults([MockFault.SENSOR_DROPOUT])
    with pytest.raises(SensorError, match="sensor_dropout"):
        reg.read_pressure_kpa()
    dev.set_faults([MockFault.COMM_LOSS])
    with pytest.raises(CommError, match="comm_loss"):
        lock.status()
    dev.set_faults([MockFault.STEPPER_STALL])
    lock.home()
    clock.t = 10.0
    assert lock.status().stalled and not lock.status().homed
    dev.set_faults([MockFault.MISSED_STEPS])
    clock.t = 11.0
    s = lock.status()
    assert s.stalled and not s.moving and not s.homed  # the stall aborted the homing
    lock.home()
    clock.t = 12.0
    assert lock.status().homed and not lock.status().stalled
    lock.lock(5)  # 30 mm, a quarter of the steps lost
    clock.t = 14.0
    s = lock.status()
    assert s.position_mm == pytest.approx(30.0) and s.encoder_mm == pytest.approx(22.5)
    dev.set_faults([MockFault.LOCK_FAILURE])
    lock.engage()
    clock.t = 15.0
    assert not lock.status().engaged
    assert lock.self_test().problems == ("clamp does not close (engage sensor)",)


def test_device_watchdog_vents_without_contact():
    backend, clock = sim(device_watchdog_s=0.5)
    backend.regulator.set_target_kpa(60.0)
    for _ in range(10):
        clock.t += 0.1
        backend.regulator.read_pressure_kpa()
    assert backend.device.true_pressure_kpa() > 55.0
    clock.t += 2.0
    assert backend.device.true_pressure_kpa() < 1.0


def test_parse_faults():
    assert parse_faults("none") == frozenset()
    assert parse_faults(" leak, comm_loss ") == {MockFault.LEAK, MockFault.COMM_LOSS}
    with pytest.raises(ValueError, match="unknown fault 'leek'"):
        parse_faults("leek")


def test_config_validation_names_the_value():
    with pytest.raises(ValueError, match=r"tau_s must be finite and > 0, got -1.0"):
        MockConfig(tau_s=-1.0)


def test_factory_picks_the_backend():
    assert make_backend("mock", 100.0).regulator.max_pressure_kpa == 100.0
    with pytest.raises(ValueError, match="backend 'can' is not one of mock, serial"):
        make_backend("can", 100.0)
    with pytest.raises(CommError, match="cannot open serial port /nonexistent/tty"):
        make_backend("serial", 100.0, port="/nonexistent/tty")


def test_fault_injection_through_the_backend_interface():
    backend, _ = sim()
    backend.set_faults("leak, stuck_valve")
    assert backend.device.faults == {MockFault.LEAK, MockFault.STUCK_VALVE}
    with pytest.raises(LimitError, match=r"mock_faults 'leek'.*unknown fault 'leek'"):
        backend.set_faults("leek")
    assert backend.device.faults == {MockFault.LEAK, MockFault.STUCK_VALVE}
    assert backend.self_test().problems == (
        "pressure decay test failed: leak",
        "valve does not follow its command: stuck valve",
    )


def test_variance_comes_from_the_configured_noise():
    backend, _ = sim(noise_kpa=0.5)
    assert backend.pressure_variance_pa2() == pytest.approx(500.0**2)
