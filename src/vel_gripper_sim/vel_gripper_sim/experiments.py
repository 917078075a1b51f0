"""The paper's experiments in the planar world, plus the stability map.

Each experiment is a function returning a JSON-safe dict and has a chart;
:func:`main` is the CLI::

    python -m vel_gripper_sim.experiments bending --out out/
    python -m vel_gripper_sim.experiments all --out out/

writes ``out/sim_<name>.json`` and ``out/sim_<name>.png``. All results are
*simulation* results of the placeholder finger model, not measurements.
"""

from __future__ import annotations

import argparse
import functools
import itertools
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS, GripperMode, locked_folds
from vel_gripper_model import PAPER_TESTED_MAX_PRESSURE_PA, FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.objects import PRESETS, ObjectSpec
from vel_gripper_sim.outlines import centroid
from vel_gripper_sim.resolution import (
    Resolution,
    chain_layout,
    chain_modes,
    max_joint_stiffness,
    stable_dt_s,
)
from vel_gripper_sim.world import (
    OBJECT_CLEARANCE_M,
    GripperWorld,
    SceneConfig,
    SimulationUnstableError,
)

KPA = 1e3
#: The paper's bending test: 0-130 kPa in 10 kPa steps.
BENDING_STEP_PA = 10e3
BENDING_PRESSURES_PA = tuple(
    float(p)
    for p in np.arange(0.0, PAPER_TESTED_MAX_PRESSURE_PA + BENDING_STEP_PA / 2, BENDING_STEP_PA)
)
#: Wide enough that the two curled fingers never touch (m).
FREE_OPENING_M = 0.25
#: Pressure ramp used to close on objects (Pa per step, s per step).
RAMP_STEP_PA = 10e3
RAMP_STEP_S = 0.05
SETTLE_TIMEOUT_S = 3.0
#: After release the object is held if, over the second half of HOLD_S, it
#: moved slower than HELD_SPEED_M_S on average and the fingers still press on it.
HOLD_S = 1.0
HELD_SPEED_M_S = 0.005
#: Pinch grasps: how far the free-bending fingertips would pass into the object (m).
PINCH_SQUEEZE_M = 0.003
#: Pull-out: ramp rate (N/s), give-up force (N), escape distance down or sideways (m)
#: and how often the load (and the area friction) is updated (s).
PULL_RATE_N_PER_S = 5.0
PULL_MAX_N = 40.0
PULL_SLIP_M = 0.01
PULL_CHUNK_S = 0.01
#: Pull-out: the fingers start this far clear of the cylinder on each side (m).
PULL_CLEARANCE_M = 0.0005
#: Pull-out: the cylinder's bottom sits this far above the straight fingertips (m),
#: where both modes bend.
PULL_TIP_INSET_M = 0.005
#: "Touching" is decided on the normal forces averaged over TOUCH_WINDOW_S (sampled
#: every TOUCH_SAMPLE_S) before the release: both fingers above TOUCH_MIN_N.
TOUCH_WINDOW_S = 0.1
TOUCH_SAMPLE_S = 0.005
TOUCH_MIN_N = 0.05
#: The issue's sweep: diameters 20-60 mm, pressures 40-130 kPa.
PULL_DIAMETERS_M = (0.02, 0.03, 0.04, 0.05, 0.06)
PULL_PRESSURES_PA = (40e3, 70e3, 100e3, 130e3)
#: The pull-out setups: the table-top placement and the D + 1 mm opening; the mode's
#: best depth; the table-top placement at one fixed opening.
TABLE_TOP = "table-top"
BEST_DEPTH = "best-depth"
FIXED_OPENING = "fixed-opening"
#: The best-depth search: centre depths in 10 mm steps (the review swept 5 mm; 10 mm
#: halves the cost and the best depths it found were 10 mm apart or more), at one
#: reference pressure, the depth then used at every pressure.
BEST_DEPTH_STEP_M = 0.01
BEST_DEPTH_REF_PA = 100e3
#: One opening for every object, as on a real gripper: the widest of the paper's
#: objects and pull-out cylinders (60 mm) plus 1 mm a side.
FIXED_OPENING_M = 0.062
#: The diameter trend needs a contact-area effect at 100-130 kPa (README): the area
#: friction of a soft skin, tau times the finger depth times the face length within
#: SKIN_DEPTH_M of the object. The paper gives neither: the skin depth is about how far
#: an inflated NinjaFlex wall gives (physics-review.md §4), and tau is swept, 3 kPa being
#: the review's estimate of the least that would give a 10 % rise.
SKIN_DEPTH_M = 1e-3
AREA_SHEAR_SWEEP_PA = (0.0, 1e3, 3e3, 10e3)
NOMINAL_SHEAR_PA = 3e3
TREND_PRESSURES_PA = (100e3, 130e3)
#: Conformity: the straight fingers start this far clear of the sample (m).
CONFORMITY_CLEARANCE_M = 0.0005
#: Conformity is the inner-face length within this of the sample (m), touching or not:
#: below the start clearance, so a straight section resting at it does not count
#: (the model's contact_length tolerance, physics-review.md §5).
CONFORMITY_TOLERANCE_M = 0.25e-3
#: The pressures and centre depths (fractions of the finger length) each lock count
#: may use on a sample, as the paper picks the effective length per sample.
CONFORMITY_PRESSURES_PA = (50e3, 70e3, 100e3, 130e3)
CONFORMITY_DEPTHS_FRAC = (0.3, 0.45, 0.6, 0.75, 0.9)
#: The half-disc: radius matched to the full finger's free curl at this pressure, its
#: flat side (the equator) this far under the palm, at the finger base.
HALF_DISC_MATCH_PA = 50e3
HALF_DISC_TOP_M = 0.0015
HALF_DISC_ARC_POINTS = 61
#: The fixed-opening grasps: the pressures tried per object and mode.
GRASP_PRESSURES_PA = (60e3, 100e3, 130e3)
#: The paper's two kinds of conformity sample.
CONSTANT = "constant curvature"
IRREGULAR = "irregular"


def default_model() -> FingerModel:
    return FingerModel()


@functools.lru_cache(maxsize=4)
def cached_law(model: FingerModel) -> FoldLaw:
    """One FoldLaw per model and process (a sweep's workers each build their own)."""
    return FoldLaw(model)


def parallel_map(func: Callable[[Any], Any], cases: Sequence[Any], jobs: int = 1) -> list[Any]:
    """``func`` over ``cases`` in order, in ``jobs`` processes (1: in this one)."""
    if jobs <= 1:
        return [func(c) for c in cases]
    with ProcessPoolExecutor(jobs) as pool:
        return list(pool.map(func, cases))


