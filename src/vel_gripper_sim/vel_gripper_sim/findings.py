"""The paper's findings as one results table, and automatic effective length in the sim.

``python -m vel_gripper_sim.experiments paper`` runs the fair setups of
:mod:`vel_gripper_sim.experiments` (pull-out, diameter trend, conformity, grasps at one
opening) and :func:`findings_table` turns them into one row per finding of the paper:
the paper's claim (its text; its figures carry no numbers we have), the sim's measured
figures and whether they agree. ``... experiments auto`` runs
:func:`auto_validation`: the model's ``choose_effective_length`` against full and tip
mode (and every other lock count), by the sim-measured pull-out force. Every number is a
simulation of the placeholder finger, not a measurement of a printed one.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS
from vel_gripper_model import FingerModel, choose_effective_length
from vel_gripper_model.effective_length import PLACEMENT_ERROR_M
from vel_gripper_sim.experiments import (
    BEST_DEPTH,
    CONFORMITY_DEPTHS_FRAC,
    CONFORMITY_PRESSURES_PA,
    CONSTANT,
    FIXED_OPENING,
    GRASP_PLANS,
    GRASP_PRESSURES_PA,
    IRREGULAR,
    KPA,
    NOMINAL_SHEAR_PA,
    PULL_CLEARANCE_M,
    PULL_DIAMETERS_M,
    PULL_PRESSURES_PA,
    TABLE_TOP,
    TREND_PRESSURES_PA,
    _figure,
    _save,
    cached_law,
    capped_force_n,
    conformity,
    conformity_samples,
    diameter_trend,
    grasp_all,
    lock_setting,
    parallel_map,
    pull_cylinder,
    pull_out,
    pull_out_object,
    rising_fraction,
    table_top_depth_m,
)
from vel_gripper_sim.objects import BOX_SHAPES, PRESETS, ObjectSpec
from vel_gripper_sim.world import OBJECT_CLEARANCE_M

#: A trend "rises" if the largest diameter's force beats the smallest's by this much
#: at every pressure of the set (below it, the sim's run-to-run spread of a few %).
TREND_MIN_RISE = 0.05
#: Auto must not do worse than the better of full and tip by more than this (issue 11).
AUTO_TOLERANCE = 0.05
#: Auto validation: the pressure cap (the paper's highest), the pull's give-up force
#: (above the tip-mode holds at the cap, so few runs are capped) and the cylinders.
AUTO_PRESSURE_PA = 130e3
AUTO_MAX_PULL_N = 80.0
AUTO_DIAMETERS_M = (0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08)
#: Auto's rule is judged over this band of placements (centre-depth offsets, m; 0 is the
#: nominal one), not at one: the model's placement error, the band its choice is rated
#: over. One cell alone can sit on a contact coincidence (a block's corner on a hinge,
#: sim README). The choice is made once, at the nominal placement, as a user's is.
AUTO_PLACEMENT_OFFSETS_M = (-PLACEMENT_ERROR_M, 0.0, PLACEMENT_ERROR_M)
#: The paper's five objects (sizes are placeholders, masses the paper's).
PAPER_OBJECTS = tuple(plan.obj for plan in GRASP_PLANS)

#: The paper's claims, quoted from its text (its figures hold no numbers we have).
PAPER = {
    "pressure": "pull-out force rises with input pressure (Fig. 15a)",
    "diameter": "pull-out force rises with cylinder diameter, 'more grasping force with "
    "the increase of ... the contact area' (Fig. 15a)",
    "small": "the constrained length generates more force for a smaller cylinder (Fig. 15b)",
    "large": "the constrained length fails to grasp a larger cylinder (Fig. 15b)",
    "constant": "the full effective length fits a constant-curvature sample best (Fig. 10)",
    "irregular": "the constrained length conforms better to the irregular samples (Fig. 10)",
    "grasps": "22-435 g objects picked up by pinch and power grasps (Fig. 12)",
}


@dataclass(frozen=True)
class PaperScope:
    """How much of each sweep ``paper`` runs; :data:`QUICK_SCOPE` is for tests."""

    diameters_m: tuple[float, ...] = PULL_DIAMETERS_M
    pressures_pa: tuple[float, ...] = PULL_PRESSURES_PA
    locks: tuple[int, ...] | None = None  # None: every lock count 0..n-1
    trend_pressures_pa: tuple[float, ...] = TREND_PRESSURES_PA
    shears_pa: tuple[float, ...] = (0.0, 1e3, NOMINAL_SHEAR_PA, 10e3)
    samples: tuple[str, ...] | None = None  # None: every conformity sample
    conformity_pressures_pa: tuple[float, ...] = CONFORMITY_PRESSURES_PA
    conformity_depths_frac: tuple[float, ...] = CONFORMITY_DEPTHS_FRAC
    grasp_pressures_pa: tuple[float, ...] = GRASP_PRESSURES_PA


FULL_SCOPE = PaperScope()


def paper(model: FingerModel, jobs: int = 1, scope: PaperScope = FULL_SCOPE) -> dict[str, Any]:
    """Every fair setup, then the findings table."""
    pull = pull_out(model, scope.diameters_m, scope.pressures_pa, scope.locks, jobs)
    trend = diameter_trend(
        model, scope.diameters_m, scope.trend_pressures_pa, scope.shears_pa, jobs
    )
    samples = conformity_samples(model)
    if scope.samples is not None:
        samples = {k: samples[k] for k in scope.samples}
    conf = conformity(
        model,
        samples,
        scope.locks,
        scope.conformity_pressures_pa,
        scope.conformity_depths_frac,
        jobs,
    )
    grasp = grasp_all(model, pressures_pa=scope.grasp_pressures_pa, jobs=jobs)
    for row in grasp["rows"]:
        row.pop("outline")  # the grasp experiment's chart needs them; the table does not
    tip = model.geometry.n_folds - DEFAULT_TIP_FREE_FOLDS
    return {
        "experiment": "paper",
        "note": "sim results of the placeholder finger; 'paper' quotes the paper's text",
        "findings": findings_table(pull, trend, conf, grasp, tip),
        "pullout": pull,
        "trend": trend,
        "conformity": conf,
        "grasp": grasp,
    }


def _pull(rows: list[dict[str, Any]], setup: str, locked: int, d_mm: float) -> list[float]:
    """Forces against pressure for one setup, lock count and diameter (capped = cap)."""
    sel = [
        r
        for r in rows
        if r["setup"] == setup and r["locked_folds"] == locked and r["diameter_mm"] == d_mm
    ]
    return [capped_force_n(r) for r in sorted(sel, key=lambda r: r["pressure_kpa"])]


def _row(key: str, sim: str, agrees: bool, measured: dict[str, Any]) -> dict[str, Any]:
    return {
        "finding": key,
        "paper": PAPER[key],
        "sim": sim,
        "verdict": "agrees" if agrees else "disagrees",
        "measured": measured,
    }


def _fmt(forces: list[float]) -> str:
    return " / ".join(f"{f:.1f}" for f in forces)


def findings_table(
    pull: dict[str, Any],
    trend: dict[str, Any],
    conf: dict[str, Any],
    grasp: dict[str, Any],
    tip_locked: int,
) -> list[dict[str, Any]]:
    """One row per paper finding, computed from the sweeps' results."""
    rows = pull["rows"]
    diam = sorted({r["diameter_mm"] for r in rows})
    press = sorted({r["pressure_kpa"] for r in rows})
    small, large = diam[0], diam[-1]
    kpa = " / ".join(f"{p:.0f}" for p in press)
    table = []

    series = [_pull(rows, TABLE_TOP, x, d) for x in (0, tip_locked) for d in diam]
    touching = [s for s in series if all(f > 0 for f in s)]
    rise_p = rising_fraction(touching)
    table.append(
        _row(
            "pressure",
            f"{rise_p:.0%} of pressure steps rise (full and tip, every touching diameter, "
            f"table-top); full {small:.0f} mm: {_fmt(_pull(rows, TABLE_TOP, 0, small))} N "
            f"at {kpa} kPa",
            rise_p == 1.0,
            {"rising_fraction": rise_p},
        )
    )

    trend_full = {
        "table-top, D + 1 mm, Coulomb": [_pull(rows, TABLE_TOP, 0, d) for d in diam],
        "fixed opening, Coulomb": [_pull(rows, FIXED_OPENING, 0, d) for d in diam],
    }
    ratios = {k: [s[-1] / max(s[0], 1e-9) for s in np.array(v).T] for k, v in trend_full.items()}
    at_trend = [s for s in trend["series"] if s["shear_pa"] == NOMINAL_SHEAR_PA]
    skin_ratio = [s["largest_over_smallest"] for s in at_trend]
    trend_kpa = [s["pressure_kpa"] for s in at_trend]
    rises = all(r > 1.0 + TREND_MIN_RISE for r in skin_ratio) and bool(skin_ratio)
    shear_rises = {
        f"{s['shear_pa'] / 1e3:g} kPa at {s['pressure_kpa']:.0f} kPa": s["largest_over_smallest"]
        for s in trend["series"]
    }
    ratio_text = "; ".join(
        f"{k}: {' / '.join(f'{x:.2f}' for x in v)} at {kpa} kPa" for k, v in ratios.items()
    )
    table.append(
        _row(
            "diameter",
            f"F({large:.0f} mm) / F({small:.0f} mm), full: {ratio_text}; fixed opening with "
            f"area friction {NOMINAL_SHEAR_PA / 1e3:g} kPa: "
            f"{' / '.join(f'{x:.2f}' for x in skin_ratio)} at "
            f"{' / '.join(f'{p:.0f}' for p in trend_kpa)} kPa",
            rises,
            {"coulomb_ratios": ratios, "area_friction_ratios": shear_rises},
        )
    )

    tip_small, full_small = (
        _pull(rows, TABLE_TOP, tip_locked, small),
        _pull(rows, TABLE_TOP, 0, small),
    )
    beats = [t > f for t, f in zip(tip_small, full_small, strict=True)]
    table.append(
        _row(
            "small",
            f"{small:.0f} mm, table-top: tip {_fmt(tip_small)} N against full "
            f"{_fmt(full_small)} N at {kpa} kPa (cap {pull['max_pull_n']:.0f} N)",
            all(beats) and bool(beats),
            {"tip_n": tip_small, "full_n": full_small},
        )
    )

    tip_large = _pull(rows, TABLE_TOP, tip_locked, large)
    tip_large_best = _pull(rows, BEST_DEPTH, tip_locked, large)
    table.append(
        _row(
            "large",
            f"{large:.0f} mm, tip: {_fmt(tip_large)} N at the table-top placement (full "
            f"{_fmt(_pull(rows, TABLE_TOP, 0, large))} N); at its best depth "
            f"{_fmt(tip_large_best)} N",
            all(f == 0.0 for f in tip_large) and bool(tip_large),
            {"tip_table_top_n": tip_large, "tip_best_depth_n": tip_large_best},
        )
    )

    summary = conf["summary"]
    discs = [s for s in summary if s["object"] == "half_disc"]
    table.append(
        _row(
            "constant",
            "; ".join(
                f"half-disc: full {s['full_mm']:.1f} mm ({s['full_pressure_kpa']:.0f} kPa) "
                f"against the best lock count {s['best_locked_folds']} locked, "
                f"{s['best_locked_mm']:.1f} mm"
                for s in discs
            )
            + f" (face within {conf['tolerance_mm']:.2g} mm)",
            bool(discs) and all(s["locked_over_full"] < 1.0 for s in discs),
            {"half_disc": discs},
        )
    )

    irregular = [s for s in summary if s["kind"] == IRREGULAR]
    better = [s for s in irregular if s["locked_over_full"] > 1.0]
    table.append(
        _row(
            "irregular",
            "; ".join(
                f"{s['object']}: {s['best_locked_folds']} locked {s['best_locked_mm']:.1f} mm "
                f"against full {s['full_mm']:.1f} mm"
                for s in irregular
            )
            + f" ({len(better)} of {len(irregular)} better)",
            len(better) >= 2,
            {
                "samples": irregular,
                "constant_curvature": [s for s in summary if s["kind"] == CONSTANT],
            },
        )
    )

    held = grasp["summary"]
    table.append(
        _row(
            "grasps",
            f"at one {grasp['opening_mm']:.0f} mm opening: "
            + "; ".join(
                f"{g['object']} held ({', '.join(g['held_by'])})"
                if g["held"]
                else f"{g['object']} DROPPED"
                for g in held
            ),
            all(g["held"] for g in held),
            {"summary": held},
        )
    )
    return table


