"""The controller's actions end to end: driver + sim + controller as processes (the launcher),
and an action client in a process of its own (action_peer.py, JSON out).

GripperCommand: reached_goal in free space, stalled on an object, preemption, cancel (holds
where it is), rejection of NaN/inf/out-of-range goals with the reason in the controller's
log; ParallelGripperCommand once; Grasp held (feedback, contact and hold pressure, free
folds), and a grasp that fails under a leak with a reason.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from cli_helpers import run_cli
from harness import LOADED_WATCHDOG, pressure_below

from vel_gripper_bringup.client import GripperClient
from vel_gripper_bringup.grasp import GraspSettings, grasp
from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig
from vel_gripper_model import FingerModel

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]

PEER = Path(__file__).with_name("action_peer.py")
NAMESPACE = "/actions_it"
MODEL = FingerModel()
N = MODEL.geometry.n_folds
PEER_TIMEOUT_S = 90.0
VENT_TIMEOUT_S = 10.0
LOG_TIMEOUT_S = 5.0
TOLERANCE_RAD = 0.02  # the controller's goal_tolerance_rad default
FREE_SPACE = {"object": "none", "opening_m": 0.25, "gravity_m_s2": 0.0}
#: The demo's closed-loop scene (scenes.GRASP_PLANS): the 202 g block, 60 mm opening.
BLOCK = {"object": "block_202g", "opening_m": 0.06, "gravity_m_s2": 9.81}
OVERRIDES = [
    *(f"sim.{k}={v}" for k, v in FREE_SPACE.items()),
    "driver.mock.speed_mm_per_s=800.0",
    "driver.mock.homing_speed_mm_per_s=800.0",
    "driver.mock.engage_time_s=0.02",
    LOADED_WATCHDOG,
]


class Output:
    """The nodes' output, kept for the log assertions (the launcher writes it line by line)."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.changed = threading.Condition()

    def write(self, text: str) -> None:
        with self.changed:
            self.lines.append(text)
            self.changed.notify_all()

    def flush(self) -> None:
        pass

    def wait_for(self, words: str, timeout_s: float) -> str:
        with self.changed:
            ok = self.changed.wait_for(lambda: any(words in x for x in self.lines), timeout_s)
        assert ok, f"{words!r} not in the node output within {timeout_s} s:\n{self.text()}"
        return next(x for x in self.lines if words in x)

    def text(self) -> str:
        return "".join(self.lines[-60:])


@pytest.fixture(scope="module")
def output():
    return Output()


@pytest.fixture(scope="module")
def launch(output):
    config = replace(LaunchConfig.load(DEFAULT_CONFIG, OVERRIDES), namespace=NAMESPACE)
    try:
        with Launch(config, out=output) as running:
            yield running
    finally:
        if os.environ.get("ACTIONS_NODE_LOG"):
            Path(os.environ["ACTIONS_NODE_LOG"]).write_text("".join(output.lines))


@pytest.fixture(scope="module")
def client(launch):
    with GripperClient(NAMESPACE) as c:
        c.wait_for(lambda s: s.joint_state_count > 0, 10.0, "joint_states")
        yield c


def run_peer(*plan: dict[str, Any]) -> list[dict[str, Any]]:
    """Run action_peer.py with ``plan``; its outcomes (AssertionError with its output)."""
    out = subprocess.run(
        [sys.executable, str(PEER), NAMESPACE, json.dumps(list(plan))],
        capture_output=True,
        text=True,
        timeout=PEER_TIMEOUT_S,
        check=False,
    )
    assert out.returncode == 0, f"action_peer exited {out.returncode}:\n{out.stderr[-3000:]}"
    return json.loads(out.stdout.strip().splitlines()[-1])["outcomes"]


def scene(client: GripperClient, values: dict[str, Any]) -> None:
    """Vent, full mode, and the sim scene ``values`` (fresh, via reset)."""
    assert client.trigger("vent").success
    client.wait_for(pressure_below(2.0), VENT_TIMEOUT_S, "vented")
    assert client.set_tip_mode(False, timeout_s=10.0).success
    assert client.set_parameters("sim", values).success
    assert client.trigger("reset").success


