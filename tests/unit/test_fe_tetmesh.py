"""vel_gripper_fe's tet10 mesher and its cavity pressure item: no solve, a few seconds."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_fe.lock import locked_top_points
from vel_gripper_fe.mesh import MeshOptions, _layout, finger_mesh
from vel_gripper_fe.pressure import (
    QUAD_POINTS,
    QUAD_WEIGHTS,
    TetCavityPressure,
    boundary_faces,
    cavity_faces,
    tri6_shape,
)
from vel_gripper_fe.solve import SolverOptions, _Problem, solve_bending
from vel_gripper_fe.tetmesh import TetMeshOptions, finger_tet_mesh, reentrant
from vel_gripper_model import NINJAFLEX, FingerGeometry

TWO_FOLDS = replace(FingerGeometry(), n_folds=2)
TINY = TetMeshOptions(element_size_m=6e-3, edge_size_m=3e-3, growth=1.0)
#: felupe tet10 points 4-9: the midpoints of these corner pairs.
EDGE_PAIRS = np.array([(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)])


@pytest.fixture(scope="module")
def tiny():
    return finger_tet_mesh(TWO_FOLDS, TINY)


def _cell_volumes_mm3(mesh):
    import felupe as fem  # noqa: PLC0415

    region = fem.RegionQuadraticTetra(fem.Mesh(mesh.points_mm, mesh.cells, "tetra10"))
    return np.asarray(region.dV).sum(axis=0)


def test_tet10_points_are_in_felupes_order_and_fill_the_hex_solid(tiny):
    assert tiny.cell_type == "tetra10" and tiny.cells.shape[1] == 10
    p, c = tiny.points_mm, tiny.cells
    for k, (a, b) in enumerate(EDGE_PAIRS, start=4):
        assert np.allclose(p[c[:, k]], 0.5 * (p[c[:, a]] + p[c[:, b]]), atol=1e-9), k
    vol = _cell_volumes_mm3(tiny)
    assert vol.min() > 0.0  # no inverted cell
    hex_mesh = finger_mesh(TWO_FOLDS, MeshOptions(4e-3, 1))
    assert vol.sum() == pytest.approx(_hex_volume_mm3(hex_mesh), rel=1e-9)


def _hex_volume_mm3(mesh):
    import felupe as fem  # noqa: PLC0415

    m = fem.Mesh(mesh.points_mm, mesh.cells, "hexahedron20")
    return float(np.asarray(fem.RegionQuadraticHexahedron(m).dV).sum())


def test_point_sets_match_the_hex_meshers(tiny):
    g = TWO_FOLDS
    assert len(tiny.blocks) == len(tiny.block_tops) == 3 and len(tiny.gap_faces) == 2
    assert np.allclose(tiny.points_mm[tiny.base, 0], 0.0) and tiny.base.size > 0
    assert np.allclose(tiny.points_mm[tiny.symmetry, 2], 0.0) and tiny.symmetry.size > 0
    for top in tiny.block_tops:
        assert top.size > 0 and np.allclose(tiny.points_mm[top, 1], g.H_1 * 1e3)
    for left, right in tiny.gap_faces:
        gap = tiny.points_mm[right, 0].min() - tiny.points_mm[left, 0].max()
        assert gap == pytest.approx(g.l_c * 1e3)
    tops = locked_top_points(tiny, 1)
    assert np.array_equal(tops, np.unique(np.concatenate(tiny.block_tops[:2])))


def test_cavity_faces_close_the_cavity_but_for_the_symmetry_plane(tiny):
    # The same check as the hex mesh's (test_fe_mesh.py): the summed outward area vector
    # of the cavity faces is (0, 0, -section), the section being the hex model's.
    hex_area = _Problem(finger_mesh(TWO_FOLDS, MeshOptions(4e-3, 1)), 0, NINJAFLEX, SolverOptions())
    tet_area = _Problem(tiny, 0, NINJAFLEX, SolverOptions()).cavity_area_vector_mm2()
    expected = hex_area.cavity_area_vector_mm2()
    assert abs(tet_area[0]) < 1e-9 and abs(tet_area[1]) < 1e-9
    assert tet_area[2] == pytest.approx(expected[2], rel=1e-9) and expected[2] < 0.0
    assert cavity_faces(tiny).shape[1] == 6


def test_reentrant_edges_are_told_from_convex_and_flat_ones():
    g = TWO_FOLDS
    lay = _layout(g)
    s = 1e3
    zb = lay.z[-1]
    x1 = lay.blocks_x[0][1]  # base block's far face: fold 1's gap starts here
    gap_bottom = (np.array([x1, g.h_1 * s, 0.0]), np.array([x1, g.h_1 * s, zb]))
    assert reentrant(*gap_bottom, lay)
    outer = (np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, zb]))  # the base's bottom edge
    assert not reentrant(*outer, lay)
    zc = lay.z[1]
    chamber_corner = (  # the base chamber's vertical corner at the side wall
        np.array([g.t_w * s, g.h_1 * s, zc]),
        np.array([g.t_w * s, (g.H_1 - g.t_c) * s, zc]),
    )
    assert reentrant(*chamber_corner, lay)
    y = (g.h_1 - g.t_c) * s  # where the channel's ceiling meets a chamber wall: convex
    x = lay.blocks_x[1][0] + g.t_w * s
    assert not reentrant(np.array([x, y, 0.0]), np.array([x, y, zc]), lay)


def _longest_edge_near_fold_1_mm(mesh, within_mm):
    """Median longest corner-to-corner edge of the cells near fold 1's gap-bottom edge."""
    x1 = _layout(TWO_FOLDS).blocks_x[0][1]
    corners = mesh.points_mm[mesh.cells[:, :4]]
    longest = np.max(
        [np.linalg.norm(corners[:, a] - corners[:, b], axis=1) for a in range(4) for b in range(a)],
        axis=0,
    )
    centroid = corners.mean(axis=1)
    d = np.hypot(centroid[:, 0] - x1, centroid[:, 1] - TWO_FOLDS.h_1 * 1e3)
    return float(np.median(longest[d < within_mm]))


