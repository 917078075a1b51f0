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
import itertools
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS, GripperMode, locked_folds
from vel_gripper_model import PAPER_TESTED_MAX_PRESSURE_PA, FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.objects import PRESETS, ObjectSpec
from vel_gripper_sim.resolution import (
    Resolution,
    chain_layout,
    chain_modes,
    max_joint_stiffness,
    stable_dt_s,
)
from vel_gripper_sim.world import GripperWorld, SceneConfig, SimulationUnstableError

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
#: Pull-out: ramp rate (N/s), give-up force (N) and slip distance (m).
PULL_RATE_N_PER_S = 5.0
PULL_MAX_N = 40.0
PULL_SLIP_M = 0.01
#: Pull-out: the fingers start this far clear of the cylinder on each side (m).
PULL_CLEARANCE_M = 0.0005
#: Pull-out: the cylinder's bottom sits this far above the straight fingertips (m),
#: where both modes bend.
PULL_TIP_INSET_M = 0.005
PULL_DIAMETERS_M = (0.03, 0.04, 0.05, 0.06)
PULL_PRESSURES_PA = (40e3, 70e3, 100e3, 130e3)
CONFORMITY_PRESSURE_PA = 100e3
#: Conformity: the straight fingers start this far clear of the sample (m).
CONFORMITY_CLEARANCE_M = 0.0005


def default_model() -> FingerModel:
    return FingerModel()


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


def close_on(world: GripperWorld, pressure_pa: float) -> None:
    """Ramp the pressure up in RAMP_STEP_PA steps, then let the fingers settle."""
    p = 0.0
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
    spec = spec or PRESETS[plan.obj]
    if plan.depth_m is not None:
        spec = replace(spec, depth_m=plan.depth_m)
    opening = plan.opening_m or pinch_opening_m(model, spec, plan.mode, plan.pressure_pa)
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


def grasp_all(model: FingerModel, law: FoldLaw | None = None) -> dict[str, Any]:
    law = law or FoldLaw(model)
    rows = [grasp_experiment(model, plan, law=law) for plan in GRASP_PLANS]
    return {
        "experiment": "grasp",
        "hold_s": HOLD_S,
        "held_speed_m_s": HELD_SPEED_M_S,
        "rows": rows,
    }


def plot_grasp(result: dict[str, Any], path: Path) -> None:
    rows = result["rows"]
    fig, axes = _figure(1, len(rows), figsize=(3.2 * len(rows), 4.2), squeeze=False)
    for ax, row in zip(axes[0], rows, strict=True):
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
    fig.suptitle("Grasps after 1 s under gravity (sim)")
    _save(fig, path)


# -- conformity ---------------------------------------------------------------------
def conformity_objects() -> dict[str, ObjectSpec]:
    """Samples of different curvature (mass irrelevant: they are held fixed)."""
    egg = [
        (0.022 * math.cos(a) * (1.0 + 0.25 * math.sin(a)), 0.03 * math.sin(a))
        for a in np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    ]
    return {
        "cylinder_30mm": ObjectSpec("cylinder", 0.1, diameter_m=0.03),
        "cylinder_50mm": ObjectSpec("cylinder", 0.1, diameter_m=0.05),
        "cylinder_80mm": ObjectSpec("cylinder", 0.1, diameter_m=0.08),
        "block_40mm": ObjectSpec("block", 0.1, width_m=0.04, height_m=0.06),
        "egg_contour": ObjectSpec("polygon", 0.1, vertices_m=tuple(egg)),
    }