def cmd(position: float, max_effort: float = 0.0) -> dict[str, Any]:
    return {"action": "gripper_cmd", "position": position, "max_effort": max_effort}


def test_gripper_cmd_reaches_a_mid_angle_in_free_space(client):
    scene(client, FREE_SPACE)
    (outcome,) = run_peer(cmd(0.8))
    assert outcome["status"] == "succeeded", outcome
    result = outcome["result"]
    assert result["reached_goal"] and not result["stalled"]
    assert result["position"] == pytest.approx(0.8, abs=TOLERANCE_RAD)
    assert abs(result["effort"]) < 0.01  # free bending: no contact moment
    # Feedback at a steady rate while it moved, rising towards the goal.
    positions = [f["position"] for f in outcome["feedback"]]
    assert len(positions) >= 2, outcome
    assert positions[-1] > positions[0]
    # The sim's fingers agree (measured, not the model estimate).
    state = client.snapshot()
    assert state.finger_angle_rad("left") == pytest.approx(0.8, abs=3 * TOLERANCE_RAD)


def test_a_new_goal_preempts_and_cancel_holds_where_it_is(client, output):
    scene(client, FREE_SPACE)
    first, second, canceled = run_peer(
        {"preempt": [cmd(2.5), cmd(0.5)], "after_position": 0.2},
        {"cancel": cmd(2.5), "after_position": 0.6},
    )
    assert first["status"] == "aborted", first
    assert not first["result"]["reached_goal"]
    line = output.wait_for("preempted by goal gripper_cmd/", LOG_TIMEOUT_S)
    assert "aborted" in line
    assert second["status"] == "succeeded", second
    assert second["result"]["position"] == pytest.approx(0.5, abs=TOLERANCE_RAD)
    # Cancel: CANCELED, and the pressure stays where it was (no vent, no rise to 2.5 rad):
    # the core holds the pressure measured at the cancel, so the fingers settle at its
    # free bend (a little past the angle at the cancel, which lagged the pressure).
    assert canceled["status"] == "canceled", canceled
    held_at = canceled["result"]["position"]
    assert 0.6 <= held_at < 2.5
    # The hold: the pressure measured at the cancel, handed to the driver (it settles there
    # within the regulator's lag: the pressure rose for one tick more) and kept.
    line = output.wait_for("canceled: holding ", LOG_TIMEOUT_S)
    hold_kpa = float(line.split("canceled: holding ")[1].split()[0])
    for _ in range(2):  # two half-second looks, the second for the check
        count = client.snapshot().joint_state_count
        client.wait_for(lambda s, c=count: s.joint_state_count > c + 50, 10.0, "50 joint states")
    after = client.snapshot()
    assert after.pressure_kpa == pytest.approx(hold_kpa, abs=3.0)
    assert after.pressure_kpa is not None
    settled = float(MODEL.angle(after.pressure_kpa * 1e3, 0))
    assert after.finger_angle_rad("left") == pytest.approx(settled, rel=0.06)
    assert held_at - 0.05 < settled
    assert "[driver] [ERROR]" not in output.text()
    # The hold is the driver's (a service setpoint), not a stream the watchdog would end.
    client.wait_for(
        lambda s: s.diagnostic_value("setpoint_source") == "service", 10.0, "a service hold"
    )


@pytest.mark.parametrize(
    ("position", "max_effort", "words"),
    [
        (math.nan, 0.0, "position nan rad is not finite"),
        (math.inf, 0.0, "position inf rad is not finite"),
        (5.0, 0.0, "position 5.0 rad is outside the reachable range [0, 3.25"),
        (-0.1, 0.0, "position -0.1 rad is outside the reachable range"),
        (0.5, -1.0, "max_effort -1.0 N*m is negative"),
    ],
)
def test_bad_goals_are_rejected_with_the_reason_in_the_log(
    launch, output, position, max_effort, words
):
    (outcome,) = run_peer(cmd(position, max_effort))
    assert outcome == {"accepted": False, "status": "rejected", "result": None, "feedback": []}
    line = output.wait_for(words, LOG_TIMEOUT_S)
    assert "[controller]" in line and "gripper_cmd goal rejected" in line
    assert launch.dead() == []


