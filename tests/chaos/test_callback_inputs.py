"""Every ROS callback of the driver, the sim and the controller fed its worst inputs by a
remote peer (issue 12 item 6: "no exception type escapes a callback"; the README's
callback audit lists each one).

The three nodes run as processes under the launcher; this test's node publishes the worst
messages to every subscription, calls every service with its worst fields, and sends
every action its worst goal. Each node must stay alive, answer every call with a reason,
and print no traceback. Before the callback audit a JointState naming a fold
``left_fold_²`` ("²".isdigit() is True, int("²") raises) killed the controller from its
timer.
"""

from __future__ import annotations

import io
import math
import threading
from typing import Any

import pytest
import rclpy
from control_msgs.action import GripperCommand, ParallelGripperCommand
from harness import call_service, wait_until
from rcl_interfaces.srv import GetParameters
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool, Trigger

from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig
from vel_gripper_common import names, qos
from vel_gripper_common.action_client import LockedActionClient
from vel_gripper_common.names import CONTROLLER_NODE, DRIVER_NODE, SIM_NODE, service_path
from vel_gripper_common.spin import SpinThread, action_ready
from vel_gripper_interfaces.action import Grasp
from vel_gripper_interfaces.msg import GripperStatus
from vel_gripper_interfaces.srv import SetEffectiveLength, SetPressure

pytestmark = [pytest.mark.chaos, pytest.mark.timeout(240)]

NODES = (DRIVER_NODE, SIM_NODE, CONTROLLER_NODE)
#: Each worst message is sent this often (best-effort topics may drop some).
REPEATS = 5
#: How many of the controller's own estimate messages to wait for after a burst, so that
#: its timer has run over what was sent (it reads the latest joint state each tick).
TICKS_AFTER = 5
CALL_TIMEOUT_S = 15.0
GOAL_TIMEOUT_S = 15.0
BAD_FLOATS = (math.nan, math.inf, -math.inf, -0.0, 1e308, -1e308, 5e-324, -5.0)
HUGE = "x" * 100_000
BAD_STRINGS = ("", HUGE, "tip\n", "\x00", "ÿ", "full; rm -rf /", "TIP")


@pytest.fixture(scope="module")
def gripper():
    out = io.StringIO()
    config = LaunchConfig.load(DEFAULT_CONFIG, ["sim.object=none"])
    with Launch(config, out=out) as launch:
        launch.output = out  # type: ignore[attr-defined]
        yield launch


@pytest.fixture(scope="module")
def peer(gripper):
    context = rclpy.Context()
    rclpy.init(context=context)
    with SpinThread(context) as spin:
        yield spin.node("callback_inputs_peer")
    rclpy.try_shutdown(context=context)


def _alive_and_clean(gripper: Any, peer: Any) -> None:
    assert gripper.dead() == []
    for node in NODES:
        where = service_path(gripper.config.namespace, f"{node}/get_parameters")
        reply = call_service(peer, GetParameters, where, GetParameters.Request(names=["x"]))
        assert reply is not None
    text = gripper.output.getvalue()
    assert "Traceback" not in text, text[-3000:]
    # Every worst input is refused by the callback itself; the net (vel_gripper_common.
    # callbacks) is for bugs, and caught one here: a status with locked_folds 255 made
    # the controller's model raise in its timer.
    nets = [line for line in text.splitlines() if "the node keeps running" in line]
    assert not nets, nets[:3]


def _joint_states() -> list[JointState]:
    left = [f"left_fold_{i}" for i in range(1, 11)]
    right = [f"right_fold_{i}" for i in range(1, 11)]
    msgs = [
        JointState(name=["left_fold_²"] * 10 + right, position=[0.1] * 20),
        JointState(name=["left_fold_0", *left[:9]], position=[0.1] * 10),
        JointState(name=["left_fold_99999999999999999999999999"], position=[0.1]),
        JointState(name=left + right, position=[math.nan] * 20),
        JointState(name=left + right, position=[1e308] * 5),  # fewer positions than names
        JointState(name=[], position=[0.1] * 20),  # more positions than names
        JointState(name=[HUGE] * 3, position=[math.inf] * 3, velocity=[math.nan]),
        JointState(name=left + right, position=[-1e308] * 20, effort=[math.inf] * 20),
    ]
    for m in msgs:
        m.header.stamp.sec = -1
    return msgs


def _statuses() -> list[GripperStatus]:
    out = []
    for mode in BAD_STRINGS:
        s = GripperStatus(mode=mode, free_folds=255, locked_folds=255, faults=[HUGE] * 20)
        s.setpoint_kpa = s.measured_kpa = math.nan
        out.append(s)
    out.append(GripperStatus(mode="tip", free_folds=0, locked_folds=0, measured_kpa=math.inf))
    return out


