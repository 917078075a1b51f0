"""Serial backend against both devices, the pty emulator and the firmware on the simulated
board (the ``device`` fixture): protocol, the cap, the lock, faults on the plant, a reset in
place; and against the emulator's transport misbehaviours: bad lines, silence, slow
replies, unplug, a device that stops reading its line."""

import math
import subprocess
import threading
import time

import pytest
import serial
from devices import (
    BUILD_TIMEOUT_S,
    DEVICES,
    FirmwareDevice,
    build_firmware,
    fill_until_full,
    open_device,
)
from harness import WAIT_S, wait_until

from vel_gripper_common.modes import GripperMode
from vel_gripper_driver import protocol as p
from vel_gripper_driver.controller import Controller
from vel_gripper_driver.emulator import Emulator
from vel_gripper_driver.hal import CommError, LimitError, SensorError
from vel_gripper_driver.mock import MockConfig, MockFault
from vel_gripper_driver.serial_backend import SerialBackend, SerialConfig
from vel_gripper_driver.simboard import SimBoard, firmware_dir
from vel_gripper_driver.state import Activity, ControllerConfig, FaultCode, SetpointSource

FAST_MOCK = MockConfig(
    tau_s=0.02, speed_mm_per_s=400.0, homing_speed_mm_per_s=400.0, engage_time_s=0.02, seed=1
)
REPLY_TIMEOUT_S = 0.05
#: The simulated board answers in 5-15 ms on a loaded box (wire time 2.8-3.7 ms).
BOARD_REPLY_TIMEOUT_S = 0.1
#: A request to a device that stopped reading must end within its write deadline and
#: the retries; the thread's CPU meanwhile must stay near nothing (it waits in select).
STOPPED_CALL_BOUND_S = 2.0
STOPPED_WAIT_S = 0.5
#: The firmware's hardware watchdog (WDTO_250MS); simavr fires it after 256 ms.
WATCHDOG_S = (0.2, 0.4)
#: How long the real firmware must run without a watchdog reset (simulated time).
NO_RESET_FOR_S = 1.0
STOPPED_CPU_SHARE = 0.1


@pytest.fixture
def emulator(tmp_path):
    with Emulator(FAST_MOCK, link=str(tmp_path / "velg")) as emu:
        yield emu


@pytest.fixture(params=DEVICES)
def device(request, tmp_path):
    """Each device in turn: the emulator, then the firmware on the simulated board."""
    with open_device(request.param, FAST_MOCK, str(tmp_path / "velg")) as dev:
        yield dev


def _config(port, kind="emulator"):
    timeout = BOARD_REPLY_TIMEOUT_S if kind == "firmware" else REPLY_TIMEOUT_S
    return SerialConfig(port=port, reply_timeout_s=timeout, reconnect_interval_s=0.1)


@pytest.fixture
def backend(emulator):
    b = SerialBackend(_config(emulator.port))
    yield b
    b.close()


@pytest.fixture
def dev_backend(device):
    b = SerialBackend(_config(device.port, device.kind))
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
        (p.encode(">", "09", ["SETP", "5"]), ("09", ("ERR", "NOCAP"))),  # no CAP sent yet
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
    with pytest.raises(ValueError, match=r"boot_wait_s must be >= 0, got -0\.5"):
        SerialConfig(boot_wait_s=-0.5)


# -- backend ---------------------------------------------------------------------------
def test_pressure_follows_and_cap_is_enforced_in_the_hal_and_the_device(device, dev_backend):
    backend = dev_backend
    assert device.cap_counts() == p.kpa_to_counts(130.0)
    backend.regulator.set_target_kpa(80.0)
    band = device.pressure_band_kpa  # the firmware's 10-bit ADC reads 0.61 kPa a step
    wait_until(lambda: abs(backend.regulator.read_pressure_kpa() - 80.0) < band, what="80 kPa")
    sent: list[str] = []
    request = backend.link.request
    backend.link.request = lambda *w: sent.append(w[0]) or request(*w)
    with pytest.raises(LimitError, match=r"130.5 kPa is outside \[0, 130.0\]"):
        backend.regulator.set_target_kpa(130.5)
    assert sent == []  # nothing was sent
    body = p.encode(">", "10", ["SETP", str(p.kpa_to_counts(131.0))])
    backend.link.close()
    assert p.decode(raw_request(device.port, body)).words == ("ERR", "RANGE")
    assert device.true_pressure_kpa() < 80.5