# -- bending sweep ------------------------------------------------------------------
def bending_sweep(
    model: FingerModel,
    pressures_pa: Sequence[float] = BENDING_PRESSURES_PA,
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS,
    resolution: Resolution | None = None,
    law: FoldLaw | None = None,
) -> dict[str, Any]:
    """Free bending, gravity off (the paper's horizontal test), sim against model."""
    law = law or FoldLaw(model)
    rows: list[dict[str, Any]] = []
    for mode in GripperMode:
        world = GripperWorld(
            model,
            SceneConfig(
                opening_m=FREE_OPENING_M,
                gravity_m_s2=0.0,
                tip_free_folds=tip_free_folds,
                resolution=resolution,
            ),
            law,
        )
        world.set_mode(mode)
        for p in pressures_pa:
            world.set_pressure(p)
            settled = world.settle(SETTLE_TIMEOUT_S)
            st = world.state(with_contacts=False)
            sim = 0.5 * (st.fingers[0].bend_angle_rad + st.fingers[1].bend_angle_rad)
            ref = float(model.angle(p, world.locked_folds))
            locked = st.fingers[0].fold_angle_rad[: world.locked_folds]
            rows.append(
                {
                    "mode": mode,
                    "pressure_kpa": p / KPA,
                    "model_angle_deg": math.degrees(ref),
                    "sim_angle_deg": math.degrees(sim),
                    "error_pct": 100.0 * (sim - ref) / ref if ref > 0 else 0.0,
                    "abs_error_deg": math.degrees(abs(sim - ref)),
                    "locked_max_abs_deg": math.degrees(float(np.max(np.abs(locked), initial=0.0))),
                    "settled": settled,
                }
            )
    errors = [abs(float(r["error_pct"])) for r in rows]
    return {
        "experiment": "bending",
        "tip_free_folds": tip_free_folds,
        "resolution": _res_dict(world.resolution),
        "rows": rows,
        "max_abs_error_pct": max(errors),
        "all_settled": all(r["settled"] for r in rows),
    }


def plot_bending(result: dict[str, Any], path: Path) -> None:
    fig, (ax, ax_err) = _figure(1, 2, figsize=(10, 4))
    for mode, color in (("full", "tab:blue"), ("tip", "tab:orange")):
        rows = [r for r in result["rows"] if r["mode"] == mode]
        p = [r["pressure_kpa"] for r in rows]
        ax.plot(p, [r["model_angle_deg"] for r in rows], "-", color=color, label=f"model, {mode}")
        ax.plot(p, [r["sim_angle_deg"] for r in rows], "o", color=color, label=f"sim, {mode}")
        ax_err.plot(p, [r["error_pct"] for r in rows], "o-", color=color, label=mode)
    ax.set(xlabel="pressure (kPa)", ylabel="bending angle (deg)", title="Free bending")
    ax.legend()
    ax_err.axhspan(-1, 1, color="0.9", label="1 % target")
    ax_err.set(xlabel="pressure (kPa)", ylabel="sim - model (%)", title="Calibration error")
    ax_err.legend()
    _save(fig, path)


# -- grasping -----------------------------------------------------------------------
@dataclass(frozen=True)
class GraspPlan:
    """How to grasp one object: mode, pressure (Pa), grasp type and opening (m).

    ``opening_m`` None (pinch): the fingertips' free-bending reach at the
    pressure, from ``FingerModel.centerline``, minus PINCH_SQUEEZE_M a side.
    """

    obj: str
    mode: GripperMode
    pressure_pa: float
    kind: str  # pinch (fingertips) or power (wrapped)
    opening_m: float | None = None
    depth_m: float | None = None


#: The paper's objects and the grasps the sim holds them with (documented
#: in the README; sizes are placeholders, masses the paper's).
GRASP_PLANS = (
    GraspPlan("plate_22g", GripperMode.TIP, 100e3, "pinch"),
    GraspPlan("knife_78g", GripperMode.FULL, 100e3, "pinch", depth_m=0.11),
    GraspPlan("block_202g", GripperMode.FULL, 100e3, "power", 0.06),
    GraspPlan("block_207g", GripperMode.FULL, 100e3, "power", 0.055),
    GraspPlan("spray_bottle_435g", GripperMode.FULL, 120e3, "power", 0.066),
)


def pinch_opening_m(
    model: FingerModel,
    spec: ObjectSpec,
    mode: GripperMode | str,
    pressure_pa: float,
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS,
) -> float:
    """Opening at which free fingertips would squeeze PINCH_SQUEEZE_M into the object."""
    locked = locked_folds(model.geometry.n_folds, tip_free_folds, mode)
    reach = float(np.max(model.centerline(pressure_pa, locked)[:, 1]))
    return spec.extent_m[0] + 2.0 * max(reach - PINCH_SQUEEZE_M, 0.001)


def plan_scene(
    model: FingerModel, plan: GraspPlan, spec: ObjectSpec | None = None
) -> tuple[ObjectSpec, float]:
    """The plan's object (``spec`` or its preset, at the plan's depth if it sets one)
    and opening (m): the plan's fixed one, else the pinch opening."""
    spec = spec or PRESETS[plan.obj]
    if plan.depth_m is not None:
        spec = replace(spec, depth_m=plan.depth_m)
    return spec, plan.opening_m or pinch_opening_m(model, spec, plan.mode, plan.pressure_pa)


def close_on(world: GripperWorld, pressure_pa: float) -> None:
    """Ramp the pressure up from where it is in RAMP_STEP_PA steps, then let the
    fingers settle."""
    p = world.pressure_pa
    while p < pressure_pa:
        p = min(pressure_pa, p + RAMP_STEP_PA)
        world.set_pressure(p)
        world.step(RAMP_STEP_S)
    world.settle(SETTLE_TIMEOUT_S)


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
    return grasp_experiment(model, plan, law=cached_law(model))


def plot_grasp(result: dict[str, Any], path: Path) -> None:
    """One panel per object: its first holding grasp (or its last try if none holds)."""
    names = list(dict.fromkeys(r["object"] for r in result["rows"]))
    shown = []
    for name in names:
        tried = [r for r in result["rows"] if r["object"] == name]
        shown.append(next((r for r in tried if r["held"]), tried[-1]))
    fig, axes = _figure(1, len(shown), figsize=(3.2 * len(shown), 4.2), squeeze=False)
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
    _save(fig, path)


# -- conformity ---------------------------------------------------------------------
@dataclass(frozen=True)
class Sample:
    """A conformity sample: its spec, a fixed centre depth (m; None: the depths of
    CONFORMITY_DEPTHS_FRAC are tried) and whether the paper counts it as constant
    curvature or irregular."""

    spec: ObjectSpec
    depth_m: float | None = None
    kind: str = IRREGULAR


def half_disc_radius_m(model: FingerModel, pressure_pa: float = HALF_DISC_MATCH_PA) -> float:
    """Radius of the circle through the full finger's fold hinges in free bending: the
    chord (fold pitch) subtends the fold angle."""
    phi = float(model.fold_angle(pressure_pa))
    return finger_dims(model).fold_pitch_m / (2.0 * math.sin(phi / 2.0))


