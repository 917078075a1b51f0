"""``python -m vel_gripper_driver.simboard``: the simulated board as a process of its own
(the way a user starts it beside ``backend:=serial``)."""

import select
import signal
import subprocess
import sys

from devices import build_firmware

from vel_gripper_driver.serial_backend import SerialBackend, SerialConfig
from vel_gripper_driver.simboard import READY_TIMEOUT_S

EXIT_TIMEOUT_S = 10.0


def _start(*args):
    return subprocess.Popen(
        [sys.executable, "-m", "vel_gripper_driver.simboard", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def test_a_misspelt_fault_is_refused_naming_the_valid_ones(tmp_path):
    build_firmware()
    proc = _start("--link", str(tmp_path / "velg"), "--faults", "leek")
    out, _ = proc.communicate(timeout=EXIT_TIMEOUT_S)
    assert proc.returncode == 2, out
    assert "unknown fault 'leek'" in out and "sensor_dropout" in out, out


def test_the_board_serves_the_driver_and_stops_on_sigterm(tmp_path):
    build_firmware()
    link = str(tmp_path / "velg")
    proc = _start("--link", link, "--faults", "sensor_nan")
    try:
        assert proc.stdout is not None
        ready = select.select([proc.stdout], [], [], READY_TIMEOUT_S)[0]
        assert ready, f"no ready line within {READY_TIMEOUT_S} s"
        line = proc.stdout.readline()  # its first line is the ready line, or it exits
        assert "listening on" in line, line
        backend = SerialBackend(SerialConfig(port=link, reply_timeout_s=READY_TIMEOUT_S / 20))
        try:
            assert backend.link.request("GETP") in (["NAN"], ["0"])  # the ADC filter's 4 ms
            assert backend.self_test().problems == ("pressure sensor gives no valid reading",)
        finally:
            backend.close()
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=EXIT_TIMEOUT_S)
        assert proc.returncode == 0 and "stopped" in out, out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(EXIT_TIMEOUT_S)