def _problems(backend):
    return backend.tendon_lock.self_test().problems


def test_lock_commands_over_serial(device, dev_backend):
    backend = dev_backend
    backend.tendon_lock.home()
    wait_until(lambda: backend.tendon_lock.status().homed, what="homed")
    backend.tendon_lock.lock(7)
    wait_until(lambda: not backend.tendon_lock.status().moving, what="move done")
    status = backend.tendon_lock.status()
    assert status.position_mm == pytest.approx(42.0) == status.encoder_mm
    backend.tendon_lock.engage()
    wait_until(lambda: backend.tendon_lock.status().engaged, what="engaged")
    device.inject(MockFault.LOCK_FAILURE)
    # Seen once the engage sensor has disagreed with the clamp command for 300 ms.
    clamp = ("clamp does not close (engage sensor)",)
    wait_until(lambda: _problems(backend) == clamp, what="the clamp fault in TEST")


def test_stall_and_missed_steps_are_seen_by_the_lock(device, dev_backend):
    backend = dev_backend
    backend.tendon_lock.home()
    wait_until(lambda: backend.tendon_lock.status().homed, what="homed")
    device.inject(MockFault.MISSED_STEPS)
    backend.tendon_lock.lock(2)
    wait_until(lambda: not backend.tendon_lock.status().moving, what="move done")
    status = backend.tendon_lock.status()
    assert status.position_mm == pytest.approx(12.0) and status.encoder_mm < 10.0, status
    steps = ("stepper loses steps (encoder mismatch)",)
    wait_until(lambda: _problems(backend) == steps, what="the encoder mismatch in TEST")
    device.set_faults([MockFault.STEPPER_STALL])
    backend.tendon_lock.lock(4)
    wait_until(lambda: backend.tendon_lock.status().stalled, what="the stall flag")
    assert "stepper stalls (stall detection)" in _problems(backend)


def _reg_problems(backend):
    return backend.regulator.self_test().problems


def test_the_regulator_self_test_sees_a_leak_and_a_stuck_valve(device, dev_backend):
    """Both infer them from the monitor (an error held 0.5 s, judged from 1 s after a
    setpoint change), never from the injected fault list."""
    backend = dev_backend
    backend.regulator.set_target_kpa(70.0)
    device.inject(MockFault.LEAK)
    leak = ("pressure decay test failed: leak",)
    wait_until(lambda: _reg_problems(backend) == leak, what="the leak in TEST")
    device.set_faults([MockFault.STUCK_VALVE])  # the valve stays where the leak left it
    backend.regulator.vent()  # the chamber cannot follow
    valve = ("valve does not follow its command: stuck valve",)
    wait_until(lambda: _reg_problems(backend) == valve, what="the stuck valve in TEST")
    wait_until(lambda: device.true_pressure_kpa() > 20.0, what="pressure held by the valve")


def test_sensor_faults_over_serial(device, dev_backend):
    backend = dev_backend
    device.inject(MockFault.SENSOR_NAN)
    wait_until(lambda: math.isnan(backend.regulator.read_pressure_kpa()), what="NaN")
    device.set_faults([MockFault.SENSOR_DROPOUT])

    def dropped_out():
        try:
            backend.regulator.read_pressure_kpa()
        except SensorError as exc:
            return "ERR SENSOR" in str(exc)
        return False

    wait_until(dropped_out, what="ERR SENSOR")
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


def test_controller_over_serial_tip_mode_and_a_leak(device, dev_backend):
    cfg = ControllerConfig(tracking_timeout_s=0.3)
    ctrl = Controller(dev_backend, cfg)
    ctrl.step()
    assert finish(ctrl, ctrl.home()).ok
    assert finish(ctrl, ctrl.request_mode(True)).ok and ctrl.mode is GripperMode.TIP
    assert ctrl.set_setpoint(70.0).ok
    device.inject(MockFault.LEAK)
    wait_until(lambda: ctrl.step().faults, what="leak fault")
    assert ctrl.faults[0].code is FaultCode.TRACKING
    # Both devices infer a leak from tracking; once vented (setpoint 0) there is nothing
    # left to see, so TEST is clean and recover waits only for the chamber to empty.
    device.clear()
    wait_until(lambda: ctrl.step().pressure_kpa < 1.0, what="vented")
    assert ctrl.recover().ok


# -- a device reset in place: both policies (restore_after_device_reset) ----------------
CONSERVATIVE = ControllerConfig(restore_after_device_reset=False)
#: Homing from the tip position and re-locking on the board: its speeds are physical.
RESTORE_WAIT_S = 15.0


