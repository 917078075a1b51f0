"""The stability detectors (quasi_static/stability.py, screen.py; issue 29 item 5): each
on a constructed case that must trigger it and one that must not."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.quasi_static import QuasiStaticGrasp
from vel_gripper_sim.quasi_static.choice import DYNAMIC, QUASI_STATIC
from vel_gripper_sim.quasi_static.screen import run_once, screened_choice
from vel_gripper_sim.quasi_static.stability import (
    FOLD_LIMIT,
    FRICTION_LIMIT,
    INTERLOCK_M,
    INTERLOCKING,
    NO_EQUILIBRIUM,
    OBJECT_JUMP_M,
    PATH_DEPENDENT,
    SNAP_THROUGH,
    STALL_LIMIT,
    StepRecord,
    interlocking,
    lowest_eigenvalue,
    path_dependent,
    pull_limit_type,
    snap_through,
)
from vel_gripper_sim.scenes import (
    GRASP_PLANS,
    PULL_CLEARANCE_M,
    plan_scene,
    pull_cylinder,
    pull_out_config,
    table_top_depth_m,
)
from vel_gripper_sim.world_types import SceneConfig


def record(low: float, obj_m: float = 0.0, joint: float = 0.01, **kw: object) -> StepRecord:
    base = StepRecord("pressure", 1e4, 0, low, 1.0, obj_m, joint, 2, 0)
    return replace(base, **kw)  # type: ignore[arg-type]


def test_lowest_eigenvalue_is_unit_free_and_signs_the_determinant() -> None:
    k = np.array([[4e6, 1e3], [1e3, 2.0]])  # N/m beside N m/rad: scaled to one unit
    low, sign = lowest_eigenvalue(k)
    assert sign == 1.0 and 0.0 < low < 1.0
    low, sign = lowest_eigenvalue(np.array([[1.0, 2.0], [2.0, 1.0]]))
    assert sign == -1.0 and low == pytest.approx(-1.0)


def test_snap_through_on_an_eigenvalue_sign_change_and_not_on_a_smooth_fall() -> None:
    smooth = [record(x) for x in (1e-3, 5e-4, 2e-4, 1e-4)]
    assert snap_through(smooth) is None
    flag = snap_through([*smooth, record(-1e-5)])
    assert flag is not None and flag.kind == SNAP_THROUGH
    assert "sign change" in flag.reason


def test_snap_through_on_a_jump() -> None:
    assert snap_through([record(1e-3, obj_m=0.5 * OBJECT_JUMP_M)] * 3) is None
    flag = snap_through([record(1e-3), record(1e-3, obj_m=2.0 * OBJECT_JUMP_M)])
    assert flag is not None and "jumped 2.00 mm > 1 mm" in flag.reason
    joints = [record(1e-3, joint=0.012) for _ in range(8)]
    assert snap_through(joints) is None
    flag = snap_through([*joints, record(1e-3, joint=0.3)])
    assert flag is not None and "a joint jumped 0.300 rad" in flag.reason


def test_pull_limit_types() -> None:
    start = record(1e-3, kind="release")
    sliding = record(9e-4, kind="pull search", sliding=2)
    assert pull_limit_type([start, sliding])[0] == FRICTION_LIMIT
    fold = record(5e-5, kind="pull search", sliding=0)
    assert pull_limit_type([start, fold])[0] == FOLD_LIMIT
    sticking = record(9e-4, kind="pull search", sliding=0)
    assert pull_limit_type([start, sticking])[0] == STALL_LIMIT
    assert pull_limit_type([start, sticking], failed=(2, 2))[0] == FRICTION_LIMIT


def test_interlocking_near_a_pivot_only() -> None:
    pivots = np.array([[0.0, 0.0], [0.0, -0.02]])
    near = np.array([[0.5 * INTERLOCK_M, -0.02]])
    flag = interlocking(near, pivots)
    assert flag is not None and flag.kind == INTERLOCKING
    assert interlocking(np.array([[0.0, -0.01]]), pivots) is None
    assert interlocking(np.zeros((0, 2)), pivots) is None


def test_path_dependence_one_step_against_ten_on_the_tip_hold(
    model: FingerModel, law: FoldLaw
) -> None:
    """The tip hold (30 mm, 0.3 kg, 100 kPa, let go under gravity) closed in one step
    reads 16.00 N a finger, in 10 kPa steps 15.64 N (docs/quasi-static.md): 2.3 % apart,
    flagged above a 1 % threshold, not above the tip grasp's expected 2.5 %; 10 kPa
    against 2.5 kPa steps (15.51 N, 0.8 %) is not flagged at 1 %."""
    spec = ObjectSpec("cylinder", 0.3, diameter_m=0.03, depth_m=table_top_depth_m(model, 0.03))
    cfg = SceneConfig(opening_m=0.03 + 2 * PULL_CLEARANCE_M, gravity_m_s2=9.81, obj=spec)

    def closed(step_pa: float) -> float:
        g = QuasiStaticGrasp(model, cfg, law)
        g.set_mode("tip")
        g.close_on(100e3, step_pa)
        g.release_object()
        return float(np.mean(g.state().normal_force_n))

    one, ten, forty = closed(100e3), closed(10e3), closed(2.5e3)
    flag = path_dependent(one, ten, 1.0)
    assert flag is not None and flag.kind == PATH_DEPENDENT
    assert flag.value == pytest.approx(2.3, abs=0.2)
    assert path_dependent(one, ten, 2.5) is None
    assert path_dependent(ten, forty, 1.0) is None


def test_no_equilibrium_in_the_full_mode_release_falls_back(
    model: FingerModel, law: FoldLaw
) -> None:
    """Full mode at 130 kPa on the 30 mm cylinder: the fingertips' cradle pushes the
    released cylinder past a limit point (docs/quasi-static.md); at 100 kPa it holds."""
    cfg = pull_out_config(model, pull_cylinder(0.03))
    failed = run_once(model, cfg, "full", 130e3, law, 10e3, False)
    assert [f.kind for f in failed.flags] == [NO_EQUILIBRIUM]
    assert "in the release" in failed.flags[0].reason
    choice, found = screened_choice(model, cfg, "full", 130e3, law)
    assert choice.fidelity == DYNAMIC and "no equilibrium" in choice.reason
    choice, found = screened_choice(model, cfg, "full", 100e3, law)
    assert choice.fidelity == QUASI_STATIC and found is not None and found.unique


def test_interlocking_on_the_block_in_the_pull_out_scene_not_in_its_hold(
    model: FingerModel, law: FoldLaw
) -> None:
    """The 202 g block in the lab's pull-out scene, tip mode: the fingertip's box corner
    at its hinge presses on the block's face (0.03 mm from the pivot, measured); in its
    grasp plan's hold the nearest contact is 2.9 mm from a pivot."""
    plan = next(p for p in GRASP_PLANS if p.obj == "block_202g")
    spec, opening = plan_scene(model, plan)
    caught = run_once(model, pull_out_config(model, spec), "tip", 100e3, law, 10e3, False)
    assert [f.kind for f in caught.flags] == [INTERLOCKING]
    hold = SceneConfig(opening_m=opening, obj=spec)
    held = run_once(model, hold, plan.mode, plan.pressure_pa, law, 10e3, False)
    assert held.flags == [] and held.nearest_pivot_m is not None
    assert held.nearest_pivot_m > INTERLOCK_M


