"""Automatic effective length in the sim: the model's ``choose_effective_length``
against full and tip mode (and every other lock count), by the sim-measured pull-out force
over the placement band. Every number is a simulation of the placeholder finger, not a
measurement of a printed one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from vel_gripper_common.lock import Lock
from vel_gripper_model import Choice, FingerModel, choose_effective_length
from vel_gripper_model.effective_length import PLACEMENT_ERROR_M
from vel_gripper_sim.held_object import OBJECT_CLEARANCE_M
from vel_gripper_sim.lab.common import KPA, cached_law, parallel_map
from vel_gripper_sim.lab.fidelity import AUTO, check_fidelity
from vel_gripper_sim.lab.plots import figure, save
from vel_gripper_sim.lab.pull_out import capped_force_n, pull_out_object
from vel_gripper_sim.objects import BOX_SHAPES, PRESETS, ObjectSpec
from vel_gripper_sim.scenes import (
    GRASP_PLANS,
    PULL_CLEARANCE_M,
    PullSetup,
    pull_cylinder,
    table_top_depth_m,
)

#: Auto must not do worse than the better of full and tip by more than this.
AUTO_TOLERANCE = 0.05
#: Auto validation: the pressure cap (the paper's highest), the pull's give-up force
#: (above the tip-mode holds at the cap, so few runs are capped) and the cylinders.
AUTO_PRESSURE_PA = 130e3
AUTO_MAX_PULL_N = 80.0
AUTO_DIAMETERS_M = (0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08)
#: Auto's rule is judged over this band of placements (centre-depth offsets, m; 0 is the
#: nominal one), not at one: the model's placement error, the band its choice is rated
#: over. One cell alone can sit on a contact coincidence (a block's corner on a hinge,
#: docs/sim-experiments.md). The choice is made once, at the nominal placement, as a user's is.
AUTO_PLACEMENT_OFFSETS_M = (-PLACEMENT_ERROR_M, 0.0, PLACEMENT_ERROR_M)
#: The paper's five objects (sizes are placeholders, masses the paper's).
PAPER_OBJECTS = tuple(plan.obj for plan in GRASP_PLANS)


@dataclass(frozen=True)
class AutoCase:
    """One object for the auto validation (picklable)."""

    model: FingerModel
    name: str
    spec: ObjectSpec
    depth_m: float
    pressure_pa: float
    every_lock: bool = True  # also pull with every other lock count, to rank the choice
    offsets_m: tuple[float, ...] = AUTO_PLACEMENT_OFFSETS_M
    fidelity: str = AUTO  # the pull-outs' (lab.fidelity.FIDELITIES)


def placement_depth_m(model: FingerModel, spec: ObjectSpec) -> float:
    """Table-top if the object fits under the palm there, else just under the palm (a
    plate or knife taller than the finger hangs below it)."""
    height = spec.extent_m[1]
    return max(table_top_depth_m(model, height), height / 2.0 + OBJECT_CLEARANCE_M)


def contour_m(spec: ObjectSpec, depth_m: float, opening_m: float) -> np.ndarray:
    """A box's outline in the model's finger frame: x down from the palm, y across from
    the left finger's face."""
    width, height = spec.extent_m
    x0, x1 = depth_m - height / 2.0, depth_m + height / 2.0
    y0, y1 = (opening_m - width) / 2.0, (opening_m + width) / 2.0
    return np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])


def _model_choice(case: AutoCase, opening_m: float) -> Choice:
    """The model's choice for ``case``'s object at ``opening_m``: a box by its contour at
    the case's depth, anything else by its width."""
    spec = case.spec
    # The sim's Coulomb coefficient of a finger-object pair is the product of the two
    # shapes' (FINGER_FRICTION x spec.friction / FINGER_FRICTION): the spec's.
    box = spec.shape in BOX_SHAPES
    return choose_effective_length(
        case.model,
        opening_m=opening_m,
        max_pressure_pa=case.pressure_pa,
        width_m=None if box else spec.extent_m[0],
        contour_m=contour_m(spec, case.depth_m, opening_m) if box else None,
        friction=spec.friction,
    )


