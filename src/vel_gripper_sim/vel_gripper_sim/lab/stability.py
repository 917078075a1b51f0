"""The stability maps: time step against stiffness in free bending, and in a contact
scene, with the predicted bound of :mod:`vel_gripper_sim.resolution`."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vel_gripper_model import PAPER_TESTED_MAX_PRESSURE_PA, FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.health import SimulationUnstableError
from vel_gripper_sim.lab.plots import figure, save
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.resolution import (
    Resolution,
    chain_layout,
    chain_modes,
    max_joint_stiffness,
    stable_dt_s,
)
from vel_gripper_sim.scenes import FREE_OPENING_M, PULL_CLEARANCE_M, table_top_depth_m
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig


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
    fig, axes = figure(1, len(panels), figsize=(4 * len(panels), 4), sharey=True, squeeze=False)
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
    save(fig, path, rect=(0, 0.08, 1, 1))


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
    """The stability map of a contact scene: time step x stiffness x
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
