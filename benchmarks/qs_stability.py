"""Where the quasi-static answer is not unique or does not exist (issue 29 item 5): the map.

Run with ``.venv/bin/python benchmarks/qs_stability.py``. Writes
``benchmarks/results/qs_stability.json`` and ``qs_stability.png``; ``--quick`` runs two
cells and one box and writes to ``out/bench-quick`` (or ``--out``).

Every cell (cylinders 20-80 mm x 40-130 kPa x full / tip, the lab's pull-out scene:
``scenes.pull_out_config``, table-top depth, gravity off) is screened
(``quasi_static.screen.assess``: closed in the scenes' 10 kPa steps and in 2.5 kPa ones,
released, pulled out) and marked: unique / path-dependent (spread %) / snap-through / no
equilibrium, with the pull-out limit's type; the box objects of the contact scenes (their
grasp plans' holds under gravity; and in the pull-out scene, both modes, at their plans'
pressure and at 130 kPa) likewise, with interlocking. The criteria are in
docs/quasi-static.md ("Where the quasi-static answer fails"), fixed before this map was
run. Speed: the screen's CPU time against one plain quasi-static answer of the same
cell, in the same run.
"""

from __future__ import annotations

import json
import os
import time
from itertools import product
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from _common import parse_args, write_results
from _scenes import contact_scene

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab.pull_out import TOUCH_MIN_N
from vel_gripper_sim.quasi_static import QuasiStaticGrasp, choose_fidelity
from vel_gripper_sim.quasi_static.choice import EXPECTED_ERROR_PULL_OUT_PCT
from vel_gripper_sim.quasi_static.screen import MAX_PULL_N, Assessment, assess, run_once
from vel_gripper_sim.scenes import (
    GRASP_PLANS,
    RAMP_STEP_PA,
    plan_scene,
    pull_cylinder,
    pull_out_config,
)

matplotlib.use("Agg")
import matplotlib.pyplot as plt

DIAMETERS_MM = (20, 30, 40, 50, 60, 70, 80)
PRESSURES_KPA = (40, 50, 60, 70, 80, 90, 100, 110, 120, 130)
MODES = ("full", "tip")
#: The boxes' pull-outs also at the lab's auto pressure (docs/sim-experiments.md: the
#: blocks' hinge-corner lottery was measured at 130 kPa).
BOX_PULL_PA = 130e3
QUICK_CELLS = ((30, 100, "tip"), (30, 130, "full"))
#: The map's marks, in the order a cell takes the first that applies.
MARKS = ("no equilibrium", "snap-through", "interlocking", "path-dependent", "unique")
#: Not a mark of the answer's failure: the fingers do not touch the object (the lab's
#: TOUCH_MIN_N on either finger), so there is no grasp to pull out.
NO_GRASP = "no grasp"
COLOURS = {
    "no equilibrium": "#d62728",
    "snap-through": "#9467bd",
    "interlocking": "#ff7f0e",
    "path-dependent": "#e7ba52",
    "unique": "#2ca02c",
    "declined": "#7f7f7f",
    NO_GRASP: "#d9d9d9",
}


def mark(found: Assessment) -> str:
    """The cell's mark: its first flag kind in MARKS' order, declined, or unique."""
    if found.scene_step.declined is not None:
        return "declined"
    kinds = {f.kind for f in found.flags}
    first = next((m for m in MARKS if m in kinds), "unique")
    low = found.scene_step.lowest_finger_n
    return NO_GRASP if first == "unique" and low is not None and low <= TOUCH_MIN_N else first


def spread_pct(a: float | None, b: float | None) -> float | None:
    return None if not a or not b else 100.0 * abs(a - b) / abs(b)


