"""The demo's Recorder: one sampler thread whatever arrives, and holds judged in sim time."""

from __future__ import annotations

import threading

import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from harness import wait_until
from visualization_msgs.msg import Marker, MarkerArray

from vel_gripper_bringup.client import GripperState
from vel_gripper_bringup.recorder import SAMPLE_PERIOD_S, Recorder

pytestmark = pytest.mark.node


class FakeNode:
    def __init__(self) -> None:
        self.callbacks: dict[str, object] = {}

    def create_subscription(self, _type, topic, callback, _qos):
        self.callbacks[topic.rsplit("/", 1)[1]] = callback


class FakeClient:
    namespace = "/ns"

    def __init__(self) -> None:
        self.node = FakeNode()

    def snapshot(self) -> GripperState:
        return GripperState(
            pressure_kpa=10.0,
            joint_names=["left_fold_1", "right_fold_1"],
            joint_positions_rad=[0.1, 0.2],
        )


def _pose(sim_s: float, y: float) -> PoseStamped:
    msg = PoseStamped()
    msg.header.stamp = Time(sec=int(sim_s), nanosec=round((sim_s % 1) * 1e9))
    msg.pose.position.y = y
    return msg


def test_markers_never_start_another_sampler():
    client = FakeClient()
    before = threading.active_count()
    rec = Recorder(client)
    try:
        for _ in range(50):
            client.node.callbacks["markers"](MarkerArray(markers=[Marker()]))
        assert threading.active_count() == before + 1
        wait_until(lambda: len(rec.samples) >= 5, 5.0, "five samples")
        n, t = len(rec.samples), rec.samples[-1].t_s
        # One sampler: about one sample per period (50 samplers would give 50x).
        assert n <= 2.0 * t / SAMPLE_PERIOD_S + 2
        last = rec.samples[-1]
        assert (last.pressure_kpa, last.left_rad, last.right_rad) == (10.0, 0.1, 0.2)
        assert last.setpoint_kpa is None and last.object_force_n is None  # not yet reported
    finally:
        rec.stop()
    assert threading.active_count() == before


def test_stop_works_when_no_markers_ever_came():
    rec = Recorder(FakeClient())
    rec.stop()
    assert rec.markers == []


def test_pose_at_waits_for_the_sim_stamp_not_the_wall_clock():
    client = FakeClient()
    rec = Recorder(client)
    try:
        on_pose = client.node.callbacks["object_pose"]
        on_pose(_pose(1.0, 0.0))
        assert rec.pose_at(1.5, timeout_s=0.05) is None  # sim time has not reached 1.5 s
        threading.Timer(0.05, lambda: on_pose(_pose(1.6, -0.01))).start()
        assert rec.pose_at(1.5, timeout_s=5.0) == (0.0, -0.01)
    finally:
        rec.stop()


def test_no_reading_is_not_a_vented_reading():
    from vel_gripper_bringup.demo import vented  # noqa: PLC0415

    assert not vented(GripperState(pressure_kpa=None))  # `(p or 0.0) < 2` said vented
    assert vented(GripperState(pressure_kpa=0.0))
    assert not vented(GripperState(pressure_kpa=2.5))


def test_a_state_that_never_comes_is_a_timeout_not_a_missing_gripper():
    from vel_gripper_bringup.client import (  # noqa: PLC0415
        GripperClient,
        GripperTimeoutError,
        GripperUnavailableError,
    )

    with (
        GripperClient("/no_such_gripper", follow=frozenset()) as client,
        pytest.raises(GripperTimeoutError, match=r"a stuck valve not seen within 0\.1 s") as e,
    ):
        client.wait_for(lambda s: False, 0.1, "a stuck valve")
    assert isinstance(e.value, GripperUnavailableError)  # old handlers still catch it
    assert "vel-gripper launch" not in str(e.value)  # no start-up hint (D4)


def test_closing_a_client_shuts_its_context_down():
    """close() releases the context too: a context left up is torn down during the
    interpreter's exit instead (one CLI run exited with SIGSEGV after printing its result
    while close() skipped the shutdown)."""
    from vel_gripper_bringup.client import GripperClient  # noqa: PLC0415

    with GripperClient("/no_such_gripper", follow=frozenset()) as client:
        context = client.node.context
        assert context.ok()
    assert not context.ok()
    client.close()  # idempotent
