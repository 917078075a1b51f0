"""The compiled Newton runs' own linear algebra (``quasi_static.kernel.lu_factor`` and
``lu_solve``, and the polygon kernel's copy of them, which numba's per-file cache needs):
one factorisation solves the tangent's systems as numpy's solve does, for a second
right-hand side too, and a singular tangent is reported, not divided by."""

from __future__ import annotations

import numpy as np
import pytest

from vel_gripper_sim.quasi_static import kernel, kernel_polygon

LU = {
    "round": (kernel.lu_factor, kernel.lu_solve),
    "polygon": (kernel_polygon._lu_factor, kernel_polygon._lu_solve),
}


@pytest.mark.parametrize("which", sorted(LU))
@pytest.mark.parametrize("size", [1, 15, 43])
def test_lu_solves_as_numpy_does(size: int, which: str) -> None:
    factor, solve = LU[which]
    rng = np.random.default_rng(size)
    for _ in range(20):
        # A tangent's scales: stiff penalty rows beside soft fold springs, and zeros
        # (the two fingers' blocks do not couple).
        a = rng.normal(size=(size, size)) * np.logspace(-2, 7, size)[:, None]
        a[rng.random((size, size)) < 0.3] = 0.0
        a += np.diag(np.full(size, 1e-3))
        factors = factor(a)
        assert factors[2]
        for _ in range(2):  # one factorisation, two right-hand sides
            b = rng.normal(size=size)
            want = np.linalg.solve(a, b)
            got = solve(factors, b)
            assert np.max(np.abs(got - want)) <= 1e-8 * np.max(np.abs(want))


@pytest.mark.parametrize("which", sorted(LU))
def test_a_singular_tangent_is_reported(which: str) -> None:
    assert not LU[which][0](np.ones((4, 4)))[2]
