"""Controller over the sim backend with a fake clock: state machine, limits, faults."""

import math

import pytest
from harness import FakeClock

from vel_gripper_common.lock import Lock
from vel_gripper_common.modes import GripperMode
from vel_gripper_driver.controller import Controller
from vel_gripper_driver.mock import MockBackend, MockConfig, MockFault
from vel_gripper_driver.state import Activity, ControllerConfig, FaultCode

DT_S = 0.01


def make(sim: MockConfig | None = None, **cfg):
    clock = FakeClock(100.0)
    backend = MockBackend(sim or MockConfig(tau_s=0.05), clock=clock)
    ctrl = Controller(backend, ControllerConfig(**cfg), clock=clock)
    return ctrl, backend, clock


def run(ctrl, clock, seconds):
    for _ in range(round(seconds / DT_S)):
        clock.t += DT_S
        ctrl.step()
    return ctrl.snapshot()


def run_motion(ctrl, clock, started, limit_s=10.0):
    """Step until the motion started by ``started`` (None) finishes; return its result."""
    assert started is None, started
    for _ in range(round(limit_s / DT_S)):
        clock.t += DT_S
        ctrl.step()
        result = ctrl.take_motion_result()
        if result is not None:
            return result
    raise AssertionError(f"motion did not finish within {limit_s} s")


def homed(**cfg):
    ctrl, backend, clock = make(**cfg)
    ctrl.step()  # a first pressure reading: motion needs a known, vented pressure
    result = run_motion(ctrl, clock, ctrl.home())
    assert result.ok, result.message
    return ctrl, backend, clock


def test_a_clamp_that_opens_by_itself_in_tip_mode_is_latched():
    """D10: the clamp opened while idle in tip mode; mode stayed tip at OK."""
    ctrl, backend, clock = homed()
    assert run_motion(ctrl, clock, ctrl.request_mode(True)).ok
    assert not run(ctrl, clock, 1.0).faults  # a closed clamp, polled while idle: fine
    backend.device.inject(MockFault.LOCK_FAILURE)  # the clamp lets go
    snap = run(ctrl, clock, 1.0)
    assert [f.code for f in snap.faults] == [FaultCode.LOCK_FAILURE]
    assert "clamp opened by itself in tip mode" in snap.faults[0].cause
    assert snap.mode is GripperMode.FULL  # the safe state, and what is reported


def test_home_then_tip_and_full_take_simulated_time():
    ctrl, backend, clock = homed()
    assert ctrl.mode is GripperMode.FULL
    t0 = clock.t
    result = run_motion(ctrl, clock, ctrl.request_mode(True))
    assert result.ok and "tip mode (3 free, 7 locked of 10)" in result.message
    # 7 folds x 6 mm at 60 mm/s = 0.7 s, plus 0.15 s to engage.
    assert 0.8 <= clock.t - t0 <= 1.0
    assert ctrl.mode is GripperMode.TIP and backend.device.lock_status().engaged
    result = run_motion(ctrl, clock, ctrl.request_mode(False))
    assert result.ok and "full mode (10 free, 0 locked of 10)" in result.message
    assert not backend.device.lock_status().engaged


def test_same_mode_is_answered_without_motion():
    ctrl, _, _ = homed()
    result = ctrl.request_mode(False)
    assert result is not None and result.ok and "already in full mode" in result.message


def test_mode_switch_while_pressurised_is_refused_and_state_unchanged():
    ctrl, _, clock = homed()
    assert ctrl.set_setpoint(60.0).ok
    run(ctrl, clock, 0.5)
    result = ctrl.request_mode(True)
    assert result is not None and not result.ok
    assert "pressurised" in result.message and "60.0 kPa" in result.message
    assert "vent" in result.message
    assert ctrl.mode is GripperMode.FULL and ctrl.activity is Activity.IDLE
    assert ctrl.setpoint_kpa == 60.0
    same = ctrl.request_mode(False)  # no motion needed: answered even under pressure
    assert same is not None and same.ok and "already in full mode" in same.message
    ctrl.vent()
    run(ctrl, clock, 0.5)
    assert run_motion(ctrl, clock, ctrl.request_mode(True)).ok


@pytest.mark.parametrize(
    ("value", "words"),
    [
        (math.nan, "nan"),
        (math.inf, "inf"),
        (-1.0, "-1.0"),
        (130.5, "130.5"),
        ("80", "'80'"),
        (True, "True"),
    ],
)
def test_bad_setpoints_are_refused_naming_the_value(value, words):
    ctrl, _, _ = homed()
    assert ctrl.set_setpoint(40.0).ok
    result = ctrl.set_setpoint(value)
    assert not result.ok and words in result.message
    assert ctrl.setpoint_kpa == 40.0 and not ctrl.faults


