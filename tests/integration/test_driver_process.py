"""The driver and emulator as real processes: start-up, signals, exit codes, a serial chain."""

import signal
import threading
from pathlib import Path

import pytest
from harness import EMULATOR_SERIAL_ARGS, Proc, call_service, wait_until
from std_srvs.srv import SetBool

from vel_gripper_common.spin import SpinThread
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_interfaces.srv import SetEffectiveLength, SetPressure

pytestmark = pytest.mark.integration

CONFIG = Path(__file__).parents[2] / "src/vel_gripper_driver/config/driver.yaml"
READY_TIMEOUT_S = 20.0
FAST = ["-p", "mock.speed_mm_per_s:=600.0", "-p", "mock.homing_speed_mm_per_s:=600.0"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_driver_runs_from_the_params_file_and_vents_on_signal(sig):
    proc = Proc("-m", "vel_gripper_driver", "--ros-args", "--params-file", str(CONFIG), *FAST)
    proc.wait_line("ready: backend mock")
    assert proc.finish(sig) == 0, proc.output
    assert "shutting down: shutdown: venting" in proc.output
    assert "Traceback" not in proc.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["-p", "backend:=can"], "backend 'can' is not one of mock, serial"),
        (["-p", "backend:=serial", "-p", "serial_port:=/nonexistent"], "cannot open serial port"),
        (["-p", "max_pressure_kpa:=900.0"], "max_pressure_kpa out of range"),
        # The cap cannot be raised past the finger's rating (first-hour trial: 500 was taken).
        (["-p", "max_pressure_kpa:=500.0"], "Max: 130.0, value: 500.0"),
    ],
)
def test_startup_failure_exits_non_zero_without_traceback(args, message):
    proc = Proc("-m", "vel_gripper_driver", "--ros-args", *args)
    assert proc.finish() == 1
    assert message in proc.output and "Traceback" not in proc.output


def test_driver_process_over_serial_to_the_emulator_process(tmp_path, context):
    link = str(tmp_path / "velg")
    emu = Proc(
        "-m",
        "vel_gripper_driver.emulator",
        "--link",
        link,
        "--speed-mm-per-s",
        "600",
        "--homing-speed-mm-per-s",
        "600",
    )
    emu.wait_line("listening on")
    driver = Proc(
        "-m",
        "vel_gripper_driver",
        "--ros-args",
        "-p",
        "backend:=serial",
        "-p",
        f"serial_port:={link}",
        *EMULATOR_SERIAL_ARGS,
        "-r",
        "__ns:=/proc_test",
    )
    spin = SpinThread(context)
    client_node = spin.node("process_test_client")
    try:
        driver.wait_line("ready: backend serial")
        reply = call_service(
            client_node,
            SetBool,
            "/proc_test/set_tip_mode",
            SetBool.Request(data=True),
            READY_TIMEOUT_S,
        )
        assert reply.success, reply.message
        assert reply.message == "now in tip mode (3 free, 7 locked of 10)"
    finally:
        spin.close()
        code = driver.finish(signal.SIGTERM)
        emu_code = emu.finish(signal.SIGTERM)
    assert code == 0, driver.output
    assert emu_code == 0 and "emulator stopped" in emu.output


def test_set_pressure_and_set_effective_length_across_processes(context):
    """A client here, the driver in another process: settle wait, every fold, status."""
    from vel_gripper_common.qos import LATCHED_STATE  # noqa: PLC0415

    ns = "/srv_proc_test"
    driver = Proc(
        "-m",
        "vel_gripper_driver",
        "--ros-args",
        *FAST,
        "-p",
        "mock.tau_s:=0.05",
        "-p",
        "mock.engage_time_s:=0.02",
        "-r",
        f"__ns:={ns}",
    )
    spin = SpinThread(context)
    client_node = spin.node("services_process_test_client")
    statuses: list[GripperStatus] = []
    cond = threading.Condition()

    def on_status(msg: GripperStatus) -> None:
        with cond:
            statuses.append(msg)
            cond.notify_all()

    client_node.create_subscription(GripperStatus, f"{ns}/status", on_status, LATCHED_STATE)

    def call(srv_type, name, **fields):
        request = srv_type.Request(**fields)
        return call_service(client_node, srv_type, f"{ns}/{name}", request, READY_TIMEOUT_S)

    try:
        driver.wait_line("ready: backend mock")
        reply = call(SetPressure, "set_pressure", pressure_kpa=60.0, settle_timeout_s=3.0)
        assert reply.success, reply.message
        assert abs(reply.measured_kpa - 60.0) <= 5.0 and "reached" in reply.message
        reply = call(SetPressure, "set_pressure", pressure_kpa=131.0, settle_timeout_s=0.0)
        assert not reply.success and "above max_pressure_kpa 130.0 kPa" in reply.message
        reply = call(SetEffectiveLength, "set_effective_length", free_folds=5)
        assert not reply.success and "pressurised" in reply.message
        reply = call(SetPressure, "set_pressure", pressure_kpa=0.0, settle_timeout_s=3.0)
        assert reply.success and reply.measured_kpa <= 5.0, reply.message
        # "Settled" is the tracking band (±5 kPa); a lock motion needs <= 3 kPa.
        wait_until(
            lambda: statuses and statuses[-1].measured_kpa <= 2.0,
            READY_TIMEOUT_S,
            "vented below the mode-switch limit",
            condition=cond,
        )
        for free in range(1, 11):
            reply = call(SetEffectiveLength, "set_effective_length", free_folds=free)
            assert reply.success, (free, reply.message)
            assert (reply.free_folds, reply.locked_folds) == (free, 10 - free)
            wait_until(
                lambda f=free: statuses and statuses[-1].free_folds == f,
                READY_TIMEOUT_S,
                f"status with {free} free folds",
                condition=cond,
            )
        assert statuses[-1].mode == "full" and statuses[-1].locked_folds == 0
        reply = call(SetEffectiveLength, "set_effective_length", free_folds=0)
        assert not reply.success and "[1, 10]" in reply.message
    finally:
        spin.close()
        code = driver.finish(signal.SIGTERM)
    assert code == 0, driver.output
    assert "Traceback" not in driver.output