def test_the_size_field_refines_at_the_reentrant_edges(tiny):
    fine = finger_tet_mesh(TWO_FOLDS, replace(TINY, edge_size_m=1e-3))
    assert len(fine.cells) > 2 * len(tiny.cells)
    near_fine = _longest_edge_near_fold_1_mm(fine, 1.0)
    assert near_fine < 0.7 * _longest_edge_near_fold_1_mm(tiny, 1.0)
    assert near_fine < 2.0  # 1 mm at the edge, growing 1 mm per mm


def test_triangle_quadrature_is_exact_to_degree_five():
    r, s = QUAD_POINTS[:, 0], QUAD_POINTS[:, 1]
    for i in range(6):
        for j in range(6 - i):
            exact = math.factorial(i) * math.factorial(j) / math.factorial(i + j + 2)
            assert QUAD_WEIGHTS @ (r**i * s**j) == pytest.approx(exact, rel=1e-12), (i, j)
    n, dn = tri6_shape(QUAD_POINTS)
    assert np.allclose(n.sum(axis=1), 1.0) and np.allclose(dn.sum(axis=1), 0.0)


def test_a_single_tets_faces_point_out_and_close():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    pts = np.vstack([p, 0.5 * (p[EDGE_PAIRS[:, 0]] + p[EDGE_PAIRS[:, 1]])])
    cells = np.arange(10)[None, :]
    faces = boundary_faces(cells)
    assert len(faces) == 4
    field = [type("U", (), {"values": np.zeros((10, 3))})()]
    area = TetCavityPressure(field, pts, faces).area_vectors_mm2()
    assert np.allclose(area.sum(axis=0), 0.0, atol=1e-12)
    centre = p.mean(axis=0)
    for face, a in zip(faces, area, strict=True):
        assert (pts[face[:3]].mean(axis=0) - centre) @ a > 0.0  # outward


def test_pressure_tangent_matches_a_central_difference_of_the_force(tiny):
    prob = _Problem(tiny, 0, NINJAFLEX, SolverOptions())
    item = prob.pressure
    item.update(0.05)
    u = prob.field[0]
    rng = np.random.default_rng(1)
    u.values[:] = 0.2 * rng.standard_normal(u.values.shape)
    x0, d = u.values.copy(), rng.standard_normal(u.values.shape)
    k = item.assemble.matrix()
    eps = 1e-6
    u.values[:] = x0 + eps * d
    f_plus = item.assemble.vector().toarray()[:, 0]
    u.values[:] = x0 - eps * d
    f_minus = item.assemble.vector().toarray()[:, 0]
    u.values[:] = x0
    fd = (f_plus - f_minus) / (2 * eps)
    assert np.linalg.norm(fd - k @ d.ravel()) < 1e-7 * np.linalg.norm(fd)
    # The force is -p times the nodal area vectors: it sums to -p times the cavity's.
    f = item.assemble.vector().toarray()[:, 0].reshape(-1, 3).sum(axis=0)
    assert np.allclose(f, -0.05 * item.area_vectors_mm2().sum(axis=0), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"element_size_m": 0.0}, "element_size_m"),
        ({"element_size_m": math.nan}, "finite"),
        ({"edge_size_m": 2e-3, "element_size_m": 1e-3}, "must not exceed"),
        ({"growth": 0.0}, "growth"),
        ({"growth": True}, "growth"),
    ],
)
def test_bad_tet_options_are_refused_with_the_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TetMeshOptions(**kwargs)


def test_solve_bending_takes_tet_options_and_labels_them():
    assert TINY.label == "t6.0e3.00r1"
    r = solve_bending(TWO_FOLDS, [0.0], 0, mesh=TINY)
    assert r.ok and r.mesh == TINY and r.tip_angle_rad[0] == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(r.min_gap_m, TWO_FOLDS.l_c)