def test_setpoint_reached_and_cap_is_accepted():
    ctrl, backend, clock = homed()
    assert ctrl.set_setpoint(130.0).ok
    snap = run(ctrl, clock, 1.0)
    assert snap.pressure_kpa == pytest.approx(130.0, abs=0.5)
    assert not snap.faults
    assert backend.device.true_pressure_kpa() <= 130.0


def test_setpoint_refused_while_switching():
    ctrl, _, clock = homed()
    assert ctrl.request_mode(True) is None
    run(ctrl, clock, 0.1)
    result = ctrl.set_setpoint(20.0)
    assert not result.ok and "switching to tip mode" in result.message
    assert ctrl.set_setpoint(0.0).ok


def test_watchdog_trips_vents_and_recover_clears():
    ctrl, backend, clock = homed(setpoint_timeout_s=0.3)
    for _ in range(20):
        assert ctrl.set_setpoint(50.0, source="stream").ok
        run(ctrl, clock, 0.05)
    assert not ctrl.faults
    for _ in range(round(1.0 / DT_S)):  # the latch, within 1 s
        snap = run(ctrl, clock, DT_S)
        if snap.faults:
            break
    assert [f.code for f in snap.faults] == [FaultCode.WATCHDOG]
    assert "setpoint_timeout_s 0.3" in snap.faults[0].cause
    assert snap.setpoint_kpa == 0.0
    # At the latch, not vented yet: recover names the pressure (the README's fault table).
    refused = ctrl.recover()
    assert not refused.ok and "has not vented below 3.0 kPa" in refused.message
    run(ctrl, clock, 0.5)
    assert backend.device.true_pressure_kpa() < 1.0
    assert ctrl.recover().ok and not ctrl.faults


def test_watchdog_not_armed_by_parameter_setpoint():
    ctrl, _, clock = homed(setpoint_timeout_s=0.2)
    assert ctrl.set_setpoint(50.0).ok
    assert not run(ctrl, clock, 1.0).faults


def test_a_stream_handing_over_to_the_service_never_trips_the_watchdog():
    """The controller streams the hold, calls set_pressure with it, and keeps streaming
    until the reply: copies of the same value after the call keep the service's setpoint
    (not re-armed); a different value takes the setpoint back, watchdog and all."""
    ctrl, _, clock = homed(setpoint_timeout_s=0.2)
    assert ctrl.set_setpoint(45.0, source="stream").ok
    run(ctrl, clock, 0.05)
    assert ctrl.set_setpoint(45.0, source="service").ok
    for _ in range(5):  # late copies of the stream
        assert ctrl.set_setpoint(45.0, source="stream").ok
        run(ctrl, clock, 0.02)
    snap = run(ctrl, clock, 1.0)
    assert not snap.faults and snap.setpoint_kpa == 45.0 and not snap.watchdog_armed
    assert ctrl.set_setpoint(30.0, source="stream").ok
    assert ctrl.snapshot().watchdog_armed
    assert [f.code for f in run(ctrl, clock, 0.5).faults] == [FaultCode.WATCHDOG]


def latch(ctrl, backend, clock, fault, action=None, seconds=3.0):
    backend.device.inject(fault)
    if action:
        action()
    snap = run(ctrl, clock, seconds)
    assert snap.faults, f"{fault} did not latch"
    return snap


@pytest.mark.parametrize(
    ("fault", "code"),
    [
        (MockFault.LEAK, FaultCode.TRACKING),
        (MockFault.SENSOR_DROPOUT, FaultCode.SENSOR),
        (MockFault.SENSOR_NAN, FaultCode.SENSOR),
        (MockFault.COMM_LOSS, FaultCode.COMM_LOSS),
    ],
)
def test_regulator_faults_latch_vent_and_recover_only_when_gone(fault, code):
    ctrl, backend, clock = homed()
    assert ctrl.set_setpoint(80.0).ok
    run(ctrl, clock, 0.5)
    snap = latch(ctrl, backend, clock, fault)
    assert snap.faults[0].code is code and snap.faults[0].stamp_s > 100.0
    assert snap.setpoint_kpa == 0.0
    # Safe state: a new setpoint and a mode switch are refused while latched.
    assert not ctrl.set_setpoint(10.0).ok
    refused = ctrl.request_mode(True)
    assert refused is not None and not refused.ok and code.value in refused.message
    result = ctrl.recover()
    assert not result.ok and code.value in result.message
    assert ctrl.faults
    backend.device.clear()
    run(ctrl, clock, 1.0)
    assert backend.device.true_pressure_kpa() < 1.0
    result = ctrl.recover()
    assert result.ok, result.message
    assert not ctrl.faults
    assert ctrl.set_setpoint(30.0).ok


