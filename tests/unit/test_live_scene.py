"""The live view's pure core against the sim's own world: markers in, the page's frame out."""

from __future__ import annotations

import json
import math

import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from sensor_msgs.msg import JointState

from vel_gripper_common import names
from vel_gripper_live import inputs
from vel_gripper_live.scene import LiveScene, advance_boxes, hinges
from vel_gripper_model import FingerModel
from vel_gripper_sim import messages
from vel_gripper_sim.markers import world_markers
from vel_gripper_sim.objects import parse_object_spec
from vel_gripper_sim.world import GripperWorld, SceneConfig

MODEL = FingerModel()
N = MODEL.geometry.n_folds
SETTLE_TIMEOUT_S = 5.0
DWELL_S = 0.05
#: Between two marker arrays the fingers are drawn from the joints: against the sim's
#: own segments, settled (m, rad). Measured 2026-12-25: under 1e-9 m for one segment a fold.
FK_TOLERANCE_M = 1e-4
FK_TOLERANCE_RAD = 1e-4


def settle(world: GripperWorld, mode: str, pressure_pa: float) -> None:
    world.set_mode(mode)
    world.set_pressure(pressure_pa)
    assert world.settle(SETTLE_TIMEOUT_S), "the sim did not settle"
    world.step(DWELL_S)


def joints(world: GripperWorld, stamp: Time) -> JointState:
    return messages.joint_state(world.state(), names.joint_names(N), stamp)


def feed(scene: LiveScene, world: GripperWorld, sec: int, now_s: float) -> None:
    """One sim tick as the node hears it: joint states and markers of the same stamp."""
    stamp = Time(sec=sec)
    js = joints(world, stamp)
    folds = inputs.folds_of(js)
    assert folds is not None
    scene.on_joints(inputs.stamp_ns(stamp), folds, now_s)
    scene.on_markers(inputs.marker_scene(world_markers(world, stamp, "palm", world.state())), now_s)


def worst_box_error(scene: LiveScene, world: GripperWorld) -> tuple[float, float]:
    drawn = scene.finger_boxes()
    truth = world.segment_boxes()
    xyz = angle = 0.0
    for f, i, cx, cy, a, _length in truth:
        box = drawn[f][i]
        xyz = max(xyz, math.dist((cx, cy), box[:2]))
        angle = max(angle, abs(a - box[2]))
    return xyz, angle


def test_the_markers_say_palm_segments_object_and_contacts():
    world = GripperWorld(MODEL, SceneConfig(obj=parse_object_spec("block_202g")))
    settle(world, "full", 90e3)
    st = world.state()
    m = inputs.marker_scene(world_markers(world, Time(sec=2), "palm", st))
    assert m.stamp_ns == 2_000_000_000
    assert m.palm_m is not None
    assert [len(b) for b in m.boxes] == [N, N]
    assert m.obj is not None and m.obj.kind == "box"
    assert m.obj.size_m == pytest.approx((0.05, 0.06))
    assert len(st.contacts) > 0, "the block is held: the scene must have contacts"
    object_contacts = [c for c in m.contacts if not c.between_fingers]
    assert len(object_contacts) == len(st.contacts)
    for c, truth in zip(object_contacts, st.contacts, strict=True):
        assert c.point_m == pytest.approx(truth.point_m)
        assert c.arrow_tip_m != c.point_m  # an arrow with a length: the force


def test_between_markers_the_fingers_follow_the_joints():
    world = GripperWorld(MODEL, SceneConfig())
    scene = LiveScene()
    settle(world, "full", 20e3)
    feed(scene, world, 1, 0.0)
    assert worst_box_error(scene, world) < (1e-9, 1e-9)
    settle(world, "full", 90e3)
    # New joint states only (the markers come at a tenth of their rate).
    folds = inputs.folds_of(joints(world, Time(sec=2)))
    assert folds is not None
    scene.on_joints(2_000_000_000, folds, 0.01)
    xyz, angle = worst_box_error(scene, world)
    assert xyz < FK_TOLERANCE_M, f"{xyz * 1e3:.4f} mm"
    assert angle < FK_TOLERANCE_RAD
    # And the markers' own boxes would be far off: the test can fail.
    stale_boxes = scene.markers.boxes if scene.markers else ([], [])
    tip_then = stale_boxes[0][-1]
    tip_now = world.segment_boxes()[N - 1]
    assert math.dist(tip_then[:2], tip_now[2:4]) > 5e-3


def test_advance_by_nothing_is_the_identity_and_keeps_each_hinge():
    world = GripperWorld(MODEL, SceneConfig())
    settle(world, "full", 50e3)
    m = inputs.marker_scene(world_markers(world, Time(sec=1), "palm"))
    folds = tuple(0.1 * i for i in range(N))
    same = advance_boxes(m.boxes[0], 1, folds, folds)
    assert [v for b in same for v in b] == pytest.approx([v for b in m.boxes[0] for v in b])
    bent = advance_boxes(m.boxes[0], 1, folds, tuple(a + 0.2 for a in folds))
    assert hinges(bent, 1)[0] == pytest.approx(hinges(m.boxes[0], 1)[0])  # the mount stays
    assert bent[-1][2] == pytest.approx(m.boxes[0][-1][2] + 0.2 * N)
    # Counts that do not fit leave the boxes as they are.
    assert advance_boxes(m.boxes[0], 1, (0.0,) * 4, (1.0,) * 4) == m.boxes[0]


