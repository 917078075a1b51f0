"""Serial backend against the pty emulator: protocol, bad lines, silence, slow, unplug."""

import math
import time

import pytest
import serial
from harness import WAIT_S, wait_until

from vel_gripper_common.modes import GripperMode
from vel_gripper_driver import protocol as p
from vel_gripper_driver.controller import Controller, ControllerConfig, FaultCode
from vel_gripper_driver.emulator import Emulator
from vel_gripper_driver.hal import CommError, LimitError, SensorError
from vel_gripper_driver.mock import MockConfig, MockFault
from vel_gripper_driver.serial_backend import SerialBackend, SerialConfig

FAST_MOCK = MockConfig(
    tau_s=0.02, speed_mm_per_s=400.0, homing_speed_mm_per_s=400.0, engage_time_s=0.02, seed=1
)
REPLY_TIMEOUT_S = 0.05


@pytest.fixture
def emulator(tmp_path):
    with Emulator(FAST_MOCK, link=str(tmp_path / "velg")) as emu:
        yield emu


@pytest.fixture
def backend(emulator):
    b = SerialBackend(
        SerialConfig(port=emulator.port, reply_timeout_s=REPLY_TIMEOUT_S, reconnect_interval_s=0.1)
    )
    yield b
    b.close()


# -- the device emulator, raw ----------------------------------------------------------
def raw_request(port, body):
    with serial.Serial(port, 115200, timeout=1.0) as link:
        link.write(body)
        return link.read_until(b"\n", 200)


@pytest.mark.parametrize(
    ("body", "reply"),
    [
        (p.encode(">", "07", ["FLY"]), ("07", ("ERR", "CMD"))),
        (p.encode(">", "08", ["SETP", "x"]), ("08", ("ERR", "ARG"))),
        (p.encode(">", "09", ["SETP", "5"]), ("09", ("ERR", "RANGE"))),  # no CAP sent yet
        (p.encode(">", "0a", ["MOVE", "100"]), ("0a", ("ERR", "STATE"))),  # not homed
        (b">0b GETP*0000\n", ("--", ("ERR", "CRC"))),
        (b">0c " + b"Z" * 80 + b"\n", ("--", ("ERR", "LONG"))),
        (p.encode(">", "0d", ["PING"]), ("0d", ("OK", "VELG", "1"))),
    ],
)
def test_emulator_answers_every_error(emulator, body, reply):
    frame = p.decode(raw_request(emulator.port, body))
    assert (frame.seq, frame.words) == reply
    assert emulator.device.true_pressure_kpa() == 0.0
    # Unreadable frames are counted and never executed.
    assert emulator.frames_rejected == (1 if reply[0] == "--" else 0)
    assert emulator.frames_executed == (0 if reply[0] == "--" else 1)


def test_serial_config_is_validated():
    with pytest.raises(ValueError, match=r"reply_timeout_s must be finite and > 0, got -1\.0"):
        SerialConfig(reply_timeout_s=-1.0)
    with pytest.raises(ValueError, match="retries 50"):
        SerialConfig(retries=50)


# -- backend ---------------------------------------------------------------------------
def test_pressure_follows_and_cap_is_enforced_in_the_hal_and_the_device(emulator, backend):
    assert emulator.logic.cap_counts == p.kpa_to_counts(130.0)
    backend.regulator.set_target_kpa(80.0)
    wait_until(lambda: abs(backend.regulator.read_pressure_kpa() - 80.0) < 0.3, what="80 kPa")
    executed = emulator.frames_executed
    with pytest.raises(LimitError, match=r"130.5 kPa is outside \[0, 130.0\]"):
        backend.regulator.set_target_kpa(130.5)
    assert emulator.frames_executed == executed  # nothing was sent
    body = p.encode(">", "10", ["SETP", str(p.kpa_to_counts(131.0))])
    backend.link.close()
    assert p.decode(raw_request(emulator.port, body)).words == ("ERR", "RANGE")
    assert emulator.device.true_pressure_kpa() < 80.5