def test_cli_command_uses_gripper_cmd(launch, client):
    scene(client, FREE_SPACE)
    out = run_cli("command", "0.6", namespace=NAMESPACE)
    assert out.returncode == 0, out.stdout + out.stderr
    assert out.stdout.startswith("succeeded: reached_goal at "), out.stdout
    reached = float(out.stdout.split(" at ")[1].split()[0])
    assert reached == pytest.approx(0.6, abs=TOLERANCE_RAD)
    out = run_cli("command", "nan", namespace=NAMESPACE)
    assert out.returncode == 1
    assert out.stdout.startswith("rejected: position nan rad"), out.stdout


def test_parallel_gripper_cmd_moves_both_virtual_joints(client):
    scene(client, FREE_SPACE)
    goal = {
        "action": "parallel_gripper_cmd",
        "name": ["left_finger", "right_finger"],
        "position": [0.6, 0.6],
    }
    bad = {**goal, "position": [0.3, 0.9]}  # one pressure cannot give both
    ok, rejected = run_peer(goal, bad)
    assert ok["status"] == "succeeded", ok
    state = ok["result"]["state"]
    assert state["name"] == ["left_finger", "right_finger"]
    assert state["position"] == pytest.approx([0.6, 0.6], abs=TOLERANCE_RAD)
    assert ok["result"]["reached_goal"]
    assert ok["feedback"] and ok["feedback"][-1]["state"]["name"] == state["name"]
    assert rejected["status"] == "rejected"


def test_gripper_cmd_stalls_on_an_object(client):
    scene(client, BLOCK)
    (outcome,) = run_peer(cmd(2.5))
    # Upstream semantics: a stall short of the goal ends ABORTED (allow_stalling false).
    assert outcome["status"] == "aborted", outcome
    result = outcome["result"]
    assert result["stalled"] and not result["reached_goal"]
    assert result["position"] < 2.0  # held back by the block
    assert result["effort"] > 0.01  # pressing on it
    assert any(f["stalled"] for f in outcome["feedback"]) or result["stalled"]


def test_grasp_action_holds_the_block_with_feedback(client):
    scene(client, BLOCK)
    (outcome,) = run_peer({"action": "grasp", "mode": "full", "hold_margin_kpa": 15.0})
    assert outcome["status"] == "succeeded", outcome
    r = outcome["result"]
    assert r["held"], r
    assert r["mode"] == "full" and r["free_folds"] == N
    assert r["contact_pressure_kpa"] > 5.0
    assert r["hold_pressure_kpa"] == pytest.approx(r["contact_pressure_kpa"] + 15.0)
    phases = [f["phase"] for f in outcome["feedback"]]
    assert "ramp" in phases, phases
    assert any(f["left_contact"] and f["right_contact"] for f in outcome["feedback"])
    # The hold is the driver's now (a pressure_kpa set): it stays after the goal.
    client.wait_for(
        lambda s: s.pressure_kpa is not None and s.pressure_kpa > r["contact_pressure_kpa"],
        5.0,
        "the hold pressure",
    )


def test_a_latched_driver_fault_ends_the_grasp_naming_it(client):
    """The fault comes from this namespace's driver ``status`` topic (GripperStatus.faults)."""
    scene(client, BLOCK)
    assert client.set_parameter("driver", "mock_faults", "sensor_nan").success
    try:
        result = grasp(client, GraspSettings(timeout_s=30.0))
        assert not result.success
        assert "fault: pressure_sensor" in result.reason, result.reason
    finally:
        assert client.set_parameter("driver", "mock_faults", "none").success
        client.trigger("vent")
        assert client.trigger("recover", timeout_s=10.0).success
        client.wait_for(pressure_below(2.0), VENT_TIMEOUT_S, "vented")


def test_grasp_fails_with_a_reason_under_a_leak(client):
    scene(client, BLOCK)
    assert client.set_parameter("driver", "mock_faults", "leak").success
    try:
        result = grasp(client, GraspSettings(timeout_s=30.0))
        assert not result.success
        assert "fault" in result.reason or "leak" in result.reason, result.reason
    finally:
        assert client.set_parameter("driver", "mock_faults", "none").success
        client.trigger("vent")
        client.wait_for(pressure_below(2.0), VENT_TIMEOUT_S, "vented")
        assert client.trigger("recover", timeout_s=10.0).success