def row_of(found: Assessment, cpu_s: float, plain_cpu_s: float) -> dict[str, Any]:
    """One cell's JSON row."""
    coarse, fine = found.scene_step, found.finer_step
    return {
        "mark": mark(found),
        "flags": [{"kind": f.kind, "reason": f.reason} for f in found.flags],
        "declined": coarse.declined,
        "force_n": coarse.force_n,
        "force_finer_n": fine.force_n,
        "force_spread_pct": spread_pct(coarse.force_n, fine.force_n),
        "pull_out_n": coarse.pull_out_n,
        "pull_out_finer_n": fine.pull_out_n,
        "pull_out_spread_pct": spread_pct(coarse.pull_out_n, fine.pull_out_n),
        "pull_limit_type": coarse.pull_limit[0] if coarse.pull_limit else None,
        "pull_limit_why": coarse.pull_limit[1] if coarse.pull_limit else None,
        "halvings": coarse.halvings,
        "nearest_pivot_mm": None
        if coarse.nearest_pivot_m is None
        else 1e3 * coarse.nearest_pivot_m,
        "screen_cpu_ms": 1e3 * cpu_s,
        "plain_answer_cpu_ms": 1e3 * plain_cpu_s,
    }


def screened_row(
    model: Any,
    law: FoldLaw,
    cfg: Any,
    mode: str,
    pressure_pa: float,
    hold_pct: float,
    pull_pct: float | None = None,
    *,
    pull_out: bool = False,
) -> dict[str, Any]:
    """The screen of one scene (``assess``) and, for its cost, one plain answer
    (``run_once``), each timed on CPU: the cell's row."""
    cpu = time.process_time()
    run_once(model, cfg, mode, pressure_pa, law, RAMP_STEP_PA, pull_out)
    plain = time.process_time() - cpu
    cpu = time.process_time()
    found = assess(
        model,
        cfg,
        mode,
        pressure_pa,
        law,
        threshold_pct=hold_pct,
        pull_threshold_pct=pull_pct,
        pull_out=pull_out,
    )
    return row_of(found, time.process_time() - cpu, plain)


def cylinder_cell(model: Any, law: FoldLaw, d_mm: int, p_kpa: int, mode: str) -> dict[str, Any]:
    """One cylinder cell: the screen, and one plain answer for its cost."""
    cfg = pull_out_config(model, pull_cylinder(d_mm * 1e-3))
    hold = choose_fidelity(model, cfg, mode, law).expected_force_error_pct or 0.0
    pull = choose_fidelity(model, cfg, mode, law, pull_out=True).expected_force_error_pct
    row = {"diameter_mm": d_mm, "pressure_kpa": p_kpa, "mode": mode}
    row |= {"threshold_hold_pct": hold, "threshold_pull_out_pct": pull}
    return row | screened_row(model, law, cfg, mode, p_kpa * 1e3, hold, pull, pull_out=True)


def box_cells(model: Any, law: FoldLaw, quick: bool) -> list[dict[str, Any]]:
    """The contact scenes' box objects, held under gravity (their grasp plans)."""
    rows = []
    plans = [p for p in GRASP_PLANS if "bottle" not in p.obj]
    for plan in plans[:1] if quick else plans:
        scene = contact_scene(model, "hold " + plan.obj, None)
        hold = choose_fidelity(model, scene.config, scene.mode, law).expected_force_error_pct
        row = {"object": plan.obj, "mode": scene.mode, "pressure_kpa": scene.pressure_pa / 1e3}
        row |= {"scene": "hold", "threshold_hold_pct": hold}
        screen = screened_row(model, law, scene.config, scene.mode, scene.pressure_pa, hold or 0.0)
        rows.append(row | screen)
        print(f"box: {json.dumps(rows[-1])}")
    return rows


