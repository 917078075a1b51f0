"""The rosidl types tools/build_interfaces.sh builds: upstream type hashes, and round trips.

The hashes are read where a peer sees them: from the ROS graph, as rmw reports the
publishers of a topic (Fast DDS takes them from the compiled C type support). The JSON type
description that the build installs under share/ is checked against the same values, so
a generator and the compiled library cannot drift apart unnoticed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from harness import wait_until

pytestmark = [pytest.mark.node, pytest.mark.timeout(60)]

#: Upstream Jazzy control_msgs and tf2_msgs (DESIGN.md, "Verified facts"): equal field
#: definitions, equal hashes, so MoveIt, ros2_controllers, tf2 and RViz peers match ours.
UPSTREAM_HASHES = {
    "tf2_msgs/msg/TFMessage": (
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
    ),
    "control_msgs/msg/GripperCommand": (
        "RIHS01_57eb8f326c9889ca8bb34ead82cc94cc09bf6bc5c3b6c09546dca3a00b589890"
    ),
    "control_msgs/action/GripperCommand_FeedbackMessage": (
        "RIHS01_392ff03fcd872f9dc2405cbeb2897fcf011ad9998458b6aa85c603b8a49e431d"
    ),
}


def _share(package: str) -> Path:
    """The package's share/ dir: through the ament index where one is set (a ROS install,
    Docker), else the venv prefix the build installed into (no AMENT_PREFIX_PATH there)."""
    from ament_index_python.packages import (  # noqa: PLC0415
        PackageNotFoundError,
        get_package_share_directory,
    )

    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, OSError):  # OSError: no AMENT_PREFIX_PATH at all
        return Path(sys.prefix) / "share" / package


@pytest.fixture
def spun(context):
    """A multi-threaded executor spinning on its own thread; yields ``make(name) -> node``."""
    from rclpy.executors import MultiThreadedExecutor  # noqa: PLC0415

    from vel_gripper_common.spin import SpinThread  # noqa: PLC0415

    with SpinThread(executor=MultiThreadedExecutor(context=context)) as spin:
        yield spin.node


def _graph_hash(node, topic: str) -> str:
    infos = wait_until(
        lambda: node.get_publishers_info_by_topic(topic), 10.0, f"a publisher on {topic}"
    )
    return str(infos[0].topic_type_hash)


def test_gripper_command_hash_on_the_graph_equals_upstream(spun):
    from control_msgs.msg import GripperCommand  # noqa: PLC0415

    node = spun("hash_probe")
    node.create_publisher(GripperCommand, "gripper_command_probe", 1)
    topic = node.resolve_topic_name("gripper_command_probe")
    assert _graph_hash(node, topic) == UPSTREAM_HASHES["control_msgs/msg/GripperCommand"]


def test_tf_message_hash_on_the_graph_equals_upstream(spun):
    from tf2_msgs.msg import TFMessage  # noqa: PLC0415

    from vel_gripper_common import names, qos  # noqa: PLC0415

    node = spun("tf_hash_probe")
    node.create_publisher(TFMessage, names.TF_TOPIC, qos.TF)
    assert _graph_hash(node, names.TF_TOPIC) == UPSTREAM_HASHES["tf2_msgs/msg/TFMessage"]


def test_gripper_command_feedback_hash_on_the_graph_equals_upstream(spun):
    from control_msgs.action import GripperCommand  # noqa: PLC0415
    from rclpy.action import ActionServer  # noqa: PLC0415

    node = spun("action_hash_probe")
    ActionServer(node, GripperCommand, "gripper_cmd_probe", lambda h: None)  # spun's to destroy
    # The action's feedback topic carries GripperCommand_FeedbackMessage.
    topic = node.resolve_topic_name("gripper_cmd_probe") + "/_action/feedback"
    expected = UPSTREAM_HASHES["control_msgs/action/GripperCommand_FeedbackMessage"]
    assert _graph_hash(node, topic) == expected


@pytest.mark.parametrize(
    ("relpath", "type_name"),
    [
        ("msg/GripperCommand.json", "control_msgs/msg/GripperCommand"),
        ("action/GripperCommand.json", "control_msgs/action/GripperCommand_FeedbackMessage"),
        ("msg/TFMessage.json", "tf2_msgs/msg/TFMessage"),
    ],
)
def test_installed_type_description_hashes_equal_upstream(relpath, type_name):
    package = type_name.split("/")[0]
    description = json.loads((_share(package) / relpath).read_text())
    hashes = {h["type_name"]: h["hash_string"] for h in description["type_hashes"]}
    assert hashes[type_name] == UPSTREAM_HASHES[type_name]


def test_parallel_gripper_command_carries_joint_states():
    from control_msgs.action import ParallelGripperCommand  # noqa: PLC0415
    from sensor_msgs.msg import JointState  # noqa: PLC0415

    goal = ParallelGripperCommand.Goal(command=JointState(name=["left_fold_1"], position=[0.3]))
    result = ParallelGripperCommand.Result(stalled=True, reached_goal=False)
    assert goal.command.position.tolist() == [0.3]
    assert isinstance(result.state, JointState)
    assert isinstance(ParallelGripperCommand.Feedback().state, JointState)


def test_gripper_status_round_trips_over_dds(spun):
    from vel_gripper_common.qos import LATCHED_STATE  # noqa: PLC0415
    from vel_gripper_interfaces.msg import GripperStatus  # noqa: PLC0415

    sent = GripperStatus(
        mode="tip",
        free_folds=3,
        locked_folds=5,
        setpoint_kpa=80.0,
        measured_kpa=79.5,
        tendon_homed=True,
        tendon_engaged=True,
        tendon_moving=False,
        faults=["leak", "stepper_stall"],
    )
    sent.header.frame_id = "probe"
    publisher_node = spun("status_pub")
    publisher = publisher_node.create_publisher(GripperStatus, "status", LATCHED_STATE)
    publisher.publish(sent)  # before the subscriber exists: transient local delivers it late
    received: list = []
    subscriber_node = spun("status_sub")
    subscriber_node.create_subscription(GripperStatus, "status", received.append, LATCHED_STATE)
    wait_until(lambda: received, 10.0, "the latched GripperStatus")
    assert received[0] == sent
    assert received[0].faults == ["leak", "stepper_stall"]


def test_grasp_action_round_trips_between_two_nodes(spun):
    from rclpy.action import ActionServer  # noqa: PLC0415

    from vel_gripper_common.action_client import LockedActionClient  # noqa: PLC0415
    from vel_gripper_interfaces.action import Grasp  # noqa: PLC0415

    def execute(handle):
        goal = handle.request
        handle.publish_feedback(
            Grasp.Feedback(pressure_kpa=42.0, left_contact=True, phase="contact")
        )
        handle.succeed()
        return Grasp.Result(
            held=True,
            message=f"held in {goal.mode}",
            contact_pressure_kpa=42.0,
            hold_pressure_kpa=42.0 + goal.hold_margin_kpa,
            free_folds=3,
            mode="tip",
        )

    server_node = spun("grasp_server")
    ActionServer(server_node, Grasp, "grasp", execute)  # spun destroys both after its stop
    client_node = spun("grasp_client")
    client = LockedActionClient(client_node, Grasp, "grasp")
    assert client.wait_for_server(timeout_sec=10.0), "grasp server not found"
    feedback: list = []
    sent = client.send_goal_async(
        Grasp.Goal(mode="auto", object_width_m=0.04, hold_margin_kpa=10.0),
        feedback_callback=lambda msg: feedback.append(msg.feedback),
    )
    handle = wait_until(lambda: sent.done() and sent.result(), 10.0, "goal response")
    assert handle.accepted
    result_future = handle.get_result_async()
    result = wait_until(lambda: result_future.done() and result_future.result(), 10.0, "result")
    assert result.result.held
    assert result.result.message == "held in auto"
    assert result.result.hold_pressure_kpa == pytest.approx(52.0)
    assert (result.result.free_folds, result.result.mode) == (3, "tip")
    wait_until(lambda: feedback, 5.0, "feedback")
    assert feedback[0].phase == "contact"
    assert feedback[0].left_contact
    assert not feedback[0].right_contact


def test_service_types_have_the_issue_fields():
    from vel_gripper_interfaces.srv import SetEffectiveLength, SetPressure  # noqa: PLC0415

    assert SetPressure.Request.get_fields_and_field_types() == {
        "pressure_kpa": "double",
        "settle_timeout_s": "double",
    }
    assert SetPressure.Response.get_fields_and_field_types() == {
        "success": "boolean",
        "message": "string",
        "measured_kpa": "double",
    }
    assert SetEffectiveLength.Request.get_fields_and_field_types() == {"free_folds": "uint8"}
    assert SetEffectiveLength.Response.get_fields_and_field_types() == {
        "success": "boolean",
        "message": "string",
        "free_folds": "uint8",
        "locked_folds": "uint8",
    }
