"""Material: planar collapse, stresses, Drucker stability, fitting."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vel_gripper_model import NINJAFLEX, LoadCase, MooneyRivlin

STRETCHES = np.linspace(0.5, 3.0, 51)


def planar_invariants(lam):
    l1, l2, l3 = lam, 1.0 / lam, np.ones_like(lam)
    i1 = l1**2 + l2**2 + l3**2
    i2 = (l1 * l2) ** 2 + (l2 * l3) ** 2 + (l3 * l1) ** 2
    return i1, i2


def test_planar_collapse_equals_general_form():
    i1, i2 = planar_invariants(STRETCHES)
    general = NINJAFLEX.strain_energy(i1, i2)
    s = STRETCHES**2 + STRETCHES**-2 - 2.0
    c = NINJAFLEX.planar_coefficients()
    assert c[1] == pytest.approx(2.898e6 - 0.045e6)
    assert c[2] == pytest.approx(-0.017e6 + 0.00226e6 + 0.183e6)
    np.testing.assert_allclose(general, c[1] * s + c[2] * s**2, rtol=1e-12, atol=1e-9)


@given(
    st.dictionaries(
        st.sampled_from([(1, 0), (0, 1), (1, 1), (2, 0), (0, 2), (3, 0), (2, 1)]),
        st.floats(-1e6, 1e6, allow_nan=False),
        min_size=1,
    ),
    st.floats(0.3, 4.0),
)
def test_planar_collapse_holds_for_any_constants(constants, lam):
    mat = MooneyRivlin(constants)
    i1, i2 = planar_invariants(np.array([lam]))
    s = lam**2 + lam**-2 - 2.0
    poly = np.polynomial.polynomial.polyval(s, mat.planar_coefficients())
    assert float(mat.strain_energy(i1, i2)[0]) == pytest.approx(poly, rel=1e-9, abs=1e-3)


def test_initial_shear_modulus_and_small_strain_stress():
    mu = NINJAFLEX.initial_shear_modulus_pa
    assert mu == pytest.approx(2 * (2.898e6 - 0.045e6))
    # Uniaxial small strain: T ~ E e with E = 3 mu for an incompressible solid.
    e = 1e-5
    t = float(NINJAFLEX.nominal_stress(LoadCase.UNIAXIAL, 1.0 + e))
    assert t == pytest.approx(3 * mu * e, rel=1e-3)
    # Planar (pure shear) small strain: T ~ 4 mu e.
    t = float(NINJAFLEX.nominal_stress(LoadCase.PLANAR, 1.0 + e))
    assert t == pytest.approx(4 * mu * e, rel=1e-3)


def test_nominal_stress_is_energy_derivative_along_each_path():
    mat = NINJAFLEX
    lam = np.linspace(0.6, 2.5, 20)
    h = 1e-6
    paths = {
        LoadCase.UNIAXIAL: (lambda x: (x**2 + 2 / x, 2 * x + x**-2), 1.0),
        LoadCase.PLANAR: (lambda x: (x**2 + x**-2 + 1, x**2 + x**-2 + 1), 1.0),
        LoadCase.EQUIBIAXIAL: (lambda x: (2 * x**2 + x**-4, x**4 + 2 * x**-2), 2.0),
    }
    for mode, (inv, factor) in paths.items():
        w = lambda x, inv=inv: mat.strain_energy(*inv(x))  # noqa: E731
        numeric = (w(lam + h) - w(lam - h)) / (2 * h) / factor
        np.testing.assert_allclose(mat.nominal_stress(mode, lam), numeric, rtol=1e-5, atol=1.0)


def test_ninjaflex_is_drucker_stable_over_its_tested_range():
    report = NINJAFLEX.drucker_stability(0.2, 7.0)
    assert report.stable, str(report)


def test_stability_flags_negative_shear_modulus_at_once():
    bad = MooneyRivlin({(1, 0): -1e6, (0, 1): 0.5e6})
    report = bad.drucker_stability()
    assert not report.stable
    assert report.first_unstable_stretch == pytest.approx(1.0, abs=1e-3)
    assert "unstable" in str(report)


def test_stability_names_first_unstable_stretch_and_mode():
    # Positive mu_0, but a softening C20 makes the tangent negative at finite strain.
    bad = MooneyRivlin({(1, 0): 0.5e6, (2, 0): -0.02e6})
    report = bad.drucker_stability(0.2, 10.0)
    assert not report.stable
    assert report.mode is not None
    lam = report.first_unstable_stretch
    assert lam is not None and abs(lam - 1.0) > 0.1
    assert float(bad.tangent(report.mode, lam)) <= 0.0
    nearer_one = lam * 0.98 if lam > 1.0 else lam / 0.98
    assert float(bad.tangent(report.mode, nearer_one)) > 0.0


def test_fit_recovers_constants_from_uniaxial_data():
    lam = np.linspace(1.01, 6.0, 80)
    stress = NINJAFLEX.nominal_stress(LoadCase.UNIAXIAL, lam)
    fitted = MooneyRivlin.fit(lam, stress)
    for pq, c in NINJAFLEX.constants_pa.items():
        assert fitted.constants_pa[pq] == pytest.approx(c, rel=1e-6, abs=10.0)


def test_fit_accepts_mixed_modes():
    lam = np.linspace(1.05, 3.0, 30)
    modes = [LoadCase.UNIAXIAL, LoadCase.PLANAR, LoadCase.EQUIBIAXIAL] * 10
    stress = np.array([NINJAFLEX.nominal_stress(m, x) for m, x in zip(modes, lam, strict=True)])
    fitted = MooneyRivlin.fit(lam, stress, modes, terms=((1, 0), (0, 1), (0, 2), (1, 1), (2, 0)))
    assert fitted.initial_shear_modulus_pa == pytest.approx(NINJAFLEX.initial_shear_modulus_pa)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"constants_pa": {}}, "at least one"),
        ({"constants_pa": {(0, 0): 1.0}}, "C00"),
        ({"constants_pa": {(1, 0): math.nan}}, "not finite"),
        ({"constants_pa": {(1, 0): 1.0}, "d_inv_pa": (0.1,)}, "incompressible"),
    ],
)
def test_bad_constants_are_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MooneyRivlin(**kwargs)


@pytest.mark.parametrize("lam", [0.0, -1.0, math.nan, math.inf])
def test_bad_stretch_is_rejected_with_its_value(lam):
    with pytest.raises(ValueError, match="stretch"):
        NINJAFLEX.nominal_stress("uniaxial", lam)
