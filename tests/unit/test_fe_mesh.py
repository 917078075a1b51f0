"""vel_gripper_fe's mesh, material and input checks: no solve, a few seconds."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_fe.lock import locked_top_points
from vel_gripper_fe.material import bulk_modulus_pa, isochoric_energy
from vel_gripper_fe.measure import block_rotations_rad, fold_angles_rad
from vel_gripper_fe.mesh import MeshOptions, finger_mesh
from vel_gripper_fe.solve import (
    MAX_PRESSURE_PA,
    SolverOptions,
    _Problem,
    check_locked_folds,
    check_pressures,
    solve_bending,
)
from vel_gripper_model import NINJAFLEX, FingerGeometry

TWO_FOLDS = replace(FingerGeometry(), n_folds=2)
COARSE = MeshOptions(element_size_m=4e-3, wall_elements=1)


def test_mesh_counts_match_the_feasibility_study():
    # The feasibility study's structured hex20 meshes (reviews/fe-feasibility.md): 10 folds
    # at h = 3 mm, 1 through the wall, 1172 cells / 26,436 DOFs; 2 folds the same, 6,636.
    full = finger_mesh(FingerGeometry(), MeshOptions(3e-3, 1))
    assert (len(full.cells), full.dofs) == (1172, 26436)
    assert finger_mesh(TWO_FOLDS, MeshOptions(3e-3, 1)).dofs == 6636
    assert full.cells.shape[1] == 20


def test_walls_get_the_requested_elements_through_their_thickness():
    g = FingerGeometry()
    for w in (1, 2, 3):
        m = finger_mesh(TWO_FOLDS, MeshOptions(3e-3, w))
        ys = np.unique(np.round(m.points_mm[:, 1], 6))
        in_bottom = ys[ys <= g.t_b * 1e3 + 1e-9]
        # w quadratic elements: 2w + 1 point layers through the bottom layer
        assert len(in_bottom) == 2 * w + 1


def test_cavity_is_closed_but_for_the_symmetry_plane():
    m = finger_mesh(TWO_FOLDS, COARSE)
    area = _Problem(m, 0, NINJAFLEX, SolverOptions()).cavity_area_vector_mm2()
    g = TWO_FOLDS
    s = 1e3
    channel = (g.n_folds * g.fold_pitch - 2 * g.t_w) * (g.h_1 - g.t_c - g.t_b)
    chambers = sum(
        (x1 - x0 - 2 * g.t_w) * (g.H_1 - g.h_1)
        for x0, x1 in [
            (0, g.a / 2),
            (g.a / 2 + g.l_c, 1.5 * g.a + g.l_c),
            (g.length - g.a / 2, g.length),
        ]
    )
    assert abs(area[0]) < 1e-9 and abs(area[1]) < 1e-9
    assert area[2] == pytest.approx(-(channel + chambers) * s * s, rel=1e-9)


def test_the_default_end_cap_is_the_mesh_before_the_field():
    # every point's x (mm) on this mesh before tip_cap_thickness_m existed (its commit's
    # parent, 4955001); the default (None: the cap is t_w) keeps the mesh bit for bit
    before_x_mm = [0.0, 0.6, 1.2, 1.5, 1.8, 2.4, 3.0, 5.0, 7.0, 7.6, 8.2, 10.0, 11.8, 12.4]
    before_x_mm += [13.0, 15.0, 17.0, 17.6, 18.2, 18.5, 18.8, 19.4, 20.0]
    m = finger_mesh(TWO_FOLDS, COARSE)
    assert TWO_FOLDS.tip_cap_thickness_m is None and m.dofs == 5244
    assert np.unique(np.round(m.points_mm[:, 0], 9)).tolist() == before_x_mm
    same = finger_mesh(replace(TWO_FOLDS, tip_cap_thickness_m=TWO_FOLDS.t_w), COARSE)
    assert np.array_equal(same.points_mm, m.points_mm) and np.array_equal(same.cells, m.cells)


def test_a_thinner_end_cap_moves_only_the_cavity_end():
    g = replace(TWO_FOLDS, tip_cap_thickness_m=0.8e-3)
    thin, ref = finger_mesh(g, COARSE), finger_mesh(TWO_FOLDS, COARSE)

    def area_mm2(m):
        return _Problem(m, 0, NINJAFLEX, SolverOptions()).cavity_area_vector_mm2()[2]

    # the channel and the tip chamber each run 0.4 mm further, over their joint height
    grown_m2 = (g.t_w - 0.8e-3) * (g.H_1 - g.t_c - g.t_b)
    assert area_mm2(thin) - area_mm2(ref) == pytest.approx(-grown_m2 * 1e6, rel=1e-9)
    assert thin.dofs == ref.dofs
    # up to the tip block's inner wall the points stay; the chamber's midpoints move
    before_cap = ref.points_mm[:, 0] < (g.length - g.a / 2 + g.t_w) * 1e3 + 1e-6
    assert np.array_equal(thin.points_mm[before_cap], ref.points_mm[before_cap])
    assert not np.array_equal(thin.points_mm, ref.points_mm)


def test_block_sets_and_gap_faces():
    m = finger_mesh(FingerGeometry(), COARSE)
    assert len(m.blocks) == len(m.block_tops) == 11 and len(m.gap_faces) == 10
    g = FingerGeometry()
    for j, (left, right) in enumerate(m.gap_faces, start=1):
        gap = m.points_mm[right, 0].min() - m.points_mm[left, 0].max()
        assert gap == pytest.approx(g.l_c * 1e3)
        assert m.points_mm[left, 1].min() == pytest.approx(g.h_1 * 1e3), j
    assert np.allclose(m.points_mm[m.base, 0], 0.0)
    assert np.allclose(m.points_mm[m.symmetry, 2], 0.0)


def test_lock_holds_the_tops_of_the_locked_segment():
    m = finger_mesh(FingerGeometry(), COARSE)
    assert locked_top_points(m, 0).size == 0
    tops = locked_top_points(m, 7)
    expected = np.unique(np.concatenate(m.block_tops[:8]))
    assert np.array_equal(tops, expected)
    assert np.array_equal(locked_top_points(m, 7, "anchor"), m.block_tops[7])
    with pytest.raises(ValueError, match="lock kind"):
        locked_top_points(m, 1, "glue")


def test_material_is_the_model_constants_on_isochoric_invariants():
    import tensortrax as tr  # noqa: PLC0415

    energy = isochoric_energy(NINJAFLEX)
    lam = 1.3
    f = np.diag([lam, 1.0, 1.0 / lam])  # planar (isochoric) stretch
    c = f.T @ f
    w_fe = float(tr.function(energy)(c.reshape(3, 3, 1, 1))[0].ravel()[0])
    i = lam**2 + lam**-2 + 1.0
    w_model = float(NINJAFLEX.strain_energy(i, i)) * 1e-6
    assert w_fe == pytest.approx(w_model, rel=1e-12)
    # A volume change alone stores no distortional energy.
    w_vol = float(tr.function(energy)((1.1**2 * np.eye(3)).reshape(3, 3, 1, 1))[0].ravel()[0])
    assert abs(w_vol) < 1e-12
    assert bulk_modulus_pa(NINJAFLEX) == pytest.approx(350 * NINJAFLEX.initial_shear_modulus_pa)


@pytest.mark.parametrize(
    ("pressures", "match"),
    [
        ([math.nan], "outside"),
        ([math.inf], "outside"),
        ([-1.0], "outside"),
        ([MAX_PRESSURE_PA * 1.01], "outside"),
        ([20e3, 10e3], "strictly increasing"),
        ([10e3, 10e3], "strictly increasing"),
        ([], "empty"),
        (["20e3"], "not a number"),
        ([True], "not a number"),
        (20e3, "1-D"),
        ("20e3", "1-D"),
    ],
)
def test_bad_pressures_are_refused_with_the_value(pressures, match):
    with pytest.raises(ValueError, match=match):
        check_pressures(pressures)
    with pytest.raises(ValueError, match=match):
        solve_bending(TWO_FOLDS, pressures, 0, mesh=COARSE)


@pytest.mark.parametrize("locked", [-1, 2, 10, 1.0, True, None, "1"])
def test_bad_locked_folds_are_refused_with_the_range(locked):
    with pytest.raises(ValueError, match=r"0\.\.1"):
        check_locked_folds(TWO_FOLDS, locked)
    with pytest.raises(ValueError, match="locked_folds"):
        solve_bending(TWO_FOLDS, [10e3], locked, mesh=COARSE)


def test_bad_types_and_options_are_refused():
    with pytest.raises(TypeError, match="FingerGeometry"):
        solve_bending({"n_folds": 2}, [10e3])  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="MeshOptions"):
        solve_bending(TWO_FOLDS, [10e3], mesh=(2e-3, 2))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="MooneyRivlin"):
        solve_bending(TWO_FOLDS, [10e3], material="ninjaflex")  # type: ignore[arg-type]
    for kwargs, match in [
        ({"element_size_m": 0.0}, "outside"),
        ({"element_size_m": math.nan}, "finite"),
        ({"element_size_m": 2.0}, "outside"),
        ({"wall_elements": 0}, "outside"),
        ({"wall_elements": 2.0}, "int"),
    ]:
        with pytest.raises(ValueError, match=match):
            MeshOptions(**kwargs)
    for kwargs, match in [
        ({"max_step_pa": -1.0}, "max_step_pa"),
        ({"max_cuts": -1}, "max_cuts"),
        ({"max_newton_iterations": 0}, "max_newton_iterations"),
        ({"newton_tol": math.nan}, "newton_tol"),
        ({"lock": "glue"}, "lock"),
        ({"bulk_ratio": 1.0}, "bulk_ratio"),
    ]:
        with pytest.raises(ValueError, match=match):
            SolverOptions(**kwargs)


def test_short_end_blocks_are_refused():
    g = replace(TWO_FOLDS, t_w=1.6e-3)  # a/2 = 3 mm < 2 t_w = 3.2 mm
    with pytest.raises(ValueError, match="a/2 > 2 t_w"):
        finger_mesh(g, COARSE)


def test_the_unloaded_finger_is_straight_with_open_gaps():
    r = solve_bending(TWO_FOLDS, [0.0], 0, mesh=COARSE)
    assert r.ok and r.status == "complete"
    assert r.tip_angle_rad[0] == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(r.min_gap_m, TWO_FOLDS.l_c)


def test_graded_mesh_is_fine_beside_the_walls_and_coarse_between():
    # grading 1.0: the size starts at the wall elements' (t_w / 2 = 0.6 mm) beside a wall
    # and grows 1 mm per mm of distance, up to the 3 mm element size.
    g = FingerGeometry()
    o = MeshOptions(3e-3, 2, grading=1.0)
    assert o.label == "h3.0w2g1" and MeshOptions(3e-3, 2).label == "h3.0w2"
    m = finger_mesh(TWO_FOLDS, o)
    uniform = finger_mesh(TWO_FOLDS, MeshOptions(3e-3, 2))
    assert m.dofs > uniform.dofs
    # the tall chamber of a block, y from h_1 to H_1 - t_c: graded from both walls
    y0, y1 = g.h_1 * 1e3, (g.H_1 - g.t_c) * 1e3
    ys = np.unique(np.round(m.points_mm[:, 1], 6))
    corners = ys[(ys >= y0 - 1e-9) & (ys <= y1 + 1e-9)][::2]  # hex20: every other is a midpoint
    sizes = np.diff(corners)
    assert sizes[0] == pytest.approx(sizes[-1], rel=1e-6)
    assert sizes[0] < 0.6 * 1.6 and sizes.max() <= 3.0 + 1e-9
    assert sizes.max() > 2.0 * sizes[0]
    assert corners[0] == pytest.approx(y0) and corners[-1] == pytest.approx(y1)


@pytest.mark.parametrize("grading", [-0.1, 2.5, math.nan, True, "1"])
def test_bad_grading_is_refused_with_the_value(grading):
    with pytest.raises(ValueError, match="grading"):
        MeshOptions(3e-3, 2, grading=grading)


def test_a_finger_curled_past_180_deg_reads_its_whole_turn():
    """Each block of a chain turned by 70 deg more than the last: the tip's 280 deg is read
    whole, not as atan2's -80, and every fold reads 70 (the wrap found at full length)."""
    mesh = finger_mesh(replace(FingerGeometry(), n_folds=4), COARSE)
    turn_rad = math.radians(70.0)
    displacement = np.zeros_like(mesh.points_mm)
    for i, block in enumerate(mesh.blocks):
        a = -i * turn_rad  # model sense is a rotation about -z
        c, s = math.cos(a), math.sin(a)
        xy = mesh.points_mm[block, :2]
        displacement[block, :2] = xy @ np.array([[c, s], [-s, c]]) - xy
    rotations = block_rotations_rad(mesh, displacement)
    assert math.degrees(rotations[-1]) == pytest.approx(70.0 * mesh.n_folds)
    assert np.degrees(fold_angles_rad(rotations)) == pytest.approx(70.0)
