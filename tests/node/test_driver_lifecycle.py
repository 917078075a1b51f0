"""The managed driver in-process: a transition that raises (its error path)."""

import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from driver_helpers import Harness
from rclpy.lifecycle import TransitionCallbackReturn

pytestmark = pytest.mark.node

ERROR = DiagnosticStatus.ERROR[0]


@pytest.fixture
def h():
    harness = Harness(autostart=False)
    yield harness
    harness.close()


def test_a_transition_that_raises_leaves_the_gripper_vented_closed_and_reported(h):
    assert h.node.lifecycle_state == "unconfigured" and h.node.backend is None
    assert h.node.trigger_configure() is TransitionCallbackReturn.SUCCESS
    assert h.node.trigger_activate() is TransitionCallbackReturn.SUCCESS
    assert h.set_pressure(60.0, settle_timeout_s=3.0).success
    device = h.device
    assert device.true_pressure_kpa() > 50.0

    def broken() -> None:
        raise RuntimeError("deactivate broke")

    h.node._deactivate = broken  # an unexpected bug inside a transition
    assert h.node.trigger_deactivate() is TransitionCallbackReturn.ERROR
    # on_error: vented, closed, unconfigured, and the reason on /diagnostics.
    assert h.node.lifecycle_state == "unconfigured" and h.node.backend is None
    h.wait_for(lambda: device.true_pressure_kpa() < 3.0, "the closed device vented")
    status = h.wait_for(
        lambda: (s := h.diag_status(": lifecycle")) is not None and s.level[0] == ERROR and s,
        "lifecycle ERROR on /diagnostics",
    )
    assert "deactivate: internal error: RuntimeError" in status.message
    assert "deactivate broke" in status.message
    reply = h.set_pressure(40.0)
    assert not reply.success and "unconfigured" in reply.message
    assert h.get_param("pressure_kpa") == 0.0  # the setpoint in force: none
    # Recoverable: configure and activate again.
    del h.node._deactivate
    assert h.node.trigger_configure() is TransitionCallbackReturn.SUCCESS
    assert h.node.trigger_activate() is TransitionCallbackReturn.SUCCESS
    assert h.set_pressure(30.0).success
    h.wait_for(
        lambda: (s := h.diag_status(": lifecycle")) is not None and s.level[0] == 0,
        "lifecycle OK once active again",
    )
