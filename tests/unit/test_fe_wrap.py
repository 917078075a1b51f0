"""The wrap criterion used to choose the placeholder geometry (vel_gripper_fe.wrap)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_fe.wrap import (
    distal_bend_rad,
    extend_folds,
    pressure_reaching,
    required_wrap_rad,
    wrap_arc_m,
)
from vel_gripper_model import FingerGeometry


def test_required_wrap_is_the_arc_over_the_radius() -> None:
    assert wrap_arc_m(0.04, 5e-3) == pytest.approx(0.025)
    assert math.degrees(required_wrap_rad(0.04, 5e-3)) == pytest.approx(71.62, abs=0.01)
    assert math.degrees(required_wrap_rad(0.08, 5e-3)) == pytest.approx(64.46, abs=0.01)
    with pytest.raises(ValueError, match="diameter_m"):
        wrap_arc_m(0.0)


def test_distal_bend_counts_cells_inside_the_arc_in_proportion() -> None:
    g = FingerGeometry()  # 10 folds, pitch 10 mm
    folds = np.arange(1.0, 11.0)  # fold j turns j
    # the last 25 mm: folds 10 and 9 whole, half of fold 8
    assert distal_bend_rad(folds, g, 0.025) == pytest.approx(10 + 9 + 4)
    assert distal_bend_rad(folds, g, g.length) == pytest.approx(folds.sum())
    rows = np.vstack((folds, 2 * folds))
    np.testing.assert_allclose(distal_bend_rad(rows, g, 0.01), [10.0, 20.0])
    with pytest.raises(ValueError, match="fold angles"):
        distal_bend_rad(folds[:4], g, 0.025)
    with pytest.raises(ValueError, match="arc_m"):
        distal_bend_rad(folds, g, 0.2)


def test_uniform_bend_over_the_arc_matches_constant_curvature() -> None:
    g = replace(FingerGeometry(), n_folds=8)
    theta = 1.2
    folds = np.full(8, theta / 8)
    arc = 0.037
    assert distal_bend_rad(folds, g, arc) == pytest.approx(theta * arc / g.length)


def test_extend_folds_repeats_the_fold_before_the_end() -> None:
    np.testing.assert_allclose(extend_folds([1.0, 2.0, 3.0, 9.0], 7), [1, 2, 3, 3, 3, 3, 9])
    np.testing.assert_allclose(extend_folds([[1.0, 5.0]], 2), [[1.0, 5.0]])
    with pytest.raises(ValueError, match="cannot extend"):
        extend_folds([1.0, 2.0, 3.0], 2)


def test_pressure_reaching_interpolates_and_stops_at_nan() -> None:
    p = [10e3, 20e3, 30e3]
    assert pressure_reaching(p, [1.0, 2.0, 4.0], 3.0) == pytest.approx(25e3)
    assert pressure_reaching(p, [1.0, 2.0, 4.0], 0.5) == pytest.approx(5e3)  # from (0, 0)
    assert pressure_reaching(p, [1.0, float("nan"), 4.0], 3.0) is None  # past a contact
    assert pressure_reaching(p, [1.0, 2.0, 2.5], 3.0) is None
