"""Closed loop over DDS with real processes: driver (sim backend) + sim, driven like a user.

Free space (no object, gravity off, fingers far apart), so the joint states
must follow the model; then faults: a dead sim, an unknown object, a leak.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest
from cli_helpers import run_cli
from demo_checks import check_demo, venv_installed
from harness import LOADED_WATCHDOG, launch_fixtures, pressure_below

from vel_gripper_bringup.client import GripperClient, GripperState
from vel_gripper_bringup.grasp import GraspSettings, grasp
from vel_gripper_model import FingerModel, choose_effective_length
from vel_gripper_model.effective_length import TABLE_TOP_INSET_M
from vel_gripper_sim.objects import PRESETS

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]

MODEL = FingerModel()
N = MODEL.geometry.n_folds
TIP_FREE = 3
#: Free-space tolerance of the tip angle against the model at the measured pressure.
ANGLE_TOLERANCE = 0.02
SETTLE_TIMEOUT_S = 20.0
#: Fast DDS forgets a killed participant when its lease (20 s by default) runs out.
DDS_LEASE_S = 30.0
NAMESPACE = "/closed_loop_it"
#: The sim's pressure_timeout_s (1 s) plus the fingers' fall and a loaded machine.
RELAX_TIMEOUT_S = 5.0
#: A welded (locked) fold stays within this of straight under any load (0.1 degree).
LOCKED_WELD_RAD = 1.7e-3
#: Sim time the object must stay in contact after its support is taken away.
HELD_SIM_S = 1.0

FREE_SPACE = [
    "sim.object=none",
    "sim.gravity_m_s2=0.0",
    "sim.opening_m=0.25",
    "driver.mock.speed_mm_per_s=400.0",
    "driver.mock.homing_speed_mm_per_s=400.0",
    LOADED_WATCHDOG,
]


launch, client = launch_fixtures(NAMESPACE, FREE_SPACE)


def model_match(locked: int, kpa: float):
    """Predicate: pressure near ``kpa``, both fingers on the model at the measured pressure."""

    def ok(s: GripperState) -> bool:
        if s.pressure_kpa is None or abs(s.pressure_kpa - kpa) > 2.0:
            return False
        target = float(MODEL.angle(s.pressure_kpa * 1e3, locked))
        angles = [s.finger_angle_rad(f) for f in ("left", "right")]
        return all(a is not None and abs(a - target) <= ANGLE_TOLERANCE * target for a in angles)

    return ok


def set_mode_vented(client: GripperClient, tip: bool) -> None:
    assert client.trigger("vent").success
    client.wait_for(pressure_below(1.0), 10.0, "vented")
    reply = client.set_tip_mode(tip, timeout_s=10.0)
    assert reply.success, reply.message
    mode = "tip" if tip else "full"
    client.wait_for(lambda s: s.mode == mode, 10.0, f"mode {mode}")


def test_bending_rises_with_pressure_and_matches_the_model(client):
    set_mode_vented(client, tip=False)
    angles = []
    for kpa in (40.0, 80.0, 120.0):
        assert client.set_pressure_kpa(kpa).success
        state = client.wait_for(
            model_match(0, kpa), SETTLE_TIMEOUT_S, f"full-mode bend at {kpa} kPa on the model"
        )
        angles.append(state.finger_angle_rad("left"))
    assert angles == sorted(angles)
    assert angles[0] > 0.3  # visibly bent at 40 kPa


def test_a_mode_switch_changes_which_folds_move(client):
    set_mode_vented(client, tip=True)
    assert client.set_pressure_kpa(80.0).success
    locked = N - TIP_FREE

    def straight(s: GripperState) -> bool:
        # The tendon holds the proximal folds straight (relocked within its settle time).
        return all(max(map(abs, s.fold_angles_rad(f)[:locked])) < 1e-3 for f in ("left", "right"))

    state = client.wait_for(
        lambda s: model_match(locked, 80.0)(s) and straight(s), SETTLE_TIMEOUT_S, "tip-mode bend"
    )
    for finger in ("left", "right"):
        assert min(state.fold_angles_rad(finger)[locked:]) > 0.1
    set_mode_vented(client, tip=False)
    assert client.set_pressure_kpa(80.0).success
    state = client.wait_for(model_match(0, 80.0), SETTLE_TIMEOUT_S, "full-mode bend")
    assert min(state.fold_angles_rad("left")) > 0.1  # now every fold bends
    assert client.trigger("vent").success


def test_bad_inputs_over_ros_leave_both_nodes_alive(launch, client):
    reply = client.set_parameter("sim", "object", "teapot")
    assert not reply.success
    assert "teapot" in reply.message
    reply = client.set_parameter("sim", "opening_m", -0.1)
    assert not reply.success
    assert "-0.1" in reply.message
    reply = client.set_pressure_kpa(float("nan"))
    assert not reply.success
    assert "nan" in reply.message.lower()
    assert launch.dead() == []
    assert client.trigger("reset").success
    assert client.trigger("recover").success


def test_a_leak_reaches_diagnostics_and_the_grasp_fails_instead_of_hanging(client):
    set_mode_vented(client, tip=False)
    assert client.set_parameter("driver", "mock_faults", "leak").success
    result = grasp(client, GraspSettings(timeout_s=30.0))
    assert not result.success
    # The controller's grasp sees the pressure lag its ramp ("... (a leak or a regulator
    # fault)") and vents, often before the driver's own tracking check latches; a steady
    # setpoint then shows the leak on /diagnostics.
    assert "fault" in result.reason
    if client.snapshot().worst_diagnostic_level() < 2:
        assert client.set_pressure_kpa(60.0).success
    state = client.wait_for(lambda s: s.worst_diagnostic_level() >= 2, 5.0, "diagnostics ERROR")
    assert any(
        "leak" in d.message.lower() or "track" in d.message.lower()
        for d in state.diagnostics.values()
        if d.level >= 2
    )
    assert client.set_parameter("driver", "mock_faults", "none").success
    # recover succeeds only once the cause is gone: the fault vented the fingers.
    client.wait_for(pressure_below(2.0), 10.0, "vented after the fault")
    reply = client.trigger("recover")
    assert reply.success, reply.message
    client.wait_for(lambda s: s.worst_diagnostic_level() < 2, 10.0, "diagnostics back to OK")


def test_kill_the_sim_the_driver_lives_a_restarted_sim_recovers(launch, client):
    set_mode_vented(client, tip=True)
    sim = launch.processes["sim"].popen
    sim.send_signal(signal.SIGKILL)
    sim.wait(timeout=10)
    dead = launch.dead()
    assert [d[0] for d in dead] == ["sim"]  # named by the launcher
    assert client.trigger("recover").success  # the driver still answers
    sim_name = f"{NAMESPACE}/sim"

    def consumers(s: GripperState) -> str:
        return s.diagnostic_value("subscriber_nodes") or ""

    # ... and reports on /diagnostics that the sim no longer consumes its pressure, once
    # DDS notices: a killed process says no goodbye, so it takes the participant lease.
    client.wait_for(lambda s: sim_name not in consumers(s), DDS_LEASE_S, "sim gone from consumers")
    launch.start("sim")
    launch.wait_ready(["sim"], timeout_s=30.0)
    assert launch.dead() == []
    client.wait_for(lambda s: sim_name in consumers(s), 10.0, "sim back among consumers")
    # The new sim picks up the latched mode and the live pressure.
    assert client.set_pressure_kpa(60.0).success
    client.wait_for(model_match(N - TIP_FREE, 60.0), SETTLE_TIMEOUT_S, "restarted sim, tip mode")
    assert client.trigger("vent").success


def test_kill_the_driver_the_sim_relaxes_like_the_device(launch, client):
    """D13: the sim kept a dead driver's pressure (fingers fully bent 3 s after SIGKILL)."""
    set_mode_vented(client, tip=False)
    assert client.set_pressure_kpa(60.0).success
    bent = client.wait_for(model_match(0, 60.0), SETTLE_TIMEOUT_S, "bent").finger_angle_rad("left")
    driver = launch.processes["driver"].popen
    driver.send_signal(signal.SIGKILL)
    driver.wait(timeout=10)
    # The sim's pressure_timeout_s (1 s, the device's own watchdog), then the fingers fall.
    client.wait_for(
        lambda s: (a := s.finger_angle_rad("left")) is not None and a < 0.05 * bent,
        RELAX_TIMEOUT_S,
        "fingers relaxed after the driver died",
    )
    client.wait_for(lambda s: s.diagnostic_value("pressure_stale") == "True", 5.0, "stale")
    launch.start("driver")
    launch.wait_ready(["driver"], timeout_s=30.0)
    client.wait_for(lambda s: s.diagnostic_value("pressure_stale") == "False", 10.0, "heard")
    assert launch.dead() == []