def test_stuck_valve_cannot_vent_and_blocks_recover():
    ctrl, backend, clock = homed()
    assert ctrl.set_setpoint(80.0).ok
    run(ctrl, clock, 0.5)
    backend.device.inject(MockFault.STUCK_VALVE)
    assert ctrl.set_setpoint(20.0).ok
    snap = run(ctrl, clock, 2.0)
    assert snap.faults[0].code is FaultCode.TRACKING
    assert "stuck valve" in snap.faults[0].cause
    backend.device.clear()
    result = ctrl.recover()
    assert not result.ok and "has not vented" in result.message
    ctrl.vent()
    run(ctrl, clock, 1.0)
    assert ctrl.recover().ok


@pytest.mark.parametrize(
    ("fault", "code", "needs_home"),
    [
        (MockFault.STEPPER_STALL, FaultCode.STEPPER_STALL, True),
        (MockFault.MISSED_STEPS, FaultCode.MISSED_STEPS, True),
        (MockFault.LOCK_FAILURE, FaultCode.LOCK_FAILURE, False),
    ],
)
def test_lock_faults_abort_the_switch(fault, code, needs_home):
    ctrl, backend, clock = homed()
    backend.device.inject(fault)
    result = run_motion(ctrl, clock, ctrl.request_mode(True))
    assert not result.ok and code.value in result.message
    assert ctrl.mode is GripperMode.FULL and ctrl.activity is Activity.IDLE
    assert [f.code for f in ctrl.faults] == [code]
    assert not ctrl.recover().ok
    backend.device.clear()
    if needs_home:  # the position is lost: recover asks for homing first
        result = ctrl.recover()
        assert not result.ok and ("home_tendon" in result.message or "stall" in result.message)
        assert run_motion(ctrl, clock, ctrl.home()).ok
    assert ctrl.recover().ok
    assert not ctrl.faults
    # The fault released the clamp, so the lock is usable again.
    assert not backend.device.lock_status().engaged
    assert run_motion(ctrl, clock, ctrl.request_mode(True)).ok


def test_tip_free_folds_change_refused_in_tip_mode():
    ctrl, _, clock = homed()
    assert ctrl.reconfigure(tip_free_folds=4).ok
    assert run_motion(ctrl, clock, ctrl.request_mode(True)).ok
    assert ctrl.lock.free_folds == 4
    result = ctrl.reconfigure(tip_free_folds=2)
    assert not result.ok and "full mode first" in result.message
    assert ctrl.config.tip_free_folds == 4
    assert "tip_free_folds 10" in (ctrl.check_config(tip_free_folds=10) or "")


def test_vent_is_always_accepted_and_device_watchdog_vents_without_contact():
    ctrl, backend, clock = homed()
    assert ctrl.set_setpoint(80.0).ok
    run(ctrl, clock, 0.5)
    backend.device.inject(MockFault.COMM_LOSS)
    result = ctrl.vent()
    assert result.ok and "failed" in result.message
    assert [f.code for f in ctrl.faults] == [FaultCode.COMM_LOSS]
    assert backend.device.true_pressure_kpa() > 70.0
    clock.t += 2.0  # the device's own watchdog vents once contact is lost
    assert backend.device.true_pressure_kpa() < 1.0


def test_a_vent_the_device_missed_is_resent_once_it_answers_again():
    # Comm loss during the fault's vent: the device keeps its 80 kPa target. Once the link is
    # back (the host polls, so the device watchdog never fires) the next step resends it.
    ctrl, backend, clock = homed(tracking_timeout_s=60.0)
    assert ctrl.set_setpoint(80.0).ok
    run(ctrl, clock, 0.5)
    backend.device.inject(MockFault.COMM_LOSS)
    ctrl.step()
    assert [f.code for f in ctrl.faults] == [FaultCode.COMM_LOSS]
    backend.device.clear()
    run(ctrl, clock, 0.5)
    assert backend.device.true_pressure_kpa() < 3.0
    assert ctrl.recover().ok
    assert ctrl.set_setpoint(40.0).ok  # and a later setpoint is not vented by a stale retry
    assert run(ctrl, clock, 0.5).pressure_kpa == pytest.approx(40.0, abs=2.0)


