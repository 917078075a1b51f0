"""The URDF of vel_gripper_description against the sim that it describes.

The URDF is parsed by a real parser (yourdfpy, from PyPI), driven by the joint states the
sim publishes (``WorldState`` fold angles under ``names.joint_names``, as the node sends
them), and its forward kinematics compared with the sim's own pymunk bodies: every
segment's origin (its fold's pivot) and heading, and the fingertip.

The bodies are compared at rest: pymunk's pivots are soft constraints, so while the chain
moves each body drifts off its parent's anchor (up to 0.25 mm measured right after a
pressure step, :func:`pivot_separation_m`) and the drift decays over about a second. Once
the sim has settled and dwelt :data:`DWELL_S`, the pivots are closed and the FK agrees to
well within 0.1 mm (the figure is in the README).
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import asdict, replace

import numpy as np
import pytest
import yaml
import yourdfpy
from sim_pivots import pivot_separation_m

from vel_gripper_common import layout, names
from vel_gripper_description import (
    description_params,
    fold_angle_limits,
    load_model,
    render_urdf,
)
from vel_gripper_description.__main__ import main as urdf_main
from vel_gripper_model import FingerGeometry, FingerModel
from vel_gripper_model.calibration import CalibrationResult, save_calibration
from vel_gripper_model.material import NINJAFLEX
from vel_gripper_sim.objects import parse_object_spec
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()
N = MODEL.geometry.n_folds
#: The issue's bound on URDF forward kinematics against the sim's segment poses (m).
FK_TOLERANCE_M = 1e-4
#: Sim time stepped after settling, so pymunk's pivot correction closes the drift (s).
DWELL_S = 2.0
SETTLE_TIMEOUT_S = 10.0
#: (label, mode, pressure Pa): straight, full-mode bends and tip-mode bends.
STATES = (
    ("zero", "full", 0.0),
    ("full 30 kPa", "full", 30e3),
    ("full 80 kPa", "full", 80e3),
    ("full 130 kPa", "full", 130e3),
    ("tip 130 kPa", "tip", 130e3),
    ("tip 60 kPa", "tip", 60e3),
)
#: Worst FK error per scene, for the summary test and the README figure.
MEASURED: dict[str, float] = {}


def load(text: str) -> yourdfpy.URDF:
    return yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)


def joint_config(world: GripperWorld) -> dict[str, float]:
    """What the sim node puts in joint_states: names.joint_names, both fingers' folds."""
    st = world.state(with_contacts=False)
    positions = [float(x) for f in st.fingers for x in f.fold_angle_rad]
    return dict(zip(names.joint_names(world.dims.n_folds), positions, strict=True))


def settle(world: GripperWorld, mode: str, pressure_pa: float) -> None:
    world.set_mode(mode)
    world.set_pressure(pressure_pa)
    assert world.settle(SETTLE_TIMEOUT_S), "the sim did not settle"
    world.step(DWELL_S)


def fk_errors(robot: yourdfpy.URDF, world: GripperWorld, prefix: str = "") -> tuple[float, float]:
    """(position m, heading rad): worst FK error over every fold pivot and both tips."""
    robot.update_cfg(joint_config(world))
    k = world.resolution.segments_per_fold
    worst_xyz = worst_angle = 0.0
    palm = names.prefixed(prefix, names.PALM_FRAME)
    for finger_name, finger in zip(names.FINGERS, world.fingers, strict=True):
        poses = []
        for fold in range(1, world.dims.n_folds + 1):
            body = finger.bodies[(fold - 1) * k]  # k = 1: the segment on fold `fold`
            frame = names.prefixed(prefix, names.segment_frame(finger_name, fold))
            poses.append((frame, (body.position.x, body.position.y), body.angle))
        raw = np.array([[b.position.x, b.position.y, b.angle, 0, 0, 0] for b in finger.bodies])
        tip_frame = names.prefixed(prefix, names.tip_frame(finger_name))
        poses.append((tip_frame, finger.tip_xy(raw), finger.bodies[-1].angle))
        for frame, (x, y), angle in poses:
            t = robot.get_transform(frame, palm)
            worst_xyz = max(worst_xyz, float(np.linalg.norm(t[:3, 3] - (x, y, 0.0))))
            heading = math.atan2(t[1, 0], t[0, 0])
            turn = (heading - angle + math.pi) % (2 * math.pi) - math.pi
            worst_angle = max(worst_angle, abs(turn))
            # The plane stays the plane: z maps to z.
            assert t[2, 2] == pytest.approx(1.0, abs=1e-12), frame
    return worst_xyz, worst_angle


