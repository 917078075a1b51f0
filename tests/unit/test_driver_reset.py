"""The core's reaction to a device reset in place (reset.py), over the mock with a fake
clock: what is restored and what is not, in which order, and how it is reported. The same
behaviour against the emulator and the firmware is in test_driver_serial.py."""

import pytest
from driver_snapshots import snapshot
from harness import FakeClock

from vel_gripper_common import faults as fault_names
from vel_gripper_common.modes import GripperMode
from vel_gripper_driver.controller import Controller
from vel_gripper_driver.diagnostics import BackendInfo, Consumers, build_statuses
from vel_gripper_driver.hal import DeviceResetError
from vel_gripper_driver.mock import MockBackend, MockConfig, MockFault
from vel_gripper_driver.settle import settle_ended
from vel_gripper_driver.state import (
    Activity,
    ControllerConfig,
    Fault,
    FaultCode,
    SetpointSource,
    check_setpoint,
)

DT_S = 0.01
RESTORE_LIMIT_S = 10.0
WARN, ERROR = b"\x01", b"\x02"


def make(**cfg):
    clock = FakeClock(100.0)
    backend = MockBackend(MockConfig(tau_s=0.05), clock=clock)
    ctrl = Controller(backend, ControllerConfig(**cfg), clock=clock)
    ctrl.step()
    return ctrl, backend, clock


def run_until(ctrl, clock, predicate, limit_s=RESTORE_LIMIT_S):
    for _ in range(round(limit_s / DT_S)):
        clock.t += DT_S
        snap = ctrl.step()
        if predicate(snap):
            return snap
    raise AssertionError(f"not reached within {limit_s} s: {ctrl.snapshot()}")


def motion(ctrl, clock, started):
    assert started is None, started
    found = []
    run_until(ctrl, clock, lambda _s: found.append(ctrl.take_motion_result()) or found[-1])
    return found[-1]


def reset(backend, evidence="STAT shows no CAP since boot"):
    """The mock device resets; the next lock poll reports it as the serial backend does."""
    backend.device.reboot()
    status = backend.tendon_lock.status

    def once():
        backend.tendon_lock.status = status
        raise DeviceResetError(f"mock: the device reset ({evidence}): cap re-sent", evidence)

    backend.tendon_lock.status = once


def reset_cause(snap):
    return next(f.cause for f in snap.faults if f.code is FaultCode.DEVICE_RESET)


def idle(snap):
    return snap.activity is Activity.IDLE


def tip_at(ctrl, clock, kpa, source=SetpointSource.SERVICE):
    assert motion(ctrl, clock, ctrl.home()).ok
    assert motion(ctrl, clock, ctrl.request_mode(True)).ok
    assert ctrl.set_setpoint(kpa, source).ok


def test_a_reset_restores_homing_the_lock_and_the_setpoint_and_blocks_nothing():
    ctrl, backend, clock = make()
    tip_at(ctrl, clock, 40.0)
    reset(backend)
    snap = run_until(ctrl, clock, lambda s: s.activity is Activity.RESTORING)
    assert snap.setpoint_kpa == 0.0 and snap.setpoint_source is SetpointSource.RESET
    assert snap.mode is GripperMode.FULL  # what the device is until the lock is back
    assert "restoring: homing, lock 3 free, 7 locked of 10, 40 kPa (service)" in reset_cause(snap)
    snap = run_until(ctrl, clock, idle)
    assert snap.mode is GripperMode.TIP and snap.setpoint_kpa == 40.0
    assert snap.setpoint_source is SetpointSource.SERVICE
    assert "the device reset once (last: STAT shows no CAP" in reset_cause(snap)
    assert "restored:" in reset_cause(snap) and not snap.blocking_faults
    assert backend.device.lock_status().engaged and backend.device.lock_status().homed
    assert ctrl.set_setpoint(60.0).ok  # the warning refuses nothing
    assert ctrl.recover().message == "cleared device_reset" and not ctrl.faults


def test_a_stream_setpoint_is_not_restored_and_its_watchdog_does_not_trip():
    """The stream is refused while the restore runs (busy), so its watchdog would trip on
    a restore that re-armed it: the stream's next message sets the pressure instead."""
    ctrl, backend, clock = make()
    tip_at(ctrl, clock, 30.0, SetpointSource.STREAM)
    reset(backend)

    def streaming_until_restoring(snap):
        if snap.activity is Activity.RESTORING:
            return True
        assert ctrl.set_setpoint(30.0, SetpointSource.STREAM).ok  # the stream goes on
        return False

    snap = run_until(ctrl, clock, streaming_until_restoring)
    assert not snap.watchdog_armed
    refused = ctrl.set_setpoint(30.0, SetpointSource.STREAM)
    assert not refused.ok and "busy restoring" in refused.message, refused.message
    snap = run_until(ctrl, clock, idle)
    assert "vented (no setpoint to restore)" in reset_cause(snap)
    assert snap.setpoint_kpa == 0.0 and snap.mode is GripperMode.TIP
    assert not snap.blocking_faults  # no setpoint_watchdog
    assert ctrl.set_setpoint(30.0, SetpointSource.STREAM).ok


