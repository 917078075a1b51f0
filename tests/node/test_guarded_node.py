"""The net under every callback (vel_gripper_common.callbacks): an exception in a service,
subscription, timer or parameter callback is answered or logged, and the spin goes on."""

from __future__ import annotations

import pytest
import rclpy
from harness import call_service, wait_until
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

from vel_gripper_common.callbacks import GuardedNode
from vel_gripper_common.spin import SpinThread

pytestmark = pytest.mark.node


class Buggy(GuardedNode):
    def __init__(self, context):
        super().__init__("buggy", context=context)
        self.ticks = 0
        self.declare_parameter("x", 1.0)
        self.add_on_set_parameters_callback(self._check)
        self.create_service(Trigger, "boom", self._boom)
        self.create_subscription(Float64, "boom_topic", self._boom_msg, 10)
        self.create_timer(0.01, self._tick)

    def _check(self, params: list[Parameter]) -> SetParametersResult:
        raise KeyError("no such rule")

    def _boom(self, _req, _resp):
        raise ZeroDivisionError("service bug")

    def _boom_msg(self, _msg):
        raise RuntimeError("subscription bug")

    def _tick(self):
        self.ticks += 1
        if self.ticks == 3:
            raise ValueError("timer bug")


def test_every_kind_of_callback_failure_is_answered_and_the_spin_goes_on(context):
    node = Buggy(context)
    peer = rclpy.create_node("peer", context=context)
    spin = SpinThread(context)  # its executor re-raises, as rclpy's do; the thread counts
    spin.add(node)
    spin.add(peer)
    with spin:
        reply = call_service(peer, Trigger, "boom", Trigger.Request())
        assert not reply.success
        assert reply.message == "internal error: ZeroDivisionError: 'service bug'"
        result = node.set_parameters([Parameter("x", value=2.0)])[0]
        assert not result.successful and "internal error: KeyError" in result.reason
        pub = peer.create_publisher(Float64, "boom_topic", 10)
        wait_until(lambda: pub.get_subscription_count() > 0, what="matched")
        pub.publish(Float64(data=1.0))
        wait_until(lambda: node.callback_errors >= 4, what="all four nets used")
        ticks = node.ticks
        wait_until(lambda: node.ticks > ticks + 3, what="the timer still ticks")
        assert spin.callback_errors == 0  # nothing escaped a callback
