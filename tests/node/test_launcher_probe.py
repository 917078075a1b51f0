"""The launcher's readiness probe against a managed node whose first reply is lost."""

from __future__ import annotations

import os
import time

import pytest
from lifecycle_msgs.srv import GetState
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.task import Future

from vel_gripper_bringup.launcher.readiness import LIFECYCLE, Expectation, open_probe
from vel_gripper_common.graph import REPLY_RESEND_S
from vel_gripper_common.spin import spun_node

pytestmark = pytest.mark.node

#: Discovery plus a resend or two, well inside the launcher's 30 s readiness timeout.
READY_WITHIN_S = 10.0


def test_a_lost_get_state_reply_is_asked_again(context):
    lost = Future()  # never done while the probe waits: the first reply never goes out
    requests: list[float] = []

    async def get_state(_request, response):
        requests.append(time.monotonic())
        if len(requests) == 1:
            await lost  # as when Fast DDS drops a reply to a client it has not matched yet
        response.current_state.label = "active"
        return response

    wanted = [Expectation(LIFECYCLE, "/lossy_lifecycle", "active")]
    # The probe outlives the server (the first context entered is the last left), so the
    # held reply never goes to a vanished client.
    with (
        open_probe(int(os.environ["ROS_DOMAIN_ID"])) as probe,
        spun_node("lossy_lifecycle", context=context) as server,
    ):
        # Reentrant: the held first call must not keep the next one waiting.
        server.create_service(
            GetState,
            "lossy_lifecycle/get_state",
            get_state,
            callback_group=ReentrantCallbackGroup(),
        )
        deadline = time.monotonic() + READY_WITHIN_S
        while probe.missing(wanted, os.getpid()) and time.monotonic() < deadline:
            probe.wait(0.05)
        left = probe.missing(wanted, os.getpid())
        lost.set_result(None)
    assert left == [], f"still missing after {READY_WITHIN_S} s: {left}"
    assert len(requests) >= 2
    # Asked again after a wait, not at every poll (the server sees the first late).
    assert requests[1] - requests[0] > REPLY_RESEND_S / 2