def test_a_vent_during_the_restore_wins_over_the_setpoint_it_would_re_send():
    ctrl, backend, clock = make()
    tip_at(ctrl, clock, 40.0)
    reset(backend)
    run_until(ctrl, clock, lambda s: s.activity is Activity.RESTORING)
    assert ctrl.vent().ok
    snap = run_until(ctrl, clock, idle)
    assert snap.setpoint_kpa == 0.0 and snap.mode is GripperMode.TIP
    assert backend.device.true_pressure_kpa() < 1.0


def test_a_motion_that_meets_the_reset_is_aborted_and_the_lock_before_it_restored():
    ctrl, backend, clock = make()
    assert motion(ctrl, clock, ctrl.home()).ok
    assert ctrl.request_mode(True) is None  # the switch to tip starts
    reset(backend)
    result = motion(ctrl, clock, None)
    assert not result.ok and "switching to tip mode aborted" in result.message, result.message
    assert "the device reset" in result.message
    snap = run_until(ctrl, clock, idle)
    assert snap.mode is GripperMode.FULL and "restored: homing, full mode" in reset_cause(snap)


def test_a_second_reset_during_the_restore_starts_it_again_and_counts():
    ctrl, backend, clock = make()
    tip_at(ctrl, clock, 40.0)
    reset(backend)
    run_until(ctrl, clock, lambda s: s.activity is Activity.RESTORING)
    reset(backend, "SETP refused with ERR NOCAP: no cap since boot")
    snap = run_until(ctrl, clock, lambda s: "restored" in reset_cause(s) and idle(s))
    assert "the device reset 2 times (last: SETP refused" in reset_cause(snap)
    assert snap.mode is GripperMode.TIP and snap.setpoint_kpa == 40.0


def test_a_stall_during_the_restore_abandons_it_and_latches():
    ctrl, backend, clock = make()
    tip_at(ctrl, clock, 40.0)
    reset(backend)
    run_until(ctrl, clock, lambda s: s.activity is Activity.RESTORING)
    backend.device.inject(MockFault.STEPPER_STALL)
    snap = run_until(ctrl, clock, lambda s: s.blocking_faults)
    assert [f.code for f in snap.blocking_faults] == [FaultCode.STEPPER_STALL]
    assert "abandoned" in reset_cause(snap) and snap.setpoint_kpa == 0.0
    assert snap.mode is GripperMode.FULL and idle(snap)


@pytest.mark.parametrize("why", ["fault", "disabled"])
def test_nothing_is_restored_while_a_fault_is_latched_or_the_node_disabled(why):
    ctrl, backend, clock = make()
    tip_at(ctrl, clock, 40.0)
    if why == "fault":
        backend.device.inject(MockFault.LEAK)
        run_until(ctrl, clock, lambda s: s.blocking_faults)
        backend.device.clear()
    else:
        ctrl.disable("inactive")
    reset(backend)
    snap = run_until(ctrl, clock, lambda s: FaultCode.DEVICE_RESET in {f.code for f in s.faults})
    assert "nothing restored" in reset_cause(snap), reset_cause(snap)
    assert idle(snap) and snap.mode is GripperMode.FULL and snap.setpoint_kpa == 0.0


def test_restore_off_latches_comm_loss_and_reports_full_mode():
    ctrl, backend, clock = make(restore_after_device_reset=False)
    tip_at(ctrl, clock, 40.0)
    reset(backend)
    snap = run_until(ctrl, clock, lambda s: s.faults)
    assert [f.code for f in snap.faults] == [FaultCode.COMM_LOSS]
    assert "the device reset" in snap.faults[0].cause and "then recover" in snap.faults[0].cause
    assert snap.mode is GripperMode.FULL and snap.setpoint_kpa == 0.0  # the clamp opened
    assert idle(snap)


def test_the_warning_is_warn_on_diagnostics_and_blocks_no_setpoint_or_settle_wait():
    warning = Fault(FaultCode.DEVICE_RESET, "the device reset once (...); restored: ...", 49.0)
    snap = snapshot(faults=(warning,))
    statuses = build_statuses(snap, BackendInfo("serial /dev/x"), Consumers((), 0), 50.0)
    faults_status = next(s for s in statuses if s.name.endswith(": faults"))
    assert faults_status.level == WARN and "device_reset: the device reset" in faults_status.message
    assert all(s.level != ERROR for s in statuses)
    assert check_setpoint(60.0, snap) is None
    assert not settle_ended(40.0)(snapshot(faults=(warning,), pressure_kpa=20.0))
    stall = Fault(FaultCode.STEPPER_STALL, "stalled", 49.0)
    both = build_statuses(
        snapshot(faults=(warning, stall)), BackendInfo("x"), Consumers((), 0), 50.0
    )
    assert next(s for s in both if s.name.endswith(": faults")).level == ERROR
    assert "refused: latched fault(s) stepper_stall;" in check_setpoint(
        60.0, snapshot(faults=(warning, stall))
    )


def test_the_shared_warning_names_match_the_driver_fault_codes():
    """The controller package reads GripperStatus.faults through vel_gripper_common.faults."""
    codes = {c.value for c in FaultCode}
    assert codes >= fault_names.WARNING_FAULTS
    assert fault_names.blocking(["device_reset", "comm_loss"]) == ["comm_loss"]