def test_an_outline_object_moves_with_its_pose():
    spec = (
        "{shape: polygon, mass_kg: 0.1, vertices_m: [[-0.01, -0.01], [0.015, -0.01], [0.0, 0.02]]}"
    )
    world = GripperWorld(MODEL, SceneConfig(obj=parse_object_spec(spec)))
    scene = LiveScene()
    st = world.state()
    assert st.object_pose is not None
    stamp = Time(sec=1)
    scene.on_object_pose(inputs.stamp_ns(stamp), st.object_pose, 0.0)
    scene.on_markers(inputs.marker_scene(world_markers(world, stamp, "palm", st)), 0.0)
    frame = scene.frame(0.0)
    obj = frame["object"]
    assert obj["kind"] == "outline"
    first = world.object_outline()[0][0]
    x, y, a = obj["x"], obj["y"], obj["angle"]
    px, py = obj["outline"][0][0]
    drawn = (x + math.cos(a) * px - math.sin(a) * py, y + math.sin(a) * px + math.cos(a) * py)
    assert drawn == pytest.approx(first, abs=1e-4)
    scene.on_object_pose(2, (x + 0.01, y, a), 0.0)  # moved 10 mm: the outline goes along
    assert scene.frame(0.0)["object"]["x"] == pytest.approx(x + 0.01)


def test_the_frame_marks_locked_folds_faults_and_staleness():
    world = GripperWorld(MODEL, SceneConfig())
    scene = LiveScene(stale_after_s=1.0)
    assert scene.frame(0.0)["stale"]  # nothing heard yet
    feed(scene, world, 1, 10.0)
    d = scene.driver
    d.mode, d.locked_folds, d.free_folds, d.tendon_engaged = "tip", N - 3, 3, True
    d.faults = ("overpressure",)
    scene.on_diagnostic("driver: regulator", DiagnosticStatus.ERROR[0], "no reading")
    scene.on_diagnostic("sim: physics", DiagnosticStatus.WARN[0], "slow")
    frame = scene.frame(10.5)
    assert not frame["stale"]
    locked = [seg[5] for seg in frame["fingers"][0]]
    assert locked == [True] * (N - 3) + [False] * 3
    assert frame["faults"] == ["driver: regulator", "overpressure"]
    assert frame["warnings"] == ["driver: regulator: no reading", "sim: physics: slow"]
    scene.on_diagnostic("driver: regulator", DiagnosticStatus.OK[0], "")
    assert scene.frame(10.5)["faults"] == ["overpressure"]
    assert scene.frame(11.01)["stale"]  # over a second without joint states
    json.dumps(frame)  # the page's wire format


@pytest.mark.parametrize(
    "names_, positions",
    [
        (["left_fold_1", "right_fold_1"], [0.1, 0.2]),
        (["left_fold_2", "right_fold_1"], [0.1, 0.2]),  # a gap: not the gripper's
        (["elbow"], [1.0]),
    ],
)
def test_joint_states_of_another_shape(names_, positions):
    js = JointState(name=names_, position=positions)
    folds = inputs.folds_of(js)
    if names_[0] == "left_fold_1":
        assert folds == ((0.1,), (0.2,))
    else:
        assert folds is None


def test_fingers_pressing_on_each_other_are_a_contact_of_their_own():
    """The default scene (60 mm, no object) at 60 kPa: the tips touch (the sim's own test
    measures it); the frame carries that contact, flagged, with its arrow."""
    world = GripperWorld(MODEL, SceneConfig())
    scene = LiveScene()
    world.set_pressure(60e3)
    world.step(2.0)
    assert world.state().finger_contacts, "the tips should touch at 60 kPa"
    feed(scene, world, 1, 0.0)
    contacts = scene.frame(0.0)["contacts"]
    between = [c for c in contacts if c[4]]
    assert between and not [c for c in contacts if not c[4]]
    x, _y, tip_x, _tip_y, _ = between[0]
    assert abs(x) < 2e-3  # on the mid-plane
    assert tip_x > x  # the left finger's push on the right one


def test_the_readme_names_every_parameter_with_its_default():
    from pathlib import Path  # noqa: PLC0415

    from vel_gripper_live.node import DEFAULTS  # noqa: PLC0415

    readme = Path(__file__).resolve().parents[2] / "src" / "vel_gripper_live" / "README.md"
    rows = {}
    for line in readme.read_text().splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 3 and cells[0].startswith("`") and cells[0].endswith("`"):
            rows[cells[0].strip("`")] = cells[1].strip("`")
    assert set(rows) >= set(DEFAULTS), sorted(set(DEFAULTS) - set(rows))
    for name, default in DEFAULTS.items():
        assert rows[name] == (str(default) if default != "" else '""'), name


def test_the_foxglove_3d_scene_has_every_segment_the_object_and_the_contacts():
    from vel_gripper_live.foxglove_scene import primitives, scene_update  # noqa: PLC0415

    world = GripperWorld(MODEL, SceneConfig(obj=parse_object_spec("block_202g")))
    settle(world, "full", 90e3)
    scene = LiveScene()
    feed(scene, world, 1, 0.0)
    frame = scene.frame(0.0)
    assert scene.markers is not None and scene.markers.frame_id == "palm"
    parts = primitives(frame)
    assert set(parts) == {"fingers", "palm", "object", "contacts"}
    assert len(parts["fingers"]["cubes"]) == 2 * N
    assert len(parts["palm"]["cubes"]) == len(parts["object"]["cubes"]) == 1
    n_contacts = len(frame["contacts"])
    assert n_contacts >= 2
    assert len(parts["contacts"]["spheres"]) == len(parts["contacts"]["arrows"]) == n_contacts
    # It encodes (protobuf), and grows with what it holds.
    full = scene_update(frame, "palm", 1_000_000_000).encode()
    bare = scene_update({**frame, "contacts": [], "object": None}, "palm", 0).encode()
    assert len(full) > len(bare) > 100
