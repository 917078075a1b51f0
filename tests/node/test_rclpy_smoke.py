"""Smoke test: real rclpy on Fast DDS from the venv (pub/sub and a service)."""

import threading

import pytest
import rclpy
from harness import call_service
from std_msgs.msg import String
from std_srvs.srv import SetBool

from vel_gripper_common.spin import SpinThread

pytestmark = pytest.mark.node

READY_TIMEOUT_S = 10.0


def test_rmw_is_fast_dds(context):
    assert rclpy.get_rmw_implementation_identifier() == "rmw_fastrtps_cpp"


def test_two_nodes_pub_sub_and_service(context):
    with SpinThread(context) as spin:
        talker, listener = spin.node("smoke_talker"), spin.node("smoke_listener")
        got = threading.Event()
        received: list[str] = []

        def on_msg(msg: String) -> None:
            received.append(msg.data)
            got.set()

        listener.create_subscription(String, "smoke_chatter", on_msg, 10)
        pub = talker.create_publisher(String, "smoke_chatter", 10)
        # Publish until the subscriber has matched and received one message.
        deadline_polls = int(READY_TIMEOUT_S / 0.05)
        for _ in range(deadline_polls):
            pub.publish(String(data="hello"))
            if got.wait(0.05):
                break
        assert received and received[0] == "hello", "no message within timeout"

        def on_request(req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
            resp.success = req.data
            resp.message = f"echo {req.data}"
            return resp

        talker.create_service(SetBool, "smoke_echo", on_request)
        reply = call_service(
            listener, SetBool, "smoke_echo", SetBool.Request(data=True), READY_TIMEOUT_S
        )
        assert reply.success is True
        assert reply.message == "echo True"
