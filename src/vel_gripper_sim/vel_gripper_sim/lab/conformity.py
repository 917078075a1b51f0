"""Conformity: how much of the finger's face meets a fixed sample, per lock count."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import finger_dims
from vel_gripper_sim.lab.common import KPA, cached_law, parallel_map
from vel_gripper_sim.lab.fidelity import (
    AUTO,
    answered_then_screened,
    closed_grasp,
    face_length_near_m,
    pick,
    require_round,
    routed,
)
from vel_gripper_sim.lab.plots import figure, save
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.outlines import centroid
from vel_gripper_sim.scenes import close_on
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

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
#: The paper's two kinds of conformity sample.
CONSTANT = "constant curvature"
IRREGULAR = "irregular"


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
    fidelity: str = AUTO  # the lab's option (lab.fidelity.FIDELITIES)


def run_conformity_case(case: ConformityCase) -> list[dict[str, Any]]:
    """Close on the fixed sample in steps up to each pressure; the face length within
    CONFORMITY_TOLERANCE_M of it, the two fingers' mean, at each."""
    start = time.perf_counter()
    width, _ = case.sample.spec.extent_m
    config = SceneConfig(
        opening_m=width + 2.0 * CONFORMITY_CLEARANCE_M,
        gravity_m_s2=0.0,
        obj=replace(case.sample.spec, depth_m=case.depth_m),
    )
    lock = Lock(case.model.geometry.n_folds, case.locked)
    law = cached_law(case.model)

    def quasi_static() -> Measured:
        return _quasi_static_conformity(case, config, lock)

    def dynamic() -> Measured:
        return _dynamic_conformity(case, config, lock)

    # Under auto the answer comes first: one it refuses (a sample not round, fingers
    # touching, no equilibrium) costs no screen; the screen closes to the highest
    # pressure on the support.
    if case.fidelity == AUTO:
        top = max(case.pressures_pa)
        measured, answered = answered_then_screened(
            case.model, config, lock, law, quasi_static, dynamic, pressure_pa=top, release=False
        )
    else:
        measured, answered = routed(
            pick(case.model, config, lock, case.fidelity, law), quasi_static, dynamic
        )
    wall_s = time.perf_counter() - start
    return [
        {
            "object": case.name,
            "kind": case.sample.kind,
            "locked_folds": case.locked,
            "pressure_kpa": p / KPA,
            "depth_mm": case.depth_m * 1e3,
            "contact_length_mm": float(np.mean(near)) * 1e3,
            "normal_force_n": pressing,
            **answered,
            "case_wall_s": wall_s,
        }
        for p, (near, pressing) in zip(case.pressures_pa, measured, strict=True)
    ]


#: Per pressure: each finger's face length near the sample (m) and normal force (N).
Measured = list[tuple[tuple[float, float], list[float]]]


def _dynamic_conformity(case: ConformityCase, config: SceneConfig, lock: Lock) -> Measured:
    world = GripperWorld(case.model, config, cached_law(case.model))
    world.set_lock(lock)
    out: Measured = []
    for p in case.pressures_pa:
        close_on(world, p)
        near = world.face_length_near_object_m(CONFORMITY_TOLERANCE_M)
        out.append((near, [f.normal_force_n for f in world.state().fingers]))
    return out


def _quasi_static_conformity(case: ConformityCase, config: SceneConfig, lock: Lock) -> Measured:
    """The same closing as a sequence of equilibria, the sample on its support."""
    require_round(config)
    grasp = closed_grasp(case.model, config, lock, 0.0, cached_law(case.model))
    out: Measured = []
    for p in case.pressures_pa:
        grasp.close_on(p)
        near = face_length_near_m(grasp, CONFORMITY_TOLERANCE_M)
        out.append((near, list(grasp.state().normal_force_n)))
    return out


def conformity(
    model: FingerModel,
    samples: dict[str, Sample] | None = None,
    locks: Sequence[int] | None = None,
    pressures_pa: Sequence[float] = CONFORMITY_PRESSURES_PA,
    depths_frac: Sequence[float] = CONFORMITY_DEPTHS_FRAC,
    jobs: int = 1,
    fidelity: str = AUTO,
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
            ConformityCase(model, name, sample, n, z, tuple(pressures_pa), fidelity)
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
    fig, ax = figure(1, 1, figsize=(9, 4))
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
    save(fig, path)
