"""The quasi-static Newton tangent is the residual's derivative: every column of
``-dR/dq`` against a central difference of the residual, in sliding and sticking states
off the cone's edge (two half Newton steps past a committed state, where a difference
would straddle the stick/slip switch). Without the term of the contact forces turning
with their normal the worst column is off by 0.07-0.2 % in these states (and up to 410 %
in others, measured); with it, under 0.04 %.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.quasi_static import QuasiStaticGrasp, kernel, solver
from vel_gripper_sim.scenes import PULL_CLEARANCE_M, pull_cylinder, table_top_depth_m
from vel_gripper_sim.world_types import SceneConfig

D = 0.03
#: Central-difference step on q (rad, m): well above round-off of the residual, well
#: below the distance to a stick/slip switch after the half steps.
STEP = 1e-9
#: Worst column's relative error allowed: measured 0.8-3.3e-4 with the turning term,
#: 6.7e-4-2.1e-3 without it (the remaining error: the stick force's own turn, the
#: object's arm, not modelled).
COLUMN_RTOL = 5e-4


def worst_column_error(g: QuasiStaticGrasp) -> tuple[float, int]:
    """Two half Newton steps from the grasp's state at its load, then the worst column's
    relative error of the tangent (without its Levenberg shift) and how many contacts
    slide there."""
    prob, mem, q = g.prob, g.mem, g.q.copy()
    for _ in range(2):
        r, t, _, _ = solver.assemble(prob, q, mem)
        q = q + 0.5 * kernel.limit(np.linalg.solve(t, r), prob.n_free, prob.released)
    _, tan, contacts, _ = solver.assemble(prob, q, mem)
    tan = tan - solver.REGULARISATION * np.eye(len(q))
    num = np.zeros_like(tan)
    for j in range(len(q)):
        dq = np.zeros_like(q)
        dq[j] = STEP
        num[:, j] = -(solver.assemble(prob, q + dq, mem)[0] - solver.assemble(prob, q - dq, mem)[0])
    num /= 2.0 * STEP
    norms = np.linalg.norm(num, axis=0)
    # A column that is zero (the object's turn while every contact slides) is judged
    # against the tangent's scale.
    col = np.linalg.norm(tan - num, axis=0) / np.maximum(norms, 1e-9 * norms.max())
    return float(col.max()), int(np.sum(contacts.sliding))


def grasp(model: FingerModel, law: FoldLaw, mode: str, gravity: float) -> QuasiStaticGrasp:
    spec = replace(pull_cylinder(D, 0.8), depth_m=table_top_depth_m(model, D), mass_kg=0.3)
    cfg = SceneConfig(opening_m=D + 2 * PULL_CLEARANCE_M, gravity_m_s2=gravity, obj=spec)
    g = QuasiStaticGrasp(model, cfg, law)
    g.set_mode(mode)
    return g


def test_tangent_while_closing_full_mode(model: FingerModel, law: FoldLaw) -> None:
    g = grasp(model, law, "full", 0.0)
    g.close_on(50e3)
    g.prob.pressure_pa = 55e3
    err, sliding = worst_column_error(g)
    assert sliding == 2  # both contacts slide along the cylinder as the fingers close
    assert err < COLUMN_RTOL


@pytest.mark.parametrize(("mode", "gravity"), [("full", 9.81), ("tip", 0.0)])
def test_tangent_under_a_pull(model: FingerModel, law: FoldLaw, mode: str, gravity: float) -> None:
    g = grasp(model, law, mode, gravity)
    g.close_on(100e3)
    g.release_object()
    g.prob.pull = np.array([0.0, -5.0])
    err, _ = worst_column_error(g)
    assert err < COLUMN_RTOL