def box_pull_out_cells(model: Any, law: FoldLaw, quick: bool) -> list[dict[str, Any]]:
    """The box objects in the lab's pull-out scene (``scenes.pull_out_config``), both
    modes at their plans' pressure: the rule sends these to dynamic (box pull-outs are not
    validated), mapped here all the same, interlocking included."""
    rows = []
    plans = [p for p in GRASP_PLANS if "bottle" not in p.obj]
    for plan in plans[:1] if quick else plans:
        spec, _ = plan_scene(model, plan)
        try:
            cfg = pull_out_config(model, spec)
        except ValueError as exc:  # taller than the table-top depth allows
            print(f"box pull-out: {plan.obj} skipped: {exc}")
            continue
        modes = MODES[1:] if quick else MODES
        for mode, pressure_pa in product(modes, sorted({plan.pressure_pa, BOX_PULL_PA})):
            hold = choose_fidelity(model, cfg, mode, law).expected_force_error_pct or 0.0
            row = {"object": plan.obj, "mode": mode, "pressure_kpa": pressure_pa / 1e3}
            row |= {"scene": "pull-out", "threshold_hold_pct": hold}
            pull = EXPECTED_ERROR_PULL_OUT_PCT
            screen = screened_row(model, law, cfg, mode, pressure_pa, hold, pull, pull_out=True)
            rows.append(row | screen)
            print(f"box pull-out: {json.dumps(rows[-1])}")
    return rows


def chart(cells: list[dict[str, Any]], boxes: list[dict[str, Any]], path: Path) -> Any:
    """Per mode, the cells' marks over diameter x pressure, each with its pull-out limit
    type (F friction, S stiffness, ? stall) and spread; the boxes below as text."""
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.4), sharey=True)
    limit_letter = {"friction": "F", "stiffness": "S", "search": "?"}
    for ax, mode in zip(axes, MODES, strict=True):
        for c in (c for c in cells if c["mode"] == mode):
            x, y = DIAMETERS_MM.index(c["diameter_mm"]), PRESSURES_KPA.index(c["pressure_kpa"])
            ax.add_patch(plt.Rectangle((x - 0.5, y - 0.5), 1, 1, color=COLOURS[c["mark"]]))
            letter = limit_letter.get((c["pull_limit_type"] or "").split(" ")[0], "-")
            if c["mark"] == NO_GRASP or (c["pull_out_n"] is None and c["force_n"]):
                letter = "" if c["mark"] == NO_GRASP else f">{MAX_PULL_N:g} N"
            spread = max(c["force_spread_pct"] or 0.0, c["pull_out_spread_pct"] or 0.0)
            ax.text(x, y, f"{letter}\n{spread:.1f}%", ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(DIAMETERS_MM)), [str(d) for d in DIAMETERS_MM])
        ax.set_yticks(range(len(PRESSURES_KPA)), [str(p) for p in PRESSURES_KPA])
        ax.set_xlim(-0.5, len(DIAMETERS_MM) - 0.5)
        ax.set_ylim(-0.5, len(PRESSURES_KPA) - 0.5)
        ax.set_xlabel("cylinder diameter (mm)")
        ax.set_title(f"{mode} mode: pull-out scene (limit type; closing-path spread)")
    axes[0].set_ylabel("pressure (kPa)")
    labels = [*MARKS, NO_GRASP, "declined"]
    handles = [plt.Rectangle((0, 0), 1, 1, color=COLOURS[m]) for m in labels]
    fig.legend(
        handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.2), ncol=len(labels), fontsize=8
    )
    groups = [("holds", [b for b in boxes if b["scene"] == "hold"])]
    groups += [
        (f"pull-outs, {m}", [b for b in boxes if b["scene"] == "pull-out" and b["mode"] == m])
        for m in MODES
    ]
    for i, (label, rows) in enumerate(groups):
        text = "; ".join(f"{b['object']} {b['pressure_kpa']:g} kPa: {b['mark']}" for b in rows)
        fig.text(0.5, 0.1 - 0.027 * i, f"box {label}: {text}", ha="center", fontsize=7)
    fig.text(
        0.5,
        0.125,
        "F friction limit, S stiffness limit (fold), ? search stall, - no limit found",
        ha="center",
        fontsize=8,
    )
    fig.tight_layout(rect=(0, 0.2, 1, 1))
    return fig


