"""One owner per device (issue 12 item 3; D2): a second driver on the same serial port is
refused before it writes a byte, naming the port and the holder, and the first one's
device keeps its pressure and mode."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from harness import EMULATOR_SERIAL_ARGS, call_service, wait_until
from std_srvs.srv import SetBool
from storm import READY_LINE, READY_TIMEOUT_S, Output

from vel_gripper_common.qos import LATCHED_STATE
from vel_gripper_common.spin import SpinThread
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_interfaces.srv import SetPressure

pytestmark = [pytest.mark.chaos, pytest.mark.timeout(180)]

NS = f"/one_owner_{os.getpid()}"
EXIT_TIMEOUT_S = 10.0
#: The first driver's setpoint while the second tries the port.
HOLD_KPA = 60.0
#: The settle wait of the first one's set_pressure (the emulator's physics, a loaded box).
SETTLE_S = 15.0
#: How long the first one's status is watched after the second was refused.
WATCH_S = 1.0


def _python(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )


def _serial_driver(link: str, ns: str) -> subprocess.Popen[str]:
    return _python(
        "-m",
        "vel_gripper_driver",
        "--ros-args",
        "-r",
        f"__ns:={ns}",
        "-p",
        "backend:=serial",
        "-p",
        f"serial_port:={link}",
        *EMULATOR_SERIAL_ARGS,
    )


def test_a_second_driver_on_the_port_is_refused_and_the_first_keeps_its_device(tmp_path, context):
    link = str(tmp_path / "velg")
    emulator = _python(
        "-m", "vel_gripper_driver.emulator", "--link", link, "--speed-mm-per-s", "600",
        "--homing-speed-mm-per-s", "600",
    )  # fmt: skip
    emu_out = Output(emulator)
    assert emu_out.wait_for("listening on", READY_TIMEOUT_S), emu_out.rest()
    first = _serial_driver(link, f"{NS}_a")
    first_out = Output(first)
    spin = SpinThread(context)
    node = spin.node("one_owner_peer")
    statuses: list[GripperStatus] = []
    node.create_subscription(GripperStatus, f"{NS}_a/status", statuses.append, LATCHED_STATE)
    try:
        assert first_out.wait_for(READY_LINE, READY_TIMEOUT_S), first_out.rest()
        reply = call_service(node, SetBool, f"{NS}_a/set_tip_mode", SetBool.Request(data=True))
        assert reply.success, reply.message
        request = SetPressure.Request(pressure_kpa=HOLD_KPA, settle_timeout_s=SETTLE_S)
        reply = call_service(node, SetPressure, f"{NS}_a/set_pressure", request, 2 * SETTLE_S)
        assert reply.success, reply.message
        t0 = time.monotonic()
        second = _serial_driver(link, f"{NS}_b")
        code = second.wait(READY_TIMEOUT_S)
        refused_s = time.monotonic() - t0
        text = second.communicate()[0]
        print(f"D2: second driver exit {code} after {refused_s:.2f} s: {text.strip()[-300:]}")
        assert code == 1 and "Traceback" not in text
        assert f"serial port {link} is in use by pid {first.pid}" in text
        # The first one's device was not touched: still in tip mode at its setpoint, no fault.
        seen = len(statuses)
        wait_until(lambda: len(statuses) >= seen + 2, WATCH_S * 5, "two more statuses")
        last = statuses[-1]
        print(f"D2: first driver after it: {last.measured_kpa:.1f} kPa, mode {last.mode}")
        assert last.mode == "tip" and abs(last.measured_kpa - HOLD_KPA) < 5.0
        assert not last.faults, last.faults
    finally:
        spin.close()
        first.send_signal(signal.SIGTERM)
        first_code = first.wait(EXIT_TIMEOUT_S)
        emulator.send_signal(signal.SIGTERM)
        emulator.wait(EXIT_TIMEOUT_S)
    assert first_code == 0, first_out.rest()