def _reset_latched_comm_loss(ctrl, backend, device):
    faults = wait_until(lambda: ctrl.step().faults, what="the reset latched")
    assert [f.code for f in faults] == [FaultCode.COMM_LOSS]
    assert "the device reset" in faults[0].cause and "cap re-sent" in faults[0].cause
    assert device.cap_counts() == p.kpa_to_counts(130.0)
    assert backend.link.stats["device_resets"] == 1


def _restored(ctrl):
    """Step ``ctrl`` until its restore is done; the device_reset warning's cause."""

    def done():
        snap = ctrl.step()
        reset = [f for f in snap.faults if f.code is FaultCode.DEVICE_RESET]
        return snap.activity is Activity.IDLE and reset and "restored" in reset[0].cause and reset

    return wait_until(done, RESTORE_WAIT_S, "the restore after the reset")[0].cause


class Calls:
    """The backend commands that change the device's state, in order, from now on."""

    def __init__(self, backend):
        self.names: list[str] = []
        for part, names in (
            (backend.regulator, ("set_target_kpa", "vent")),
            (backend.tendon_lock, ("home", "lock", "engage", "release")),
        ):
            for name in names:
                setattr(part, name, self._spy(name, getattr(part, name)))

    def _spy(self, name, method):
        def call(*args):
            self.names.append(f"{name}{args}" if args else name)
            return method(*args)

        return call


def _tip_at_40_kpa(ctrl, device):
    ctrl.step()
    assert finish(ctrl, ctrl.home()).ok
    assert finish(ctrl, ctrl.request_mode(True)).ok and ctrl.mode is GripperMode.TIP
    assert ctrl.set_setpoint(40.0, SetpointSource.SERVICE).ok
    wait_until(lambda: device.true_pressure_kpa() > 35.0, what="40 kPa")


def test_a_brownout_while_holding_pressure_restores_lock_then_setpoint(device, dev_backend):
    """Issue 30: after a reset in place the host re-sends its cap and its state, in a safe
    order (cap, homing, the lock it had, then the setpoint), and says so at WARN level."""
    ctrl = Controller(dev_backend, ControllerConfig())
    _tip_at_40_kpa(ctrl, device)
    lock = ctrl.lock
    calls = Calls(dev_backend)
    device.reboot()  # the board: a brown-out; the emulator: a reset in place
    wait_until(lambda: ctrl.step().activity is Activity.RESTORING, what="the restore started")
    assert device.cap_counts() == p.kpa_to_counts(130.0)  # the cap came first
    busy = ctrl.set_setpoint(60.0)  # truthful while restoring: refused, nothing sent
    assert not busy.ok and "restoring the lock and setpoint" in busy.message, busy.message
    cause = _restored(ctrl)
    assert "the device reset once" in cause and "restored: homing, lock 3 free" in cause, cause
    assert "40 kPa (service)" in cause, cause
    assert calls.names == [
        "vent",
        "home",
        f"lock({lock.locked_folds},)",
        "engage",
        "set_target_kpa(40.0,)",
    ]
    assert ctrl.lock == lock and ctrl.setpoint_kpa == 40.0
    wait_until(lambda: device.true_pressure_kpa() > 35.0, what="40 kPa again")
    snap = ctrl.step()
    assert snap.lock_status.homed and snap.lock_status.engaged
    assert [f.code for f in snap.faults] == [FaultCode.DEVICE_RESET]
    assert not snap.blocking_faults and dev_backend.link.stats["device_resets"] == 1
    assert ctrl.set_setpoint(50.0).ok  # the warning blocks nothing
    assert ctrl.recover().ok and not ctrl.faults  # and recover clears it
    assert ctrl.setpoint_kpa == 50.0


def test_with_restore_off_a_reset_re_sends_the_cap_and_latches_comm_loss(device, dev_backend):
    """The conservative policy: cap only, comm_loss latched, home and recover by hand (D9:
    before, the driver never re-sent CAP and every setpoint latched a bogus overpressure)."""
    ctrl = Controller(dev_backend, CONSERVATIVE)
    ctrl.step()
    assert finish(ctrl, ctrl.home()).ok
    assert ctrl.set_setpoint(40.0).ok
    device.reboot()
    _reset_latched_comm_loss(ctrl, dev_backend, device)
    assert ctrl.activity is Activity.IDLE and ctrl.setpoint_kpa == 0.0  # nothing restored
    refused = ctrl.recover()  # the reset lost the homing too
    assert not refused.ok and "call home_tendon" in refused.message, refused.message
    assert finish(ctrl, ctrl.home()).ok
    assert ctrl.recover().ok, ctrl.faults
    assert ctrl.set_setpoint(40.0).ok  # the device takes setpoints again: no ERR RANGE
    wait_until(lambda: ctrl.step().pressure_kpa > 30.0, what="pressure after the reset")
    assert not ctrl.faults