def plot_paper(result: dict[str, Any], path: Path) -> None:
    """The findings table as a figure."""
    rows = result["findings"]
    fig, ax = _figure(1, 1, figsize=(15, 1.0 + 0.9 * len(rows)))
    ax.axis("off")
    cells = [[r["finding"], _wrap(r["paper"], 45), _wrap(r["sim"], 95), r["verdict"]] for r in rows]
    table = ax.table(
        cellText=cells,
        colLabels=["finding", "paper (its text)", "sim (measured, placeholder finger)", "verdict"],
        colWidths=[0.07, 0.25, 0.58, 0.08],
        loc="center",
        cellLoc="left",
    )
    table.auto_set_font_size(False)
    table.set_fontsize(7)
    for (i, j), cell in table.get_celld().items():
        cell.set_height(0.12 if i else 0.04)
        if i and j == 3:
            cell.set_facecolor("#d8f0d8" if rows[i - 1]["verdict"] == "agrees" else "#f6d0d0")
    ax.set_title("The paper's findings in the sim (one run)")
    _save(fig, path)


def _wrap(text: str, width: int) -> str:
    words, lines, line = text.split(), [], ""
    for w in words:
        if line and len(line) + len(w) + 1 > width:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}".strip()
    return "\n".join([*lines, line])


