"""The fold-weights variant of the model (FE: the end folds bend more than eq 19's uniform phi)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vel_gripper_model import UNIFORM_FOLDS, FingerGeometry, FingerModel, FoldWeights
from vel_gripper_model.calibration import calibrate, load_calibration, save_calibration

#: About what the FE twin measures on the placeholder finger (vel_gripper_fe README).
FE_LIKE = FoldWeights(end=5.0, after_lock=2.0)


def test_uniform_weights_are_the_papers_eq_19():
    paper, same = FingerModel(), FingerModel(fold_weights=UNIFORM_FOLDS)
    for k in (0, 3, 7, 10):
        assert same.effective_folds(k) == paper.free_folds(k)
        assert same.angle(80e3, k) == paper.angle(80e3, k) == (10 - k) * paper.fold_angle(80e3)


@pytest.mark.parametrize(
    ("locked", "expected"),
    [
        (0, [1] * 9 + [5]),
        (7, [0] * 7 + [2, 1, 5]),
        (8, [0] * 8 + [2, 5]),
        (9, [0] * 9 + [5]),  # one free fold: it is the end fold
        (10, [0] * 10),
    ],
)
def test_the_end_fold_and_the_first_free_fold_carry_the_weights(locked, expected):
    assert FE_LIKE.per_fold(10, locked).tolist() == expected
    m = FingerModel(fold_weights=FE_LIKE)
    assert m.effective_folds(locked) == sum(expected)
    assert m.angle(50e3, locked) == pytest.approx(sum(expected) * m.fold_angle(50e3))


def test_weighted_model_inverts_and_its_centerline_turns_by_the_angle():
    m = FingerModel(fold_weights=FE_LIKE)
    for k in (0, 7):
        theta = m.angle(60e3, k)
        assert m.pressure_for_angle(theta, k) == pytest.approx(60e3, rel=1e-9)
        line = m.centerline(60e3, k)
        d = line[-1] - line[-2]
        assert math.atan2(d[1], d[0]) == pytest.approx(theta, rel=1e-9)
    assert m.angle_map([60e3], [0, 7])[:, 0] == pytest.approx([m.angle(60e3, 0), m.angle(60e3, 7)])
    # tip mode against full: (2 + 1 + 5) / (9 + 5), against eq 19's 3 / 10
    assert m.angle(60e3, 7) / m.angle(60e3, 0) == pytest.approx(8 / 14)


@pytest.mark.parametrize("bad", [0.0, -1.0, 25.0, math.inf, math.nan, True])
def test_bad_weights_are_refused_with_the_value_and_the_range(bad):
    with pytest.raises(ValueError, match=r"FoldWeights\.end .* (outside|finite)"):
        FoldWeights(end=bad)
    with pytest.raises(ValueError, match="fold_weights"):
        FingerModel(fold_weights=(5.0, 2.0))  # type: ignore[arg-type]


def test_calibration_fits_alpha_under_fixed_weights_and_saves_them(tmp_path):
    truth = FingerModel(
        FingerGeometry(alpha=2.0), fold_weights=FE_LIKE
    )  # data from the weighted variant
    p = np.array([20e3, 50e3, 80e3, 20e3, 50e3, 80e3])
    k = np.array([0, 0, 0, 7, 7, 7])
    theta = np.array([truth.angle(pi, int(ki)) for pi, ki in zip(p, k, strict=True)])
    fit = calibrate(p, theta, k, fit=("alpha",), fold_weights=FE_LIKE)
    assert fit.fitted["alpha"] == pytest.approx(2.0, rel=1e-4)
    assert fit.max_error_pct < 1e-3 and fit.model().fold_weights == FE_LIKE
    # uniform folds cannot fit both lock counts: the variant is what the data need
    uniform = calibrate(p, theta, k, fit=("alpha",))
    assert uniform.max_error_pct > 20.0
    save_calibration(fit, tmp_path / "w.yaml")
    assert load_calibration(tmp_path / "w.yaml").fold_weights == FE_LIKE
    save_calibration(uniform, tmp_path / "u.yaml")
    assert "fold_weights" not in (tmp_path / "u.yaml").read_text()
    assert load_calibration(tmp_path / "u.yaml").fold_weights == UNIFORM_FOLDS