def test_the_device_vents_on_its_own_when_the_host_goes_silent(device, dev_backend):
    dev_backend.regulator.set_target_kpa(40.0)  # the last frame the device hears
    silent_since = time.monotonic()
    wait_until(lambda: device.true_pressure_kpa() > 30.0, what="40 kPa")
    wait_until(lambda: device.true_pressure_kpa() < 20.0, what="vented by the device watchdog")
    silent_s = time.monotonic() - silent_since
    assert silent_s >= 0.9 * p.DEVICE_WATCHDOG_S, silent_s  # not before its timeout


def test_comm_loss_on_the_line_is_probed_and_the_device_vents_on_its_own(device, dev_backend):
    """comm_loss on the plant (the board: nothing crosses the line; the emulator: the
    device says nothing): the host fails fast between probes, the device's own watchdog
    vents, and the first probe after the line is back gets through."""
    backend = dev_backend
    backend.regulator.set_target_kpa(40.0)
    wait_until(lambda: device.true_pressure_kpa() > 30.0, what="40 kPa")
    device.inject(MockFault.COMM_LOSS)
    with pytest.raises(CommError, match="after 3 attempts"):
        backend.regulator.read_pressure_kpa()
    with pytest.raises(CommError, match=r"has not answered for .* \(next probe in"):
        backend.tendon_lock.status()
    wait_until(lambda: device.true_pressure_kpa() < 5.0, what="vented by the device watchdog")
    device.clear()
    wait_until(lambda: _reads(backend), what="a probe gets through")
    assert backend.link.unanswered_s is None


def test_a_brownout_leaves_the_board_safe(tmp_path):
    """After a brown-out the firmware starts from its safe state before anything else:
    vented (PWM 0), clamp open, stepper off, not homed, cap 0."""
    device = FirmwareDevice(FAST_MOCK, str(tmp_path / "velg"))
    backend = SerialBackend(_config(device.port, "firmware"))
    try:
        backend.tendon_lock.home()
        wait_until(lambda: backend.tendon_lock.status().homed, what="homed")
        backend.tendon_lock.engage()
        backend.regulator.set_target_kpa(60.0)
        wait_until(lambda: device.true_pressure_kpa() > 50.0, what="60 kPa")
        assert device.board.state()["clamp_out"] == 1
        backend.close()
        device.reboot()
        state = device.board.state()
        assert state["target_kpa"] == 0.0 and state["clamp_out"] == 0, state
        assert device.cap_counts() == 0
        # No flag: not homed, not capped, and not engaged once the sensor has followed.
        stat = p.encode(">", "01", ["STAT"])
        wait_until(lambda: p.decode(raw_request(device.port, stat)).words[-1] == "0", what="STAT")
        wait_until(lambda: device.true_pressure_kpa() < 1.0, what="the chamber vented")
    finally:
        backend.close()
        device.close()


@pytest.mark.parametrize("restore", [True, False], ids=["restore", "conservative"])
def test_a_setpoint_that_meets_a_reset_is_never_reported_taken(device, dev_backend, restore):
    """Issue 30: after a reset in place a set_pressure replied successful, then the device
    refused SETP (cap 0) and the driver latched overpressure. The device now refuses with
    ERR NOCAP, the host re-sends CAP, and the setpoint is reported not applied; with the
    restore the setpoint before it (20 kPa, which the device had taken) comes back, never
    the refused 40."""
    ctrl = Controller(dev_backend, ControllerConfig(restore_after_device_reset=restore))
    ctrl.step()
    assert finish(ctrl, ctrl.home()).ok
    assert ctrl.set_setpoint(20.0).ok
    device.reboot()
    result = ctrl.set_setpoint(40.0)  # before any STAT poll saw the reset
    assert not result.ok and "setpoint 40.0 kPa not applied" in result.message, result.message
    evidence = "SETP refused with ERR NOCAP"
    assert evidence in (result.message if restore else ctrl.faults[0].cause), result.message
    assert device.cap_counts() == p.kpa_to_counts(130.0)
    assert device.true_pressure_kpa() < 20.0  # venting from 20 kPa: nothing was applied
    if restore:
        assert "restoring: homing, full mode, 20 kPa (param)" in result.message, result.message
        peak = [0.0]

        def restored_and_settled():
            peak[0] = max(peak[0], device.true_pressure_kpa())
            return ctrl.step().activity is Activity.IDLE and abs(peak[0] - 20.0) < 2.0

        wait_until(restored_and_settled, RESTORE_WAIT_S, "20 kPa again")
        assert "restored" in _restored(ctrl) and ctrl.setpoint_kpa == 20.0
        assert peak[0] < 25.0, peak  # never the refused 40
    else:
        assert "not applied: comm_loss" in result.message, result.message
        assert [f.code for f in ctrl.faults] == [FaultCode.COMM_LOSS]
        assert finish(ctrl, ctrl.home()).ok
        assert ctrl.recover().ok, ctrl.faults
    assert ctrl.set_setpoint(40.0).ok