@pytest.mark.skipif(venv_installed(), reason="run by test_quick_start's make demo, same checks")
def test_demo_runs_end_to_end(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "vel_gripper_bringup.demo", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    check_demo(tmp_path, out.stdout)


def test_cli_grasp_reports_refusal_and_failure(launch):
    out = run_cli("grasp", "teapot", namespace=NAMESPACE)
    assert out.returncode == 1
    assert "teapot" in out.stdout
    # Free space: nothing to grasp, so the ramp reaches its limit and says so.
    out = run_cli("grasp", "none", "--opening", "0.25", "--max-kpa", "40", namespace=NAMESPACE)
    assert out.returncode == 1
    assert "no contact up to 40 kPa" in out.stdout
    assert launch.dead() == []


def test_closed_loop_grasp_in_tip_mode_finds_contact_and_holds(launch, client):
    scene = {"object": "plate_22g", "opening_m": 0.0188, "gravity_m_s2": 9.81}
    assert client.set_parameters("sim", scene).success
    try:
        result = grasp(client, GraspSettings(mode="tip", timeout_s=40.0))
        assert result.success, result.reason
        assert result.contact_pressure_kpa is not None and result.contact_pressure_kpa > 20.0
        assert result.hold_pressure_kpa == pytest.approx(result.contact_pressure_kpa + 15.0)
        state = client.snapshot()
        locked = N - TIP_FREE
        # The tendon lock is a weld: the locked folds stay straight under the pinch.
        folds = state.fold_angles_rad("left")
        assert max(map(abs, folds[:locked])) < LOCKED_WELD_RAD
        # The fingers stalled on the plate: short of their free-space bend.
        assert state.pressure_kpa is not None
        free = float(MODEL.angle(state.pressure_kpa * 1e3, locked))
        left = state.finger_angle_rad("left")
        assert left is not None and left < 0.9 * free
    finally:
        client.trigger("vent")
        free_space = {"object": "none", "opening_m": 0.25, "gravity_m_s2": 0.0}
        assert client.set_parameters("sim", free_space).success


def test_closed_loop_grasp_in_auto_mode_locks_where_the_model_chose_and_holds(launch, client):
    """Issue 11: the model picks the lock count, the driver locks there, the sim follows
    the driver's status at that fold, and the object stays in the hand once released."""
    spec = PRESETS["cylinder_40mm"]
    width_m = spec.diameter_m
    # Where the choice assumes the object sits: the model's table-top placement (its
    # bottom TABLE_TOP_INSET_M above the straight fingertips), not just under the palm.
    depth_m = MODEL.geometry.length - width_m / 2 - TABLE_TOP_INSET_M
    obj = {"shape": "cylinder", "diameter_m": width_m, "mass_kg": spec.mass_kg,
           "friction": spec.friction, "depth_m": depth_m}  # fmt: skip
    scene = {"object": json.dumps(obj), "opening_m": 0.06, "gravity_m_s2": 9.81}
    choice = choose_effective_length(MODEL, opening_m=0.06, max_pressure_pa=130e3, width_m=width_m)
    assert 0 < choice.locked_folds < N - TIP_FREE  # neither full nor the default tip
    assert client.set_parameters("sim", scene).success
    try:
        settings = GraspSettings(mode="auto", object_width_m=width_m, timeout_s=40.0)
        result = grasp(client, settings)
        assert result.success, result.reason
        assert f"auto: {choice.locked_folds} locked" in result.reason, result.reason
        state = client.snapshot()
        folds = state.fold_angles_rad("left")
        assert max(map(abs, folds[: choice.locked_folds])) < LOCKED_WELD_RAD  # the weld
        assert min(folds[choice.locked_folds :]) > 0.05  # the free ones bend
        assert client.trigger("release_object").success
        t0 = client.snapshot().joint_stamp_s
        client.wait_for(
            lambda s: s.joint_stamp_s is not None and s.joint_stamp_s > t0 + HELD_SIM_S,
            SETTLE_TIMEOUT_S,
            f"{HELD_SIM_S} s of sim time after the release",
        )
        contact = client.snapshot().diagnostic_value("left_contact_length_m")
        assert contact is not None and float(contact) > 0.0, "the cylinder fell out"
    finally:
        client.trigger("vent")
        free_space = {"object": "none", "opening_m": 0.25, "gravity_m_s2": 0.0}
        assert client.set_parameters("sim", free_space).success
