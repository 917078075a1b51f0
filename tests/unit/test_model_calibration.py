"""Calibration: recover alpha from noisy data, justify extra parameters, YAML round trip."""

from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_model import NINJAFLEX, FingerGeometry, FingerModel, MooneyRivlin
from vel_gripper_model.calibration import (
    angle_errors_pct,
    calibrate,
    load_calibration,
    save_calibration,
)

TRUE_ALPHA = 1.6
PRESSURES = np.arange(10e3, 131e3, 10e3)  # the paper's test protocol


def synthetic(alpha=TRUE_ALPHA, noise=0.02, seed=0, material=NINJAFLEX, locked=0):
    model = FingerModel(replace(FingerGeometry(), alpha=alpha), material)
    theta = model.angle(PRESSURES, locked)
    rng = np.random.default_rng(seed)
    return theta * (1.0 + noise * rng.standard_normal(PRESSURES.size))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_recovers_known_alpha_from_noisy_data(seed):
    result = calibrate(PRESSURES, synthetic(seed=seed), fit=("alpha",))
    assert result.fitted["alpha"] == pytest.approx(TRUE_ALPHA, abs=0.03)
    assert result.n_points == PRESSURES.size
    assert 0.5 < result.rms_error_pct < 5.0  # ~ the injected 2 % noise
    assert result.max_error_pct >= result.rms_error_pct


def test_auto_fits_only_what_the_data_justify():
    # Data made with alpha alone: the stiffness scale is not identified, so it is not fitted.
    result = calibrate(PRESSURES, synthetic(seed=3))
    assert set(result.fitted) == {"alpha"}
    # Noise-free full- and tip-mode data over a wide range from a stiffer material:
    # both parameters are identified, and both are recovered.
    stiff = MooneyRivlin({pq: 1.5 * c for pq, c in NINJAFLEX.constants_pa.items()})
    p = np.arange(10e3, 301e3, 10e3)
    true = FingerModel(replace(FingerGeometry(), alpha=TRUE_ALPHA), stiff)
    theta = np.r_[true.angle(p), true.angle(p, 7)]
    locked = np.r_[np.zeros(p.size, int), np.full(p.size, 7)]
    result = calibrate(np.r_[p, p], theta, locked)
    assert result.fitted["alpha"] == pytest.approx(TRUE_ALPHA, rel=1e-4)
    assert result.fitted["stiffness_scale"] == pytest.approx(1.5, rel=1e-4)
    assert result.max_error_pct < 1e-6


def test_errors_are_reported_as_percent_of_measured_angle():
    model = FingerModel()
    theta = model.angle(PRESSURES) * 1.05
    max_pct, rms_pct = angle_errors_pct(model, PRESSURES, theta)
    assert max_pct == pytest.approx(100 * 0.05 / 1.05)
    assert rms_pct == pytest.approx(100 * 0.05 / 1.05)


def test_yaml_round_trip(tmp_path):
    result = calibrate(PRESSURES, synthetic(), fit=("alpha",))
    path = tmp_path / "finger.yaml"
    save_calibration(result, path)
    loaded = load_calibration(path)
    assert loaded == result
    np.testing.assert_allclose(loaded.model().angle(PRESSURES), result.model().angle(PRESSURES))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[1, 2]", "not a vel_gripper_calibration"),
        ("vel_gripper_calibration: 1\ngeometry: {}\n", "malformed"),
        ("vel_gripper_calibration: 1\ngeometry: {nope: 1}\n", "unknown geometry fields"),
    ],
)
def test_malformed_yaml_is_rejected(tmp_path, text, match):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_calibration(path)


@pytest.mark.parametrize(
    ("pressure", "angle", "match"),
    [
        ([1e3, 2e3], [0.1], "equal length"),
        ([1e3, np.nan], [0.1, 0.2], "finite"),
        ([1e3], [0.1], "too few"),
    ],
)
def test_bad_data_is_rejected(pressure, angle, match):
    with pytest.raises(ValueError, match=match):
        calibrate(pressure, angle)
