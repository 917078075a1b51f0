"""Fill the quasi-static fidelity's numba cache once, at install time.

The compiled kernels (``vel_gripper_sim.quasi_static``, ``@numba.njit(cache=True)``)
compile on their first use in a fresh clone: about 37 s of CPU, measured. Without this
step every pytest worker would pay it in the first quasi-static test it runs; with it,
they load the cache (about 0.35 s). It runs one scene of each kind the kernels serve (a
round object closed on, let go and pulled out; a box object held), so every entry point
is compiled with the argument types the fidelity uses. ``make install`` runs it again
when a quasi-static source changes.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.quasi_static import QuasiStaticGrasp
from vel_gripper_sim.scenes import (
    GRASP_PLANS,
    PULL_CLEARANCE_M,
    plan_scene,
    pull_cylinder,
    table_top_depth_m,
)
from vel_gripper_sim.world_types import SceneConfig

CYLINDER_M = 0.03
PRESSURE_PA = 100e3
MAX_PULL_N = 40.0


def main() -> int:
    t0 = time.perf_counter()
    model = FingerModel()
    law = FoldLaw(model)
    spec = replace(pull_cylinder(CYLINDER_M), depth_m=table_top_depth_m(model, CYLINDER_M))
    cfg = SceneConfig(opening_m=CYLINDER_M + 2 * PULL_CLEARANCE_M, gravity_m_s2=0.0, obj=spec)
    g = QuasiStaticGrasp(model, cfg, law)
    g.set_mode("tip")
    g.close_on(PRESSURE_PA)
    g.release_object()
    g.pull_out_force(MAX_PULL_N)
    plan = next(p for p in GRASP_PLANS if p.obj.startswith("block"))
    box, opening = plan_scene(model, plan)
    h = QuasiStaticGrasp(model, SceneConfig(opening_m=opening, obj=box), law)
    h.set_mode(plan.mode)
    h.close_on(plan.pressure_pa)
    h.release_object()
    print(f"quasi-static kernels compiled or loaded in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
