"""The compiled Newton's own linear algebra (``quasi_static.kernel.lu_factor`` and
``lu_solve``): one factorisation solves the tangent's systems as numpy's solve does, for
a second right-hand side too, and a singular tangent is reported, not divided by."""

from __future__ import annotations

import numpy as np
import pytest

from vel_gripper_sim.quasi_static import kernel


@pytest.mark.parametrize("size", [1, 15, 43])
def test_lu_solves_as_numpy_does(size: int) -> None:
    rng = np.random.default_rng(size)
    for _ in range(20):
        # A tangent's scales: stiff penalty rows beside soft fold springs, and zeros
        # (the two fingers' blocks do not couple).
        a = rng.normal(size=(size, size)) * np.logspace(-2, 7, size)[:, None]
        a[rng.random((size, size)) < 0.3] = 0.0
        a += np.diag(np.full(size, 1e-3))
        factors = kernel.lu_factor(a)
        assert factors[2]
        for _ in range(2):  # one factorisation, two right-hand sides
            b = rng.normal(size=size)
            want = np.linalg.solve(a, b)
            got = kernel.lu_solve(factors, b)
            assert np.max(np.abs(got - want)) <= 1e-8 * np.max(np.abs(want))


def test_a_singular_tangent_is_reported() -> None:
    assert not kernel.lu_factor(np.ones((4, 4)))[2]
