"""The pictures: timeline, pose and grasp charts from synthetic runs (no ROS processes)."""

from __future__ import annotations

import math

import matplotlib.image as mpimg
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker

from vel_gripper_bringup import plots
from vel_gripper_bringup.recorder import Sample
from vel_gripper_bringup.state import DiagnosticEntry, DriverStatus, GripperState

PHYSICS = "/vel_gripper/sim: physics"


def _samples(n: int = 60) -> list[Sample]:
    return [
        Sample(0.05 * i, min(60.0, 2.0 * i), 60.0, 0.01 * i, 0.01 * i, 0.2 * max(0, i - 30), 0.0)
        for i in range(n)
    ]


def _markers() -> list[Marker]:
    palm = Marker(ns="palm", type=Marker.CUBE)
    palm.scale.x, palm.scale.y = 0.062, 0.002
    seg = Marker(ns="left_finger", type=Marker.CUBE)
    seg.pose.position.x, seg.pose.position.y, seg.pose.orientation.w = -0.03, -0.02, 1.0
    seg.scale.x, seg.scale.y = 0.01, 0.02
    obj = Marker(ns="object", type=Marker.CYLINDER)
    obj.pose.position.y = -0.05
    obj.scale.x = 0.03
    point = Marker(ns="contacts", type=Marker.SPHERE)
    point.pose.position.x, point.pose.position.y = -0.015, -0.05
    arrow = Marker(ns="contacts", type=Marker.ARROW)
    arrow.points = [Point(x=-0.015, y=-0.05), Point(x=-0.005, y=-0.05)]
    return [Marker(action=Marker.DELETEALL), palm, seg, obj, point, arrow]


def _written(path) -> tuple[int, int]:
    image = mpimg.imread(path)
    assert image.std() > 0.01  # not a blank canvas
    return image.shape[0], image.shape[1]


def test_the_timeline_has_setpoint_and_contact_force_and_labels_on_two_rows(tmp_path, monkeypatch):
    rows = []
    real = plots._spans

    def spy(top, others, events, end_s):
        real(top, others, events, end_s)
        rows.extend(t.get_position()[1] for t in top.texts)

    monkeypatch.setattr(plots, "_spans", spy)
    events = [(0.0, "power grasp, full mode"), (0.5, "support removed"), (1.0, "pinch, tip mode")]
    plots.chart_timeline(_samples(), events, "demo", tmp_path / "timeline.png")
    assert _written(tmp_path / "timeline.png")[1] > 1000
    # Neighbouring labels alternate rows, so a short step's label cannot run into the next.
    assert len(rows) == 3 and rows[0] != rows[1] and rows[0] == rows[2]


def test_the_pose_draws_palm_contacts_and_arrows_with_the_caption(tmp_path):
    caption = plots.lock_caption(60.0, 3, 7)
    assert caption == "60.0 kPa, 3 free, 7 locked folds"
    assert plots.lock_caption(40.0, 10, 0) == "40.0 kPa, 10 free, 0 locked folds (full mode)"
    assert plots.lock_caption(None, None, None) == "- kPa, lock -"
    fig_path = tmp_path / "pose.png"
    plots.chart_pose(_markers(), "pinch", caption, fig_path)
    _written(fig_path)


def test_the_grasp_chart_puts_the_pose_beside_pressure_and_force(tmp_path):
    path = tmp_path / "grasp.png"
    plots.chart_grasp(_markers(), _samples(), "grasp block_202g", "40.0 kPa, full mode", path)
    height, width = _written(path)
    assert width > 1.5 * height  # two panels side by side


def test_a_sample_takes_the_setpoint_and_the_contact_forces_when_reported():
    status = DriverStatus("full", 10, 0, 50.0, 48.0, True, False, False, (), 1.0)
    physics = DiagnosticEntry(0, "running", {"finger_contact_force_n": "0.800"})
    state = GripperState(
        pressure_kpa=48.0,
        joint_names=["left_fold_1", "right_fold_1"],
        joint_positions_rad=[0.3, 0.31],
        status=status,
        wrench=(3.0, 4.0, 0.0),
        diagnostics={PHYSICS: physics},
    )
    s = Sample.of(2.0, state)
    assert s is not None
    assert (s.setpoint_kpa, s.object_force_n, s.finger_force_n) == (50.0, 5.0, 0.8)
    assert math.isclose(s.left_rad, 0.3) and Sample.of(2.0, GripperState()) is None


def test_the_caption_of_a_state_takes_the_lock_from_the_driver_status():
    """One caption for the demo's pose picture and the CLI's grasp picture."""
    assert plots.caption_of(GripperState()) == "- kPa, lock -"
    status = DriverStatus("tip", 6, 4, 60.0, 59.4, True, True, False, (), 1.0)
    state = GripperState(pressure_kpa=59.4, mode="tip", status=status)
    # An effective length is not called tip mode (the mode topic says "tip" for any lock).
    assert plots.caption_of(state) == "59.4 kPa, 6 free, 4 locked folds"