def run_auto_case(case: AutoCase) -> dict[str, Any]:
    """The model's choice, then the sim's pull-out with it, with full and with tip, at
    every placement of the band (and with every lock count at the nominal one)."""
    if 0.0 not in case.offsets_m:
        raise ValueError(f"offsets_m {case.offsets_m} must hold the nominal placement 0.0")
    model, spec = case.model, case.spec
    width = spec.extent_m[0]
    opening = width + 2.0 * PULL_CLEARANCE_M
    choice = _model_choice(case, opening)
    n = model.geometry.n_folds
    tip = Lock.tip(n).locked_folds
    compared = {0: case.pressure_pa, tip: case.pressure_pa, choice.locked_folds: choice.pressure_pa}
    answered: list[str] = []  # each pull-out's fidelity and reason

    def pull(locked: int, pressure_pa: float, offset_m: float) -> tuple[float, bool]:
        row = pull_out_object(
            model,
            spec,
            pressure_pa,
            Lock(n, locked),
            PullSetup(depth_m=case.depth_m + offset_m, opening_m=opening, law=cached_law(model)),
            max_pull_n=AUTO_MAX_PULL_N,
            fidelity=case.fidelity,
        )
        answered.append(f"{row['fidelity']}: {row['fidelity_reason']}")
        return capped_force_n(row), row["pull_out_force_n"] is None

    nominal = dict.fromkeys(range(n) if case.every_lock else (), case.pressure_pa) | compared
    at_nominal = {locked: pull(locked, p, 0.0) for locked, p in nominal.items()}
    band = {
        offset: at_nominal
        if offset == 0.0
        else {locked: pull(locked, p, offset) for locked, p in compared.items()}
        for offset in case.offsets_m
    }

    def forces(locked: int) -> list[float]:
        return [band[offset][locked][0] for offset in case.offsets_m]

    auto_b, full_b, tip_b = forces(choice.locked_folds), forces(0), forces(tip)
    mean = {
        key: float(np.mean(f)) for key, f in (("auto", auto_b), ("full", full_b), ("tip", tip_b))
    }
    auto, full, tip_f = at_nominal[choice.locked_folds], at_nominal[0], at_nominal[tip]
    by_lock = [at_nominal[k][0] for k in sorted(at_nominal)] if case.every_lock else None
    return {
        "object": case.name,
        "width_mm": width * 1e3,
        "depth_mm": case.depth_m * 1e3,
        "opening_mm": opening * 1e3,
        "chosen_locked_folds": choice.locked_folds,
        "chosen_pressure_kpa": choice.pressure_pa / KPA,
        "model_hold_n": choice.hold_n,
        "model_squeeze_n": choice.candidates[choice.locked_folds].squeeze_n,
        "model_hold_full_tip_n": [choice.candidates[0].hold_n, choice.candidates[tip].hold_n],
        "why": choice.why,
        # At the nominal placement.
        "auto_n": auto[0],
        "full_n": full[0],
        "tip_n": tip_f[0],
        "capped": {"auto": auto[1], "full": full[1], "tip": tip_f[1]},
        "auto_over_best_nominal": ratio_to_better(auto[0], full[0], tip_f[0]),
        "within_rule_nominal": within_rule(auto[0], full[0], tip_f[0]),
        # Over the band, where the rule is judged: each mode's mean hold.
        "band": {
            "offsets_mm": [o * 1e3 for o in case.offsets_m],
            "auto_n": auto_b,
            "full_n": full_b,
            "tip_n": tip_b,
        },
        "band_mean_n": mean,
        "auto_over_best": ratio_to_better(mean["auto"], mean["full"], mean["tip"]),
        "within_rule": within_rule(mean["auto"], mean["full"], mean["tip"]),
        # Every lock count 0..n-1 at the cap (capped runs count as the cap): where the
        # sim's best lies, and how the model ranked them.
        "sim_by_lock_n": by_lock,
        "model_hold_by_lock_n": [c.hold_n for c in choice.candidates],
        "sim_best_locked_folds": int(np.argmax(by_lock)) if by_lock else None,
        "fidelity": {why: answered.count(why) for why in dict.fromkeys(answered)},  # and why
    }


def ratio_to_better(auto_n: float, full_n: float, tip_n: float) -> float:
    """Auto's hold over the better of full and tip (inf if neither holds)."""
    better = max(full_n, tip_n)
    return auto_n / better if better > 0 else float("inf")


def within_rule(auto_n: float, full_n: float, tip_n: float) -> bool:
    """Issue 11's rule: auto is at most AUTO_TOLERANCE below the better of full and tip."""
    return auto_n >= (1.0 - AUTO_TOLERANCE) * max(full_n, tip_n)


def auto_cases(
    model: FingerModel,
    diameters_m: tuple[float, ...] = AUTO_DIAMETERS_M,
    objects: tuple[str, ...] = PAPER_OBJECTS,
    pressure_pa: float = AUTO_PRESSURE_PA,
) -> list[AutoCase]:
    cases = [
        AutoCase(
            model,
            f"cylinder_{d * 1e3:.0f}mm",
            pull_cylinder(d),
            table_top_depth_m(model, d),
            pressure_pa,
        )
        for d in diameters_m
    ]
    for name in objects:
        spec = PRESETS[name]
        cases.append(AutoCase(model, name, spec, placement_depth_m(model, spec), pressure_pa))
    return cases