def test_lock_commands_over_serial(emulator, backend):
    backend.tendon_lock.home()
    wait_until(lambda: backend.tendon_lock.status().homed, what="homed")
    backend.tendon_lock.lock(7)
    wait_until(lambda: not backend.tendon_lock.status().moving, what="move done")
    assert backend.tendon_lock.status().position_mm == pytest.approx(42.0)
    backend.tendon_lock.engage()
    wait_until(lambda: backend.tendon_lock.status().engaged, what="engaged")
    emulator.device.inject(MockFault.LOCK_FAILURE)
    assert backend.tendon_lock.self_test().problems == ("clamp does not close (engage sensor)",)


def test_sensor_faults_over_serial(emulator, backend):
    emulator.device.inject(MockFault.SENSOR_NAN)
    assert math.isnan(backend.regulator.read_pressure_kpa())
    emulator.device.set_faults([MockFault.SENSOR_DROPOUT])
    with pytest.raises(SensorError, match="ERR SENSOR"):
        backend.regulator.read_pressure_kpa()
    assert backend.regulator.self_test().problems == ("pressure sensor gives no valid reading",)


@pytest.mark.parametrize(
    ("mode", "stat"),
    [("garbage", "rejected_frame"), ("partial", None), ("oversized", "rejected_long")],
)
def test_bad_replies_are_rejected_never_used(emulator, backend, mode, stat):
    backend.regulator.set_target_kpa(50.0)
    emulator.mode = mode
    with pytest.raises(CommError, match="after 3 attempts"):
        backend.regulator.read_pressure_kpa()
    if stat:
        assert backend.link.stats[stat] >= 3
    assert backend.link.stats["retries"] == 2
    emulator.mode = "normal"
    # The next probe (the link fails fast between probes while the device has not answered).
    wait_until(lambda: _reads(backend, near_kpa=50.0), what="50 kPa")


def test_silence_times_out_within_the_retry_budget(emulator, backend):
    emulator.mode = "silent"
    # Behaviour, not wall time (the latency belongs in benchmarks/driver.py): one try and
    # `retries` more, each bounded by the reply timeout, then a CommError saying so.
    with pytest.raises(CommError, match=rf"after 3 attempts of {REPLY_TIMEOUT_S} s \(no reply\)"):
        backend.tendon_lock.status()
    assert backend.link.stats["retries"] == 2


def test_a_device_that_stopped_answering_is_probed_not_waited_out(emulator):
    # D12: every request to a hung device waited out its attempts (a worker step cost
    # about 1.2 s of serial timeouts, and a vent waited behind them).
    config = SerialConfig(port=emulator.port, reply_timeout_s=REPLY_TIMEOUT_S, probe_interval_s=1.0)
    backend = SerialBackend(config)
    try:
        emulator.mode = "hung"
        with pytest.raises(CommError, match="after 3 attempts"):
            backend.regulator.read_pressure_kpa()
        ignored = emulator.frames_ignored
        with pytest.raises(CommError, match=r"has not answered for .* \(next probe in"):
            backend.tendon_lock.status()  # at once, nothing written
        assert backend.link.stats["failed_fast"] == 1 and emulator.frames_ignored == ignored
        # VENT is still written (a device that executes but cannot answer takes it).
        with pytest.raises(CommError, match="VENT written without waiting for its reply"):
            backend.regulator.vent()
        wait_until(lambda: emulator.frames_ignored == ignored + 1, what="the VENT on the line")
        assert backend.link.unanswered_s is not None
        emulator.mode = "normal"
        wait_until(lambda: _reads(backend), what="a probe gets through")
        assert backend.link.stats["probes"] >= 1 and backend.link.unanswered_s is None
        assert backend.tendon_lock.status().homed is False  # back to normal requests
    finally:
        backend.close()


def test_slow_replies_within_timeout_work_and_late_ones_are_discarded(emulator, backend):
    emulator.reply_delay_s = REPLY_TIMEOUT_S / 3
    assert backend.link.request("PING") == ["VELG", "1"]
    emulator.reply_delay_s = REPLY_TIMEOUT_S * 1.5
    with pytest.raises(CommError):
        backend.link.request("PING")
    # The first attempt's reply arrived during the second attempt: seen, and dropped.
    assert backend.link.stats["rejected_stale"] >= 1
    emulator.reply_delay_s = 0.0
    wait_until(lambda: _pings(backend), what="a prompt reply once the delay is gone")
    assert backend.tendon_lock.status().homed is False
    assert backend.regulator.read_pressure_kpa() == 0.0


