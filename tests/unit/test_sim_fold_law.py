"""The fold law: the model's fold moment as tabulated, separable joint springs."""

import numpy as np
import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims

MODEL = FingerModel()
LAW = FoldLaw(MODEL)


def test_equilibrium_table_matches_model_off_grid():
    p = np.array([1.3e3, 5.25e3, 47.7e3, 88.1e3, 125.9e3])
    table = np.array([LAW.equilibrium_angle(x) for x in p])
    exact = np.asarray(MODEL.fold_angle(p))
    assert np.max(np.abs(table / exact - 1.0)) < 1e-3


@pytest.mark.parametrize("p_pa", [20e3, 70e3, 130e3])
def test_moment_matches_model_and_vanishes_at_equilibrium(p_pa):
    phi_eq = LAW.equilibrium_angle(p_pa)
    phi = np.array([0.0, 0.5 * phi_eq, phi_eq, 1.5 * phi_eq])
    ours = LAW.moment(p_pa, phi)
    exact = np.asarray(MODEL.fold_moment(p_pa, phi))
    scale = float(MODEL.fold_moment(p_pa, 0.0))
    assert np.max(np.abs(ours - exact)) < 2e-3 * scale
    assert abs(float(LAW.moment(p_pa, phi_eq))) < 1e-12


def test_secant_through_equilibrium_reproduces_the_moment():
    p = 100e3
    phi_eq = LAW.equilibrium_angle(p)
    phi = np.array([0.0, 0.1, phi_eq + 1e-9, phi_eq + 0.2])
    k = LAW.secant_stiffness(p, phi)
    assert np.all(k > 0.0)
    np.testing.assert_allclose(k * (phi_eq - phi), LAW.moment(p, phi), rtol=1e-9, atol=1e-12)
    # At the equilibrium the secant is the tangent.
    assert k[2] == pytest.approx(float(MODEL.fold_stiffness(phi_eq)), rel=1e-3)


@pytest.mark.parametrize("bad", [-1.0, 1e9, float("nan")])
def test_pressure_outside_model_range_is_rejected_with_limit(bad):
    with pytest.raises(ValueError, match=r"outside the model range \[0, "):
        LAW.check_pressure(bad)


class _CoupledModel:
    """Air moment depending on the fold angle: not f(P) - R(phi)."""

    def __init__(self):
        self.geometry = MODEL.geometry
        self.domain = MODEL.domain

    def fold_angle(self, p):
        return MODEL.fold_angle(p)

    def fold_moment(self, p, phi):
        return np.asarray(MODEL.fold_moment(p, phi)) * (1.0 + 0.1 * np.asarray(phi))

    def fold_stiffness(self, phi):
        return MODEL.fold_stiffness(phi)


def test_non_separable_model_is_refused():
    with pytest.raises(ValueError, match="not of the form"):
        FoldLaw(_CoupledModel())


def test_dims_and_mass_are_physical():
    d = finger_dims(MODEL)
    assert d.n_folds == MODEL.geometry.n_folds
    assert d.length_m == pytest.approx(MODEL.geometry.length)
    # Hollow printed NinjaFlex finger: a few grams to a few tens of grams.
    assert 0.003 < d.mass_per_length_kg_m * d.length_m < 0.05
