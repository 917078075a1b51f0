"""An action client in a process of its own: runs one plan of goals, prints the outcomes as JSON.

Started by test_actions.py as ``python action_peer.py NAMESPACE PLAN_JSON``. A plan is a
list of steps, run in order:

- ``{"action": "gripper_cmd", "position": 0.8, "max_effort": 0.0}``: one goal, to its result;
- ``{"action": "parallel_gripper_cmd", "name": [...], "position": [...]}``: the same;
- ``{"action": "grasp", "mode": "full", "max_pressure_kpa": 0.0, "hold_margin_kpa": 15.0}``;
- ``{"preempt": [goal_a, goal_b], "after_position": 0.2}``: send ``goal_a``, and once its
  feedback passes ``after_position`` rad send ``goal_b``; both results;
- ``{"cancel": goal, "after_position": 0.3}``: send ``goal``, cancel once its feedback
  passes ``after_position`` rad; the result.

The last line of stdout is ``{"outcomes": [...]}``, one entry per goal: ``accepted``,
``status`` (succeeded, aborted, canceled or rejected), ``result`` and ``feedback`` (the
feedback messages as plain dicts). Every wait is bounded; a missed one exits 3 naming it.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from typing import Any

import rclpy
from action_msgs.msg import GoalStatus
from control_msgs.action import GripperCommand, ParallelGripperCommand

from vel_gripper_common.action_client import LockedActionClient
from vel_gripper_common.spin import action_ready, spun_node
from vel_gripper_interfaces.action import Grasp

SERVER_TIMEOUT_S = 15.0
ACCEPT_TIMEOUT_S = 10.0
RESULT_TIMEOUT_S = float(__import__("os").environ.get("PEER_RESULT_TIMEOUT_S", "45"))
FEEDBACK_TIMEOUT_S = 15.0
STATUS = {
    GoalStatus.STATUS_SUCCEEDED: "succeeded",
    GoalStatus.STATUS_CANCELED: "canceled",
    GoalStatus.STATUS_ABORTED: "aborted",
}
TYPES = {
    "gripper_cmd": GripperCommand,
    "parallel_gripper_cmd": ParallelGripperCommand,
    "grasp": Grasp,
}


class MissedError(RuntimeError):
    """A bounded wait ran out."""


def _plain(msg: Any) -> Any:
    """A message as JSON-able data (NaN as null)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: _plain(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, list | tuple) or type(msg).__name__ == "array":
        return [_plain(v) for v in msg]
    if isinstance(msg, float) and not math.isfinite(msg):
        return None
    return msg


def _wait(event: threading.Event, timeout_s: float, what: str) -> None:
    if not event.wait(timeout_s):
        raise MissedError(f"{what} not within {timeout_s} s")


def _goal(step: dict[str, Any]) -> Any:
    action = step["action"]
    if action == "gripper_cmd":
        goal = GripperCommand.Goal()
        goal.command.position = float(step["position"])
        goal.command.max_effort = float(step.get("max_effort", 0.0))
        return goal
    if action == "parallel_gripper_cmd":
        goal = ParallelGripperCommand.Goal()
        goal.command.name = list(step.get("name", []))
        goal.command.position = [float(v) for v in step["position"]]
        goal.command.effort = [float(v) for v in step.get("effort", [])]
        return goal
    return Grasp.Goal(
        mode=step.get("mode", "full"),
        object_width_m=float(step.get("object_width_m", 0.0)),
        max_pressure_kpa=float(step.get("max_pressure_kpa", 0.0)),
        hold_margin_kpa=float(step.get("hold_margin_kpa", 15.0)),
    )


def _position(feedback: Any) -> float:
    if hasattr(feedback, "position"):
        return float(feedback.position)
    return float(max(feedback.state.position, default=0.0))


class Goal:
    """One goal in flight: its feedback, and events for acceptance, result and progress."""

    def __init__(self, clients: dict[str, LockedActionClient], step: dict[str, Any]) -> None:
        self.feedback: list[Any] = []
        self.threshold: float | None = None
        self.passed = threading.Event()
        self.accepted = threading.Event()
        self.finished = threading.Event()
        self.handle: Any = None
        self.response: Any = None
        client = clients[step["action"]]
        self.sent = client.send_goal_async(_goal(step), feedback_callback=self._on_feedback)
        self.sent.add_done_callback(self._on_accept)

    def _on_feedback(self, msg: Any) -> None:
        self.feedback.append(msg.feedback)
        if self.threshold is not None and _position(msg.feedback) >= self.threshold:
            self.passed.set()

    def _on_accept(self, future: Any) -> None:
        self.handle = future.result()
        if self.handle.accepted:
            result = self.handle.get_result_async()
            result.add_done_callback(self._on_result)
        self.accepted.set()

    def _on_result(self, future: Any) -> None:
        self.response = future.result()
        self.finished.set()

    def outcome(self) -> dict[str, Any]:
        _wait(self.accepted, ACCEPT_TIMEOUT_S, "the goal response")
        fb = [_plain(f) for f in self.feedback]
        if not self.handle.accepted:
            return {"accepted": False, "status": "rejected", "result": None, "feedback": fb}
        _wait(self.finished, RESULT_TIMEOUT_S, "the result")
        fb = [_plain(f) for f in self.feedback]
        status = STATUS.get(self.response.status, str(self.response.status))
        return {
            "accepted": True,
            "status": status,
            "result": _plain(self.response.result),
            "feedback": fb,
        }


def _cancel(goal: Goal) -> None:
    canceled = threading.Event()
    goal.handle.cancel_goal_async().add_done_callback(lambda _f: canceled.set())
    _wait(canceled, ACCEPT_TIMEOUT_S, "the cancel response")


def run(node: Any, plan: list[dict[str, Any]]) -> list[dict[str, Any]]:
    clients = {name: LockedActionClient(node, t, name) for name, t in TYPES.items()}
    for name, client in clients.items():
        ready = client.wait_for_server(timeout_sec=SERVER_TIMEOUT_S)
        if not (ready and action_ready(node, TYPES[name], name, SERVER_TIMEOUT_S)):
            raise MissedError(f"action server {name} not answering within {SERVER_TIMEOUT_S} s")
    outcomes = []
    for step in plan:
        if "preempt" in step:
            first_step, second_step = step["preempt"]
            first = Goal(clients, first_step)
            first.threshold = float(step["after_position"])
            _wait(first.passed, FEEDBACK_TIMEOUT_S, "feedback past after_position")
            second = Goal(clients, second_step)
            outcomes += [first.outcome(), second.outcome()]
        elif "cancel" in step:
            goal = Goal(clients, step["cancel"])
            goal.threshold = float(step["after_position"])
            _wait(goal.passed, FEEDBACK_TIMEOUT_S, "feedback past after_position")
            _cancel(goal)
            outcomes.append(goal.outcome())
        else:
            outcomes.append(Goal(clients, step).outcome())
    return outcomes  # the clients are destroyed with the node, after its spin stops


def main() -> int:
    namespace, plan = sys.argv[1], json.loads(sys.argv[2])
    rclpy.init()
    code = 0
    try:
        with spun_node(f"action_peer_{int(time.monotonic() * 1e3)}", namespace=namespace) as node:
            print(json.dumps({"outcomes": run(node, plan)}), flush=True)
    except MissedError as exc:
        print(f"action_peer: {exc}", file=sys.stderr, flush=True)
        code = 3
    finally:
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