def rounded_box(
    width_m: float, height_m: float, corner_m: float
) -> tuple[tuple[float, float], ...]:
    """A box with quarter-circle corners (5 points each), centred on the origin."""
    hx, hy = width_m / 2.0 - corner_m, height_m / 2.0 - corner_m
    pts = []
    for cx, cy, a0 in ((hx, hy, 0.0), (-hx, hy, 90.0), (-hx, -hy, 180.0), (hx, -hy, 270.0)):
        for a in np.radians(a0 + np.linspace(0.0, 90.0, 5)):
            pts.append((cx + corner_m * math.cos(a), cy + corner_m * math.sin(a)))
    return tuple(pts)


def conformity_samples(model: FingerModel) -> dict[str, Sample]:
    """Samples of different curvature (mass irrelevant: they are held fixed).

    ``half_disc``: constant curvature as a single finger meets it, the flat side (the
    equator) at the finger base and the radius the full finger's free curl at
    HALF_DISC_MATCH_PA; in a two-finger hand a cylinder's equator sits a radius below
    the palm, where a straight-then-curled finger fits it as well (physics-review.md §5).
    ``flat_flank``: flat sides rounding into 20 mm corners, the review's box.
    """
    egg = [
        (0.022 * math.cos(a) * (1.0 + 0.25 * math.sin(a)), 0.03 * math.sin(a))
        for a in np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    ]
    r = half_disc_radius_m(model)
    arc = [
        (r * math.cos(a), -r * math.sin(a)) for a in np.linspace(0.0, math.pi, HALF_DISC_ARC_POINTS)
    ]
    return {
        # The world centres a polygon on its area centroid: depth_m is the centroid's.
        "half_disc": Sample(
            ObjectSpec("polygon", 0.1, vertices_m=tuple(arc)),
            HALF_DISC_TOP_M - centroid(arc)[1],
            CONSTANT,
        ),
        "cylinder_30mm": Sample(ObjectSpec("cylinder", 0.1, diameter_m=0.03), kind=CONSTANT),
        "cylinder_50mm": Sample(ObjectSpec("cylinder", 0.1, diameter_m=0.05), kind=CONSTANT),
        "cylinder_80mm": Sample(ObjectSpec("cylinder", 0.1, diameter_m=0.08), kind=CONSTANT),
        "block_40mm": Sample(ObjectSpec("block", 0.1, width_m=0.04, height_m=0.06)),
        "flat_flank": Sample(ObjectSpec("polygon", 0.1, vertices_m=rounded_box(0.05, 0.07, 0.02))),
        "egg_contour": Sample(ObjectSpec("polygon", 0.1, vertices_m=tuple(egg))),
    }


@dataclass(frozen=True)
class ConformityCase:
    """One sample, lock count and depth, pressed at every pressure in turn (picklable)."""

    model: FingerModel
    name: str
    sample: Sample
    locked: int
    depth_m: float
    pressures_pa: tuple[float, ...]


def run_conformity_case(case: ConformityCase) -> list[dict[str, Any]]:
    """Close on the fixed sample in steps up to each pressure; the face length within
    CONFORMITY_TOLERANCE_M of it, the two fingers' mean, at each."""
    width, _ = case.sample.spec.extent_m
    mode, free = lock_setting(case.model, case.locked)
    config = SceneConfig(
        opening_m=width + 2.0 * CONFORMITY_CLEARANCE_M,
        gravity_m_s2=0.0,
        obj=replace(case.sample.spec, depth_m=case.depth_m),
        tip_free_folds=free,
    )
    world = GripperWorld(case.model, config, cached_law(case.model))
    world.set_mode(mode)
    rows = []
    for p in case.pressures_pa:
        close_on(world, p)
        near = world.face_length_near_object_m(CONFORMITY_TOLERANCE_M)
        pressing = [f.normal_force_n for f in world.state().fingers]
        rows.append(
            {
                "object": case.name,
                "kind": case.sample.kind,
                "locked_folds": case.locked,
                "pressure_kpa": p / KPA,
                "depth_mm": case.depth_m * 1e3,
                "contact_length_mm": float(np.mean(near)) * 1e3,
                "normal_force_n": pressing,
            }
        )
    return rows


def conformity(
    model: FingerModel,
    samples: dict[str, Sample] | None = None,
    locks: Sequence[int] | None = None,
    pressures_pa: Sequence[float] = CONFORMITY_PRESSURES_PA,
    depths_frac: Sequence[float] = CONFORMITY_DEPTHS_FRAC,
    jobs: int = 1,
) -> dict[str, Any]:
    """Contact length on fixed samples for every lock count, pressure and depth.

    Each sample's verdict compares full mode at its best pressure and depth with the
    best lock count (1..n-1) at its best: the lock count and pressure are chosen per
    sample, as the paper does. The sample stays on its support (the paper presses the
    finger on a fixed sample).
    """
    samples = conformity_samples(model) if samples is None else samples
    locks = list(range(model.geometry.n_folds)) if locks is None else list(locks)
    length = finger_dims(model).length_m
    cases = []
    for name, sample in samples.items():
        height = sample.spec.extent_m[1]
        depths = (
            [sample.depth_m]
            if sample.depth_m is not None
            else [max(f * length, height / 2.0 + 0.01) for f in depths_frac]
        )
        cases += [
            ConformityCase(model, name, sample, n, z, tuple(pressures_pa))
            for n in locks
            for z in depths
        ]
    rows = [r for rs in parallel_map(run_conformity_case, cases, jobs) for r in rs]
    summary = [conformity_verdict(name, samples[name].kind, rows) for name in samples]
    return {
        "experiment": "conformity",
        "tolerance_mm": CONFORMITY_TOLERANCE_M * 1e3,
        "clearance_mm": CONFORMITY_CLEARANCE_M * 1e3,
        "rows": rows,
        "summary": summary,
    }


