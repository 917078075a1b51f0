"""The fingers pressing on each other: measured, reported on /diagnostics and as a message.

In the default scene (60 mm opening, no object) a full finger curls into the other one
long before 130 kPa; its tip angle is then the contact's, not the model's free bend
(measured: 47.6 deg at 60 kPa, where the model says 80.1 deg).
"""

import math

import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from visualization_msgs.msg import Marker

from vel_gripper_model import FingerModel
from vel_gripper_sim import messages
from vel_gripper_sim.diagnostics import physics_status
from vel_gripper_sim.markers import (
    ARROW_M_PER_N,
    ARROW_MAX_M,
    CONTACT_NAMESPACE,
    FINGER_CONTACT_NAMESPACE,
    PALM_NAMESPACE,
    world_markers,
)
from vel_gripper_sim.objects import PRESETS
from vel_gripper_sim.session import Pacing, SimSession
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()
SETTLE_S = 2.0


@pytest.fixture(scope="module")
def free_scene():
    """The default scene at 20 kPa (apart) and at 60 kPa (pressing), one session each."""
    out = {}
    for kpa in (20.0, 60.0):
        s = SimSession(MODEL, SceneConfig(), Pacing(1.0))
        s.world.set_pressure(kpa * 1e3)
        s.world.step(SETTLE_S)
        out[kpa] = s
    return out


def test_apart_at_low_pressure_the_finger_bends_as_the_model_says(free_scene):
    st = free_scene[20.0].state()
    assert st.finger_contacts == [] and st.finger_contact_force_n == 0.0
    assert st.fingers[0].bend_angle_rad == pytest.approx(MODEL.angle(20e3), rel=0.02)


def test_pressing_fingers_are_measured_and_hold_the_tip_angle_below_the_free_bend(free_scene):
    st = free_scene[60.0].state()
    assert st.finger_contacts, "the tips should touch at 60 kPa"
    assert st.finger_contact_force_n > 0.1
    assert st.fingers[0].bend_angle_rad < 0.8 * MODEL.angle(60e3)
    c = st.finger_contacts[0]
    assert abs(c.point_m[0]) < 2e-3  # on the mid-plane, by symmetry
    assert math.hypot(*c.normal) == pytest.approx(1.0)
    assert c.normal[0] > 0.0  # from the left finger toward the right one


def test_diagnostics_say_so_and_give_the_force(free_scene):
    pressing = physics_status("sim: physics", free_scene[60.0], 1.0, "none")
    v = {kv.key: kv.value for kv in pressing.values}
    assert pressing.level == DiagnosticStatus.OK
    assert "the fingers press on each other" in pressing.message
    assert float(v["finger_contact_force_n"]) > 0.1 and int(v["finger_contacts"]) >= 1
    apart = physics_status("sim: physics", free_scene[20.0], 1.0, "none")
    assert apart.message == "running"
    assert {kv.key: kv.value for kv in apart.values}["finger_contact_force_n"] == "0.000"


def test_the_finger_contact_message_is_the_left_fingers_force_on_the_right(free_scene):
    st = free_scene[60.0].state()
    msg = messages.finger_contact(st, Time(sec=1), "palm")
    f = msg.wrench.force
    assert math.hypot(f.x, f.y) == pytest.approx(st.finger_contact_force_n)
    assert f.x > 0.0 and msg.header.frame_id == "palm"
    zero = messages.finger_contact(free_scene[20.0].state(), Time(sec=1), "palm").wrench
    assert (zero.force.x, zero.force.y, zero.torque.z) == (0.0, 0.0, 0.0)


def test_markers_show_the_palm_and_each_contact_with_its_force_arrow(free_scene):
    """The finger-to-finger contact here; the object's contacts below."""
    st = free_scene[60.0].state()
    out = world_markers(free_scene[60.0].world, Time(sec=1), "palm", st).markers
    assert out[0].action == Marker.DELETEALL  # a contact gone since does not linger
    assert [m.ns for m in out].count(PALM_NAMESPACE) == 1
    arrows = [m for m in out if m.ns == FINGER_CONTACT_NAMESPACE and m.type == Marker.ARROW]
    assert len(arrows) == len(st.finger_contacts) >= 1
    start, end = arrows[0].points
    assert end.x > start.x  # the left finger pushes the right one toward +x
    length = math.hypot(end.x - start.x, end.y - start.y)
    assert length == pytest.approx(min(ARROW_MAX_M, ARROW_M_PER_N * st.finger_contact_force_n))


def test_object_contact_arrows_push_into_the_object():
    s = SimSession(MODEL, SceneConfig(obj=PRESETS["block_202g"]), Pacing(1.0))
    s.world.set_pressure(40e3)
    s.world.step(SETTLE_S)
    st = s.state()
    assert st.contacts and st.object_pose is not None
    out = world_markers(s.world, Time(sec=1), "palm", st).markers
    arrows = [m for m in out if m.ns == CONTACT_NAMESPACE and m.type == Marker.ARROW]
    assert len(arrows) == len(st.contacts)
    cx, cy = st.object_pose[:2]
    for a in arrows:
        start, end = a.points
        # Along the push, toward the object's centre.
        assert (end.x - start.x) * (cx - start.x) + (end.y - start.y) * (cy - start.y) > 0.0
