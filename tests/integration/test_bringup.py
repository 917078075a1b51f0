"""Integration: the launcher starts real node processes; the CLI and client talk over DDS.

These tests need only the driver, so they run whether or not a sim is configured.
"""

from __future__ import annotations

import io
import math
import signal
import textwrap
from dataclasses import replace
from pathlib import Path

import pytest
from cli_helpers import run_cli
from harness import pressure_above, pressure_below

from vel_gripper_bringup.client import GripperClient
from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig, LaunchError

pytestmark = [pytest.mark.integration, pytest.mark.timeout(90)]

#: Fast simulated hardware so mode switches take tens of milliseconds.
FAST_DRIVER = [
    "driver.mock.tau_s=0.05",
    "driver.mock.speed_mm_per_s=800.0",
    "driver.mock.homing_speed_mm_per_s=800.0",
    "driver.mock.engage_time_s=0.02",
]


def driver_only(overrides=FAST_DRIVER, namespace: str | None = None) -> LaunchConfig:
    config = LaunchConfig.load(DEFAULT_CONFIG, overrides)
    nodes = tuple(replace(n, enabled=n.name == "driver") for n in config.nodes)
    return replace(config, nodes=nodes, namespace=namespace or config.namespace)


@pytest.fixture(scope="module")
def driver():
    launch = Launch(driver_only())
    with launch:
        yield launch


@pytest.fixture(scope="module")
def client(driver):
    with GripperClient(driver.config.namespace) as c:
        yield c


def test_launch_is_ready_with_every_service(driver, client):
    assert driver.dead() == []
    reply = client.set_tip_mode(True)
    assert reply.success, reply.message
    assert "tip" in reply.message
    client.wait_for(lambda s: s.mode == "tip", 5.0, "mode tip")
    reply = client.set_tip_mode(False)
    assert reply.success, reply.message
    client.wait_for(lambda s: s.mode == "full", 5.0, "mode full")


def setpoint_diagnostic(text: str):
    """Predicate: the driver's diagnostics report the setpoint as ``text`` (kPa, 2 decimals)."""
    return lambda s: s.diagnostic_value("setpoint_kpa") == text


@pytest.mark.parametrize(
    ("value", "words"),
    [(math.nan, "nan"), (-5.0, "-5.0"), (131.0, "131.0"), (math.inf, "inf")],
)
def test_bad_pressure_over_ros_is_refused_and_the_driver_lives(driver, client, value, words):
    assert client.set_pressure_kpa(12.5).success
    client.wait_for(setpoint_diagnostic("12.50"), 5.0, "setpoint 12.50 on /diagnostics")
    reply = client.set_pressure_kpa(value)
    assert not reply.success
    assert words in reply.message.lower()
    assert driver.dead() == []
    # Still alive and responsive, and the setpoint did not move: neither the parameter
    # nor the controller's setpoint, in the diagnostics published after the refusal.
    assert client.trigger("recover").success
    assert client.get_parameter("driver", "pressure_kpa") == 12.5
    seen = client.snapshot().diagnostic_count
    later = client.wait_for(
        lambda s: s.diagnostic_count >= seen + 2, 5.0, "two more /diagnostics messages"
    )
    assert later.diagnostic_value("setpoint_kpa") == "12.50"
    assert client.trigger("vent").success


def test_wrong_type_over_ros_is_refused(driver, client):
    assert client.set_pressure_kpa(7.5).success
    reply = client.set_parameter("driver", "pressure_kpa", "eighty")
    assert not reply.success
    assert "DOUBLE" in reply.message and "STRING" in reply.message, reply.message
    assert client.get_parameter("driver", "pressure_kpa") == 7.5
    assert client.set_pressure_kpa(20.0).success
    client.wait_for(pressure_above(15.0), 10.0, "pressure near 20 kPa")
    assert client.trigger("vent").success
    client.wait_for(pressure_below(2.0), 10.0, "vented pressure")


def test_cli_drives_the_running_driver(driver):
    out = run_cli("pressure", "30")
    assert out.returncode == 0, out.stderr
    out = run_cli("pressure", "500")
    assert out.returncode == 1
    assert "500" in out.stdout
    out = run_cli("vent")
    assert out.returncode == 0, out.stderr
    out = run_cli("state")
    assert out.returncode == 0, out.stderr
    assert "mode full" in out.stdout