def conformity(
    model: FingerModel,
    pressure_pa: float = CONFORMITY_PRESSURE_PA,
    depths_frac: Sequence[float] = (0.3, 0.45, 0.6, 0.75, 0.9),
    law: FoldLaw | None = None,
) -> dict[str, Any]:
    """Contact length on fixed samples, full vs tip, at the best of a few depths.

    The sample stays on its support (the paper presses the finger on a fixed
    sample); ``depths_frac`` are centre depths as fractions of the finger length.
    """
    law = law or FoldLaw(model)
    length = finger_dims(model).length_m
    rows = []
    for name, spec in conformity_objects().items():
        width, height = spec.extent_m
        for mode in GripperMode:
            best: dict[str, Any] | None = None
            for frac in depths_frac:
                depth = max(frac * length, height / 2.0 + 0.01)
                placed = replace(spec, depth_m=depth)
                world = GripperWorld(
                    model,
                    SceneConfig(
                        opening_m=width + 2.0 * CONFORMITY_CLEARANCE_M, gravity_m_s2=0.0, obj=placed
                    ),
                    law,
                )
                world.set_mode(mode)
                close_on(world, pressure_pa)
                st = world.state()
                contact = float(np.mean([f.contact_length_m for f in st.fingers]))
                if best is None or contact > best["contact_length_mm"] / 1e3:
                    best = {
                        "object": name,
                        "mode": mode,
                        "radius_mm": spec.min_radius_m * 1e3 if spec.shape == "cylinder" else None,
                        "depth_mm": depth * 1e3,
                        "contact_length_mm": contact * 1e3,
                        "contact_fraction": contact / length,
                    }
            assert best is not None
            rows.append(best)
    return {"experiment": "conformity", "pressure_kpa": pressure_pa / KPA, "rows": rows}


def plot_conformity(result: dict[str, Any], path: Path) -> None:
    rows = result["rows"]
    names = list(dict.fromkeys(r["object"] for r in rows))
    x = np.arange(len(names))
    fig, ax = _figure(1, 1, figsize=(8, 4))
    for off, mode, color in ((-0.2, "full", "tab:blue"), (0.2, "tip", "tab:orange")):
        vals = [next(r for r in rows if r["object"] == n and r["mode"] == mode) for n in names]
        ax.bar(x + off, [v["contact_length_mm"] for v in vals], 0.4, color=color, label=mode)
    ax.set_xticks(x, names, rotation=15)
    ax.set(
        ylabel="contact length per finger (mm)",
        title=(f"Conformity at {result['pressure_kpa']:.0f} kPa (sim, best placement)"),
    )
    ax.legend()
    _save(fig, path)


# -- pull-out -----------------------------------------------------------------------
def pull_out_scene(
    model: FingerModel,
    diameter_m: float,
    pressure_pa: float,
    mode: GripperMode | str,
    friction: float = 0.8,
    law: FoldLaw | None = None,
    lock_law: str = SceneConfig.lock_law,
) -> GripperWorld:
    """The pull-out grasp, closed at ``pressure_pa`` with the cylinder still on its support.

    Gravity is off so the pull is the only load; the cylinder sits near the
    fingertips (PULL_TIP_INSET_M) with the fingers PULL_CLEARANCE_M clear of it.
    """
    length = finger_dims(model).length_m
    depth = length - diameter_m / 2.0 - PULL_TIP_INSET_M
    spec = ObjectSpec("cylinder", 0.1, friction, diameter_m=diameter_m, depth_m=depth)
    opening = diameter_m + 2.0 * PULL_CLEARANCE_M
    config = SceneConfig(opening_m=opening, gravity_m_s2=0.0, obj=spec, lock_law=lock_law)
    world = GripperWorld(model, config, law)
    world.set_mode(mode)
    close_on(world, pressure_pa)
    return world


