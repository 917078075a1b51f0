"""The quasi-static fidelity sees the pymunk world's geometry: chain poses, box corners,
the mount, and the circle-to-box gap against pymunk's own shape query."""

from __future__ import annotations

import numpy as np
import pymunk
import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.quasi_static.geometry import (
    HandGeometry,
    circle_boxes,
    circle_polygon_features,
    circle_polygons,
    finger_geometry,
)
from vel_gripper_sim.resolution import Resolution
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig


@pytest.mark.parametrize("k", [1, 2])
def test_poses_and_corners_are_the_worlds(model: FingerModel, k: int) -> None:
    cfg = SceneConfig(opening_m=0.05, gravity_m_s2=0.0, resolution=Resolution(k, 1e-4, 10))
    world = GripperWorld(model, cfg, FoldLaw(model))
    rng = np.random.default_rng(3)
    for chain in world.fingers:
        geom = finger_geometry(finger_dims(model), k, chain.sign, cfg.opening_m)
        phi = rng.uniform(-0.1, 0.3, geom.n)
        poses = geom.poses(phi)
        np.testing.assert_allclose(poses, chain.chain_poses(phi), atol=1e-12)
        chain.drive(phi, phi, 0.0)  # put the pymunk bodies there
        corners = geom.corners(poses)
        for i, shape in enumerate(chain.shapes):
            verts = [shape.body.local_to_world(v) for v in shape.get_vertices()]
            np.testing.assert_allclose(_sorted(corners[i]), _sorted(verts), atol=1e-12)
        (mount_shape,) = chain.mount.shapes
        mount = [chain.mount.local_to_world(v) for v in mount_shape.get_vertices()]
        np.testing.assert_allclose(_sorted(geom.mount_corners()), _sorted(mount), atol=1e-12)


def _sorted(points: object) -> np.ndarray:
    """Vertices in a fixed order (pymunk stores a polygon's counter-clockwise)."""
    a = np.round(np.asarray(points, dtype=float), 12)
    return a[np.lexsort((a[:, 1], a[:, 0]))]


def test_circle_to_box_gap_is_pymunks(model: FingerModel) -> None:
    spec = ObjectSpec("cylinder", 0.1, diameter_m=0.03)
    assert spec.extent_m[0] == 0.03
    geom = finger_geometry(finger_dims(model), 1, 1, 0.04)
    poses = geom.poses(np.full(geom.n, 0.15))
    polys = geom.corners(poses)
    space = pymunk.Space()
    shapes = [pymunk.Poly(space.static_body, [tuple(p) for p in poly]) for poly in polys]
    space.add(*shapes)
    for shape in shapes:
        shape.cache_bb()
    rng = np.random.default_rng(7)
    for centre in rng.uniform([-0.03, -0.12], [0.03, -0.02], (40, 2)):
        gap, normal, point = circle_polygons(centre, 0.015, polys)
        for i, shape in enumerate(shapes):
            q = shape.point_query(tuple(centre))
            assert gap[i] == pytest.approx(q.distance - 0.015, abs=1e-9)
            np.testing.assert_allclose(point[i], tuple(q.point), atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-12)


def test_circle_to_box_in_the_box_frame_is_the_polygon_answer(model: FingerModel) -> None:
    """The evaluation's rectangle routine (``circle_boxes``, the centre clamped in each
    box's frame) gives the generic polygon routine's gap, normal, point and turn radius,
    corners and centres inside a box included."""
    dims = finger_dims(model)
    rng = np.random.default_rng(1)
    corners = inside = 0
    for k in (1, 2):
        hand = HandGeometry(
            (finger_geometry(dims, k, 1, 0.031), finger_geometry(dims, k, -1, 0.031))
        )
        for _ in range(100):
            poses = hand.poses(rng.uniform(-0.05, 0.3, (2, hand.fingers[0].n)))
            centre = rng.uniform([-0.03, -0.12], [0.03, 0.0])
            radius = float(rng.uniform(0.002, 0.03))
            want = circle_polygon_features(centre, radius, hand.polygons(poses))
            got = circle_boxes(centre, radius, hand.frames(poses), hand.extents)
            for a, b in zip(want, got, strict=True):
                np.testing.assert_allclose(b, a, atol=1e-12)
            corners += int(np.sum(want[3] > 0.0))
            inside += int(np.sum(want[0] < -radius))
    assert corners > 0 and inside > 0  # both special cases were exercised
