"""Automatic effective length: the choice per cylinder size, and its time against brute force.

Run with ``.venv/bin/python benchmarks/effective_length.py [--quick]``. Writes
``effective_length.json`` and ``effective_length.png`` to ``benchmarks/results/``
(``out/bench-quick/`` with ``--quick``).

For each cylinder (20-80 mm, table-top placement, opening D + 1 mm, cap 130 kPa):

1. ``choose_effective_length`` (tables built once beforehand, the default placement
   error: three placements per choice), timed per choice;
2. the baseline in the same run, ``effective_length.brute_force_choice``: every lock count
   x a 0.5 kPa pressure grid, one ``FingerModel.centerline`` per point, with the same
   criterion, timed per choice. The two must agree on the lock count;
3. the model's criterion ``hold`` (the pull-out force of the grasp, N: the peak of the
   escape path, docs/effective-length.md) for the choice, for full (0 locked)
   and for the default tip (3 free folds), and the squeeze at touch beside it.

Also timed: building the tables, and one choice from a contour (a 30 mm circle as
outline points). All criterion values are the *model's* (placeholder geometry), not
measurements. The sim's hold force is the lead's validation (issue 11 item 4).
"""

from __future__ import annotations

import json
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from _common import jsonable, parse_args, write_results

from vel_gripper_model import FingerModel, choose_effective_length
from vel_gripper_model import effective_length as el
from vel_gripper_model.geometry import PAPER_TIP_FREE_FOLDS

CAP_PA = 130e3
CLEARANCE_M = 0.5e-3  # each side: opening = D + 1 mm, the sim's pull-out setup
CONTOUR_DIAMETER_M = 0.03
CONTOUR_POINTS = 180  # a 2 degree step
GOAL_MEDIAN_S = 1e-3  # the brief's target: well under 1 ms per choice


@dataclass(frozen=True)
class Sizes:
    """How big a run is; ``--quick`` shrinks the counts, never the code paths."""

    diameters_mm: tuple[int, ...]
    repeats: int  # timing repeats of the fast choice
    brute_step_pa: float  # the baseline's pressure grid


FULL = Sizes(tuple(range(20, 81, 5)), repeats=300, brute_step_pa=el.BRUTE_FORCE_STEP_PA)
QUICK = Sizes((20, 50, 80), repeats=3, brute_step_pa=10e3)


def timed(fn: Callable[[], Any], repeats: int) -> tuple[dict[str, float], Any]:
    """Median and best wall time of ``fn()`` over ``repeats`` calls (s), and its last result."""
    result = fn()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return {"median_s": statistics.median(times), "best_s": min(times), "repeats": repeats}, result


def per_size(model: FingerModel, sizes: Sizes) -> list[dict[str, Any]]:
    tip_locked = model.geometry.n_folds - PAPER_TIP_FREE_FOLDS
    rows = []
    for d_mm in sizes.diameters_mm:
        d = d_mm / 1e3
        kw = {"width_m": d, "opening_m": d + 2 * CLEARANCE_M, "max_pressure_pa": CAP_PA}
        t_fast, fast = timed(lambda kw=kw: choose_effective_length(model, **kw), sizes.repeats)
        t_brute, brute = timed(
            lambda kw=kw: el.brute_force_choice(model, pressure_step_pa=sizes.brute_step_pa, **kw),
            1,
        )
        full, tip = fast.candidates[0], fast.candidates[tip_locked]
        rows.append(
            {
                "diameter_mm": d_mm,
                "locked_folds": fast.locked_folds,
                "free_folds": fast.free_folds,
                "pressure_kpa": fast.pressure_pa / 1e3,
                "contact_pressure_kpa": fast.contact_pressure_pa / 1e3,
                "hold_n": {"auto": fast.hold_n, "full": full.hold_n, "tip": tip.hold_n},
                "squeeze_n": {
                    "auto": fast.candidates[fast.locked_folds].squeeze_n,
                    "full": full.squeeze_n,
                    "tip": tip.squeeze_n,
                },
                "pull_angle_deg": float(
                    np.degrees(fast.candidates[fast.locked_folds].pull_angle_rad)
                ),
                "auto_over_full": fast.hold_n / full.hold_n if full.hold_n else float("inf"),
                "auto_over_tip": fast.hold_n / tip.hold_n if tip.hold_n else float("inf"),
                "why": fast.why,
                "brute_force": {
                    "locked_folds": brute.locked_folds,
                    "pressure_kpa": brute.pressure_pa / 1e3,
                    "hold_n": brute.hold_n,
                },
                "agree": brute.locked_folds == fast.locked_folds,
                "rel_dhold_vs_brute": abs(fast.hold_n / brute.hold_n - 1.0),
                "time_fast": t_fast,
                "time_brute_force": t_brute,
                "speedup": t_brute["median_s"] / t_fast["median_s"],
            }
        )
        print(f"{d_mm} mm: {fast.why} ({t_fast['median_s'] * 1e3:.3f} ms)", flush=True)
    return rows


