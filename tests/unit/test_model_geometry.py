"""Finger geometry: the paper's symbols (eqs 1-5, 9) and validation."""

import math
from dataclasses import replace

import pytest

from vel_gripper_model import FingerGeometry


def test_default_geometry_symbols_are_consistent():
    g = FingerGeometry()
    assert g.x_e == pytest.approx(g.a / 2 + g.l_c)
    assert g.t_e == pytest.approx((g.t_w + g.t_c) / 2)
    assert g.V_tt == pytest.approx(2 * g.v_s + g.v_t + g.v_b)
    assert g.d == pytest.approx((g.H_1 - g.h_e) / 2)
    # Eq 5 corrected: a height between the bottom layer and the top of the connector.
    assert g.t_b / 2 < g.h_ee < g.h_e
    assert g.length == pytest.approx(g.n_folds * g.fold_pitch)


def test_h_e_follows_eq_2_in_millimetres():
    g = FingerGeometry()
    expected_mm = (g.a / g.b) * (g.h_1 * 1e3 + (g.a * 1e3 / 2) ** g.alpha)
    assert g.h_e * 1e3 == pytest.approx(expected_mm)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("n_folds", 0, "n_folds = 0"),
        ("n_folds", 2.5, "n_folds"),
        ("a", -1e-3, "a = -0.001"),
        ("b", 0.0, "b = 0.0"),
        ("t_w", math.nan, "t_w = nan"),
        ("t_w", 0.011, "thinner than the width"),
        ("t_c", 9e-3, "thinner than the connector"),
        ("H_1", 4e-3, "H_1"),
        ("tip_cap_thickness_m", -1e-3, "tip_cap_thickness_m = -0.001 must be > 0"),
        ("tip_cap_thickness_m", math.inf, "tip_cap_thickness_m = inf must be a finite"),
        # a/2 = 3 mm holds t_w 1.2, a chamber and a cap thinner than 1.8 mm
        ("tip_cap_thickness_m", 1.8e-3, r"tip_cap_thickness_m = 0.0018 m.*t_w \+ cap < a/2"),
    ],
)
def test_invalid_geometry_names_the_field(field, value, match):
    with pytest.raises(ValueError, match=match):
        replace(FingerGeometry(), **{field: value})