def conformity_verdict(name: str, kind: str, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Full mode's best against the best lock count's best on one sample."""
    mine = [r for r in rows if r["object"] == name]

    def best(sel: list[dict[str, Any]]) -> dict[str, Any] | None:
        return max(sel, key=lambda r: r["contact_length_mm"], default=None)

    full = best([r for r in mine if r["locked_folds"] == 0])
    locked = best([r for r in mine if r["locked_folds"] > 0])
    full_mm = full["contact_length_mm"] if full else 0.0
    locked_mm = locked["contact_length_mm"] if locked else 0.0
    return {
        "object": name,
        "kind": kind,
        "full_mm": full_mm,
        "full_pressure_kpa": full["pressure_kpa"] if full else None,
        "best_locked_mm": locked_mm,
        "best_locked_folds": locked["locked_folds"] if locked else None,
        "best_locked_pressure_kpa": locked["pressure_kpa"] if locked else None,
        "locked_over_full": locked_mm / full_mm if full_mm > 0 else math.inf,
    }


def plot_conformity(result: dict[str, Any], path: Path) -> None:
    summary = result["summary"]
    x = np.arange(len(summary))
    fig, ax = _figure(1, 1, figsize=(9, 4))
    ax.bar(x - 0.2, [s["full_mm"] for s in summary], 0.4, color="tab:blue", label="full (best P)")
    ax.bar(
        x + 0.2,
        [s["best_locked_mm"] for s in summary],
        0.4,
        color="tab:orange",
        label="best lock count (best P)",
    )
    for i, s in enumerate(summary):
        ax.annotate(
            f"{s['best_locked_folds']}L", (i + 0.2, s["best_locked_mm"]), ha="center", fontsize=7
        )
    ax.set_xticks(x, [s["object"] for s in summary], rotation=15)
    ax.set(
        ylabel=f"face within {result['tolerance_mm']:.2g} mm, per finger (mm)",
        title="Conformity: lock count and pressure chosen per sample (sim)",
    )
    ax.legend()
    _save(fig, path)


# -- pull-out -----------------------------------------------------------------------
def pull_cylinder(diameter_m: float, friction: float = 0.8) -> ObjectSpec:
    """The pull-out cylinder (0.1 kg; its mass does not matter with gravity off)."""
    return ObjectSpec("cylinder", 0.1, friction, diameter_m=diameter_m)


def table_top_depth_m(model: FingerModel, height_m: float) -> float:
    """Centre depth of an object resting on the table: its bottom PULL_TIP_INSET_M above
    the straight fingertips, as a table-top object meets a gripper lowered onto it."""
    return finger_dims(model).length_m - height_m / 2.0 - PULL_TIP_INSET_M


def lock_setting(model: FingerModel, locked: int) -> tuple[GripperMode, int]:
    """(mode, tip_free_folds) that lock ``locked`` proximal folds (0: full mode)."""
    n = model.geometry.n_folds
    if locked == 0:
        return GripperMode.FULL, DEFAULT_TIP_FREE_FOLDS
    return GripperMode.TIP, n - locked


def pull_out_grasp(
    model: FingerModel,
    spec: ObjectSpec,
    pressure_pa: float,
    mode: GripperMode | str,
    *,
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS,
    depth_m: float | None = None,
    opening_m: float | None = None,
    law: FoldLaw | None = None,
    lock_law: str = SceneConfig.lock_law,
) -> GripperWorld:
    """An object closed on at ``pressure_pa``, still on its support, gravity off.

    ``depth_m`` None: the table-top placement; ``opening_m`` None: the object's width
    plus PULL_CLEARANCE_M a side.
    """
    width, height = spec.extent_m
    depth = table_top_depth_m(model, height) if depth_m is None else depth_m
    opening = width + 2.0 * PULL_CLEARANCE_M if opening_m is None else opening_m
    config = SceneConfig(
        opening_m=opening,
        gravity_m_s2=0.0,
        obj=replace(spec, depth_m=depth),
        lock_law=lock_law,
        tip_free_folds=tip_free_folds,
    )
    world = GripperWorld(model, config, law)
    world.set_mode(mode)
    close_on(world, pressure_pa)
    return world


def pull_out_scene(
    model: FingerModel,
    diameter_m: float,
    pressure_pa: float,
    mode: GripperMode | str,
    friction: float = 0.8,
    law: FoldLaw | None = None,
    lock_law: str = SceneConfig.lock_law,
) -> GripperWorld:
    """The pull-out grasp of a cylinder at the table-top placement and D + 1 mm opening."""
    return pull_out_grasp(
        model, pull_cylinder(diameter_m, friction), pressure_pa, mode, law=law, lock_law=lock_law
    )


def mean_grasp(world: GripperWorld) -> tuple[list[float], float]:
    """Each finger's normal force (N) and the mean contact length (m), averaged over
    TOUCH_WINDOW_S: one step's impulses chatter, so one snapshot can read 0."""
    forces, lengths = [], []
    for _ in range(round(TOUCH_WINDOW_S / TOUCH_SAMPLE_S)):
        world.step(TOUCH_SAMPLE_S)
        st = world.state()
        forces.append([f.normal_force_n for f in st.fingers])
        lengths.append(np.mean([f.contact_length_m for f in st.fingers]))
    return [float(f) for f in np.mean(forces, axis=0)], float(np.mean(lengths))


def pull_out_object(
    model: FingerModel,
    spec: ObjectSpec,
    pressure_pa: float,
    mode: GripperMode | str,
    *,
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS,
    depth_m: float | None = None,
    opening_m: float | None = None,
    law: FoldLaw | None = None,
    lock_law: str = SceneConfig.lock_law,
    shear_pa: float = 0.0,
    max_pull_n: float = PULL_MAX_N,
) -> dict[str, Any]:
    """Ramp a pull along -y (out of the hand) on :func:`pull_out_grasp` until the object
    escapes: PULL_SLIP_M down *or* sideways (a sideways escape is a pull-out too).

    The force is 0 if the fingers did not touch it (time-averaged, :func:`mean_grasp`),
    None if it held up to ``max_pull_n``. ``shear_pa`` > 0 adds the area friction of a
    soft skin: ``shear_pa`` times the finger depth times the face length within
    SKIN_DEPTH_M of the object, re-measured every PULL_CHUNK_S.
    """
    world = pull_out_grasp(
        model,
        spec,
        pressure_pa,
        mode,
        tip_free_folds=tip_free_folds,
        depth_m=depth_m,
        opening_m=opening_m,
        law=law,
        lock_law=lock_law,
    )
    forces, contact = mean_grasp(world)  # still on its support: the grasp before any load
    touching = min(forces) > TOUCH_MIN_N
    start = world.state(with_contacts=False).object_pose
    assert start is not None
    world.release_object()
    depth_of_finger_m = finger_dims(model).width_m
    force = 0.0
    critical: float | None = None if touching else 0.0
    escape: str | None = None
    while touching and force < max_pull_n:
        force += PULL_RATE_N_PER_S * PULL_CHUNK_S
        world.set_object_force(0.0, -force)
        if shear_pa:
            near = sum(world.face_length_near_object_m(SKIN_DEPTH_M))
            world.set_object_shear(shear_pa * depth_of_finger_m * near)
        world.step(PULL_CHUNK_S)
        pose = world.state(with_contacts=False).object_pose
        assert pose is not None
        escape = escape_direction(start, pose)
        if escape is not None:
            critical = force
            break
    config = world.config
    assert config.obj is not None and config.obj.depth_m is not None
    return {
        "object": spec.name or spec.shape,
        "pressure_kpa": pressure_pa / KPA,
        "mode": GripperMode(mode),
        "locked_folds": locked_folds(model.geometry.n_folds, tip_free_folds, mode),
        "lock_law": lock_law,
        "opening_mm": config.opening_m * 1e3,
        "depth_mm": config.obj.depth_m * 1e3,
        "touching": touching,
        "normal_force_n": forces,
        "contact_length_mm": contact * 1e3,
        "shear_pa": shear_pa,
        "max_pull_n": max_pull_n,
        "pull_out_force_n": critical,
        "escape": escape,
    }


def escape_direction(
    start: tuple[float, float, float], pose: tuple[float, float, float]
) -> str | None:
    """``down`` or ``sideways`` once the object has moved PULL_SLIP_M either way from
    ``start`` (x, y, angle), else None; settling up into the hand is no escape."""
    down, sideways = start[1] - pose[1], abs(pose[0] - start[0])
    if max(down, sideways) <= PULL_SLIP_M:
        return None
    return "down" if down >= sideways else "sideways"


def pull_out_force(
    model: FingerModel,
    diameter_m: float,
    pressure_pa: float,
    mode: GripperMode | str,
    friction: float = 0.8,
    law: FoldLaw | None = None,
    lock_law: str = SceneConfig.lock_law,
    *,
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS,
    depth_m: float | None = None,
    opening_m: float | None = None,
    shear_pa: float = 0.0,
    max_pull_n: float = PULL_MAX_N,
) -> dict[str, Any]:
    """:func:`pull_out_object` on a cylinder of ``diameter_m``."""
    row = pull_out_object(
        model,
        pull_cylinder(diameter_m, friction),
        pressure_pa,
        mode,
        tip_free_folds=tip_free_folds,
        depth_m=depth_m,
        opening_m=opening_m,
        law=law,
        lock_law=lock_law,
        shear_pa=shear_pa,
        max_pull_n=max_pull_n,
    )
    return {"diameter_mm": diameter_m * 1e3, **row}


def capped_force_n(row: dict[str, Any]) -> float:
    """A pull-out force, a capped one (held to the cap) counted as the cap."""
    f = row["pull_out_force_n"]
    return float(row["max_pull_n"] if f is None else f)


@dataclass(frozen=True)
class PullCase:
    """One pull-out run of a sweep (picklable, for a process pool)."""

    model: FingerModel
    setup: str  # which sweep: PULL_SETUPS
    diameter_m: float
    pressure_pa: float
    locked: int
    depth_m: float | None = None
    opening_m: float | None = None
    shear_pa: float = 0.0


def run_pull_case(case: PullCase) -> dict[str, Any]:
    mode, free = lock_setting(case.model, case.locked)
    row = pull_out_force(
        case.model,
        case.diameter_m,
        case.pressure_pa,
        mode,
        law=cached_law(case.model),
        tip_free_folds=free,
        depth_m=case.depth_m,
        opening_m=case.opening_m,
        shear_pa=case.shear_pa,
    )
    return {"setup": case.setup, **row}


def best_depth_search(
    model: FingerModel, diameters_m: Sequence[float], locks: Sequence[int], jobs: int = 1
) -> dict[tuple[float, int], float]:
    """Each (diameter, lock count)'s best centre depth (m): the highest pull-out at
    BEST_DEPTH_REF_PA over depths from just under the palm to the table-top one, in
    BEST_DEPTH_STEP_M steps (table-top included)."""
    cases = []
    for d in diameters_m:
        top = table_top_depth_m(model, d)
        highest = d / 2.0 + OBJECT_CLEARANCE_M
        for z in np.arange(top, highest - 1e-9, -BEST_DEPTH_STEP_M):
            cases += [
                PullCase(model, BEST_DEPTH, d, BEST_DEPTH_REF_PA, n, depth_m=float(z))
                for n in locks
            ]
    rows = parallel_map(run_pull_case, cases, jobs)
    best: dict[tuple[float, int], tuple[float, float]] = {}
    for case, row in zip(cases, rows, strict=True):
        key = (case.diameter_m, case.locked)
        assert case.depth_m is not None
        if key not in best or capped_force_n(row) > best[key][0]:
            best[key] = (capped_force_n(row), case.depth_m)
    return {k: z for k, (_, z) in best.items()}


#: A setup's placement per (diameter, lock count): PullCase's ``depth_m`` and ``opening_m``.
Placement = Callable[[float, int], dict[str, float]]


def pull_cases(
    model: FingerModel,
    setup: str,
    locks: Sequence[int],
    grid: Sequence[tuple[float, float]],
    placement: Placement = lambda d, x: {},
) -> list[PullCase]:
    """The rows of one pull-out setup: every lock count in ``locks`` x every (diameter,
    pressure) of ``grid``, placed by ``placement`` (default: table-top, D + 1 mm)."""
    return [PullCase(model, setup, d, p, x, **placement(d, x)) for x in locks for d, p in grid]


def pull_out(
    model: FingerModel,
    diameters_m: Sequence[float] = PULL_DIAMETERS_M,
    pressures_pa: Sequence[float] = PULL_PRESSURES_PA,
    locks: Sequence[int] | None = None,
    jobs: int = 1,
) -> dict[str, Any]:
    """The fair pull-out sweep (README, "Pull-out"): at the table-top placement and the
    D + 1 mm opening every lock count in ``locks`` (default 0..n-1); full and tip also
    at their best depth and at the fixed opening FIXED_OPENING_M."""
    n = model.geometry.n_folds
    tip = n - DEFAULT_TIP_FREE_FOLDS
    locks = list(range(n)) if locks is None else list(locks)
    modes = [x for x in (0, tip) if x in locks]
    grid = list(itertools.product(diameters_m, pressures_pa))
    depth = best_depth_search(model, diameters_m, modes, jobs)
    cases = pull_cases(model, TABLE_TOP, locks, grid)
    cases += pull_cases(model, BEST_DEPTH, modes, grid, lambda d, x: {"depth_m": depth[d, x]})
    cases += pull_cases(
        model, FIXED_OPENING, modes, grid, lambda d, x: {"opening_m": FIXED_OPENING_M}
    )
    rows = parallel_map(run_pull_case, cases, jobs)
    base = [r for r in rows if r["setup"] == TABLE_TOP and r["locked_folds"] in (0, tip)]
    return {
        "experiment": "pullout",
        "setups": {
            TABLE_TOP: "cylinder bottom 5 mm above the straight fingertips, opening D + 1 mm",
            BEST_DEPTH: f"the mode's best centre depth at {BEST_DEPTH_REF_PA / KPA:.0f} kPa "
            f"({BEST_DEPTH_STEP_M * 1e3:.0f} mm steps), opening D + 1 mm",
            FIXED_OPENING: f"table-top, one opening of {FIXED_OPENING_M * 1e3:.0f} mm",
        },
        "clearance_mm": PULL_CLEARANCE_M * 1e3,
        "touch_window_s": TOUCH_WINDOW_S,
        "touch_min_n": TOUCH_MIN_N,
        "slip_mm": PULL_SLIP_M * 1e3,
        "pull_rate_n_per_s": PULL_RATE_N_PER_S,
        "max_pull_n": PULL_MAX_N,
        "rows": rows,
        "trends": pull_out_trends(base),
    }


def diameter_trend(
    model: FingerModel,
    diameters_m: Sequence[float] = PULL_DIAMETERS_M,
    pressures_pa: Sequence[float] = TREND_PRESSURES_PA,
    shears_pa: Sequence[float] = AREA_SHEAR_SWEEP_PA,
    jobs: int = 1,
) -> dict[str, Any]:
    """Full mode's pull-out against diameter at the fixed opening, with the area
    friction of a soft skin at each ``shears_pa`` (0: rigid Coulomb contact only)."""
    cases = [
        PullCase(model, FIXED_OPENING, d, p, 0, opening_m=FIXED_OPENING_M, shear_pa=tau)
        for tau in shears_pa
        for p in pressures_pa
        for d in diameters_m
    ]
    rows = parallel_map(run_pull_case, cases, jobs)
    series = []
    for tau in shears_pa:
        for p in pressures_pa:
            sel = [r for r in rows if r["shear_pa"] == tau and r["pressure_kpa"] == p / KPA]
            f = [capped_force_n(r) for r in sorted(sel, key=lambda r: r["diameter_mm"])]
            series.append(
                {
                    "shear_pa": tau,
                    "pressure_kpa": p / KPA,
                    "force_n": f,
                    "largest_over_smallest": f[-1] / max(f[0], 1e-9),
                    "rising_fraction": rising_fraction([f]),
                }
            )
    return {
        "experiment": "diameter_trend",
        "opening_mm": FIXED_OPENING_M * 1e3,
        "skin_depth_mm": SKIN_DEPTH_M * 1e3,
        "diameters_mm": [d * 1e3 for d in diameters_m],
        "rows": rows,
        "series": series,
    }


def rising_fraction(seqs: Sequence[Sequence[float]]) -> float:
    """Fraction of consecutive steps that do not fall (1.0: every series rises)."""
    steps = [b >= a for s in seqs for a, b in itertools.pairwise(s)]
    return sum(steps) / max(len(steps), 1)


def pull_out_trends(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Full against tip (table-top, D + 1 mm): rises with pressure and with diameter,
    and tip over full on the smallest and the largest cylinder."""

    def series(mode: str, key: str, fixed_key: str) -> list[list[float]]:
        groups: dict[float, list[tuple[float, float]]] = {}
        for r in rows:
            if r["mode"] == mode:
                groups.setdefault(r[fixed_key], []).append((r[key], _force(r)))
        return [[f for _, f in sorted(g)] for g in groups.values()]

    diam = sorted({r["diameter_mm"] for r in rows})
    small, large = diam[0], diam[-1]

    def mean_force(mode: str, d: float) -> float:
        return float(
            np.mean([_force(r) for r in rows if r["mode"] == mode and r["diameter_mm"] == d])
        )

    return {
        "full_rises_with_pressure_fraction": rising_fraction(
            series("full", "pressure_kpa", "diameter_mm")
        ),
        "full_rises_with_diameter_fraction": rising_fraction(
            series("full", "diameter_mm", "pressure_kpa")
        ),
        "small_cylinder_tip_over_full": mean_force("tip", small)
        / max(mean_force("full", small), 1e-9),
        "large_cylinder_tip_over_full": mean_force("tip", large)
        / max(mean_force("full", large), 1e-9),
        "note": "forces capped at max_pull_n count as max_pull_n",
    }


def _force(row: dict[str, Any]) -> float:
    return capped_force_n({"max_pull_n": PULL_MAX_N, **row})


def plot_pull_out(result: dict[str, Any], path: Path) -> None:
    rows = result["rows"]
    setups = list(result["setups"])
    fig, axes = _figure(1, len(setups), figsize=(4.2 * len(setups), 4), sharey=True)
    tip = max(r["locked_folds"] for r in rows if r["mode"] == "tip")
    for ax, setup in zip(axes, setups, strict=True):
        for mode, locked, style in (("full", 0, "-"), ("tip", tip, "--")):
            sel = [r for r in rows if r["setup"] == setup and r["locked_folds"] == locked]
            for i, d in enumerate(sorted({r["diameter_mm"] for r in sel})):
                line = sorted(
                    (r for r in sel if r["diameter_mm"] == d), key=lambda r: r["pressure_kpa"]
                )
                ax.plot(
                    [r["pressure_kpa"] for r in line],
                    [_force(r) for r in line],
                    style,
                    marker="o",
                    color=f"C{i}",
                    label=f"{mode}, D = {d:.0f} mm",
                )
        ax.set(xlabel="pressure (kPa)", title=f"{setup} (sim)")
    axes[0].set_ylabel(f"pull-out force (N; {PULL_MAX_N:.0f} N = held to the cap)")
    axes[-1].legend(fontsize=6, ncol=2)
    _save(fig, path)


def plot_diameter_trend(result: dict[str, Any], path: Path) -> None:
    fig, axes = _figure(1, 1, figsize=(6, 4))
    d = result["diameters_mm"]
    for i, s in enumerate(result["series"]):
        style = (
            "-" if s["pressure_kpa"] == max(x["pressure_kpa"] for x in result["series"]) else "--"
        )
        axes.plot(
            d,
            s["force_n"],
            style,
            marker="o",
            color=f"C{i // 2}",
            label=f"tau {s['shear_pa'] / 1e3:g} kPa, {s['pressure_kpa']:.0f} kPa",
        )
    axes.set(
        xlabel="cylinder diameter (mm)",
        ylabel="pull-out force (N)",
        title=f"Full mode, one {result['opening_mm']:.0f} mm opening, area friction tau (sim)",
    )
    axes.legend(fontsize=7)
    _save(fig, path)


# -- stability map ------------------------------------------------------------------
def stability_map(
    model: FingerModel,
    dts_s: Sequence[float] = (1e-4, 2e-4, 3e-4, 4e-4, 5e-4, 7e-4, 1e-3, 1.5e-3),
    stiffness_scales: Sequence[float] = (0.25, 0.5, 1.0, 2.0, 4.0),
    segments: Sequence[int] = (1, 2, 3),
    probe_s: float = 0.3,
) -> dict[str, Any]:
    """Free bending at the highest table pressure with on_instability='raise'.

    A point is stable if ``probe_s`` of closing from straight to 130 kPa passes
    the world's health checks (finite state, pivots together, bounded energy).
    """
    dims = finger_dims(model)
    cells = []
    verdicts: list[tuple[float, float, bool]] = []
    for scale in stiffness_scales:
        law = FoldLaw(model, stiffness_scale=scale)
        for k in segments:
            layout = chain_layout(dims, k)
            omega = chain_modes(
                dims, layout, np.full(len(layout.joint_s_m), max_joint_stiffness(law, k))
            )
            predicted = stable_dt_s(omega, SceneConfig().damping_ratio)
            for dt in dts_s:
                cfg = SceneConfig(
                    opening_m=FREE_OPENING_M,
                    gravity_m_s2=0.0,
                    resolution=Resolution(k, dt, 10),
                    on_instability="raise",
                )
                world = GripperWorld(model, cfg, law)
                world.set_pressure(PAPER_TESTED_MAX_PRESSURE_PA)
                try:
                    world.step(probe_s)
                    stable, reason = True, ""
                except SimulationUnstableError as exc:
                    stable, reason = False, str(exc)
                verdicts.append((dt, predicted, stable))
                cells.append(
                    {
                        "stiffness_scale": scale,
                        "segments_per_fold": k,
                        "dt_s": dt,
                        "stable": stable,
                        "predicted_stable_dt_s": predicted,
                        "reason": reason[:160],
                    }
                )
    agree = sum((dt <= bound) == stable for dt, bound, stable in verdicts)
    return {
        "experiment": "stability",
        "probe_s": probe_s,
        "cells": cells,
        "prediction_agreement": agree / len(cells),
    }


def _stability_map(
    cells: list[dict[str, Any]],
    panel_key: str,
    panel_title: Callable[[Any], str],
    classes: tuple[tuple[Callable[[dict[str, Any]], bool], str, str, str], ...],
    bound_label: str,
    suptitle: str,
    path: Path,
    circled: Callable[[dict[str, Any]], bool] = lambda c: False,
) -> None:
    """Time step against stiffness, one panel per value of ``panel_key``: each
    ``(predicate, marker, colour, label)`` class of cells, the predicted bound, and a
    circle on every ``circled`` cell."""
    panels = sorted({c[panel_key] for c in cells})
    fig, axes = _figure(1, len(panels), figsize=(4 * len(panels), 4), sharey=True, squeeze=False)
    for ax, value in zip(axes[0], panels, strict=True):
        sel = [c for c in cells if c[panel_key] == value]
        for predicate, marker, color, label in classes:
            pts = [c for c in sel if predicate(c)]
            ax.scatter(
                [c["stiffness_scale"] for c in pts],
                [c["dt_s"] * 1e3 for c in pts],
                marker=marker,
                color=color,
                label=label,
            )
        scales = sorted({c["stiffness_scale"] for c in sel})
        pred = [
            next(c["predicted_stable_dt_s"] for c in sel if c["stiffness_scale"] == s)
            for s in scales
        ]
        ax.plot(scales, np.array(pred) * 1e3, "k--", label=bound_label)
        for c in filter(circled, sel):
            ax.scatter(c["stiffness_scale"], c["dt_s"] * 1e3, s=160, facecolors="none",
                       edgecolors="k")  # fmt: skip
        ax.set(xscale="log", yscale="log", xlabel="stiffness x model", title=panel_title(value))
        ax.set_xticks(scales, [f"{x:g}" for x in scales], minor=False)
        ax.set_xticks([], minor=True)
    axes[0][0].set_ylabel("time step (ms)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=len(classes) + 1, fontsize=8)
    fig.suptitle(suptitle)
    _save(fig, path, rect=(0, 0.08, 1, 1))


def plot_stability(result: dict[str, Any], path: Path) -> None:
    _stability_map(
        result["cells"],
        "segments_per_fold",
        lambda k: f"{k} segment(s)/fold",
        (
            (lambda c: c["stable"], "o", "tab:green", "stable"),
            (lambda c: not c["stable"], "x", "tab:red", "blow-up detected"),
        ),
        "predicted bound",
        "Stability map (free bending, a step from 0 to 130 kPa)",
        path,
    )


# -- contact stability map -----------------------------------------------------------
#: The contact map's scene: a cylinder of this diameter at the D + 1 mm opening, its
#: bottom on the table-top inset, closed on in full mode in one pressure step, then let go.
CONTACT_MAP_DIAMETER_M = 0.04
#: How long the fingers close on the supported object before it is let go (sim s).
CONTACT_MAP_CLOSE_S = 0.2
#: The reference step of each (stiffness, mass): well below every bound of the map.
CONTACT_MAP_REFERENCE_DT_S = 1e-4
#: A cell agrees with its reference if it ends the same way (the object held: touched by
#: both fingers and moved less than its radius, or not) and its object moved within this
#: of the reference's (m). The move is not converged in dt (0.435 kg: 2.5 mm at 0.05 ms,
#: 6.9 mm at 0.2 ms, measured: the catch after a one-step close is an impact), so a
#: tighter bound would judge the integrator, not the recovery.
CONTACT_MAP_MOVE_TOL_M = 5e-3


def _contact_probe(
    model: FingerModel,
    law: FoldLaw,
    dt_s: float,
    mass_kg: float,
    policy: str,
    probe_s: float,
) -> tuple[bool, str, float, bool]:
    """One contact-scene probe: (no SimulationUnstableError, its reason, how far the
    object moved after its release (m), whether it is still held)."""
    d = CONTACT_MAP_DIAMETER_M
    spec = ObjectSpec("cylinder", mass_kg, diameter_m=d, depth_m=table_top_depth_m(model, d))
    cfg = SceneConfig(
        opening_m=d + 2.0 * PULL_CLEARANCE_M,
        obj=spec,
        resolution=Resolution(1, dt_s, 10),
        on_instability=policy,
    )
    world = GripperWorld(model, cfg, law)
    try:
        world.set_pressure(PAPER_TESTED_MAX_PRESSURE_PA)
        world.step(CONTACT_MAP_CLOSE_S)
        pose = world.state().object_pose
        assert pose is not None
        world.release_object()
        world.step(probe_s)
        st = world.state()
        after = st.object_pose
        assert after is not None
    except SimulationUnstableError as exc:
        return False, str(exc), math.nan, False
    moved = math.hypot(after[0] - pose[0], after[1] - pose[1])
    held = all(f.normal_force_n > 0.0 for f in st.fingers) and moved < d / 2.0
    return True, "", moved, held


def _share(flags: list[Any]) -> float:
    return sum(flags) / len(flags) if flags else math.nan


def contact_stability_map(
    model: FingerModel,
    dts_s: Sequence[float] = (2e-4, 4e-4, 7e-4, 1e-3, 1.5e-3, 2.5e-3),
    stiffness_scales: Sequence[float] = (0.5, 1.0, 2.0),
    masses_kg: Sequence[float] = (0.05, 0.435, 2.0),
    probe_s: float = 0.3,
) -> dict[str, Any]:
    """The stability map of a contact scene (issue 14 item 3): time step x stiffness x
    object mass, one segment per fold, physical inertia.

    Each cell closes on a 40 mm cylinder in one step to 130 kPa, lets it go under gravity
    and holds ``probe_s``: first with ``on_instability="raise"`` (stable: no blow-up
    detected), then, where that blew up, with the default ``"substep"`` policy, which
    must recover *and* end as the fine reference at CONTACT_MAP_REFERENCE_DT_S does
    (``agrees_with_reference``: held or not alike, the object's move within
    CONTACT_MAP_MOVE_TOL_M; a light object is pushed out and a heavy one on soft folds
    falls, which is physics, not a blow-up). The
    predicted bound is the free chain's (:func:`stable_dt_s`): Chipmunk's contacts are
    impulses, not springs, so the object's mass adds no mode to it, and the cells say
    where that assumption fails (``bound_fails``).
    """
    dims = finger_dims(model)
    layout = chain_layout(dims, 1)
    cells = []
    for scale in stiffness_scales:
        law = FoldLaw(model, stiffness_scale=scale)
        omega = chain_modes(
            dims, layout, np.full(len(layout.joint_s_m), max_joint_stiffness(law, 1))
        )
        predicted = stable_dt_s(omega, SceneConfig().damping_ratio)
        for mass in masses_kg:
            ref_dt = CONTACT_MAP_REFERENCE_DT_S
            _, _, ref_move, ref_held = _contact_probe(model, law, ref_dt, mass, "raise", probe_s)
            for dt in dts_s:
                stable, reason, move, held = _contact_probe(model, law, dt, mass, "raise", probe_s)
                recovery_reason, survived = "", stable
                if not stable:
                    survived, recovery_reason, move, held = _contact_probe(
                        model, law, dt, mass, "substep", probe_s
                    )
                agrees = held == ref_held and abs(move - ref_move) <= CONTACT_MAP_MOVE_TOL_M
                cells.append(
                    {
                        "stiffness_scale": scale,
                        "mass_kg": mass,
                        "dt_s": dt,
                        "stable": stable,
                        "predicted_stable_dt_s": predicted,
                        "bound_fails": (dt <= predicted) != stable,
                        "held": held,
                        "reference_held": ref_held,
                        "agrees_with_reference": agrees,
                        # A blow-up the substep policy ran through to the end (no raise).
                        "recovered": not stable and survived,
                        "object_move_mm": move * 1e3,
                        "reference_move_mm": ref_move * 1e3,
                        "reason": (reason or recovery_reason)[:160],
                    }
                )
    return {
        "experiment": "contact_stability",
        "probe_s": probe_s,
        "diameter_mm": CONTACT_MAP_DIAMETER_M * 1e3,
        "cells": cells,
        "prediction_agreement": sum(not c["bound_fails"] for c in cells) / len(cells),
        # Every blow-up recovered by substepping (the scene ran on to the end); and how
        # often a recovered cell ends as its reference does, against the stable cells' rate
        # (the catch is not converged in dt, so neither is 100 %).
        "recovery_holds": all(c["recovered"] for c in cells if not c["stable"]),
        "recovered_agreeing": _share([c["agrees_with_reference"] for c in cells if c["recovered"]]),
        "stable_agreeing": _share([c["agrees_with_reference"] for c in cells if c["stable"]]),
    }


def plot_contact_stability(result: dict[str, Any], path: Path) -> None:
    _stability_map(
        result["cells"],
        "mass_kg",
        lambda mass: f"{mass:g} kg object",
        (
            (lambda c: c["stable"], "o", "tab:green", "stable"),
            (lambda c: c["recovered"], "s", "tab:orange", "blow-up, recovered by substepping"),
            (
                lambda c: not c["stable"] and not c["recovered"],
                "x",
                "tab:red",
                "blow-up, not recovered",
            ),
        ),
        "predicted bound (free chain)",
        "Contact stability (40 mm cylinder caught under gravity; circled: the bound is wrong)",
        path,
        circled=lambda c: c["bound_fails"],
    )


# -- plumbing -----------------------------------------------------------------------
def _res_dict(res: Resolution) -> dict[str, Any]:
    return {
        "segments_per_fold": res.segments_per_fold,
        "dt_s": res.dt_s,
        "iterations": res.iterations,
    }


def _figure(nrows: int, ncols: int, figsize: tuple[float, float], **kw: Any) -> tuple[Figure, Any]:
    """A pyplot-free figure (no GUI backend, no global state)."""
    fig = Figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kw)


def _save(fig: Figure, path: Path, rect: tuple[float, float, float, float] = (0, 0, 1, 1)) -> None:
    fig.tight_layout(rect=rect)
    fig.savefig(path, dpi=110)


Experiment = Callable[[FingerModel, int], dict[str, Any]]
Plot = Callable[[dict[str, Any], Path], None]


def experiments() -> dict[str, tuple[Experiment, Plot]]:
    """The CLI's experiments: each takes the model and the worker count."""
    # findings builds on this module's scenes, so it is imported here, not at the top.
    from vel_gripper_sim import findings  # noqa: PLC0415 - findings imports this module

    return {
        "bending": (lambda m, _jobs: bending_sweep(m), plot_bending),
        "conformity": (lambda m, jobs: conformity(m, jobs=jobs), plot_conformity),
        "grasp": (lambda m, jobs: grasp_all(m, jobs=jobs), plot_grasp),
        "pullout": (lambda m, jobs: pull_out(m, jobs=jobs), plot_pull_out),
        "trend": (lambda m, jobs: diameter_trend(m, jobs=jobs), plot_diameter_trend),
        "stability": (lambda m, _jobs: stability_map(m), plot_stability),
        "contact_stability": (lambda m, _jobs: contact_stability_map(m), plot_contact_stability),
        "paper": (lambda m, jobs: findings.paper(m, jobs=jobs), findings.plot_paper),
        "auto": (lambda m, jobs: findings.auto_validation(m, jobs=jobs), findings.plot_auto),
    }


#: The experiment names, in the order ``all`` runs them.
EXPERIMENT_NAMES = (
    "bending",
    "conformity",
    "grasp",
    "pullout",
    "trend",
    "stability",
    "contact_stability",
    "paper",
    "auto",
)


def run(
    name: str, out_dir: Path, model: FingerModel | None = None, jobs: int = 1
) -> dict[str, Any]:
    """Run one experiment and write ``sim_<name>.json`` and ``sim_<name>.png``."""
    table = experiments()
    if name not in table:
        raise ValueError(f"experiment {name!r} is not one of {', '.join(table)}")
    model = model or default_model()
    out_dir.mkdir(parents=True, exist_ok=True)
    func, plot = table[name]
    start = time.perf_counter()
    result = func(model, jobs)
    result["wall_time_s"] = time.perf_counter() - start
    (out_dir / f"sim_{name}.json").write_text(json.dumps(result, indent=1))
    plot(result, out_dir / f"sim_{name}.png")
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vel_gripper_sim.experiments")
    parser.add_argument("experiment", choices=[*EXPERIMENT_NAMES, "all"])
    parser.add_argument("--out", type=Path, default=Path("out"), help="output directory")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes for the sweeps")
    args = parser.parse_args(argv)
    names = list(EXPERIMENT_NAMES) if args.experiment == "all" else [args.experiment]
    model = default_model()
    for name in names:
        result = run(name, args.out, model, args.jobs)
        print(f"{name}: wrote {args.out / f'sim_{name}.json'} ({result['wall_time_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