@pytest.fixture(scope="module")
def robot() -> yourdfpy.URDF:
    return load(render_urdf())


def test_the_urdf_has_the_palm_the_fold_joints_and_the_tips(robot):
    assert robot.base_link == "palm"
    revolute = [j.name for j in robot.robot.joints if j.type == "revolute"]
    assert revolute == [*robot.actuated_joint_names] == names.joint_names(N)
    lower, upper = fold_angle_limits(MODEL)
    assert upper == pytest.approx(float(MODEL.fold_angle(MODEL.domain.max_pressure_pa)))
    for name in revolute:
        joint = robot.joint_map[name]
        assert (joint.limit.lower, joint.limit.upper) == (lower, upper)
        assert joint.limit.effort > 0.0
        finger, _ = names.parse_joint_name(name)
        assert list(joint.axis) == [0.0, 0.0, 1.0 if finger == "left" else -1.0]
    links = set(robot.link_map)
    for finger in names.FINGERS:
        assert {names.tip_frame(finger), names.mount_frame(finger)} <= links
        assert {names.segment_frame(finger, i) for i in range(1, N + 1)} <= links


def test_the_boxes_are_sized_from_the_geometry(robot):
    g = MODEL.geometry
    for finger in names.FINGERS:
        sizes = [
            tuple(robot.link_map[names.segment_frame(finger, i)].visuals[0].geometry.box.size)
            for i in range(1, N + 1)
        ]
        assert sizes[:-1] == [pytest.approx((g.fold_pitch, g.H_1, g.b))] * (N - 1)
        assert sizes[-1] == pytest.approx((g.tip_length, g.H_1, g.b))
        mount = robot.link_map[names.mount_frame(finger)]
        assert tuple(mount.collisions[0].geometry.box.size) == pytest.approx(
            (g.base_length, g.H_1, g.b)
        )
    palm = robot.link_map["palm"].visuals[0].geometry.box.size
    assert tuple(palm) == pytest.approx((layout.DEFAULT_OPENING_M, 2 * layout.PALM_RADIUS_M, g.b))


@pytest.mark.parametrize("scene", [None, "block_202g"], ids=["free", "block_202g"])
def test_forward_kinematics_matches_the_sims_segments_within_0_1_mm(robot, scene):
    obj = None if scene is None else parse_object_spec(scene)
    world = GripperWorld(MODEL, SceneConfig(obj=obj))
    assert world.resolution.segments_per_fold == 1
    lower, upper = fold_angle_limits(MODEL)
    worst = 0.0
    for label, mode, pressure in STATES:
        if pressure:
            settle(world, mode, pressure)
        config = joint_config(world)
        assert all(lower <= q <= upper for q in config.values()), label
        xyz, angle = fk_errors(robot, world)
        assert xyz < FK_TOLERANCE_M, f"{label}: {xyz * 1e3:.4f} mm"
        assert angle < 1e-9, f"{label}: heading off by {angle:.3g} rad"
        worst = max(worst, xyz)
    bend = sum(joint_config(world).values())
    assert bend > 0.5  # the last state is really bent
    MEASURED[scene or "free"] = worst


def test_the_residual_in_motion_is_the_sims_own_pivot_drift(robot):
    """Right after a step the bodies are off their own pivots; the FK error is that drift
    carried along the chain, not a difference of the description."""
    world = GripperWorld(MODEL, SceneConfig())
    world.set_pressure(60e3)
    world.step(0.15)
    xyz, angle = fk_errors(robot, world)
    drift = pivot_separation_m(world)
    assert angle < 1e-9
    assert xyz <= N * drift + 1e-9


