"""Grasps under gravity: one plan (:func:`grasp_experiment`), and the paper's five
objects at one opening (:func:`grasp_all`)."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from vel_gripper_common.modes import GripperMode
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab.common import KPA, cached_law, parallel_map
from vel_gripper_sim.lab.fidelity import record
from vel_gripper_sim.lab.plots import figure, save
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.quasi_static import choose_fidelity
from vel_gripper_sim.quasi_static.choice import DYNAMIC
from vel_gripper_sim.scenes import (
    FIXED_OPENING_M,
    GRASP_PLANS,
    HELD_SPEED_M_S,
    HOLD_S,
    GraspPlan,
    close_on,
    plan_scene,
)
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

#: The fixed-opening grasps: the pressures tried per object and mode.
GRASP_PRESSURES_PA = (60e3, 100e3, 130e3)


def grasp_experiment(
    model: FingerModel,
    plan: GraspPlan,
    spec: ObjectSpec | None = None,
    gravity_m_s2: float = 9.81,
    law: FoldLaw | None = None,
) -> dict[str, Any]:
    """Close on the object at its support, release it under gravity, hold HOLD_S."""
    spec, opening = plan_scene(model, plan, spec)
    world = GripperWorld(
        model, SceneConfig(opening_m=opening, gravity_m_s2=gravity_m_s2, obj=spec), law
    )
    world.set_mode(plan.mode)
    close_on(world, plan.pressure_pa)
    before = world.state()
    world.release_object()
    world.step(HOLD_S / 2.0)
    mid = world.state(with_contacts=False).object_pose
    world.step(HOLD_S / 2.0)
    after = world.state()
    assert before.object_pose is not None and after.object_pose is not None and mid is not None
    drop = math.hypot(
        after.object_pose[0] - before.object_pose[0], after.object_pose[1] - before.object_pose[1]
    )
    # Mean speed over the second half: contact chatter does not count as sliding.
    speed = math.hypot(after.object_pose[0] - mid[0], after.object_pose[1] - mid[1]) / (
        HOLD_S / 2.0
    )
    touching = all(f.normal_force_n > 0.0 for f in after.fingers)
    held = speed < HELD_SPEED_M_S and touching
    return {
        "object": plan.obj,
        "mass_g": spec.mass_kg * 1e3,
        "mode": plan.mode,
        "kind": plan.kind,
        "pressure_kpa": plan.pressure_pa / KPA,
        "opening_mm": opening * 1e3,
        "held": held,
        "displacement_mm": drop * 1e3,
        "final_speed_m_s": speed,
        "normal_force_n": [f.normal_force_n for f in after.fingers],
        "friction_force_n": [f.friction_force_n for f in after.fingers],
        "contact_length_mm": [f.contact_length_m * 1e3 for f in after.fingers],
        "grasp_wrench": list(after.grasp_wrench),
        "weight_n": spec.mass_kg * gravity_m_s2,
        "outline": {
            "fingers": [world.finger_outline(i) for i in range(2)],
            "object": world.object_outline(),
        },
    }


def grasp_all(
    model: FingerModel,
    opening_m: float = FIXED_OPENING_M,
    pressures_pa: Sequence[float] = GRASP_PRESSURES_PA,
    jobs: int = 1,
) -> dict[str, Any]:
    """The paper's five objects at ONE opening, as on a real gripper: each in both modes
    at each pressure, at its plan's placement (GRASP_PLANS give the grasp kind and the
    knife's depth; their per-object openings are the demo's, not used here)."""
    cases = [
        (model, replace(plan, mode=mode, pressure_pa=p, opening_m=opening_m))
        for plan in GRASP_PLANS
        for mode in GripperMode
        for p in pressures_pa
    ]
    rows = parallel_map(_run_grasp_case, cases, jobs)
    summary = []
    for plan in GRASP_PLANS:
        held = [r for r in rows if r["object"] == plan.obj and r["held"]]
        summary.append(
            {
                "object": plan.obj,
                "held_by": [f"{r['mode']} {r['pressure_kpa']:.0f} kPa" for r in held],
                "held": bool(held),
            }
        )
    return {
        "experiment": "grasp",
        "opening_mm": opening_m * 1e3,
        "hold_s": HOLD_S,
        "held_speed_m_s": HELD_SPEED_M_S,
        "rows": rows,
        "summary": summary,
    }


def _run_grasp_case(case: tuple[FingerModel, GraspPlan]) -> dict[str, Any]:
    model, plan = case
    start = time.perf_counter()
    row = grasp_experiment(model, plan, law=cached_law(model))
    return {**row, **_fidelity(model, plan), "wall_s": time.perf_counter() - start}


def _fidelity(model: FingerModel, plan: GraspPlan) -> dict[str, Any]:
    """The rule's choice for a hold, recorded; the dynamic world answers every hold: the
    row measures what the quasi-static fidelity does not report (the speed over the hold,
    the outlines), and on the bottle at this opening it answers none of the six grasps
    (fingers touching, no equilibrium at the release: docs/sim-experiments.md)."""
    spec, opening = plan_scene(model, plan, None)
    config = SceneConfig(opening_m=opening, obj=spec)
    choice = choose_fidelity(model, config, plan.mode, cached_law(model))
    why = f"holds are dynamic in the lab; the rule's choice: {choice.fidelity} ({choice.reason})"
    return record(choice, DYNAMIC, why)


def plot_grasp(result: dict[str, Any], path: Path) -> None:
    """One panel per object: its first holding grasp (or its last try if none holds)."""
    names = list(dict.fromkeys(r["object"] for r in result["rows"]))
    shown = []
    for name in names:
        tried = [r for r in result["rows"] if r["object"] == name]
        shown.append(next((r for r in tried if r["held"]), tried[-1]))
    fig, axes = figure(1, len(shown), figsize=(3.2 * len(shown), 4.2), squeeze=False)
    for ax, row in zip(axes[0], shown, strict=True):
        for finger in row["outline"]["fingers"]:
            for poly in finger:
                xs, ys = zip(*[*poly, poly[0]], strict=True)
                ax.fill(np.array(xs) * 1e3, np.array(ys) * 1e3, color="tab:blue", alpha=0.6)
        for poly in row["outline"]["object"]:
            xs, ys = zip(*[*poly, poly[0]], strict=True)
            ax.fill(np.array(xs) * 1e3, np.array(ys) * 1e3, color="tab:brown", alpha=0.7)
        verdict = "held" if row["held"] else "DROPPED"
        ax.set_title(
            f"{row['object']}\n{row['kind']}, {row['mode']}, "
            f"{row['pressure_kpa']:.0f} kPa: {verdict}",
            fontsize=8,
        )
        ax.set_aspect("equal")
        ax.set_xlim(-70, 70)
        ax.set_ylim(-200, 10)
        ax.set_xlabel("x (mm)")
    fig.suptitle(f"Grasps at one {result['opening_mm']:.0f} mm opening, 1 s under gravity (sim)")
    save(fig, path)