@pytest.mark.parametrize("restore", [True, False], ids=["restore", "conservative"])
def test_a_reset_in_the_middle_of_a_reply_is_restored_or_latched(device, dev_backend, restore):
    """A brown-out cuts the next reply (a poll's) in tip mode at 40 kPa: the cut line is
    rejected, the retry reaches the rebooted device, and the reset is seen (cap re-sent),
    then restored or latched as comm_loss."""
    ctrl = Controller(dev_backend, ControllerConfig(restore_after_device_reset=restore))
    _tip_at_40_kpa(ctrl, device)
    rejected = dev_backend.link.stats["rejected_frame"]
    device.reset_mid_reply(6)
    if restore:
        cause = _restored(ctrl)
        assert "restored: homing, lock 3 free" in cause and "40 kPa (service)" in cause, cause
        assert ctrl.mode is GripperMode.TIP and ctrl.setpoint_kpa == 40.0
        wait_until(lambda: device.true_pressure_kpa() > 35.0, what="40 kPa again")
    else:
        _reset_latched_comm_loss(ctrl, dev_backend, device)
        assert ctrl.mode is GripperMode.FULL and ctrl.setpoint_kpa == 0.0
    assert dev_backend.link.stats["rejected_frame"] > rejected, dev_backend.link.stats
    assert dev_backend.link.stats["device_resets"] == 1


def test_a_misspelt_transport_mode_is_refused(emulator):
    with pytest.raises(ValueError, match="emulator mode 'garbge' is not one of normal, silent"):
        emulator.mode = "garbge"
    assert emulator.mode == "normal"


def test_recover_runs_the_device_self_test_once(device, dev_backend, monkeypatch):
    backend = dev_backend
    ctrl = Controller(backend, ControllerConfig())
    device.inject(MockFault.SENSOR_NAN)
    wait_until(lambda: ctrl.step().faults, what="the sensor fault latched")
    sent: list[str] = []
    request = backend.link.request
    monkeypatch.setattr(backend.link, "request", lambda *w: sent.append(w[0]) or request(*w))
    ctrl.recover()
    assert sent.count("TEST") == 1


def test_fault_injection_needs_the_mock_backend(dev_backend):
    backend = dev_backend
    backend.set_faults("none")  # nothing to inject: fine on any backend
    with pytest.raises(LimitError, match="mock_faults 'leak' needs backend mock"):
        backend.set_faults("leak")
    assert backend.link_stats() == dict(backend.link.stats)
    assert backend.pressure_variance_pa2() == 0.0


def test_a_device_that_stops_reading_costs_no_cpu_and_fails_in_bounded_time(emulator):
    """Issue 30: pyserial's write (no write timeout) retried EAGAIN in a loop on a full
    port: 100 % of a core, forever, with the link's lock held, so nothing could vent.
    Before the fix this call did not return within 3 s and its process used ~53 % of a
    core on the loaded 2-core box (all it was given); now it waits in select."""
    # A write deadline long enough that the CPU share is measured over a real wait.
    backend = SerialBackend(SerialConfig(port=emulator.port, reply_timeout_s=STOPPED_WAIT_S))
    emulator.mode = "stopped"
    wait_until(lambda: not emulator.reading, what="the device stops reading")
    fill_until_full(emulator.port)
    result: dict[str, object] = {}

    def call():
        t0 = time.thread_time()
        try:
            backend.regulator.read_pressure_kpa()
        except CommError as exc:
            result["error"] = str(exc)
        result["cpu_s"] = time.thread_time() - t0

    worker = threading.Thread(target=call, daemon=True)
    t0 = time.monotonic()
    worker.start()
    worker.join(STOPPED_CALL_BOUND_S)
    wall_s = time.monotonic() - t0
    assert not worker.is_alive(), "the request to a device that stopped reading never ended"
    print(f"stopped device: the request failed after {wall_s:.3f} s, {result['cpu_s']} s CPU")
    assert "does not take bytes" in str(result["error"]), result
    assert wall_s >= STOPPED_WAIT_S and result["cpu_s"] < STOPPED_CPU_SHARE * wall_s, result
    backend.close()


