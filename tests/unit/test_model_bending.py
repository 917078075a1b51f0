"""The bending map, its inverse and the domain (geometry and solvers have their own files)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import brentq

from vel_gripper_model import NINJAFLEX, FingerModel, MooneyRivlin

MODEL = FingerModel()
N = MODEL.geometry.n_folds
PRESSURES = np.linspace(0.0, 130e3, 1301)


# -- the default finger -------------------------------------------------------------
def test_default_finger_wraps_a_40_to_80_mm_object():
    # Free bending radius at 130 kPa: the finger curls tighter than a 40 mm object's radius
    # plus half the finger, and bends enough to reach halfway round an 80 mm one.
    theta = MODEL.angle(130e3)
    assert math.radians(150) < theta < math.radians(270)
    radius = MODEL.geometry.length / theta
    assert radius < 0.040


# -- forward map --------------------------------------------------------------------
def test_angle_is_zero_at_zero_pressure_and_monotonic():
    theta = MODEL.angle(PRESSURES)
    assert theta[0] == 0.0
    assert np.all(np.diff(theta) > 0.0)


def test_equilibrium_matches_brentq_on_eq_18():
    g = MODEL.geometry
    c = NINJAFLEX.planar_coefficients()

    def residual(lam, p):
        s = lam**2 + lam**-2 - 2
        dw = 2 * c[1] * (lam - lam**-3) + 4 * c[2] * (lam - lam**-3) * s  # eq 18
        return g.V_tt * dw - p * g.A * g.d * g.x_e / g.h_ee  # eqs 16-17

    for p in (1e3, 40e3, 130e3):
        lam = brentq(residual, 1.0, 2.0, args=(p,), xtol=1e-15)
        assert MODEL.stretch(p) == pytest.approx(lam, abs=1e-13)
        assert MODEL.fold_angle(p) == pytest.approx(g.x_e / g.h_ee * (lam - 1), abs=1e-12)


def test_angle_scales_with_free_folds_and_map_shape():
    theta_map = MODEL.angle_map(PRESSURES)
    assert theta_map.shape == (N + 1, PRESSURES.size)
    np.testing.assert_allclose(theta_map[0], MODEL.angle(PRESSURES))
    np.testing.assert_allclose(theta_map[N - 3], 3 * MODEL.fold_angle(PRESSURES))
    assert np.all(theta_map[N] == 0.0)
    assert MODEL.angle(80e3, locked_folds=7) == pytest.approx(0.3 * MODEL.angle(80e3))


def test_fold_moment_vanishes_at_equilibrium_and_restores():
    p = 90e3
    phi = MODEL.fold_angle(p)
    assert abs(MODEL.fold_moment(p, phi)) < 1e-12
    assert MODEL.fold_moment(p, phi - 0.05) > 0.0
    assert MODEL.fold_moment(p, phi + 0.05) < 0.0
    h = 1e-6
    numeric = -(MODEL.fold_moment(p, phi + h) - MODEL.fold_moment(p, phi - h)) / (2 * h)
    assert MODEL.fold_stiffness(phi) == pytest.approx(numeric, rel=1e-5)


def test_centerline_shape():
    g = MODEL.geometry
    straight = MODEL.centerline(0.0)
    assert straight.shape == (N + 2, 2)
    np.testing.assert_allclose(straight[:, 1], 0.0)
    assert straight[-1, 0] == pytest.approx(g.length)
    tip = MODEL.centerline(100e3, locked_folds=7)
    np.testing.assert_allclose(tip[: 7 + 2, 1], 0.0, atol=1e-15)  # base, locked joints, joint 8
    assert tip[-1, 1] > 0.0
    # Segment lengths are preserved when bent.
    seg = np.linalg.norm(np.diff(MODEL.centerline(130e3), axis=0), axis=1)
    np.testing.assert_allclose(seg, np.linalg.norm(np.diff(straight, axis=0), axis=1))
    # Tip heading equals theta.
    d = np.diff(MODEL.centerline(60e3), axis=0)[-1]
    assert math.atan2(d[1], d[0]) == pytest.approx(MODEL.angle(60e3))


# -- inverse ------------------------------------------------------------------------
def test_inverse_composed_with_forward_is_identity():
    for locked in (0, 7):
        theta = MODEL.angle(PRESSURES, locked)
        np.testing.assert_allclose(
            MODEL.pressure_for_angle(theta[1:], locked), PRESSURES[1:], rtol=1e-10
        )
        assert MODEL.pressure_for_angle(0.0, locked) == 0.0


@given(st.floats(0.0, 130e3), st.integers(0, 9))
def test_round_trip_property(p, locked):
    theta = MODEL.angle(p, locked)
    assert MODEL.pressure_for_angle(theta, locked) == pytest.approx(p, rel=1e-9, abs=1e-6)


@given(st.floats(0.0, 129e3), st.floats(1.0, 1e3))
def test_monotonic_property(p, dp):
    assert MODEL.angle(p + dp) > MODEL.angle(p)


# -- validity -----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("pressure", "match"),
    [
        (-1.0, "negative"),
        (math.nan, "not finite"),
        (math.inf, "not finite"),
        (1e7, "above the model's domain limit"),
    ],
)
def test_bad_pressure_raises_naming_value_and_limit(pressure, match):
    for call in (MODEL.angle, MODEL.fold_angle, MODEL.stretch):
        with pytest.raises(ValueError, match=match):
            call(pressure)
    with pytest.raises(ValueError, match=match):
        MODEL.angle(np.array([10e3, pressure]))


def test_domain_covers_the_operating_range_and_is_enforced():
    dom = MODEL.domain
    assert dom.max_pressure_pa > 130e3
    assert dom.limited_by == "fold angle"
    assert MODEL.fold_angle(dom.max_pressure_pa) == pytest.approx(math.pi / 2)
    with pytest.raises(ValueError, match=f"{dom.max_pressure_pa:.6g}"):
        MODEL.angle(dom.max_pressure_pa * 1.001)


def test_unstable_material_shrinks_the_domain():
    # Softening C20: W' turns over inside the fold-angle limit.
    soft = MooneyRivlin({(1, 0): 0.5e6, (2, 0): -0.3e6})
    model = FingerModel(material=soft)
    assert model.domain.limited_by == "material stability"
    _, w2 = model.energy.rate_and_curvature(model.domain.max_stretch)
    assert w2 > 0.0
    p_top = model.domain.max_pressure_pa
    lam = model.stretch(p_top * 0.999)
    assert float(model.energy.rate(lam)) == pytest.approx(p_top * 0.999 * model.load_per_pa)


def test_material_with_no_stiffness_is_refused():
    with pytest.raises(ValueError, match="no stable equilibrium"):
        FingerModel(material=MooneyRivlin({(1, 0): -1e6}))


@pytest.mark.parametrize(
    ("angle", "locked"), [(-0.1, 0), (math.nan, 0), (100.0, 0), (0.5, N), (0.1, N + 1)]
)
def test_bad_angle_or_lock_raises(angle, locked):
    with pytest.raises(ValueError, match=r"angle|locked_folds"):
        MODEL.pressure_for_angle(angle, locked)


@pytest.mark.parametrize("locked", [-1, N + 1, 1.5, True])
def test_bad_locked_folds_raises(locked):
    with pytest.raises(ValueError, match="locked_folds"):
        MODEL.angle(10e3, locked)