def auto_validation(
    model: FingerModel,
    jobs: int = 1,
    cases: list[AutoCase] | None = None,
    fidelity: str = AUTO,
) -> dict[str, Any]:
    """Auto (the model's lock count and pressure) against full and tip, by the sim's
    pull-out force over the placement band, and the rule: auto's mean hold >=
    (1 - AUTO_TOLERANCE) x the better of full's and tip's. Each case with ``every_lock``
    (the default) also pulls with every other lock count at the nominal placement, so
    each row says where the sim's best lies."""
    check_fidelity(fidelity)
    cases = auto_cases(model) if cases is None else cases
    cases = [replace(c, fidelity=fidelity) for c in cases]
    rows = parallel_map(run_auto_case, cases, jobs)
    cells = [
        {"object": r["object"], "offset_mm": o, "auto_over_best": ratio_to_better(a, f, t)}
        for r in rows
        for o, a, f, t in zip(
            *(r["band"][k] for k in ("offsets_mm", "auto_n", "full_n", "tip_n")), strict=True
        )
        if not within_rule(a, f, t)
    ]
    return {
        "experiment": "auto",
        "fidelity": fidelity,
        "pressure_cap_kpa": AUTO_PRESSURE_PA / KPA,
        "max_pull_n": AUTO_MAX_PULL_N,
        "tolerance": AUTO_TOLERANCE,
        "placement_offsets_mm": sorted({o for r in rows for o in r["band"]["offsets_mm"]}),
        "criterion": "hold (the model's pull-out: the peak of the escape path, "
        "M (sin theta + mu cos theta) / arm, two fingers)",
        "rule": "over the placement band, auto's mean pull-out >= (1 - tolerance) x the "
        "larger of full's and tip's mean; the choice is made at the nominal placement",
        "rows": rows,
        "rule_holds": all(r["within_rule"] for r in rows),
        "failures": [r["object"] for r in rows if not r["within_rule"]],
        # Reported beside the rule: where a single placement alone would fail it.
        "nominal_failures": [r["object"] for r in rows if not r["within_rule_nominal"]],
        "cells_below_tolerance": cells,
        "cells": sum(len(r["band"]["offsets_mm"]) for r in rows),
    }


def plot_auto(result: dict[str, Any], path: Path) -> None:
    """The chosen lock count against diameter, and the three modes' holds: the band's
    mean, with its lowest and highest placement as the bar."""
    rows = result["rows"]
    cyl = [r for r in rows if r["object"].startswith("cylinder_")]
    other = [r for r in rows if not r["object"].startswith("cylinder_")]
    fig, (ax_n, ax_f, ax_o) = figure(1, 3, figsize=(14, 4))
    d = [r["width_mm"] for r in cyl]
    ax_n.plot(d, [r["chosen_locked_folds"] for r in cyl], "o-", label="chosen (model)")
    if all(r.get("sim_best_locked_folds") is not None for r in cyl):
        best = [r["sim_best_locked_folds"] for r in cyl]
        ax_n.plot(d, best, "x", ms=9, label="sim's best lock count (nominal placement)")
    ax_n.set(xlabel="cylinder diameter (mm)", ylabel="locked folds", title="Auto's choice")
    ax_n.legend(fontsize=7)

    def spread(group: list[dict[str, Any]], mode: str) -> tuple[list[float], np.ndarray]:
        """The band's mean per row, and its distance to the lowest and highest cell."""
        mean = [r["band_mean_n"][mode] for r in group]
        cells = [r["band"][f"{mode}_n"] for r in group]
        err = [[m - min(c) for m, c in zip(mean, cells, strict=True)]]
        err.append([max(c) - m for m, c in zip(mean, cells, strict=True)])
        return mean, np.array(err)

    for mode, style in (("auto", "o-"), ("full", "s--"), ("tip", "^--")):
        mean, err = spread(cyl, mode)
        ax_f.errorbar(d, mean, yerr=err, fmt=style, capsize=3, label=mode)
    band = result.get("placement_offsets_mm", [0.0])
    ax_f.set(
        xlabel="cylinder diameter (mm)",
        ylabel=f"pull-out force (N; {result['max_pull_n']:.0f} = cap)",
        title=f"Hold at {result['pressure_cap_kpa']:.0f} kPa (sim; mean over "
        f"{min(band):+.0f}..{max(band):+.0f} mm)",
    )
    ax_f.legend()
    x = np.arange(len(other))
    for off, mode in ((-0.27, "auto"), (0.0, "full"), (0.27, "tip")):
        mean, err = spread(other, mode)
        ax_o.bar(x + off, mean, 0.27, yerr=err, capsize=2, label=mode)
    ax_o.set_xticks(x, [f"{r['object']}\n{r['chosen_locked_folds']}L" for r in other], fontsize=6)
    ax_o.set(ylabel="pull-out force (N)", title="The paper's objects (sim; band mean)")
    ax_o.legend()
    save(fig, path)