def test_effective_length_locks_at_every_valid_fold_count():
    ctrl, backend, clock = homed()
    n, travel = ctrl.config.n_folds, MockConfig().travel_per_fold_mm
    for free in range(1, n):  # from full mode, and then from every other lock position
        result = run_motion(ctrl, clock, ctrl.request_effective_length(free))
        assert result.ok, result.message
        # "tip mode" names the configured tip lock (3 free) only; the rest are lengths.
        word = "in tip mode" if free == 3 else "at an effective length"
        assert f"now {word} ({free} free, {n - free} locked of {n})" in result.message
        status = backend.device.lock_status()
        assert status.engaged and status.encoder_mm == pytest.approx((n - free) * travel)
        snap = ctrl.snapshot()
        assert (snap.mode, snap.free_folds) == (GripperMode.TIP, free)
    # n free folds is full mode: the clamp opens.
    result = run_motion(ctrl, clock, ctrl.request_effective_length(n))
    assert result.ok and "full mode (10 free, 0 locked of 10)" in result.message
    assert not backend.device.lock_status().engaged


def test_effective_length_already_there_is_answered_without_motion():
    ctrl, _, clock = homed()
    assert run_motion(ctrl, clock, ctrl.request_effective_length(4)).ok
    result = ctrl.request_effective_length(4)
    assert result is not None and result.ok
    assert result.message == "already at an effective length (4 free, 6 locked of 10)"
    assert ctrl.activity is Activity.IDLE


def test_effective_length_leaves_the_tip_preset_and_tip_mode_goes_back_to_it():
    # Issue 31: a 6-free-fold lock is not "tip mode", and it does not rewrite the preset.
    ctrl, backend, clock = homed()
    result = run_motion(ctrl, clock, ctrl.request_effective_length(6))
    assert result.message == "now at an effective length (6 free, 4 locked of 10)"
    assert ctrl.config.tip_free_folds == 3
    assert ctrl.snapshot().lock == Lock(10, 4)
    result = run_motion(ctrl, clock, ctrl.request_mode(True))  # relocks at the preset
    assert result.message == "now in tip mode (3 free, 7 locked of 10)"
    travel = MockConfig().travel_per_fold_mm
    assert backend.device.lock_status().encoder_mm == pytest.approx(7 * travel)


@pytest.mark.parametrize("free", [0, 11, -1, True, 2.5, "3", None])
def test_bad_effective_length_is_refused_and_state_unchanged(free):
    ctrl, _, _ = homed()
    before = ctrl.snapshot()
    result = ctrl.request_effective_length(free)
    assert result is not None and not result.ok
    assert repr(free) in result.message and "[1, 10]" in result.message
    after = ctrl.snapshot()
    assert (after.mode, after.free_folds, after.activity) == (
        before.mode,
        before.free_folds,
        before.activity,
    )


def test_effective_length_refused_while_pressurised():
    ctrl, _, clock = homed()
    assert ctrl.set_setpoint(50.0).ok
    run(ctrl, clock, 1.0)
    result = ctrl.request_effective_length(5)
    assert result is not None and not result.ok and "pressurised" in result.message
    assert ctrl.config.tip_free_folds == 3  # unchanged


def test_disabled_controller_refuses_commands_that_pressurise_or_move():
    """The managed node's inactive state: refused with the reason, state unchanged."""
    ctrl, _, clock = homed()
    assert ctrl.set_setpoint(60.0).ok
    run(ctrl, clock, 0.5)
    result = ctrl.disable("inactive for the test")
    assert result.ok and "venting from" in result.message
    snap = run(ctrl, clock, 0.5)
    assert snap.setpoint_kpa == 0.0 and snap.pressure_kpa < 3.0
    assert snap.disabled_reason == "inactive for the test"
    for refused in (
        ctrl.set_setpoint(40.0),
        ctrl.request_mode(True),
        ctrl.request_mode(False),  # even "already there": a command is refused as a whole
        ctrl.request_effective_length(4),
        ctrl.home(),
    ):
        assert refused is not None and not refused.ok
        assert "inactive for the test" in refused.message, refused.message
    assert ctrl.mode is GripperMode.FULL and ctrl.activity is Activity.IDLE
    assert ctrl.setpoint_kpa == 0.0
    # What only makes the gripper safer still runs.
    assert ctrl.set_setpoint(0.0).ok and ctrl.vent().ok and ctrl.recover().ok
    assert ctrl.reconfigure(setpoint_timeout_s=1.0).ok
    assert ctrl.enable().ok and ctrl.snapshot().disabled_reason == ""
    assert ctrl.set_setpoint(40.0).ok


def test_disable_lets_a_started_motion_finish_vented():
    ctrl, _, clock = homed()
    started = ctrl.request_mode(True)
    ctrl.disable("inactive")
    result = run_motion(ctrl, clock, started)
    assert result.ok and ctrl.mode is GripperMode.TIP
    refused = ctrl.request_mode(False)
    assert refused is not None and not refused.ok and "inactive" in refused.message