def test_the_handshake_survives_a_reset_on_open_and_the_bootloader_wait(tmp_path):
    """An Uno resets when the port opens (DTR) and Optiboot waits about 1 s before the
    firmware runs: longer than 3 PINGs of 0.1 s. The host PINGs for boot_wait_s."""
    device = FirmwareDevice(FAST_MOCK, str(tmp_path / "velg"), reset_on_open_ms=1000.0)
    try:
        t0 = time.monotonic()
        backend = SerialBackend(_config(device.port, "firmware"))
        took = time.monotonic() - t0
        try:
            assert 1.0 <= took < SerialConfig().boot_wait_s + 1.0, took
            assert backend.link.request("PING") == ["VELG", "1"]
            assert device.cap_counts() == p.kpa_to_counts(130.0)
        finally:
            backend.close()
        # The board must see the port closed before the next open resets it again.
        wait_until(lambda: device.board.state()["host_open"] == 0, what="the port closed")
        with pytest.raises(CommError, match=r"within 0.3 s \(3 attempts\)"):
            SerialBackend(SerialConfig(port=device.port, boot_wait_s=0.3))
    finally:
        device.close()


def test_a_reset_in_the_middle_of_a_reply_is_never_read_as_a_reply(tmp_path):
    """A brown-out cuts a reply mid-line: the partial line is rejected, the retry reaches
    the rebooted firmware, and the reset is detected (cap re-sent)."""
    device = FirmwareDevice(FAST_MOCK, str(tmp_path / "velg"))
    backend = SerialBackend(_config(device.port, "firmware"))
    try:
        device.board.command("reset-mid-reply 6", "sim ok reset-mid-reply")
        with pytest.raises(CommError, match="the device reset"):
            backend.tendon_lock.status()
        assert backend.link.stats["rejected_frame"] >= 1, backend.link.stats
        assert backend.link.stats["device_resets"] == 1
        assert device.cap_counts() == p.kpa_to_counts(130.0)
        assert backend.tendon_lock.status().homed is False
    finally:
        backend.close()
        device.close()


def _firmware_without_its_watchdog_kick(tmp_path):
    """The firmware built with its one ``wdt_reset()`` removed (a main loop that hangs)."""
    build_firmware()
    src = firmware_dir() / "src"
    text = (src / "velg.c").read_text()
    assert text.count("        wdt_reset();") == 1
    (tmp_path / "velg.c").write_text(text.replace("        wdt_reset();", ""))
    elf = tmp_path / "velg_no_kick.elf"
    flags = ["-mmcu=atmega328p", "-DF_CPU=16000000UL", "-Os", "-std=gnu11", "-Wl,--gc-sections"]
    include = [f"-I{src.parent / 'build'}", f"-I{src}"]
    subprocess.run(
        ["avr-gcc", *flags, *include, "-o", str(elf), str(tmp_path / "velg.c"), str(src / "hw.c")],
        check=True,
        timeout=BUILD_TIMEOUT_S,
    )
    return elf


def test_the_hardware_watchdog_resets_a_firmware_that_stops_kicking_it(tmp_path):
    elf = _firmware_without_its_watchdog_kick(tmp_path)
    with SimBoard(str(tmp_path / "hung"), elf=elf) as board:
        line = board.expect("sim reset watchdog", 10 * WATCHDOG_S[1])
        t_s = float(line.split("t_s=")[1])
        assert WATCHDOG_S[0] <= t_s <= WATCHDOG_S[1], line
    with SimBoard(str(tmp_path / "real")) as board:  # the real firmware kicks it
        wait_until(lambda: board.state()["t_s"] > NO_RESET_FOR_S, what="a simulated second")
        assert not [x for x in board.output if "sim reset" in x], board.output
