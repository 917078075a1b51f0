"""``vel_gripper_common.action_client``: a goal response taken while its request is still
being recorded (rclpy#1123) is kept, where rclpy's own client drops it."""

from __future__ import annotations

import threading

import pytest
from control_msgs.action import GripperCommand
from rclpy.action import ActionClient, ActionServer

from vel_gripper_common.action_client import LockedActionClient
from vel_gripper_common.spin import SpinThread

pytestmark = [pytest.mark.node, pytest.mark.timeout(60)]

#: How long the sender is held inside rclpy's window, at most (s).
HOLD_S = 1.0
#: How long a goal response may take once the sender is let go (s).
REPLY_TIMEOUT_S = 5.0


class _HeldSend:
    """The client's rcl handle, except that ``send_goal_request`` returns only once the
    executor thread has taken the goal's response (or after HOLD_S): it holds the sender
    inside the window between rclpy's send and its record of the request."""

    def __init__(self, handle, taken: threading.Event) -> None:
        self._handle, self._taken = handle, taken

    def send_goal_request(self, request):
        sequence_number = self._handle.send_goal_request(request)
        self._taken.wait(HOLD_S)
        return sequence_number

    def __getattr__(self, name: str):
        return getattr(self._handle, name)

    def __enter__(self):
        return self._handle.__enter__()

    def __exit__(self, *exc):
        return self._handle.__exit__(*exc)


def _racing(base: type) -> type:
    class Racing(base):
        def __init__(self, *args, **kwargs) -> None:
            super().__init__(*args, **kwargs)
            self.goal_response_taken = threading.Event()
            self._client_handle = _HeldSend(self._client_handle, self.goal_response_taken)

        def take_data(self):
            data = super().take_data()
            if "goal" in data:
                self.goal_response_taken.set()
            return data

    return Racing


def _goal_reply(context, client_class: type):
    """A GripperCommand goal from ``client_class``'s client, the executor thread taking
    its response inside the window; the goal handle, or None if no reply came."""

    def execute(handle):
        handle.succeed()
        return GripperCommand.Result(position=handle.request.command.position)

    with SpinThread(context) as spin:
        ActionServer(spin.node("race_server"), GripperCommand, "race", execute)  # spin destroys
        client = _racing(client_class)(spin.node("race_client"), GripperCommand, "race")
        assert client.wait_for_server(timeout_sec=10.0), "the server was not found"
        goal = GripperCommand.Goal()
        goal.command.position = 0.3
        sent = client.send_goal_async(goal)
        assert client.goal_response_taken.is_set(), "the response came after the window"
        replied = threading.Event()
        sent.add_done_callback(lambda _f: replied.set())
        if not replied.wait(REPLY_TIMEOUT_S):
            return None
        handle = sent.result()
        result = handle.get_result_async()
        done = threading.Event()
        result.add_done_callback(lambda _f: done.set())
        assert done.wait(REPLY_TIMEOUT_S), "no result"
        assert result.result().result.position == pytest.approx(0.3)
        return handle


def test_a_response_taken_before_its_request_is_recorded_still_completes_the_goal(context):
    handle = _goal_reply(context, LockedActionClient)
    assert handle is not None, f"no goal response within {REPLY_TIMEOUT_S} s"
    assert handle.accepted


def test_rclpys_own_client_drops_that_response(context):
    # The upstream race the client above works around. If a newer rclpy records the
    # request before sending it, this fails: LockedActionClient can then go.
    assert _goal_reply(context, ActionClient) is None
