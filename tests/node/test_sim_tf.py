"""The sim node's /tf: world -> palm and palm -> object, with the sim's own pose.

A separate subscriber with tf2_ros's QoS (reliable, volatile, depth 100) reads /tf as
robot_state_publisher's peers and RViz do; the object frame must carry the pose that the
sim's ``object_pose`` topic reports for the same stamp, and the palm the placement.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
import types

import pytest
import rclpy
from geometry_msgs.msg import PoseStamped
from harness import wait_until
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy, qos_profile_sensor_data
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from vel_gripper_common import names, qos
from vel_gripper_common.spin import SpinThread
from vel_gripper_sim import node as sim_node
from vel_gripper_sim.frames import palm_rotation
from vel_gripper_sim.node import MAX_CATCH_UP_TICKS, SimNode, SimStartupError

pytestmark = pytest.mark.node

READY_TIMEOUT_S = 10.0
NS = "/left_hand/vel_gripper"
PREFIX = "left_hand_"
PALM_XYZ = [0.1, -0.2, 0.5]
YAW = 0.3


def _stamp(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def test_tf_carries_world_to_palm_and_the_object_frame_with_the_sims_pose(context):  # noqa: PLR0915
    node = SimNode(
        context=context,
        namespace=NS,
        parameter_overrides=[
            Parameter("object", value="block_202g"),
            Parameter("real_time_factor", value=5.0),
            Parameter("frame_prefix", value=PREFIX),
            Parameter("palm_xyz_m", value=PALM_XYZ),
            Parameter("palm_yaw_rad", value=YAW),
        ],
    )
    probe = rclpy.create_node("tf_probe", namespace=NS, context=context)
    lock = threading.Lock()
    tf: list[TFMessage] = []
    poses: dict[int, PoseStamped] = {}

    def on_tf(msg: TFMessage) -> None:
        with lock:
            tf.append(msg)

    def on_pose(msg: PoseStamped) -> None:
        with lock:
            poses[_stamp(msg.header.stamp)] = msg

    probe.create_subscription(TFMessage, names.TF_TOPIC, on_tf, qos.TF)
    probe.create_subscription(PoseStamped, "object_pose", on_pose, qos_profile_sensor_data)
    spin = SpinThread(context)
    spin.add(node)
    spin.add(probe)
    try:
        # /tf is the global topic, whatever the namespace.
        infos = wait_until(
            lambda: probe.get_publishers_info_by_topic("/tf"), READY_TIMEOUT_S, "a /tf publisher"
        )
        assert qos.TF.depth == 100  # tf2_ros DynamicBroadcasterQoS
        # What the graph reports of the QoS (DDS does not carry the history depth).
        assert infos[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE
        assert infos[0].qos_profile.durability == DurabilityPolicy.VOLATILE
        # Release the block so it moves: the frame must follow the sim, not a constant.
        release = probe.create_client(Trigger, "release_object")
        assert release.wait_for_service(timeout_sec=READY_TIMEOUT_S)
        release.call_async(Trigger.Request())

        def matched():
            with lock:
                pairs = []
                for msg in tf:
                    by_child = {t.child_frame_id: t for t in msg.transforms}
                    obj = by_child.get(f"{PREFIX}object")
                    if obj is not None and _stamp(obj.header.stamp) in poses:
                        pairs.append((msg, poses[_stamp(obj.header.stamp)]))
                return pairs if len(pairs) >= 20 else None

        pairs = wait_until(matched, 30.0, "/tf messages with the object frame and object_pose")
        heights = set()
        for msg, pose in pairs:
            by_child = {t.child_frame_id: t for t in msg.transforms}
            assert set(by_child) == {f"{PREFIX}palm", f"{PREFIX}object"}
            palm = by_child[f"{PREFIX}palm"]
            assert palm.header.frame_id == "world"
            tr, q = palm.transform.translation, palm.transform.rotation
            assert [tr.x, tr.y, tr.z] == PALM_XYZ
            assert (q.x, q.y, q.z, q.w) == pytest.approx(palm_rotation(YAW), abs=1e-12)
            obj = by_child[f"{PREFIX}object"]
            assert obj.header.frame_id == f"{PREFIX}palm" == pose.header.frame_id
            assert obj.header.stamp == palm.header.stamp == pose.header.stamp
            ot, oq = obj.transform.translation, obj.transform.rotation
            p, r = pose.pose.position, pose.pose.orientation
            assert (ot.x, ot.y, ot.z) == (p.x, p.y, 0.0)
            assert (oq.x, oq.y, oq.z, oq.w) == (r.x, r.y, r.z, r.w)
            assert math.isclose(oq.z**2 + oq.w**2, 1.0, rel_tol=1e-12)
            heights.add(round(ot.y, 6))
        assert len(heights) > 1, "the object frame never moved after the release"
        assert node.session.world.object_body is not None
    finally:
        spin.close()


def test_no_object_no_object_frame(context):
    node = SimNode(context=context, parameter_overrides=[Parameter("real_time_factor", value=5.0)])
    probe = rclpy.create_node("tf_probe", namespace=names.DEFAULT_NAMESPACE, context=context)
    tf: list[TFMessage] = []
    probe.create_subscription(TFMessage, names.TF_TOPIC, tf.append, qos.TF)
    spin = SpinThread(context)
    spin.add(node)
    spin.add(probe)
    try:
        wait_until(lambda: len(tf) >= 5, READY_TIMEOUT_S, "/tf")
        for msg in list(tf):
            assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == [
                ("world", "palm")
            ]
    finally:
        spin.close()


@pytest.mark.parametrize(
    ("name", "value", "reason"),
    [
        ("palm_xyz_m", [0.0, 1.0], "palm_xyz_m"),
        ("frame_prefix", "a b", "frame prefix"),
        ("world_frame", "palm", "must differ"),
        ("clock_topic", "a b", "clock_topic"),
    ],
)
def test_bad_frame_parameters_refuse_to_start(context, name, value, reason):
    with pytest.raises(SimStartupError, match=reason):
        SimNode(context=context, parameter_overrides=[Parameter(name, value=value)])


def test_a_late_tick_publishes_the_periods_it_missed_and_counts_a_stall(
    context, fake_clock, monkeypatch
):
    """A loaded machine delays the tick (with an rcl timer joint_states at 500 Hz fell to
    88 %): a late tick steps and publishes each missed period at its own sim time, up to
    MAX_CATCH_UP_TICKS; the rest are dropped and counted, not replayed."""
    node = SimNode(context=context, parameter_overrides=[Parameter("publish_rate_hz", value=500.0)])
    node.stop_ticking()  # ticks by hand, each at a chosen lateness
    # What the real loop dropped before it stopped is the machine's load, not this test's:
    # under load 5-13 it had dropped 130 ticks by now, and the count below failed.
    node._dropped_ticks = 0
    # The node's clock moves only by hand: on the wall clock a loaded machine added a
    # missed period of its own (6 ticks where 4 were due, in a fresh-clone run).
    fake_clock.t = time.monotonic()  # from now: the loop may have anchored the sim to it
    monkeypatch.setattr(sim_node, "time", types.SimpleNamespace(monotonic=fake_clock))
    node._next_tick_wall_s = None  # the stopped loop's deadline is not this clock's
    sim_times: list[float] = []
    tick_once = node._tick_once

    def recorded(wall_s: float) -> None:
        tick_once(wall_s)
        sim_times.append(node.session.sim_time_s)

    node._tick_once = recorded
    period = node._timer_period_s
    node._on_tick()  # anchors the sim clock to the wall: one tick, none missed
    assert len(sim_times) == 1
    fake_clock.advance(10 * period)  # wall time for the sim to be due
    node._next_tick_wall_s = fake_clock() - 2.5 * period  # the timer missed 2 periods
    node._on_tick()
    assert len(sim_times) == 1 + 3
    assert all(b > a for a, b in itertools.pairwise(sim_times[1:])), sim_times
    node._next_tick_wall_s = fake_clock() - 20.5 * period  # a stall: 21 periods due
    node._on_tick()
    assert len(sim_times) == 1 + 3 + MAX_CATCH_UP_TICKS
    assert node._dropped_ticks == 21 - MAX_CATCH_UP_TICKS
    node.destroy_node()