def _blank_record(grasp: QuasiStaticGrasp) -> Any:
    """A stand-in for ``grasp._record``: a constant record appended, nothing computed."""
    blank = ("blank", 0.0, 0, np.ones((1, 1)), (0.0, 0.0), np.zeros(0, dtype=bool))
    return lambda *_: grasp._steps.append(blank)


def record_overhead(model: Any, law: FoldLaw, repeats: int) -> dict[str, Any]:
    """The per-step records' cost (one evaluation and one eigen-decomposition a committed
    step) on the 30 mm pull-outs at 100 kPa: median CPU with them and with the record
    made a no-op, alternating, in this run."""
    cfg = pull_out_config(model, pull_cylinder(0.03))
    out: dict[str, Any] = {}
    for mode in MODES:
        times: dict[str, list[float]] = {"recorded": [], "not_recorded": []}
        for _ in range(repeats):
            for label, samples in times.items():
                grasp = QuasiStaticGrasp(model, cfg, law)
                if label == "not_recorded":  # a constant record: no evaluation, no eigen
                    grasp._record = _blank_record(grasp)  # type: ignore[method-assign]
                cpu = time.process_time()
                grasp.set_mode(mode)
                grasp.close_on(100e3)
                grasp.release_object()
                grasp.pull_out_force(MAX_PULL_N)
                samples.append(1e3 * (time.process_time() - cpu))
        out[mode] = {f"{k}_cpu_ms_median": float(np.median(v)) for k, v in times.items()}
    return out


def summary(cells: list[dict[str, Any]], boxes: list[dict[str, Any]]) -> dict[str, Any]:
    """Counts of each mark and limit type, and the screen's cost against a plain answer."""
    rows = cells + boxes
    marks = {m: sum(r["mark"] == m for r in rows) for m in (*MARKS, NO_GRASP, "declined")}
    limits: dict[str, int] = {}
    for c in cells:
        limits[str(c["pull_limit_type"])] = limits.get(str(c["pull_limit_type"]), 0) + 1
    screen = np.array([r["screen_cpu_ms"] for r in rows])
    plain = np.array([r["plain_answer_cpu_ms"] for r in rows])
    return {
        "marks": marks,
        "pull_limit_types": limits,
        "screen_cpu_ms_median": float(np.median(screen)),
        "plain_answer_cpu_ms_median": float(np.median(plain)),
        "screen_over_plain_median": float(np.median(screen / np.maximum(plain, 1e-9))),
    }


def main(argv: list[str] | None = None) -> int:
    args = parse_args(__doc__, argv)
    model = FingerModel()
    law = FoldLaw(model)
    start_wall, start_cpu = time.perf_counter(), time.process_time()
    run_once(model, pull_out_config(model, pull_cylinder(0.03)), "tip", 20e3, law, 10e3, True)
    first_use = {
        "wall_s": time.perf_counter() - start_wall,
        "cpu_s": time.process_time() - start_cpu,
    }
    grid = (
        QUICK_CELLS
        if args.quick
        else [(d, p, m) for m in MODES for d in DIAMETERS_MM for p in PRESSURES_KPA]
    )
    cells = []
    for d, p, m in grid:
        cells.append(cylinder_cell(model, law, d, p, m))
        print(f"cell: {json.dumps(cells[-1])}")
    boxes = box_cells(model, law, args.quick) + box_pull_out_cells(model, law, args.quick)
    overhead = record_overhead(model, law, 2 if args.quick else 7)
    print(f"record overhead: {json.dumps(overhead)}")
    report = {
        "load_average": os.getloadavg(),
        "record_overhead": overhead,
        "first_use": first_use,
        "wall_s": time.perf_counter() - start_wall,
        "cpu_s": time.process_time() - start_cpu,
        "summary": summary(cells, boxes),
        "cells": cells,
        "boxes": boxes,
    }
    print(f"summary: {json.dumps(report['summary'])}")
    write_results("qs_stability", report, chart(cells, boxes, args.out), args.out, quick=args.quick)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
