"""``vel_gripper_common.spin``: the one way a client spins its node on a thread."""

from __future__ import annotations

import pytest
from harness import call_service
from rclpy._rclpy_pybind11 import InvalidHandle
from std_srvs.srv import Trigger

from vel_gripper_common.spin import SpinThread, spun_node


def test_a_spun_node_serves_while_the_caller_blocks_and_is_destroyed_after(context):
    with spun_node("spin_server", context=context) as server:
        server.create_service(Trigger, "spin_probe", lambda _q, r: setattr(r, "success", True) or r)
        with SpinThread(context) as spin:
            caller = spin.node("spin_caller")
            reply = call_service(caller, Trigger, "/spin_probe", Trigger.Request())
            assert reply.success
        thread = spin._thread
    assert not thread.is_alive()
    with pytest.raises(InvalidHandle):
        server.get_node_names()
    with pytest.raises(InvalidHandle):
        caller.get_node_names()