def pull_out_force(
    model: FingerModel,
    diameter_m: float,
    pressure_pa: float,
    mode: GripperMode | str,
    friction: float = 0.8,
    law: FoldLaw | None = None,
    lock_law: str = SceneConfig.lock_law,
) -> dict[str, Any]:
    """Ramp a pull along -y (out of the hand) on :func:`pull_out_scene` until the
    cylinder slips PULL_SLIP_M. The critical force is 0 if the fingers never
    touched it, None if it held up to PULL_MAX_N.
    """
    world = pull_out_scene(model, diameter_m, pressure_pa, mode, friction, law, lock_law)
    opening = world.config.opening_m
    start = world.state()  # still on its support: the grasp before any load
    world.release_object()
    assert start.object_pose is not None
    y0 = start.object_pose[1]
    contact = float(np.mean([f.contact_length_m for f in start.fingers]))
    touching = all(f.normal_force_n > 0.0 for f in start.fingers)
    chunk_s = 0.01
    force = 0.0
    critical: float | None = None if touching else 0.0
    while touching and force < PULL_MAX_N:
        force += PULL_RATE_N_PER_S * chunk_s
        world.set_object_force(0.0, -force)
        world.step(chunk_s)
        pose = world.state(with_contacts=False).object_pose
        assert pose is not None
        if y0 - pose[1] > PULL_SLIP_M:
            critical = force
            break
    return {
        "diameter_mm": diameter_m * 1e3,
        "pressure_kpa": pressure_pa / KPA,
        "mode": mode,
        "lock_law": lock_law,
        "opening_mm": opening * 1e3,
        "touching": touching,
        "normal_force_n": [f.normal_force_n for f in start.fingers],
        "contact_length_mm": contact * 1e3,
        "pull_out_force_n": critical,
    }


def pull_out(
    model: FingerModel,
    diameters_m: Sequence[float] = PULL_DIAMETERS_M,
    pressures_pa: Sequence[float] = PULL_PRESSURES_PA,
    law: FoldLaw | None = None,
) -> dict[str, Any]:
    law = law or FoldLaw(model)
    rows = [
        pull_out_force(model, d, p, mode, law=law)
        for mode in GripperMode
        for d in diameters_m
        for p in pressures_pa
    ]
    return {
        "experiment": "pullout",
        "clearance_mm": PULL_CLEARANCE_M * 1e3,
        "pull_rate_n_per_s": PULL_RATE_N_PER_S,
        "max_pull_n": PULL_MAX_N,
        "rows": rows,
        "trends": pull_out_trends(rows),
    }


