"""The scene's TF frames (vel_gripper_sim.frames) and the session that computes them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.frames import (
    FrameNames,
    PalmPlacement,
    palm_rotation,
    scene_transforms,
    yaw_quaternion,
)
from vel_gripper_sim.objects import parse_object_spec
from vel_gripper_sim.session import SimSession
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()


def rotation_matrix(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_the_palm_stands_upright_so_the_sims_gravity_points_down_the_world_z():
    r = rotation_matrix(palm_rotation(0.0))
    assert r @ (1, 0, 0) == pytest.approx((1, 0, 0))  # across the gripper: world x
    assert r @ (0, 1, 0) == pytest.approx((0, 0, 1))  # the plane's up: world up
    assert r @ (0, 0, 1) == pytest.approx((0, -1, 0))  # out of the plane: world -y
    g = SceneConfig().gravity_m_s2
    assert r @ (0, -g, 0) == pytest.approx((0, 0, -g))


@pytest.mark.parametrize("yaw", [-2.0, 0.4, math.pi])
def test_the_yaw_turns_the_upright_plane_about_world_z(yaw):
    r = rotation_matrix(palm_rotation(yaw))
    assert np.linalg.norm(palm_rotation(yaw)) == pytest.approx(1.0)
    assert r @ (0, 1, 0) == pytest.approx((0, 0, 1))
    assert r @ (1, 0, 0) == pytest.approx((math.cos(yaw), math.sin(yaw), 0))


def test_transforms_follow_the_worlds_object_and_the_names():
    session = SimSession(
        MODEL,
        SceneConfig(obj=parse_object_spec("block_202g")),
        placement=PalmPlacement((1.0, 2.0, 3.0), 0.5),
        frames=FrameNames("r_", "map"),
    )
    session.release_object()
    session.world.step(0.2)
    state = session.state()
    palm, obj = session.transforms(state)
    assert (palm.parent, palm.child, palm.translation_m) == ("map", "r_palm", (1.0, 2.0, 3.0))
    assert palm.rotation_xyzw == palm_rotation(0.5)
    assert state.object_pose is not None
    x, y, angle = state.object_pose
    assert (obj.parent, obj.child) == ("r_palm", "r_object")
    assert obj.translation_m == (x, y, 0.0)
    assert obj.rotation_xyzw == yaw_quaternion(angle)
    assert y < -0.03  # it fell: the pose is the world's, not the start


def test_no_object_gives_the_palm_only():
    session = SimSession(MODEL, SceneConfig())
    (palm,) = session.transforms()
    assert (palm.parent, palm.child) == ("world", "palm")
    assert scene_transforms(session.state(), PalmPlacement(), FrameNames()) == [palm]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"prefix": "a b"}, "frame prefix"), ({"world": ""}, "empty"), ({"world": "palm"}, "differ")],
)
def test_bad_frame_names(kwargs, match):
    with pytest.raises(ValueError, match=match):
        FrameNames(**kwargs)


@pytest.mark.parametrize(
    ("xyz", "yaw"), [((0.0, 0.0), 0.0), ((0.0, math.nan, 0.0), 0.0), ((0.0, 0.0, 0.0), math.inf)]
)
def test_bad_placements(xyz, yaw):
    with pytest.raises(ValueError, match="palm"):
        PalmPlacement(xyz, yaw)
