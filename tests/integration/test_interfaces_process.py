"""The built types across processes with real rclpy on Fast DDS (interface_peer.py serves)."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from harness import call_service, wait_until

pytestmark = [pytest.mark.integration, pytest.mark.timeout(90)]

PEER = Path(__file__).with_name("interface_peer.py")
NAMESPACE = "/vel_gripper_ifaces"
READY_TIMEOUT_S = 30.0
REPLY_TIMEOUT_S = 15.0
EXIT_TIMEOUT_S = 10.0


def _wait_ready(proc: subprocess.Popen[str], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    assert proc.stdout is not None
    while (remaining := deadline - time.monotonic()) > 0:
        ready, _, _ = select.select([proc.stdout], [], [], remaining)
        line = proc.stdout.readline() if ready else ""
        if "READY" in line:
            return
        if proc.poll() is not None:
            raise AssertionError(f"peer exited {proc.returncode}: {proc.stdout.read()}")
    raise AssertionError(f"peer not ready within {timeout_s} s")


@pytest.fixture
def peer():
    proc = subprocess.Popen(
        [sys.executable, str(PEER), NAMESPACE],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        _wait_ready(proc, READY_TIMEOUT_S)
        yield proc
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=EXIT_TIMEOUT_S) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=EXIT_TIMEOUT_S)


@pytest.fixture
def client_node(context):
    import rclpy  # noqa: PLC0415
    from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415

    node = rclpy.create_node("interface_client", namespace=NAMESPACE, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield node
    executor.shutdown(timeout_sec=5.0)
    node.destroy_node()
    thread.join(timeout=5.0)


def _run_goal(node, action_type, name: str, goal):
    """Send one goal; return (feedback list, result) within the reply timeout."""
    from rclpy.action import ActionClient  # noqa: PLC0415

    client = ActionClient(node, action_type, name)
    try:
        assert client.wait_for_server(timeout_sec=REPLY_TIMEOUT_S), f"no {name} server"
        feedback: list = []
        sent = client.send_goal_async(goal, feedback_callback=feedback.append)
        handle = wait_until(lambda: sent.done() and sent.result(), REPLY_TIMEOUT_S, "accept")
        assert handle.accepted
        done = handle.get_result_async()
        result = wait_until(lambda: done.done() and done.result(), REPLY_TIMEOUT_S, "result")
        wait_until(lambda: feedback, REPLY_TIMEOUT_S, f"{name} feedback")
        return [m.feedback for m in feedback], result.result
    finally:
        client.destroy()


def test_gripper_command_goal_to_another_process(peer, client_node):
    from control_msgs.action import GripperCommand  # noqa: PLC0415

    goal = GripperCommand.Goal()
    goal.command.position = 0.8
    goal.command.max_effort = 2.5
    feedback, result = _run_goal(client_node, GripperCommand, "gripper_cmd", goal)
    assert feedback[0].position == pytest.approx(0.4)
    assert (result.position, result.effort, result.reached_goal) == (0.8, 2.5, True)


def test_grasp_goal_to_another_process(peer, client_node):
    from vel_gripper_interfaces.action import Grasp  # noqa: PLC0415

    feedback, result = _run_goal(client_node, Grasp, "grasp", Grasp.Goal(mode="full"))
    assert feedback[0].phase == "closing"
    assert (result.held, result.mode, result.free_folds) == (True, "full", 8)


def test_set_pressure_service_in_another_process(peer, client_node):
    from vel_gripper_interfaces.srv import SetPressure  # noqa: PLC0415

    request = SetPressure.Request(pressure_kpa=55.0, settle_timeout_s=0.0)
    reply = call_service(client_node, SetPressure, "set_pressure", request, REPLY_TIMEOUT_S)
    assert reply.success
    assert reply.measured_kpa == 55.0
    assert reply.message == "echo 55.0"