# -- automatic effective length in the sim -------------------------------------------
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


def run_auto_case(case: AutoCase) -> dict[str, Any]:
    """The model's choice, then the sim's pull-out with it, with full and with tip, at
    every placement of the band (and with every lock count at the nominal one)."""
    if 0.0 not in case.offsets_m:
        raise ValueError(f"offsets_m {case.offsets_m} must hold the nominal placement 0.0")
    model, spec = case.model, case.spec
    width = spec.extent_m[0]
    opening = width + 2.0 * PULL_CLEARANCE_M
    # The sim's Coulomb coefficient of a finger-object pair is the product of the two
    # shapes' (FINGER_FRICTION x spec.friction / FINGER_FRICTION): the spec's.
    box = spec.shape in BOX_SHAPES
    choice = choose_effective_length(
        model,
        opening_m=opening,
        max_pressure_pa=case.pressure_pa,
        width_m=None if box else width,
        contour_m=contour_m(spec, case.depth_m, opening) if box else None,
        friction=spec.friction,
    )
    n = model.geometry.n_folds
    tip = n - DEFAULT_TIP_FREE_FOLDS
    compared = {0: case.pressure_pa, tip: case.pressure_pa, choice.locked_folds: choice.pressure_pa}

    def pull(locked: int, pressure_pa: float, offset_m: float) -> tuple[float, bool]:
        mode, free = lock_setting(model, locked)
        row = pull_out_object(
            model,
            spec,
            pressure_pa,
            mode,
            tip_free_folds=free,
            depth_m=case.depth_m + offset_m,
            opening_m=opening,
            law=cached_law(model),
            max_pull_n=AUTO_MAX_PULL_N,
        )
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
    model: FingerModel, jobs: int = 1, cases: list[AutoCase] | None = None
) -> dict[str, Any]:
    """Auto (the model's lock count and pressure) against full and tip, by the sim's
    pull-out force over the placement band, and the rule: auto's mean hold >=
    (1 - AUTO_TOLERANCE) x the better of full's and tip's. Each case with ``every_lock``
    (the default) also pulls with every other lock count at the nominal placement, so
    each row says where the sim's best lies."""
    cases = auto_cases(model) if cases is None else cases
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
    fig, (ax_n, ax_f, ax_o) = _figure(1, 3, figsize=(14, 4))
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
    _save(fig, path)