def test_autostart_false_is_ready_unconfigured_and_the_cli_brings_it_up():
    """--autostart false: the launcher waits for an unconfigured driver, which refuses
    commands until the CLI's lifecycle transitions make it active."""
    ns = "/vel_gripper_managed"
    launch = Launch(driver_only([*FAST_DRIVER, "driver.autostart=false"], namespace=ns))
    with launch:
        assert run_cli("lifecycle", "get", namespace=ns).stdout.strip() == "unconfigured"
        out = run_cli("pressure", "30", namespace=ns)
        assert out.returncode == 1
        assert "unconfigured" in out.stdout, out.stdout
        out = run_cli("lifecycle", "activate", namespace=ns)
        assert out.returncode == 1
        assert "activate is not a transition from unconfigured" in out.stdout, out.stdout
        for transition, change in (
            ("configure", "unconfigured -> inactive"),
            ("activate", "inactive -> active"),
        ):
            out = run_cli("lifecycle", transition, namespace=ns)
            assert (out.returncode, out.stdout.strip()) == (0, f"{transition}: {change}"), (
                out.stderr
            )
        out = run_cli("pressure", "30", namespace=ns)
        assert out.returncode == 0, out.stdout + out.stderr
        with GripperClient(ns) as c:
            c.wait_for(pressure_above(20.0), 10.0, "pressure near 30 kPa")
            reply = c.change_state("deactivate")
            assert reply.success, reply.message
            assert reply.message == "deactivate: active -> inactive"
            c.wait_for(pressure_below(3.0), 10.0, "vented once inactive")
            assert not c.set_pressure_kpa(30.0).success
            reply = c.change_state("shutdown")
            assert (reply.success, reply.message) == (True, "shutdown: inactive -> finalized")
        assert launch.dead() == []


def test_a_failed_configure_gives_the_driver_s_reason():
    ns = "/vel_gripper_bad_port"
    overrides = ["driver.autostart=false", "driver.backend=serial", "driver.serial_port=/no/velg"]
    with Launch(driver_only(overrides, namespace=ns)):
        out = run_cli("lifecycle", "configure", namespace=ns)
        assert out.returncode == 1, out.stdout + out.stderr
        assert out.stdout.startswith("configure failed: unconfigured -> unconfigured: configure:")
        assert "cannot open serial port" in out.stdout and "/no/velg" in out.stdout, out.stdout


def test_cli_without_nodes_fails_fast_and_says_so():
    out = run_cli("vent", namespace="/nobody", timeout_s=1.5)
    assert out.returncode == 2
    assert "/nobody/vent not available after 1.5 s" in out.stderr
    assert "vel-gripper launch" in out.stderr


def test_sigterm_vents_and_exits_zero():
    # A namespace of its own: with the module's driver alive in the default one, the
    # launcher's readiness saw *its* services, and the SIGTERM reached the new driver
    # still importing (exit -15; 3 of 4 runs under load).
    launch = Launch(driver_only(namespace="/vel_gripper_sigterm"))
    with launch:
        with GripperClient(launch.config.namespace) as c:
            assert c.set_pressure_kpa(40.0).success
            c.wait_for(pressure_above(30.0), 10.0, "pressure near 40 kPa")
        proc = launch.processes["driver"].popen
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=15) == 0


def test_readiness_timeout_names_what_is_missing(tmp_path: Path):
    cfg = tmp_path / "launch.yaml"
    cfg.write_text(
        textwrap.dedent(
            """
            namespace: /vel_gripper_probe
            ready_timeout_s: 8.0  # the driver alone takes 3 s (duplicate_check_s)
            nodes:
              driver:
                module: vel_gripper_driver
                params_file: $(find-pkg-share vel_gripper_driver)/config/driver.yaml
                ready:
                  services: [set_tip_mode, no_such_service]
                  topics: [pressure]
            """
        )
    )
    missing = r"missing driver: service /vel_gripper_probe/no_such_service$"
    with pytest.raises(LaunchError, match=missing), Launch(LaunchConfig.load(cfg)):
        pass