def pull_out_trends(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Compare with the paper's three findings; each verdict is what the sim shows."""

    def force(r: dict[str, Any]) -> float:
        return PULL_MAX_N if r["pull_out_force_n"] is None else float(r["pull_out_force_n"])

    def series(mode: str, key: str, fixed_key: str) -> list[list[float]]:
        groups: dict[float, list[tuple[float, float]]] = {}
        for r in rows:
            if r["mode"] == mode:
                groups.setdefault(r[fixed_key], []).append((r[key], force(r)))
        return [[f for _, f in sorted(g)] for g in groups.values()]

    def rising(seqs: list[list[float]]) -> float:
        steps = [b >= a for s in seqs for a, b in itertools.pairwise(s)]
        return sum(steps) / max(len(steps), 1)

    diam = sorted({r["diameter_mm"] for r in rows})
    small, large = diam[0], diam[-1]

    def mean_force(mode: str, d: float) -> float:
        return float(
            np.mean([force(r) for r in rows if r["mode"] == mode and r["diameter_mm"] == d])
        )

    return {
        "full_rises_with_pressure_fraction": rising(series("full", "pressure_kpa", "diameter_mm")),
        "full_rises_with_diameter_fraction": rising(series("full", "diameter_mm", "pressure_kpa")),
        "small_cylinder_tip_over_full": mean_force("tip", small)
        / max(mean_force("full", small), 1e-9),
        "large_cylinder_tip_over_full": mean_force("tip", large)
        / max(mean_force("full", large), 1e-9),
        "note": "forces capped at max_pull_n count as max_pull_n",
    }


def plot_pull_out(result: dict[str, Any], path: Path) -> None:
    rows = result["rows"]
    fig, axes = _figure(1, 2, figsize=(10, 4), sharey=True)
    for ax, mode in zip(axes, ("full", "tip"), strict=True):
        for d in sorted({r["diameter_mm"] for r in rows}):
            sel = sorted(
                (r for r in rows if r["mode"] == mode and r["diameter_mm"] == d),
                key=lambda r: r["pressure_kpa"],
            )
            f = [np.nan if r["pull_out_force_n"] is None else r["pull_out_force_n"] for r in sel]
            ax.plot([r["pressure_kpa"] for r in sel], f, "o-", label=f"D = {d:.0f} mm")
        ax.set(xlabel="pressure (kPa)", title=f"{mode} effective length (sim)")
        ax.legend()
    axes[0].set_ylabel("pull-out force (N)")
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


def plot_stability(result: dict[str, Any], path: Path) -> None:
    cells = result["cells"]
    ks = sorted({c["segments_per_fold"] for c in cells})
    fig, axes = _figure(1, len(ks), figsize=(4 * len(ks), 4), sharey=True, squeeze=False)
    for ax, k in zip(axes[0], ks, strict=True):
        sel = [c for c in cells if c["segments_per_fold"] == k]
        for stable, marker, color in ((True, "o", "tab:green"), (False, "x", "tab:red")):
            pts = [c for c in sel if c["stable"] == stable]
            ax.scatter(
                [c["stiffness_scale"] for c in pts],
                [c["dt_s"] * 1e3 for c in pts],
                marker=marker,
                color=color,
                label="stable" if stable else "blow-up detected",
            )
        scales = sorted({c["stiffness_scale"] for c in sel})
        pred = [
            next(c["predicted_stable_dt_s"] for c in sel if c["stiffness_scale"] == s)
            for s in scales
        ]
        ax.plot(scales, np.array(pred) * 1e3, "k--", label="predicted bound")
        ax.set(xscale="log", yscale="log", xlabel="stiffness x model", title=f"{k} segment(s)/fold")
        ax.set_xticks(scales, [f"{x:g}" for x in scales], minor=False)
        ax.set_xticks([], minor=True)
    axes[0][0].set_ylabel("time step (ms)")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8)
    fig.suptitle("Stability map (free bending, a step from 0 to 130 kPa)")
    _save(fig, path, rect=(0, 0.08, 1, 1))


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


EXPERIMENTS: dict[
    str, tuple[Callable[[FingerModel], dict[str, Any]], Callable[[dict[str, Any], Path], None]]
] = {
    "bending": (bending_sweep, plot_bending),
    "conformity": (conformity, plot_conformity),
    "grasp": (grasp_all, plot_grasp),
    "pullout": (pull_out, plot_pull_out),
    "stability": (stability_map, plot_stability),
}


def run(name: str, out_dir: Path, model: FingerModel | None = None) -> dict[str, Any]:
    """Run one experiment and write ``sim_<name>.json`` and ``sim_<name>.png``."""
    if name not in EXPERIMENTS:
        raise ValueError(f"experiment {name!r} is not one of {', '.join(EXPERIMENTS)}")
    model = model or default_model()
    out_dir.mkdir(parents=True, exist_ok=True)
    func, plot = EXPERIMENTS[name]
    start = time.perf_counter()
    result = func(model)
    result["wall_time_s"] = time.perf_counter() - start
    (out_dir / f"sim_{name}.json").write_text(json.dumps(result, indent=1))
    plot(result, out_dir / f"sim_{name}.png")
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vel_gripper_sim.experiments")
    parser.add_argument("experiment", choices=[*EXPERIMENTS, "all"])
    parser.add_argument("--out", type=Path, default=Path("out"), help="output directory")
    args = parser.parse_args(argv)
    names = list(EXPERIMENTS) if args.experiment == "all" else [args.experiment]
    model = default_model()
    for name in names:
        result = run(name, args.out, model)
        print(f"{name}: wrote {args.out / f'sim_{name}.json'} ({result['wall_time_s']:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
