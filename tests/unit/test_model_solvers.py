"""Root finders for the equilibrium stretch against brentq, and their failure modes."""

import numpy as np
import pytest

from vel_gripper_model import FingerModel, MooneyRivlin
from vel_gripper_model.solvers import LookupTable, SolverError, bisection, brentq_loop, newton

MODEL = FingerModel()
PRESSURES = np.linspace(0.0, 130e3, 1301)


def test_all_solvers_agree_with_brentq():
    q = MODEL.load(PRESSURES)
    lam_max = MODEL.domain.max_stretch
    ref = brentq_loop(q, MODEL.energy, lam_max)
    for start in ("series", "linear", "one"):
        lam, iterations = newton(q, MODEL.energy, lam_max, start=start)
        assert np.max(np.abs(lam - ref)) < 1e-13
        assert iterations <= 8
    lam, _ = bisection(q, MODEL.energy, lam_max)
    assert np.max(np.abs(lam - ref)) < 1e-13
    table = LookupTable(MODEL.energy, lam_max, size=4096)
    assert np.max(np.abs(table(q) - ref)) < 1e-8


def test_plain_newton_from_a_poor_start_finds_the_wrong_root_safeguarded_does_not():
    # A softening material: W' rises, turns over at the domain's end, and falls again,
    # so a pressure has a second, unstable equilibrium beyond the turning point.
    soft = MooneyRivlin({(1, 0): 0.5e6, (2, 0): -0.3e6})
    model = FingerModel(material=soft)
    lam_top = model.domain.max_stretch
    q = model.load(np.array([model.domain.max_pressure_pa * 0.5]))
    wrong, _ = newton(q, model.energy, 50.0, start=lam_top + 0.2, safeguard=False)
    right, _ = newton(q, model.energy, lam_top, start=lam_top + 0.2)
    assert float(wrong[0]) > lam_top  # converged, but to the unstable branch
    assert 1.0 < float(right[0]) < lam_top
    for lam in (wrong, right):
        assert float(model.energy.rate(lam)[0]) == pytest.approx(float(q[0]), rel=1e-9)


def test_newton_that_cannot_converge_raises():
    q = MODEL.load(np.array([100e3]))
    with pytest.raises(SolverError, match="did not converge"):
        newton(q, MODEL.energy, MODEL.domain.max_stretch, start="one", max_iter=1)


def test_lookup_table_refuses_a_non_monotonic_energy():
    soft = MooneyRivlin({(1, 0): 0.5e6, (2, 0): -0.3e6})
    model = FingerModel(material=soft)
    with pytest.raises(SolverError, match="not increasing"):
        LookupTable(model.energy, 3.0)


def test_top_of_the_domain_solves_for_a_stiff_material():
    # The domain's top pressure must round so that its load stays inside the bracket.
    stiff = MooneyRivlin({(1, 0): 0.5e6, (2, 0): 20e6, (0, 2): 20e6})
    model = FingerModel(material=stiff)
    q = model.load(np.array([model.domain.max_pressure_pa]))
    lam, iterations = newton(q, model.energy, model.domain.max_stretch)
    ref = brentq_loop(q, model.energy, model.domain.max_stretch)
    assert float(lam[0]) == pytest.approx(float(ref[0]), abs=1e-13)
    assert iterations < 15


def test_lookup_table_refuses_loads_outside_it():
    table = LookupTable(MODEL.energy, 1.2, size=64)
    with pytest.raises(ValueError, match="outside the table"):
        table(np.array([0.0, 10 * float(table.load[-1])]))