def test_readiness_waits_for_the_sim_to_hear_the_driver(tmp_path: Path):
    """A counter the sim never reports is never 'heard': the timeout names it (the shipped
    config waits for ``pressure_readings``, which the demo and closed-loop tests use)."""
    cfg = tmp_path / "launch.yaml"
    cfg.write_text(
        textwrap.dedent(
            """
            namespace: /vel_gripper_heard
            ready_timeout_s: 15.0
            nodes:
              driver:
                module: vel_gripper_driver
                ready: {topics: [pressure]}
              sim:
                module: vel_gripper_sim
                ready:
                  first_message: joint_states
                  heard_from: {driver: no_such_counter}
            """
        )
    )
    # Under load the sim's first joint state may be missing too: match the counter only.
    missing = r"missing sim: .*/vel_gripper_heard/sim's /diagnostics no_such_counter > 0$"
    with pytest.raises(LaunchError, match=missing), Launch(LaunchConfig.load(cfg)):
        pass


def test_a_node_that_dies_at_start_is_named(tmp_path: Path):
    cfg = tmp_path / "launch.yaml"
    cfg.write_text(
        "nodes:\n  ghost:\n    module: vel_gripper_no_such_module\n    ready: {topics: [chatter]}\n"
    )
    died = r"node 'ghost' \(pid \d+\) exited with code 1"
    with pytest.raises(LaunchError, match=died), Launch(LaunchConfig.load(cfg)):
        pass


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("nodes: {}\n", "'nodes' must map"),
        ("nodes:\n  d: {module: x, colour: red}\n", "unknown keys"),
        ("namespace: relative\nnodes:\n  d: {module: x}\n", "must be absolute"),
        ("nodes:\n  d: {module: x, params_file: nope.yaml}\n", "does not exist"),
    ],
)
def test_bad_launch_config_is_rejected(tmp_path: Path, text, match):
    cfg = tmp_path / "launch.yaml"
    cfg.write_text(text)
    with pytest.raises(LaunchError, match=match):
        LaunchConfig.load(cfg)


def test_bad_override_is_rejected():
    with pytest.raises(LaunchError, match="unknown node 'robot'"):
        LaunchConfig.load(DEFAULT_CONFIG, ["robot.speed=1"])
    with pytest.raises(LaunchError, match="not of the form"):
        LaunchConfig.load(DEFAULT_CONFIG, ["driver"])


def test_two_grippers_diagnostics_are_told_apart():
    """D14: statuses were named "driver: ..." for every gripper, so a fault in /g2 showed
    in /g1's client (and failed its grasp)."""
    with (
        Launch(driver_only(namespace="/vel_gripper_g1")) as g1,
        Launch(driver_only(namespace="/vel_gripper_g2")) as g2,
        GripperClient(g1.config.namespace) as c1,
        GripperClient(g2.config.namespace) as c2,
    ):
        assert c2.set_parameter("driver", "mock_faults", "sensor_nan").success
        c2.wait_for(lambda s: s.worst_diagnostic_level() == 2, 10.0, "the fault in /g2")
        seen = c1.snapshot().diagnostic_count
        state = c1.wait_for(lambda s: s.diagnostic_count >= seen + 2, 10.0, "more of /g1's")
        assert state.worst_diagnostic_level() == 0, state.diagnostics
        assert state.diagnostics and all(
            name.startswith("/vel_gripper_g1/driver: ") for name in state.diagnostics
        )
        assert "/vel_gripper_g2/driver: faults" in c2.snapshot().diagnostics


def test_a_misspelt_parameter_stops_the_launch_naming_the_nearest_one():
    """rclpy ignores an override it has no declaration for; the node refuses it instead."""
    out = io.StringIO()
    overrides = [*FAST_DRIVER, "driver.pressur_kpa=10.0"]
    died = r"node 'driver' \(pid \d+\) exited with code 1"
    config = driver_only(overrides, namespace="/vel_gripper_misspelt")
    with pytest.raises(LaunchError, match=died), Launch(config, out):
        pass
    assert "has no parameter 'pressur_kpa' (did you mean 'pressure_kpa'?)" in out.getvalue()