def contour_timing(model: FingerModel, sizes: Sizes) -> dict[str, Any]:
    d = CONTOUR_DIAMETER_M
    depth = model.geometry.length - d / 2 - el.TABLE_TOP_INSET_M
    a = np.linspace(0.0, 2 * np.pi, CONTOUR_POINTS, endpoint=False)
    pts = np.column_stack((depth + d / 2 * np.cos(a), d / 2 + CLEARANCE_M + d / 2 * np.sin(a)))
    kw = {"opening_m": d + 2 * CLEARANCE_M, "max_pressure_pa": CAP_PA}
    t, choice = timed(
        lambda: choose_effective_length(model, contour_m=pts, **kw), max(sizes.repeats // 30, 1)
    )
    width = choose_effective_length(model, width_m=d, **kw)
    return {
        "what": f"a {d * 1e3:g} mm circle as {CONTOUR_POINTS} outline points, both fingers",
        **t,
        "locked_folds": choice.locked_folds,
        "hold_n": choice.hold_n,
        "same_width_locked_folds": width.locked_folds,
        "same_width_hold_n": width.hold_n,
    }


def plot(rows: list[dict[str, Any]]) -> plt.Figure:
    d = [r["diameter_mm"] for r in rows]
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(17, 5.5))
    ax.plot(d, [r["locked_folds"] for r in rows], "o-", label="auto (tables)")
    ax.plot(d, [r["brute_force"]["locked_folds"] for r in rows], "x", ms=10, label="brute force")
    ax.set(
        xlabel="cylinder diameter (mm)",
        ylabel="locked folds chosen",
        title="Chosen lock count (table-top, opening D + 1 mm, 130 kPa)",
        ylim=(-0.5, 9.5),
    )
    ax.legend()
    for key, style in (("auto", "o-"), ("full", "s--"), ("tip", "^:")):
        bx.plot(d, [r["hold_n"][key] for r in rows], style, label=key)
    bx.set(
        xlabel="cylinder diameter (mm)",
        ylabel="model hold: pull-out of the grasp (N)",
        title=f"Model criterion 'hold': auto vs full vs tip ({PAPER_TIP_FREE_FOLDS} free)\n"
        "(tip 0: it does not reach; placeholder geometry, not measured)",
    )
    bx.legend()
    fast = [1e3 * r["time_fast"]["median_s"] for r in rows]
    brute = [1e3 * r["time_brute_force"]["median_s"] for r in rows]
    cx.semilogy(d, fast, "o-", label="choose_effective_length (median)")
    cx.semilogy(d, brute, "x--", label="brute force: every lock x 0.5 kPa grid")
    cx.axhline(1e3 * GOAL_MEDIAN_S, color="grey", ls=":", lw=0.8, label="1 ms")
    cx.set(xlabel="cylinder diameter (mm)", ylabel="time per choice (ms)", title="Time")
    cx.legend(fontsize=8)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> int:
    t0 = time.perf_counter()
    args = parse_args(__doc__, argv)
    sizes = QUICK if args.quick else FULL
    model = FingerModel()
    t_build0 = time.perf_counter()
    el.tables_for(model)
    build_s = time.perf_counter() - t_build0
    rows = per_size(model, sizes)
    fast_median = statistics.median(r["time_fast"]["median_s"] for r in rows)
    report: dict[str, Any] = {
        "model": str(model.domain),
        "sizes": vars(sizes),
        "setup": (
            f"cylinders at the table-top placement (bottom {el.TABLE_TOP_INSET_M * 1e3:g} mm "
            f"above the straight tips), opening D + {2 * CLEARANCE_M * 1e3:g} mm, cap "
            f"{CAP_PA / 1e3:g} kPa, criterion 'hold' (the pull-out: the escape path's peak, "
            f"friction {el.DEFAULT_FRICTION:g}), each lock count rated at its worst placement "
            f"within +-{el.PLACEMENT_ERROR_M * 1e3:g} mm"
        ),
        "tables_build_s": build_s,
        "per_size": rows,
        "contour": contour_timing(model, sizes),
        "summary": {
            "median_time_per_choice_ms": 1e3 * fast_median,
            "median_speedup_vs_brute_force": statistics.median(r["speedup"] for r in rows),
            "locked_by_diameter_mm": {r["diameter_mm"]: r["locked_folds"] for r in rows},
            "auto_over_full": {r["diameter_mm"]: r["auto_over_full"] for r in rows},
            "auto_over_tip": {r["diameter_mm"]: r["auto_over_tip"] for r in rows},
        },
        "goals": {
            "median_choice_below_1_ms": fast_median < GOAL_MEDIAN_S,
            "agrees_with_brute_force": all(r["agree"] for r in rows),
            "never_below_full_or_tip": all(
                r["hold_n"]["auto"] >= max(r["hold_n"]["full"], r["hold_n"]["tip"]) for r in rows
            ),
        },
    }
    fig = plot(rows)
    report["runtime_s"] = time.perf_counter() - t0
    write_results("effective_length", report, fig, args.out, quick=args.quick)
    print(json.dumps(jsonable({k: report[k] for k in ("summary", "goals")}), indent=2))
    print(f"done in {report['runtime_s']:.1f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