def test_two_segments_per_fold_bend_one_fold_at_one_pivot():
    """Round objects under the resolution rule's radius get k > 1 sub-segments per fold;
    the URDF bends each fold at its one pivot, so only the tips are comparable: measured
    0.22 mm on the 40 mm cylinder at 80 kPa."""
    world = GripperWorld(MODEL, SceneConfig(obj=parse_object_spec("cylinder_40mm")))
    assert world.resolution.segments_per_fold == 2
    robot = load(render_urdf())
    settle(world, "full", 80e3)
    robot.update_cfg(joint_config(world))
    for finger_name, finger in zip(names.FINGERS, world.fingers, strict=True):
        raw = np.array([[b.position.x, b.position.y, b.angle, 0, 0, 0] for b in finger.bodies])
        t = robot.get_transform(names.tip_frame(finger_name), "palm")
        assert math.dist(t[:2, 3], finger.tip_xy(raw)) < 0.5e-3


def test_a_prefix_renames_every_link_and_no_joint():
    robot = load(render_urdf(description_params(prefix="left_hand_")))
    assert robot.base_link == "left_hand_palm"
    assert all(name.startswith("left_hand_") for name in robot.link_map)
    assert list(robot.actuated_joint_names) == names.joint_names(N)
    world = GripperWorld(MODEL, SceneConfig())
    settle(world, "full", 100e3)
    assert fk_errors(robot, world, prefix="left_hand_")[0] < FK_TOLERANCE_M


def test_a_calibrated_geometry_and_opening_regenerate_the_urdf(tmp_path):
    geometry = replace(FingerGeometry(), n_folds=6, a=7.0e-3, l_c=5.0e-3)
    path = tmp_path / "finger.yaml"
    path.write_text(yaml.safe_dump({k: v for k, v in asdict(geometry).items() if k != "b"}))
    model = load_model(path)
    assert model.geometry == geometry
    opening = 0.07
    robot = load(render_urdf(description_params(model, opening)))
    assert list(robot.actuated_joint_names) == names.joint_names(6)
    world = GripperWorld(model, SceneConfig(opening_m=opening))
    settle(world, "full", 90e3)
    assert sum(joint_config(world).values()) > 0.3
    assert fk_errors(robot, world)[0] < FK_TOLERANCE_M


def test_geometry_files_calibrations_json_and_bad_ones(tmp_path):
    geometry = replace(FingerGeometry(), n_folds=8, alpha=1.6)
    calib = tmp_path / "calibration.yaml"
    save_calibration(CalibrationResult(geometry, NINJAFLEX, {"alpha": 1.6}, 1.0, 0.5, 10), calib)
    assert load_model(calib).geometry == geometry
    js = tmp_path / "g.json"
    js.write_text(json.dumps({"geometry": {"n_folds": 4}}))
    assert load_model(js).geometry.n_folds == 4
    bad = tmp_path / "bad.yaml"
    bad.write_text("n_folds: 4\npitch: 0.01\n")
    with pytest.raises(ValueError, match="unknown FingerGeometry fields \\['pitch'\\]"):
        load_model(bad)
    bad.write_text("n_folds: 0\n")
    with pytest.raises(ValueError, match="invalid geometry"):
        load_model(bad)
    with pytest.raises(ValueError, match="cannot read"):
        load_model(tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="opening_m"):
        description_params(opening_m=-1.0)
    with pytest.raises(ValueError, match="prefix"):
        description_params(prefix="a b")


def test_the_command_writes_the_urdf(tmp_path, capsys):
    out = tmp_path / "gripper.urdf"
    assert urdf_main(["-o", str(out), "--prefix", "r_", "--opening-m", "0.05"]) == 0
    robot = load(out.read_text())
    assert robot.base_link == "r_palm"
    left = robot.get_transform("r_left_mount", "r_palm")
    assert left[0, 3] == pytest.approx(-0.025)
    assert urdf_main(["--geometry", str(tmp_path / "nope.yaml")]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_measured_figure():
    """The worst FK error over the scenes above (printed for the README; -s shows it)."""
    if len(MEASURED) < 2:
        pytest.skip("the FK tests did not run in this session")
    worst = max(MEASURED.values())
    print(f"worst URDF FK error against the sim at rest: {worst * 1e3:.6f} mm {MEASURED}")
    assert worst < FK_TOLERANCE_M