def test_unplug_and_replug(emulator, backend):
    backend.regulator.set_target_kpa(40.0)
    emulator.disconnect()
    with pytest.raises(CommError, match=r"lost|disconnected|no valid reply"):
        backend.regulator.read_pressure_kpa()
    with pytest.raises(CommError, match="disconnected"):
        backend.regulator.read_pressure_kpa()
    emulator.reconnect()
    wait_until(lambda: _reads(backend), what="reconnect")
    assert backend.link.stats["reconnects"] >= 1
    assert emulator.logic.cap_counts == p.kpa_to_counts(130.0)  # cap re-sent after replug


def _pings(backend):
    try:
        return backend.link.request("PING") == ["VELG", "1"]
    except CommError:
        return False


def _reads(backend, near_kpa=None):
    try:
        value = backend.regulator.read_pressure_kpa()
    except CommError:
        return False
    return near_kpa is None or abs(value - near_kpa) < 0.3


def finish(ctrl, started):
    """Step ``ctrl`` until the motion ``started`` (None: it started) ends; its result."""
    assert started is None, started
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline:
        ctrl.step()
        if (result := ctrl.take_motion_result()) is not None:
            return result
        time.sleep(0.005)
    raise AssertionError("motion did not finish")


def test_controller_over_serial_tip_mode_and_a_leak(emulator, backend):
    cfg = ControllerConfig(tracking_timeout_s=0.3)
    ctrl = Controller(backend, cfg)
    ctrl.step()
    assert finish(ctrl, ctrl.home()).ok
    assert finish(ctrl, ctrl.request_mode(True)).ok and ctrl.mode is GripperMode.TIP
    assert ctrl.set_setpoint(70.0).ok
    emulator.device.inject(MockFault.LEAK)
    wait_until(lambda: ctrl.step().faults, what="leak fault")
    assert ctrl.faults[0].code is FaultCode.TRACKING
    assert "leak" in ctrl.recover().message
    emulator.device.clear()
    wait_until(lambda: ctrl.step().pressure_kpa < 1.0, what="vented")
    assert ctrl.recover().ok


def test_a_device_reset_in_place_is_detected_and_the_cap_re_sent(emulator, backend):
    """D9: after a brown-out (cap back to 0, no re-enumeration) the driver never re-sent
    CAP: the reset read as a leak, then every setpoint latched a bogus overpressure."""
    ctrl = Controller(backend, ControllerConfig())
    ctrl.step()
    assert finish(ctrl, ctrl.home()).ok
    assert ctrl.set_setpoint(40.0).ok
    emulator.reboot()
    faults = wait_until(lambda: ctrl.step().faults, what="the reset latched")
    assert [f.code for f in faults] == [FaultCode.COMM_LOSS]
    assert "the device reset" in faults[0].cause and "cap re-sent" in faults[0].cause
    assert emulator.logic.cap_counts == p.kpa_to_counts(130.0)
    assert backend.link.stats["device_resets"] == 1
    assert ctrl.recover().ok, ctrl.faults
    assert ctrl.set_setpoint(40.0).ok  # the device takes setpoints again: no ERR RANGE
    wait_until(lambda: ctrl.step().pressure_kpa > 30.0, what="pressure after the reset")
    assert not ctrl.faults


def test_a_misspelt_transport_mode_is_refused(emulator):
    with pytest.raises(ValueError, match="emulator mode 'garbge' is not one of normal, silent"):
        emulator.mode = "garbge"
    assert emulator.mode == "normal"


def test_recover_runs_the_device_self_test_once(emulator, backend, monkeypatch):
    ctrl = Controller(backend, ControllerConfig())
    emulator.device.inject(MockFault.SENSOR_NAN)
    ctrl.step()
    assert ctrl.faults
    sent: list[str] = []
    request = backend.link.request
    monkeypatch.setattr(backend.link, "request", lambda *w: sent.append(w[0]) or request(*w))
    ctrl.recover()
    assert sent.count("TEST") == 1


def test_fault_injection_needs_the_mock_backend(backend):
    backend.set_faults("none")  # nothing to inject: fine on any backend
    with pytest.raises(LimitError, match="mock_faults 'leak' needs backend mock"):
        backend.set_faults("leak")
    assert backend.link_stats() == dict(backend.link.stats)
    assert backend.pressure_variance_pa2() == 0.0
