"""Smoke: ``python -m vel_gripper_sim`` as a real process, probed over DDS, stopped by SIGINT."""

import os
import signal
import subprocess
import sys
import threading

import pytest
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

from vel_gripper_common.spin import SpinThread

pytestmark = [pytest.mark.integration, pytest.mark.timeout(60)]

FIRST_MESSAGE_TIMEOUT_S = 20.0
EXIT_TIMEOUT_S = 20.0


def _stop(proc: subprocess.Popen[str], sig: signal.Signals) -> str:
    """Send ``sig`` and return the output (see :func:`_collect`)."""
    proc.send_signal(sig)
    return _collect(proc, sig)


def _collect(proc: subprocess.Popen[str], sig: signal.Signals) -> str:
    """The output of a process sent ``sig``; one still alive after EXIT_TIMEOUT_S is made
    to dump its Python stacks (faulthandler, SIGABRT) so the failure says where."""
    try:
        return proc.communicate(timeout=EXIT_TIMEOUT_S)[0]
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGABRT)
        out = proc.communicate(timeout=EXIT_TIMEOUT_S)[0]
        why = f"no exit {EXIT_TIMEOUT_S} s after {sig.name}:\n{out[-4000:]}"
        raise AssertionError(why) from None


NS = f"/sim_smoke_{os.getpid()}"


def test_process_publishes_and_exits_cleanly_on_sigint(context):
    proc = subprocess.Popen(
        [
            sys.executable,
            "-X",
            "faulthandler",
            "-m",
            "vel_gripper_sim",
            "--ros-args",
            "-r",
            f"__ns:={NS}",
            "-p",
            "object:=block_202g",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    spin = SpinThread(context)
    probe = spin.node("sim_smoke_probe", namespace=NS)
    got = threading.Event()
    names: list[str] = []

    def on_js(msg: JointState) -> None:
        names[:] = list(msg.name)
        got.set()

    probe.create_subscription(JointState, "joint_states", on_js, qos_profile_sensor_data)
    try:
        assert got.wait(FIRST_MESSAGE_TIMEOUT_S), "no joint_states from the sim process"
        assert names[0] == "left_fold_1" and names[-1].startswith("right_fold_")
        out = _stop(proc, signal.SIGINT)
        assert proc.returncode == 0, out
        assert "ready: object 'block_202g'" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=EXIT_TIMEOUT_S)
        spin.close()


def test_process_refuses_a_bad_scene_with_exit_code_1():
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "vel_gripper_sim",
            "--ros-args",
            "-r",
            f"__ns:={NS}_bad",
            "-p",
            "object:=spray_bottle_435g",
            "-p",
            "opening_m:=0.03",
        ],
        check=False,
        capture_output=True,
        text=True,
        timeout=FIRST_MESSAGE_TIMEOUT_S,
    )
    assert proc.returncode == 1
    assert "does not fit the opening 0.03 m" in proc.stdout + proc.stderr


@pytest.mark.parametrize(
    "module", ["vel_gripper_sim", "vel_gripper_driver", "vel_gripper_controller"]
)
def test_use_sim_time_at_start_up_is_refused_with_exit_code_1(module):
    """D11: the sim started with use_sim_time waited for its own /clock forever."""
    ros_args = ["--ros-args", "-r", f"__ns:={NS}_simtime", "-p", "use_sim_time:=true"]
    proc = subprocess.run(
        [sys.executable, "-m", module, *ros_args],
        check=False,
        capture_output=True,
        text=True,
        timeout=FIRST_MESSAGE_TIMEOUT_S,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1, out[-2000:]
    assert "use_sim_time true is not supported" in out and "Traceback" not in out


#: The spec form the sim README documents, unquoted on the command line (review D17).
UNQUOTED_MAPPING = "object:={shape: cylinder, mass_kg: 0.1, diameter_m: 0.05}"


@pytest.mark.parametrize(
    "module", ["vel_gripper_sim", "vel_gripper_driver", "vel_gripper_controller"]
)
def test_an_argument_rcl_cannot_parse_is_one_fatal_line_and_exit_code_1(module):
    """D17: an unquoted YAML mapping in -p gave an RCLError traceback from rclpy.init,
    after rcl's own error line."""
    ros_args = ["--ros-args", "-r", f"__ns:={NS}_yaml", "-p", UNQUOTED_MAPPING]
    proc = subprocess.run(
        [sys.executable, "-m", module, *ros_args],
        check=False,
        capture_output=True,
        text=True,
        timeout=FIRST_MESSAGE_TIMEOUT_S,
    )
    out = (proc.stdout + proc.stderr).strip()
    assert proc.returncode == 1, out[-2000:]
    assert len(out.splitlines()) == 1 and "[FATAL]" in out and "Traceback" not in out, out
    assert f"invalid command-line argument '-p {UNQUOTED_MAPPING}'" in out
    assert "couldn't parse parameter override rule (Unknown YAML event)" in out
    assert "pass anything else (e.g. a mapping) as a quoted string, -p 'object:=\"...\"'" in out


def test_the_quoted_mapping_is_read_as_the_spec():
    # The form the hint gives: rcl passes the string on, and the sim parses the spec.
    quoted = 'object:="{shape: cylinder, mass_kg: 0.1, diameter_m: 0.5}"'  # too wide
    proc = subprocess.run(
        [sys.executable, "-m", "vel_gripper_sim", "--ros-args", "-p", quoted],
        check=False,
        capture_output=True,
        text=True,
        timeout=FIRST_MESSAGE_TIMEOUT_S,
    )
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1 and "Traceback" not in out, out[-2000:]
    assert "does not fit the opening" in out, out[-2000:]


#: Sims stopped per signal; the old rclpy-handler race hit about 1 stop in 8.
REPEATS = 6
#: Six sims at 1000 Hz on 2 cores: beside two fresh-clone CI runs and `make bench` (load
#: average 13) their start-up alone outlasted the module's 60 s, in both cases.
STORM_TIMEOUT_S = 240
#: The sim prints this once its node, timers and publishers exist.
READY_LINE = "ready: object"


def _start_sim(ns: str) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-X", "faulthandler", "-m", "vel_gripper_sim"]
    cmd += ["--ros-args", "-r", f"__ns:={ns}"]
    # publish_rate_hz at its top: the signal lands inside a publishing tick more often.
    cmd += ["-p", "publish_rate_hz:=1000.0"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.mark.timeout(STORM_TIMEOUT_S)
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_every_stop_by_signal_exits_0_without_a_traceback(sig):
    procs = [_start_sim(f"{NS}_stop_{sig.name}_{i}") for i in range(REPEATS)]
    try:
        for proc in procs:
            assert proc.stdout is not None
            for line in proc.stdout:  # bounded by the test's timeout
                if READY_LINE in line:
                    break
        for proc in procs:  # all at once: their exits overlap
            proc.send_signal(sig)
        outputs = [_collect(proc, sig) for proc in procs]
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.communicate(timeout=EXIT_TIMEOUT_S)
    for proc, out in zip(procs, outputs, strict=True):
        assert proc.returncode == 0, out[-2000:]
        assert "Traceback" not in out, out[-2000:]