def test_the_tip_pull_out_is_a_friction_limit(model: FingerModel, law: FoldLaw) -> None:
    """The 30 mm tip pull-out at 100 kPa (32.41 N): every contact slides at the last load
    held (the search's stick-slip point); a grasp held to the ceiling has no limit type."""
    cfg = pull_out_config(model, pull_cylinder(0.03))
    out = run_once(model, cfg, "tip", 100e3, law, 10e3, True)
    assert out.pull_out_n == pytest.approx(32.41, abs=0.05)
    assert out.pull_limit is not None and out.pull_limit[0] == FRICTION_LIMIT
    held = run_once(model, cfg, "tip", 130e3, law, 10e3, True)
    assert held.pull_out_n is None and held.pull_limit is None


def test_a_declined_scene_is_sent_to_dynamic(model: FingerModel, law: FoldLaw) -> None:
    """The bottle's power grasp: its fingertips meet under it (finger-finger contact
    beside a round object is declined), so the screen sends it to dynamic, saying why."""
    plan = next(p for p in GRASP_PLANS if "bottle" in p.obj)
    spec, opening = plan_scene(model, plan)
    cfg = SceneConfig(opening_m=opening, obj=spec)
    choice, found = screened_choice(model, cfg, plan.mode, plan.pressure_pa, law)
    assert found is not None and found.scene_step.declined is not None
    assert choice.fidelity == DYNAMIC and "declined" in choice.reason
