"""The built types across processes with real rclpy on Fast DDS (interface_peer.py serves)."""

from __future__ import annotations

import os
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
EXIT_TIMEOUT_S = 20.0


class Peer:
    """interface_peer.py as a child process; its output is read on a thread (never a full
    pipe) and shown when it misbehaves."""

    def __init__(self) -> None:
        self.popen = subprocess.Popen(
            [sys.executable, str(PEER), NAMESPACE],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        self.lines: list[str] = []
        self.ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            self.lines.append(line)
            if line.startswith("READY"):
                self.ready.set()

    def output(self) -> str:
        return "".join(self.lines)

    def wait_ready(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not self.ready.wait(0.1):
            assert self.popen.poll() is None, f"peer exited early:\n{self.output()}"
            assert time.monotonic() < deadline, f"peer not ready in {timeout_s} s:\n{self.output()}"

    def stop(self, timeout_s: float) -> int:
        """SIGINT, as a user's Ctrl-C; the exit code, or AssertionError if it hangs."""
        self.popen.send_signal(signal.SIGINT)
        try:
            return self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            message = f"peer ignored SIGINT for {timeout_s} s:\n{self.output()}"
            raise AssertionError(message) from None


@pytest.fixture
def peer():
    proc = Peer()
    try:
        proc.wait_ready(READY_TIMEOUT_S)
        yield proc
        assert proc.stop(EXIT_TIMEOUT_S) == 0, proc.output()
    finally:
        if proc.popen.poll() is None:
            proc.popen.kill()
            proc.popen.wait(timeout=EXIT_TIMEOUT_S)


@pytest.fixture
def client_node(context):
    from vel_gripper_common.spin import spun_node  # noqa: PLC0415

    with spun_node("interface_client", context=context, namespace=NAMESPACE) as node:
        yield node


def _run_goal(node, action_type, name: str, goal):
    """Send one goal; return (feedback list, result) within the reply timeout."""
    from vel_gripper_common.action_client import LockedActionClient  # noqa: PLC0415
    from vel_gripper_common.spin import action_ready  # noqa: PLC0415

    client = LockedActionClient(node, action_type, name)  # destroyed with the spun node
    assert client.wait_for_server(timeout_sec=REPLY_TIMEOUT_S), f"no {name} server"
    assert action_ready(node, action_type, name, REPLY_TIMEOUT_S), f"{name} not answering"
    feedback: list = []
    sent = client.send_goal_async(goal, feedback_callback=feedback.append)
    handle = wait_until(lambda: sent.done() and sent.result(), REPLY_TIMEOUT_S, "accept")
    assert handle.accepted
    done = handle.get_result_async()
    result = wait_until(lambda: done.done() and done.result(), REPLY_TIMEOUT_S, "result")
    wait_until(lambda: feedback, REPLY_TIMEOUT_S, f"{name} feedback")
    return [m.feedback for m in feedback], result.result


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
