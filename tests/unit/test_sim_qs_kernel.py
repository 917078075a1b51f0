"""The compiled quasi-static evaluation (:mod:`vel_gripper_sim.quasi_static.kernel`,
through ``solver.assemble``) against its numpy oracle (:mod:`.reference`) on random
states: residual, tangent, contacts and geometry equal to 1e-12 of each quantity's
scale, in states that cover every branch (sliding and sticking, corner and edge
contacts, the centre inside a box, the palm, inherited stick forces)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.quasi_static import QuasiStaticGrasp, reference, solver
from vel_gripper_sim.quasi_static.solver import Memory
from vel_gripper_sim.scenes import PULL_CLEARANCE_M, pull_cylinder, table_top_depth_m
from vel_gripper_sim.world import PALM_RADIUS_M
from vel_gripper_sim.world_types import SceneConfig

D = 0.03
RTOL = 1e-12
STATES = 60


def closed(model: FingerModel, law: FoldLaw, mode: str, gravity: float) -> QuasiStaticGrasp:
    spec = replace(pull_cylinder(D, 0.8), depth_m=table_top_depth_m(model, D), mass_kg=0.3)
    cfg = SceneConfig(opening_m=D + 2 * PULL_CLEARANCE_M, gravity_m_s2=gravity, obj=spec)
    g = QuasiStaticGrasp(model, cfg, law)
    g.set_mode(mode)
    g.close_on(60e3)
    g.release_object()
    return g


def random_memory(rng: np.random.Generator, m: int) -> Memory:
    """Stick forces, material points near the contacts' scale, some donors."""
    donor = np.where(rng.random(m) < 0.5, rng.integers(0, m, m), -1)
    return Memory(
        rng.normal(0.0, 3.0, (m, 2)),
        rng.normal(0.0, 0.01, (m, 2)),
        rng.normal(0.0, 0.01, (m, 2)),
        donor,
    )


def assert_close(got: np.ndarray, want: np.ndarray, what: str) -> None:
    scale = max(float(np.max(np.abs(want), initial=0.0)), 1e-300)
    err = float(np.max(np.abs(got - want), initial=0.0))
    assert err <= RTOL * scale, f"{what}: {err:.3g} against scale {scale:.3g}"


@pytest.mark.parametrize(("mode", "gravity"), [("full", 9.81), ("tip", 0.0)])
def test_kernel_equals_the_numpy_oracle(
    model: FingerModel, law: FoldLaw, mode: str, gravity: float
) -> None:
    g = closed(model, law, mode, gravity)
    prob, rng = g.prob, np.random.default_rng(29)
    n = prob.fingers[0].n
    seen = {"sliding": 0, "sticking": 0, "corner": 0, "inside": 0, "palm": 0, "donor": 0}
    for i in range(STATES):
        q = g.q.copy()
        q[: 2 * prob.n_free] += rng.normal(0.0, 0.02, 2 * prob.n_free)
        # Object moves from 0 to 20 mm: light touches, deep overlaps, the centre in a box.
        q[2 * prob.n_free :] += rng.normal(0.0, 0.02 * i / STATES, 3)
        if i % 5 == 0:  # pressed up into the palm
            q[2 * prob.n_free + 1] = -(prob.radius + PALM_RADIUS_M) + rng.uniform(0.0, 1e-3)
        prob.pull = rng.normal(0.0, 5.0, 2)
        mem = random_memory(rng, len(g.mem.force)) if i % 2 else g.mem
        r1, t1, c1, g1 = solver.assemble(prob, q, mem)
        r2, t2, c2, g2 = reference.assemble(prob, q, mem)
        assert np.array_equal(c1.candidate, c2.candidate)
        assert np.array_equal(c1.sliding, c2.sliding)
        assert_close(r1, r2, "residual")
        assert_close(t1, t2, "tangent")
        for key in ("poses", "gap", "normal", "point", "turn"):
            assert_close(g1[key], g2[key], key)
        for key in ("normal_force", "friction_force", "mu", "turn_radius"):
            assert_close(getattr(c1, key), getattr(c2, key), key)
        seen["sliding"] += int(np.sum(c1.sliding))
        seen["sticking"] += int(np.sum(~c1.sliding))
        seen["corner"] += int(np.sum(c1.turn_radius > 0.0))
        seen["inside"] += int(np.sum(g1["gap"] < -prob.radius))
        seen["palm"] += int(np.sum(c1.candidate == 2 * n + 2))
        seen["donor"] += int(np.sum(mem.donor[c1.candidate] >= 0)) if len(mem.donor) else 0
    assert min(seen.values()) > 0, seen  # every branch compared at least once
