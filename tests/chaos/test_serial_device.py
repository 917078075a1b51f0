"""A serial device that hangs or lies, under a real driver process (review D12; issue 12
item 8: "a serial device that resets, lies and hangs").

The device is the pty emulator, run in this process so that the test can make it hang or
lie mid-session; the driver is a real process (``backend:=serial`` on the pty) and every
request goes over DDS from a peer node. Each test prints its figures.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import pytest
import rclpy
from devices import fill_until_full
from harness import EMULATOR_REPLY_TIMEOUT, call_client, wait_until
from std_srvs.srv import SetBool, Trigger
from storm import READY_LINE, READY_TIMEOUT_S, Output

from vel_gripper_common.qos import LATCHED_STATE
from vel_gripper_common.spin import SpinThread
from vel_gripper_driver import protocol as p
from vel_gripper_driver.emulator import Emulator
from vel_gripper_driver.mock import MockConfig
from vel_gripper_driver.node_base import VENT_TIMEOUT_S
from vel_gripper_driver.serial_backend import SerialConfig
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_interfaces.srv import SetPressure

pytestmark = [pytest.mark.chaos, pytest.mark.timeout(180)]

HOLD_KPA = 60.0
CAP_KPA = 130.0  # the driver's max_pressure_kpa default, sent to the device as CAP
SETTLE_S = 15.0
EXIT_TIMEOUT_S = 10.0
#: DDS round trip and scheduling on a loaded 2-core box, on top of the driver's own bound.
TRANSPORT_SLACK_S = 1.5
#: The device's own watchdog vents after 1 s of silence; then the chamber decays.
DEVICE_VENTED_KPA = 5.0
DEVICE_VENT_WAIT_S = 10.0
FAULT_WAIT_S = 10.0
FAST_DEVICE = MockConfig(speed_mm_per_s=600.0, homing_speed_mm_per_s=600.0, tau_s=0.05)
#: The driver's own reply timeout (3 x 0.1 s), for the tests whose bound depends on it: a
#: vent against a dead device. The others take the harness's loaded-machine one, since the
#: emulator shares this process's GIL with the peer: a CI run latched comm_loss before the
#: reset test's first setpoint.
DRIVER_REPLY_TIMEOUT = f"serial.reply_timeout_s:={SerialConfig.reply_timeout_s}"


class Peer:
    """A client node in its own context, spun on a thread, with the driver's latest status."""

    def __init__(self, ns: str) -> None:
        self.ns = ns
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f"serial_chaos_peer_{os.getpid()}", context=self.context)
        self.statuses: list[GripperStatus] = []
        self.node.create_subscription(
            GripperStatus, f"{ns}/status", self.statuses.append, LATCHED_STATE
        )
        self._clients: dict[str, Any] = {}
        self._spin = SpinThread(self.context)
        self._spin.add(self.node)

    def client(self, srv_type: Any, name: str) -> Any:
        if name not in self._clients:
            self._clients[name] = self.node.create_client(srv_type, f"{self.ns}/{name}")
        return self._clients[name]

    def call(self, srv_type: Any, name: str, request: Any, timeout_s: float = 30.0) -> Any:
        return call_client(self.client(srv_type, name), request, timeout_s)

    def status(self) -> GripperStatus | None:
        return self.statuses[-1] if self.statuses else None

    def close(self) -> None:
        self._spin.close()
        rclpy.try_shutdown(context=self.context)