def test_every_subscription_takes_its_worst_messages_and_every_node_lives(gripper, peer):
    ns = gripper.config.namespace
    estimates: list[JointState] = []
    peer.create_subscription(
        JointState, f"{ns}/estimated_joint_states", estimates.append, qos.SENSOR_STREAM
    )
    wait_until(lambda: estimates, CALL_TIMEOUT_S, "the controller's estimates")
    pubs = {
        "setpoint": peer.create_publisher(
            Float64, f"{ns}/{names.PRESSURE_SETPOINT_TOPIC}", qos.COMMAND_STREAM
        ),
        "pressure": peer.create_publisher(
            FluidPressure, f"{ns}/{names.PRESSURE_TOPIC}", qos.SENSOR_STREAM
        ),
        "mode": peer.create_publisher(String, f"{ns}/{names.MODE_TOPIC}", qos.LATCHED_STATE),
        "status": peer.create_publisher(
            GripperStatus, f"{ns}/{names.STATUS_TOPIC}", qos.LATCHED_STATE
        ),
        "joints": peer.create_publisher(
            JointState, f"{ns}/{names.JOINT_STATES_TOPIC}", qos.SENSOR_STREAM
        ),
    }
    wait_until(
        lambda: all(p.get_subscription_count() > 0 for p in pubs.values()),
        CALL_TIMEOUT_S,
        "every node subscribed",
    )
    sent = 0
    for _ in range(REPEATS):
        for value in BAD_FLOATS:
            pubs["setpoint"].publish(Float64(data=value))
            pubs["pressure"].publish(FluidPressure(fluid_pressure=value, variance=value))
            sent += 2
        for text in BAD_STRINGS:
            pubs["mode"].publish(String(data=text))
            sent += 1
        for status in _statuses():
            pubs["status"].publish(status)
            sent += 1
        for joints in _joint_states():
            pubs["joints"].publish(joints)
            seen = len(estimates)
            wait_until(lambda s=seen: len(estimates) >= s + TICKS_AFTER, CALL_TIMEOUT_S, "ticks")
            sent += 1
    print(f"sent {sent} worst messages to 6 subscriptions of 3 nodes")
    _alive_and_clean(gripper, peer)


def _ok_or_reason(reply: Any) -> None:
    assert reply.success or reply.message, reply


def test_every_service_answers_its_worst_requests_with_a_reason(gripper, peer):
    ns = gripper.config.namespace
    calls: list[tuple[Any, str, Any]] = []
    for value in BAD_FLOATS:
        for settle in (0.0, math.nan, math.inf, -1.0, 1e9):
            request = SetPressure.Request(pressure_kpa=value, settle_timeout_s=settle)
            calls.append((SetPressure, names.SET_PRESSURE_SERVICE, request))
    for free in (0, 11, 255):
        calls.append((SetEffectiveLength, names.SET_EFFECTIVE_LENGTH_SERVICE,
                      SetEffectiveLength.Request(free_folds=free)))  # fmt: skip
    for tip in (True, False, True):
        calls.append((SetBool, names.SET_TIP_MODE_SERVICE, SetBool.Request(data=tip)))
    for name in (names.VENT_SERVICE, names.RECOVER_SERVICE, names.HOME_TENDON_SERVICE,
                 names.RESET_SERVICE, names.RELEASE_OBJECT_SERVICE):  # fmt: skip
        calls.append((Trigger, name, Trigger.Request()))
    refused = 0
    for srv_type, name, request in calls:
        reply = call_service(peer, srv_type, f"{ns}/{name}", request, CALL_TIMEOUT_S)
        _ok_or_reason(reply)
        refused += not reply.success
        assert "internal error" not in reply.message, (name, request, reply.message)
    print(f"{len(calls)} worst service calls: {refused} refused with a reason, all answered")
    _alive_and_clean(gripper, peer)


def _ready_client(peer: Any, action_type: Any, name: str) -> Any:
    """One ActionClient per action, probed once: a new client per goal meant a new
    discovery per goal, and under load one probe went unanswered for 15 s."""
    client = LockedActionClient(peer, action_type, name)
    assert client.wait_for_server(timeout_sec=GOAL_TIMEOUT_S), name
    assert action_ready(peer, action_type, name, GOAL_TIMEOUT_S), name
    return client


def _send_goal(client: Any, name: str, goal: Any) -> str:
    done = threading.Event()
    future = client.send_goal_async(goal)
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(GOAL_TIMEOUT_S), f"no answer to the {name} goal"
    handle = future.result()
    if not handle.accepted:
        return "rejected"
    finished = threading.Event()
    result = handle.get_result_async()
    result.add_done_callback(lambda _f: finished.set())
    assert finished.wait(GOAL_TIMEOUT_S), f"no result for the {name} goal"
    return f"status {result.result().status}"


def test_every_action_answers_its_worst_goals(gripper, peer):
    ns = gripper.config.namespace
    command = _ready_client(peer, GripperCommand, f"{ns}/gripper_cmd")
    parallel = _ready_client(peer, ParallelGripperCommand, f"{ns}/parallel_gripper_cmd")
    grasp = _ready_client(peer, Grasp, f"{ns}/grasp")
    outcomes = []  # the clients live on with the peer, whose SpinThread destroys them
    for value in (math.nan, math.inf, -math.inf, -1.0, 1e308):
        goal = GripperCommand.Goal()
        goal.command.position, goal.command.max_effort = value, value
        outcomes.append(_send_goal(command, "gripper_cmd", goal))
        pgoal = ParallelGripperCommand.Goal()
        pgoal.command = JointState(name=["x", "", HUGE[:1000]], position=[value], effort=[value])
        outcomes.append(_send_goal(parallel, "parallel_gripper_cmd", pgoal))
    for mode in BAD_STRINGS:
        g = Grasp.Goal(mode=mode, object_width_m=math.nan, max_pressure_kpa=math.inf)
        g.hold_margin_kpa = -math.inf
        outcomes.append(_send_goal(grasp, "grasp", g))
    print(f"{len(outcomes)} worst goals: {sorted(set(outcomes))}")
    _alive_and_clean(gripper, peer)
