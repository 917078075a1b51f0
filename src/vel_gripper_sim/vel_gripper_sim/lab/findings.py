"""The paper's findings as one results table.

``python -m vel_gripper_sim.lab paper`` runs the fair setups of the lab (pull-out,
diameter trend, conformity, grasps at one opening) and :func:`findings_table` turns them
into one row per finding of the paper: the paper's claim (its text; its figures carry no
numbers we have), the sim's measured figures and whether they agree. Every number is a
simulation of the placeholder finger, not a measurement of a printed one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.lab.conformity import (
    CONFORMITY_DEPTHS_FRAC,
    CONFORMITY_PRESSURES_PA,
    CONSTANT,
    IRREGULAR,
    conformity,
    conformity_samples,
)
from vel_gripper_sim.lab.fidelity import AUTO, check_fidelity, fidelity_count
from vel_gripper_sim.lab.grasp import GRASP_PRESSURES_PA, grasp_all
from vel_gripper_sim.lab.plots import figure, save
from vel_gripper_sim.lab.pull_out import (
    BEST_DEPTH,
    FIXED_OPENING,
    NOMINAL_SHEAR_PA,
    PULL_DIAMETERS_M,
    PULL_PRESSURES_PA,
    TABLE_TOP,
    TREND_PRESSURES_PA,
    capped_force_n,
    diameter_trend,
    pull_out,
    rising_fraction,
)

#: A trend "rises" if the largest diameter's force beats the smallest's by this much
#: at every pressure of the set (below it, the sim's run-to-run spread of a few %).
TREND_MIN_RISE = 0.05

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


def paper(
    model: FingerModel, jobs: int = 1, scope: PaperScope = FULL_SCOPE, fidelity: str = AUTO
) -> dict[str, Any]:
    """Every fair setup, then the findings table. ``fidelity``: the pull-outs' (``auto``:
    each scene the resolution rule's choice, :mod:`~vel_gripper_sim.lab.fidelity`)."""
    check_fidelity(fidelity)
    clock = [time.perf_counter()]

    def lap() -> float:
        clock.append(time.perf_counter())
        return clock[-1] - clock[-2]

    pull = pull_out(model, scope.diameters_m, scope.pressures_pa, scope.locks, jobs, fidelity)
    phase_s = {"pullout": lap()}
    trend = diameter_trend(
        model, scope.diameters_m, scope.trend_pressures_pa, scope.shears_pa, jobs, fidelity
    )
    phase_s["trend"] = lap()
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
        fidelity,
    )
    phase_s["conformity"] = lap()
    grasp = grasp_all(model, pressures_pa=scope.grasp_pressures_pa, jobs=jobs)
    phase_s["grasp"] = lap()
    for row in grasp["rows"]:
        row.pop("outline")  # the grasp experiment's chart needs them; the table does not
    tip = Lock.tip(model.geometry.n_folds).locked_folds
    return {
        "experiment": "paper",
        "note": "sim results of the placeholder finger; 'paper' quotes the paper's text",
        "fidelity": fidelity,
        "phase_wall_s": phase_s,
        "fidelity_count": {
            "pull-outs": fidelity_count([*pull["rows"], *trend["rows"]]),
            "conformity": fidelity_count(conf["rows"]),
            "grasps": fidelity_count(grasp["rows"]),
        },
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
    return [
        _pressure_finding(rows, diam, kpa, tip_locked),
        _diameter_finding(rows, diam, kpa, trend),
        _small_finding(pull, rows, small, kpa, tip_locked),
        _large_finding(rows, large, tip_locked),
        _constant_finding(conf),
        _irregular_finding(conf["summary"]),
        _grasps_finding(grasp),
    ]


def _pressure_finding(
    rows: list[dict[str, Any]], diam: list[float], kpa: str, tip_locked: int
) -> dict[str, Any]:
    """The 'pressure' row."""
    small = diam[0]
    series = [_pull(rows, TABLE_TOP, x, d) for x in (0, tip_locked) for d in diam]
    touching = [s for s in series if all(f > 0 for f in s)]
    rise_p = rising_fraction(touching)
    return _row(
        "pressure",
        f"{rise_p:.0%} of pressure steps rise (full and tip, every touching diameter, "
        f"table-top); full {small:.0f} mm: {_fmt(_pull(rows, TABLE_TOP, 0, small))} N "
        f"at {kpa} kPa",
        rise_p == 1.0,
        {"rising_fraction": rise_p},
    )


def _diameter_finding(
    rows: list[dict[str, Any]], diam: list[float], kpa: str, trend: dict[str, Any]
) -> dict[str, Any]:
    """The 'diameter' row."""
    small, large = diam[0], diam[-1]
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
    return _row(
        "diameter",
        f"F({large:.0f} mm) / F({small:.0f} mm), full: {ratio_text}; fixed opening with "
        f"area friction {NOMINAL_SHEAR_PA / 1e3:g} kPa: "
        f"{' / '.join(f'{x:.2f}' for x in skin_ratio)} at "
        f"{' / '.join(f'{p:.0f}' for p in trend_kpa)} kPa",
        rises,
        {"coulomb_ratios": ratios, "area_friction_ratios": shear_rises},
    )


def _small_finding(
    pull: dict[str, Any], rows: list[dict[str, Any]], small: float, kpa: str, tip_locked: int
) -> dict[str, Any]:
    """The 'small' row."""
    tip_small, full_small = (
        _pull(rows, TABLE_TOP, tip_locked, small),
        _pull(rows, TABLE_TOP, 0, small),
    )
    beats = [t > f for t, f in zip(tip_small, full_small, strict=True)]
    return _row(
        "small",
        f"{small:.0f} mm, table-top: tip {_fmt(tip_small)} N against full "
        f"{_fmt(full_small)} N at {kpa} kPa (cap {pull['max_pull_n']:.0f} N)",
        all(beats) and bool(beats),
        {"tip_n": tip_small, "full_n": full_small},
    )


def _large_finding(rows: list[dict[str, Any]], large: float, tip_locked: int) -> dict[str, Any]:
    """The 'large' row."""
    tip_large = _pull(rows, TABLE_TOP, tip_locked, large)
    tip_large_best = _pull(rows, BEST_DEPTH, tip_locked, large)
    return _row(
        "large",
        f"{large:.0f} mm, tip: {_fmt(tip_large)} N at the table-top placement (full "
        f"{_fmt(_pull(rows, TABLE_TOP, 0, large))} N); at its best depth "
        f"{_fmt(tip_large_best)} N",
        all(f == 0.0 for f in tip_large) and bool(tip_large),
        {"tip_table_top_n": tip_large, "tip_best_depth_n": tip_large_best},
    )


def _constant_finding(conf: dict[str, Any]) -> dict[str, Any]:
    """The 'constant' row."""
    summary = conf["summary"]
    discs = [s for s in summary if s["object"] == "half_disc"]
    return _row(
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


def _irregular_finding(summary: list[dict[str, Any]]) -> dict[str, Any]:
    """The 'irregular' row."""
    irregular = [s for s in summary if s["kind"] == IRREGULAR]
    better = [s for s in irregular if s["locked_over_full"] > 1.0]
    return _row(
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


def _grasps_finding(grasp: dict[str, Any]) -> dict[str, Any]:
    """The 'grasps' row."""
    held = grasp["summary"]
    return _row(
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


def plot_paper(result: dict[str, Any], path: Path) -> None:
    """The findings table as a figure."""
    rows = result["findings"]
    fig, ax = figure(1, 1, figsize=(15, 1.0 + 0.9 * len(rows)))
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
    save(fig, path)


def _wrap(text: str, width: int) -> str:
    words, lines, line = text.split(), [], ""
    for w in words:
        if line and len(line) + len(w) + 1 > width:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}".strip()
    return "\n".join([*lines, line])