def start_driver(
    link: str, ns: str, params: tuple[str, ...] = ()
) -> tuple[subprocess.Popen[str], Output]:
    """The driver on ``link``; ``params``: more ``name:=value`` overrides."""
    extra = [arg for param in params for arg in ("-p", param)]
    proc = subprocess.Popen(
        [sys.executable, "-m", "vel_gripper_driver", "--ros-args", "-r", f"__ns:={ns}",
         "-p", "backend:=serial", "-p", f"serial_port:={link}",
         "-p", "duplicate_check_s:=0.5", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    out = Output(proc)
    assert out.wait_for(READY_LINE, READY_TIMEOUT_S), out.rest()
    return proc, out


def stop_driver(proc: subprocess.Popen[str], out: Output) -> str:
    proc.send_signal(signal.SIGTERM)
    code = proc.wait(EXIT_TIMEOUT_S)
    text = out.rest()
    assert code == 0 and "Traceback" not in text, text[-2000:]
    return text


@pytest.fixture
def rig(tmp_path, request):
    """The emulator and a driver on it (``request.param``: its extra parameters)."""
    ns = f"/serial_chaos_{os.getpid()}"
    with Emulator(FAST_DEVICE, link=str(tmp_path / "velg")) as emulator:
        params = getattr(request, "param", ())
        if not any(param.startswith("serial.reply_timeout_s:=") for param in params):
            params = (EMULATOR_REPLY_TIMEOUT, *params)
        proc, out = start_driver(emulator.port, ns, params)
        peer = Peer(ns)
        try:
            yield emulator, peer, proc, out
        finally:
            peer.close()
            if proc.poll() is None:
                stop_driver(proc, out)


def pressurise(peer: Peer, kpa: float = HOLD_KPA) -> None:
    request = SetPressure.Request(pressure_kpa=kpa, settle_timeout_s=SETTLE_S)
    reply = peer.call(SetPressure, "set_pressure", request, 2 * SETTLE_S)
    assert reply.success, reply.message


def timed(peer: Peer, srv_type: Any, name: str, request: Any) -> tuple[str, float, Any]:
    t0 = time.monotonic()
    reply = peer.call(srv_type, name, request)
    return name, time.monotonic() - t0, reply


@pytest.mark.parametrize("rig", [(DRIVER_REPLY_TIMEOUT,)], ids=["default_reply"], indirect=True)
def test_vent_on_a_hung_device_is_answered_within_the_bound_and_the_device_vents(rig):
    emulator, peer, proc, _out = rig
    pressurise(peer)
    for name, srv in (("vent", Trigger), ("recover", Trigger), ("home_tendon", Trigger)):
        peer.client(srv, name).wait_for_service(timeout_sec=10.0)
    peer.client(SetBool, "set_tip_mode").wait_for_service(timeout_sec=10.0)
    emulator.mode = "hung"  # the firmware stops: nothing executed, nothing answered
    hung_t = time.monotonic()
    # Six concurrent calls, as in the review (a 4-thread service pool): three vents.
    calls = [
        ("vent", Trigger, Trigger.Request()),
        ("recover", Trigger, Trigger.Request()),
        ("vent", Trigger, Trigger.Request()),
        ("home_tendon", Trigger, Trigger.Request()),
        ("set_tip_mode", SetBool, SetBool.Request(data=True)),
        ("vent", Trigger, Trigger.Request()),
    ]
    with ThreadPoolExecutor(len(calls)) as pool:
        results = list(pool.map(lambda c: timed(peer, c[1], c[0], c[2]), calls))
    for name, took, reply in results:
        print(f"D12: {name} replied after {took:.3f} s: {reply.success} {reply.message!r}")
    vents = [(took, reply) for name, took, reply in results if name == "vent"]
    print(f"D12: slowest of 6 concurrent calls {max(r[1] for r in results):.3f} s")
    for took, reply in vents:
        assert took <= VENT_TIMEOUT_S + TRANSPORT_SLACK_S, (took, reply.message)
        # Exactly what happened: accepted (vent is always accepted), the device not taking it.
        assert reply.success, reply.message
        assert "vent command failed" in reply.message, reply.message
        assert "the device watchdog vents on its own" in reply.message, reply.message
    first_vent_s = min(took for took, _reply in vents)
    for name, took, reply in results:
        assert took <= VENT_TIMEOUT_S + TRANSPORT_SLACK_S or name != "vent"
        if name == "recover" and reply.success:
            # The one truthful success: a recover that reached the idle worker before any
            # exchange with the dead device had failed (nothing latched yet). Seen once in
            # 19 fresh-clone runs: it replied after 6 ms, the vents after 0.31 s.
            assert reply.message == "no latched faults", reply.message
            assert took < first_vent_s, (took, first_vent_s)
        elif name != "vent":
            assert not reply.success, (name, reply.message)
    status = wait_until(
        lambda: (s := peer.status()) is not None and "comm_loss" in s.faults and s,
        FAULT_WAIT_S,
        "comm_loss latched",
    )
    print(f"D12: comm_loss on the status topic {time.monotonic() - hung_t:.2f} s after the hang")
    assert status.setpoint_kpa == 0.0
    wait_until(
        lambda: emulator.device.true_pressure_kpa() < DEVICE_VENTED_KPA,
        DEVICE_VENT_WAIT_S,
        "the device's own watchdog vents it",
    )
    print(
        f"D12: device below {DEVICE_VENTED_KPA} kPa {time.monotonic() - hung_t:.2f} s after "
        f"the hang ({emulator.frames_ignored} frames ignored while hung)"
    )
    assert proc.poll() is None  # the driver is alive
    emulator.mode = "normal"
    reply = wait_until(
        lambda: (r := peer.call(Trigger, "recover", Trigger.Request())).success and r,
        FAULT_WAIT_S,
        "recover once the device answers",
    )
    print(f"D12: {reply.message}")
    pressurise(peer, 30.0)
    assert emulator.logic.cap_counts == p.kpa_to_counts(CAP_KPA)  # the cap held


#: A device that stopped reading its line: the driver's CPU while three vents wait on it.
#: Before the write deadline pyserial retried EAGAIN in a loop: 38 % of a core measured at
#: load 7.9 (all the box gave it), the worker stuck for good; after: 7 %.
STOPPED_CPU_SHARE = 0.25
STOPPED_WINDOW_S = 3.0


def _process_cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.parametrize("rig", [(DRIVER_REPLY_TIMEOUT,)], ids=["default_reply"], indirect=True)
def test_a_device_that_stops_reading_costs_the_driver_no_cpu_and_vent_still_runs(rig):
    """Issue 30: "a hung device costs a whole core". pyserial's write, with no write
    timeout, spun on EAGAIN once the device's input was full, holding the link: the
    worker never ran another command (vents answered "the hardware worker is blocked")."""
    emulator, peer, proc, _out = rig
    pressurise(peer)
    peer.client(Trigger, "vent").wait_for_service(timeout_sec=10.0)
    emulator.mode = "stopped"
    wait_until(lambda: not emulator.reading, FAULT_WAIT_S, "the device stops reading")
    fill_until_full(emulator.port)
    c0, t0 = _process_cpu_s(proc.pid), time.monotonic()
    with ThreadPoolExecutor(3) as pool:
        vents = [pool.submit(timed, peer, Trigger, "vent", Trigger.Request()) for _ in range(3)]
        time.sleep(STOPPED_WINDOW_S)  # the measurement window itself, not a readiness wait
        share = (_process_cpu_s(proc.pid) - c0) / (time.monotonic() - t0)
        results = [v.result() for v in vents]
    print(f"stopped device: driver CPU {share * 100:.0f} % of a core over {STOPPED_WINDOW_S} s")
    for _name, took, reply in results:
        print(f"stopped device: vent after {took:.2f} s: {reply.message!r}")
        assert took <= VENT_TIMEOUT_S + TRANSPORT_SLACK_S, (took, reply.message)
        assert "vent command failed" in reply.message, reply.message  # the worker ran it
    assert share < STOPPED_CPU_SHARE, share
    emulator.mode = "normal"
    assert proc.poll() is None


@pytest.mark.parametrize(
    ("rig", "restore"),
    [((), True), (("restore_after_device_reset:=false",), False)],
    ids=["restore", "conservative"],
    indirect=["rig"],
)
def test_a_set_pressure_after_a_reset_in_place_is_never_answered_successful(rig, restore):
    """Issue 30: after a reset in place (cap back to 0) a 40 kPa set_pressure replied
    successful; the device then refused SETP and the driver latched overpressure. Now it
    is answered "not applied"; by default the driver restores the 30 kPa it held (the
    warning device_reset, which blocks nothing), else it latches comm_loss."""
    emulator, peer, proc, _out = rig
    pressurise(peer, 30.0)
    emulator.reboot()
    request = SetPressure.Request(pressure_kpa=40.0, settle_timeout_s=0.0)
    reply = peer.call(SetPressure, "set_pressure", request)
    print(f"after a reset in place: set_pressure {reply.success} {reply.message!r}")
    assert not reply.success, reply.message
    # Whether the lock poll or the SETP saw the reset first, the status names it.
    status = wait_fault(peer, "device_reset" if restore else "comm_loss")
    assert "overpressure" not in status.faults, status.faults
    assert emulator.logic.cap_counts == p.kpa_to_counts(CAP_KPA)  # the cap was re-sent
    assert emulator.device.true_pressure_kpa() < 31.0  # 40 kPa was never applied
    if restore:
        restored = wait_until(
            lambda: (s := peer.status()) is not None and s.setpoint_kpa == 30.0 and s,
            LATCH_WAIT_S,
            "30 kPa restored",
        )
        assert restored.faults == ["device_reset"] and restored.tendon_homed, restored
        pressurise(peer, 40.0)  # the warning blocks nothing
    else:
        assert peer.status().setpoint_kpa == 0.0
    assert proc.poll() is None


#: How long a latched fault may take to show (tracking faults wait tracking_timeout_s).
LATCH_WAIT_S = 10.0


class PeakPressure:
    """The device's true pressure, sampled on a thread: the highest it reached."""

    def __init__(self, emulator: Emulator) -> None:
        self.peak = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(emulator,), daemon=True)
        self._thread.start()

    def _run(self, emulator: Emulator) -> None:
        while not self._stop.wait(0.005):
            self.peak = max(self.peak, emulator.device.true_pressure_kpa())

    def stop(self) -> float:
        self._stop.set()
        self._thread.join(EXIT_TIMEOUT_S)
        return self.peak


def wait_fault(peer: Peer, code: str) -> GripperStatus:
    return wait_until(
        lambda: (s := peer.status()) is not None and code in s.faults and s,
        LATCH_WAIT_S,
        f"{code} latched",
    )


def recover_when_sane(peer: Peer) -> str:
    assert peer.call(Trigger, "vent", Trigger.Request()).success
    reply = wait_until(
        lambda: (r := peer.call(Trigger, "recover", Trigger.Request())).success and r,
        LATCH_WAIT_S,
        "recover once the device is sane",
    )
    return reply.message


def test_a_device_that_lies_latches_a_fault_keeps_the_cap_and_recovers(rig):
    emulator, peer, proc, out = rig
    peak = PeakPressure(emulator)
    figures: list[str] = []

    def lie(what: str, code: str, start: Any, end: Any) -> None:
        pressurise(peer)
        t0 = time.monotonic()
        start()
        status = wait_fault(peer, code)
        took = time.monotonic() - t0
        # Latched with the setpoint forced to 0; pressure refused naming the fault.
        assert status.setpoint_kpa == 0.0 and proc.poll() is None
        reply = peer.call(SetPressure, "set_pressure", SetPressure.Request(pressure_kpa=20.0))
        assert not reply.success and f"latched fault(s) {code}" in reply.message, reply.message
        end()
        figures.append(f"{what}: {code} after {took:.2f} s, then {recover_when_sane(peer)!r}")

    def claim(kpa: float | None) -> Any:
        return lambda: setattr(emulator.logic, "claimed_kpa", kpa)

    def mode(name: str) -> Any:
        return lambda: setattr(emulator, "mode", name)

    # It claims more than the cap + margin, while it holds 60 kPa: overpressure, vented.
    lie("claims 150 kPa", "overpressure", claim(150.0), claim(None))
    # It claims an empty chamber at a 60 kPa setpoint: a tracking fault (leak, low supply).
    lie("claims 0 kPa", "pressure_tracking", claim(0.0), claim(None))
    # Valid frames with words that are not numbers (a firmware bug), then line noise.
    lie("malformed replies", "comm_loss", mode("malformed"), mode("normal"))
    lie("garbled frames", "comm_loss", mode("garbage"), mode("normal"))
    # Hangs mid-session, then answers again.
    lie("hangs", "comm_loss", mode("hung"), mode("normal"))
    # The cap held: the device's own CAP is still the driver's, nothing went above it.
    reply = peer.call(SetPressure, "set_pressure", SetPressure.Request(pressure_kpa=CAP_KPA + 1))
    assert not reply.success and "above max_pressure_kpa" in reply.message, reply.message
    pressurise(peer, 30.0)
    highest = peak.stop()
    for line in figures:
        print(f"lying device: {line}")
    print(f"lying device: highest true pressure {highest:.1f} kPa (cap {CAP_KPA} kPa)")
    assert highest <= CAP_KPA
    assert emulator.logic.cap_counts == p.kpa_to_counts(CAP_KPA)
    text = stop_driver(proc, out)
    for cause in (
        "fault overpressure: pressure 150.",
        "above 140.0 kPa",
        "(leak or low supply)",
        "malformed reply",
    ):
        assert cause in text, [x for x in text.splitlines() if "fault" in x]  # logged, with why
