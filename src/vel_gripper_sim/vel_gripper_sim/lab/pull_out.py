"""Pull-out: the load that pulls a grasped object out of the hand, its sweeps (every lock
count, the best depth, one fixed opening) and the diameter trend with area friction."""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vel_gripper_common.lock import Lock
from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS, GripperMode
from vel_gripper_model import FingerModel
from vel_gripper_sim.contacts import CONTACT_GAP_M
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.held_object import OBJECT_CLEARANCE_M
from vel_gripper_sim.lab.common import KPA, cached_law, parallel_map
from vel_gripper_sim.lab.fidelity import (
    AUTO,
    answered_then_screened,
    closed_grasp,
    face_length_near_m,
    pick,
    routed,
)
from vel_gripper_sim.lab.plots import figure, save
from vel_gripper_sim.lab.pull_dynamic import (
    CLOSED,
    PULL_MAX_N,
    TOUCH_MIN_N,
    TOUCH_WINDOW_S,
    dynamic_pull_out,
    no_hand_off,
    scene_row,
)
from vel_gripper_sim.lab.pull_ramp import (
    COARSE_THEN_FINE,
    FINE,
    PULL_RATE_N_PER_S,
    PULL_SLIP_M,
    SKIN_DEPTH_M,
    fallback_ramp_for,
)
from vel_gripper_sim.objects import ROUND_SHAPES, ObjectSpec
from vel_gripper_sim.quasi_static.choice import DYNAMIC, QUASI_STATIC, pull_out_error_pct
from vel_gripper_sim.quasi_static.ejection import ejected_pull_out, ejection_followed
from vel_gripper_sim.quasi_static.grasp import NoEquilibriumError, QuasiStaticGrasp
from vel_gripper_sim.quasi_static.handoff import HandedOffError, HandOff, hand_off
from vel_gripper_sim.scenes import (
    FIXED_OPENING_M,
    PULL_CLEARANCE_M,
    TABLE_TOP_SETUP,
    PullSetup,
    as_lock,
    pull_cylinder,
    pull_out_config,
    table_top_depth_m,
)
from vel_gripper_sim.world_types import SceneConfig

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
#: The diameter trend needs a contact-area effect at 100-130 kPa (README): the area
#: friction of a soft skin, tau times the finger depth times the face length within
#: SKIN_DEPTH_M (lab.pull_ramp) of the object. The paper gives neither: the skin depth
#: is about how far an inflated NinjaFlex wall gives (physics-review.md §4), and tau is
#: swept, 3 kPa being the review's estimate of the least that would give a 10 % rise.
AREA_SHEAR_SWEEP_PA = (0.0, 1e3, 3e3, 10e3)
NOMINAL_SHEAR_PA = 3e3
TREND_PRESSURES_PA = (100e3, 130e3)


def pull_out_object(
    model: FingerModel,
    spec: ObjectSpec,
    pressure_pa: float,
    lock: Lock | GripperMode | str,
    setup: PullSetup = TABLE_TOP_SETUP,
    *,
    shear_pa: float = 0.0,
    max_pull_n: float = PULL_MAX_N,
    fidelity: str = DYNAMIC,
    fallback_ramp: str = COARSE_THEN_FINE,
) -> dict[str, Any]:
    """The pull-out of ``spec`` (the row's keys below), answered by ``fidelity``: the
    dynamic world (:func:`dynamic_pull_out`, the default here), the quasi-static one
    (:func:`quasi_static_pull_out`), or ``auto``, the resolution rule's choice; the row
    says which answered and why (:mod:`~vel_gripper_sim.lab.fidelity`: a scene
    the quasi-static fidelity declines falls back to the dynamic world).

    The force is 0 if the fingers did not touch it, None if it held up to
    ``max_pull_n``. ``shear_pa`` > 0 adds the area friction of a soft skin: ``shear_pa``
    times the finger depth times the face length within SKIN_DEPTH_M of the object.
    ``lock``: a :class:`Lock`, or a mode (tip at the setup's ``tip_free_folds``).
    ``fallback_ramp``: the pull ramp of a row that falls back under ``auto``
    (:mod:`~vel_gripper_sim.lab.pull_ramp`; ``--fidelity dynamic`` ramps at 5 N/s).
    """
    lock = as_lock(model, lock, setup.tip_free_folds)
    config = pull_out_config(model, spec, setup)
    start = time.perf_counter()  # the screen's cost is the row's too
    args = (model, spec, pressure_pa, lock, setup)

    def quasi_static() -> dict[str, Any]:
        return quasi_static_pull_out(*args, shear_pa=shear_pa, max_pull_n=max_pull_n)

    def dynamic(start: HandOff | None = None, ramp: str = FINE) -> dict[str, Any]:
        return dynamic_pull_out(
            *args, shear_pa=shear_pa, max_pull_n=max_pull_n, start=start, ramp=ramp
        )

    if fidelity == AUTO:  # the answer first: a refusal costs no screen
        ramp, note = fallback_ramp_for(fallback_ramp, shear_pa, lock.locked_folds)
        row, answered = answered_then_screened(
            model,
            config,
            lock,
            setup.law,
            quasi_static,
            dynamic,
            pressure_pa=pressure_pa,
            pull_out=True,
            handed=lambda state: dynamic(state, ramp),
            fallback=lambda: dynamic(None, ramp),
            # The ramp's note where a pull ran (its ramp None: not touching, no pull).
            note=lambda fell: note if fell.get("pull_ramp", {}).get("ramp") == ramp else "",
        )
    else:
        choice = pick(model, config, lock, fidelity, setup.law, pull_out=True)
        row, answered = routed(choice, quasi_static, dynamic)
    if answered["fidelity"] == QUASI_STATIC:  # the force part needs the answer
        force = row["pull_out_force_n"]
        answered["expected_force_error_pct"] = pull_out_error_pct(
            force, lock.locked_folds, max_pull_n
        )
    return {**row, **answered, "wall_s": time.perf_counter() - start}


def quasi_static_pull_out(
    model: FingerModel,
    spec: ObjectSpec,
    pressure_pa: float,
    lock: Lock,
    setup: PullSetup,
    *,
    shear_pa: float,
    max_pull_n: float,
) -> dict[str, Any]:
    """The pull-out as a sequence of equilibria: closed on its support in the scenes'
    steps, touching if both fingers press above TOUCH_MIN_N, released, then the limit
    load of the pull (``QuasiStaticGrasp.pull_out_force``, to 0.05 N).

    Area friction: the dynamic world's is a velocity-only joint of up to S = shear x
    finger depth x face length near the object, so while the object creeps out it
    carries S and the fingers the rest of the pull. The equilibria depend on the
    fingers' share alone, so the limit is the fingers' limit plus S at the last held
    equilibrium. A release that ejects the object into the palm is followed without
    area friction (:mod:`~vel_gripper_sim.quasi_static.ejection`: the pull-out is its
    descent's). UnsupportedSceneError / NoEquilibriumError pass to the caller."""
    config = pull_out_config(model, spec, setup)
    grasp = closed_grasp(model, config, lock, pressure_pa, setup.law)
    forces = list(grasp.state().normal_force_n)
    touching = min(forces) > TOUCH_MIN_N
    round_object = spec.shape in ROUND_SHAPES  # the face length is measured for these
    contact = float(np.mean(face_length_near_m(grasp, CONTACT_GAP_M))) if round_object else None
    critical: float | None = 0.0
    shear_n = 0.0
    ejected: float | None = None  # the ejected object's radius (m)
    if touching:
        closed = hand_off(grasp, lock, CLOSED)  # the state the dynamic world's release acts on
        try:
            grasp, fingers_n, ejected = _released(grasp, spec, shear_pa, max_pull_n)
        except NoEquilibriumError as exc:
            why = no_hand_off(lock)
            if why is None:
                raise HandedOffError(exc, closed) from exc
            raise NoEquilibriumError(f"{exc}; {why}") from exc
        if shear_pa:
            near = sum(face_length_near_m(grasp, SKIN_DEPTH_M, ejected))
            shear_n = shear_pa * finger_dims(model).width_m * near
        total_n = None if fingers_n is None else fingers_n + shear_n
        critical = None if total_n is None or total_n >= max_pull_n else total_n
    return {
        **scene_row(spec, pressure_pa, lock, setup, config),
        "touching": touching,
        "normal_force_n": forces,
        "contact_length_mm": None if contact is None else contact * 1e3,
        "shear_pa": shear_pa,
        "area_friction_n": shear_n,
        "max_pull_n": max_pull_n,
        "pull_out_force_n": critical,
        "escape": None if critical is None or not touching else "limit load",
        "release": "ejected into the palm" if ejected else "held",
        "evaluations": grasp.evaluations,
    }


def _released(
    grasp: QuasiStaticGrasp, spec: ObjectSpec, shear_pa: float, max_pull_n: float
) -> tuple[QuasiStaticGrasp, float | None, float | None]:
    """Release ``grasp`` and pull it out: the grasp the answer is read on, the fingers'
    limit load (N; None: held) and the ejected object's radius (m; None: not ejected).
    NoEquilibriumError where the release snaps and the ejection is not followed."""
    try:
        grasp.release_object()
        return grasp, grasp.pull_out_force(max_pull_n), None
    except NoEquilibriumError as exc:  # a snap: an ejection is followed, else raised
        if shear_pa and ejection_followed(grasp):  # not within tolerance with it
            raise NoEquilibriumError(f"{exc}; an ejection with area friction") from exc
        grasp, descent = ejected_pull_out(grasp, exc, max_pull_n)
        return grasp, descent.pull_out_n, spec.extent_m[0] / 2.0


def pull_out_force(
    model: FingerModel,
    diameter_m: float,
    pressure_pa: float,
    lock: Lock | GripperMode | str,
    friction: float = 0.8,
    law: FoldLaw | None = None,
    lock_law: str = SceneConfig.lock_law,
    *,
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS,
    depth_m: float | None = None,
    opening_m: float | None = None,
    shear_pa: float = 0.0,
    max_pull_n: float = PULL_MAX_N,
    fidelity: str = DYNAMIC,
    fallback_ramp: str = COARSE_THEN_FINE,
) -> dict[str, Any]:
    """:func:`pull_out_object` on a cylinder of ``diameter_m`` (the keywords are
    :class:`~vel_gripper_sim.scenes.PullSetup`'s)."""
    setup = PullSetup(depth_m, opening_m, tip_free_folds, law, lock_law)
    row = pull_out_object(
        model,
        pull_cylinder(diameter_m, friction),
        pressure_pa,
        lock,
        setup,
        shear_pa=shear_pa,
        max_pull_n=max_pull_n,
        fidelity=fidelity,
        fallback_ramp=fallback_ramp,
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
    fidelity: str = AUTO  # the lab's option (lab.fidelity.FIDELITIES)


def run_pull_case(case: PullCase) -> dict[str, Any]:
    row = pull_out_force(
        case.model,
        case.diameter_m,
        case.pressure_pa,
        Lock(case.model.geometry.n_folds, case.locked),
        law=cached_law(case.model),
        depth_m=case.depth_m,
        opening_m=case.opening_m,
        shear_pa=case.shear_pa,
        fidelity=case.fidelity,
    )
    return {"setup": case.setup, **row}


def best_depth_search(
    model: FingerModel,
    diameters_m: Sequence[float],
    locks: Sequence[int],
    jobs: int = 1,
    fidelity: str = AUTO,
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
                PullCase(
                    model, BEST_DEPTH, d, BEST_DEPTH_REF_PA, n, depth_m=float(z), fidelity=fidelity
                )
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
    fidelity: str = AUTO,
) -> list[PullCase]:
    """The rows of one pull-out setup: every lock count in ``locks`` x every (diameter,
    pressure) of ``grid``, placed by ``placement`` (default: table-top, D + 1 mm)."""
    return [
        PullCase(model, setup, d, p, x, **placement(d, x), fidelity=fidelity)
        for x in locks
        for d, p in grid
    ]


def pull_out(
    model: FingerModel,
    diameters_m: Sequence[float] = PULL_DIAMETERS_M,
    pressures_pa: Sequence[float] = PULL_PRESSURES_PA,
    locks: Sequence[int] | None = None,
    jobs: int = 1,
    fidelity: str = AUTO,
) -> dict[str, Any]:
    """The fair pull-out sweep (README, "Pull-out"): at the table-top placement and the
    D + 1 mm opening every lock count in ``locks`` (default 0..n-1); full and tip also
    at their best depth and at the fixed opening FIXED_OPENING_M. ``fidelity``: see
    :func:`pull_out_object` (``auto``: each row the rule's choice)."""
    n = model.geometry.n_folds
    tip = Lock.tip(n).locked_folds
    locks = list(range(n)) if locks is None else list(locks)
    modes = [x for x in (0, tip) if x in locks]
    grid = list(itertools.product(diameters_m, pressures_pa))
    start = time.perf_counter()
    depth = best_depth_search(model, diameters_m, modes, jobs, fidelity)
    search_s = time.perf_counter() - start
    cases = pull_cases(model, TABLE_TOP, locks, grid, fidelity=fidelity)
    cases += pull_cases(
        model, BEST_DEPTH, modes, grid, lambda d, x: {"depth_m": depth[d, x]}, fidelity
    )
    cases += pull_cases(
        model, FIXED_OPENING, modes, grid, lambda d, x: {"opening_m": FIXED_OPENING_M}, fidelity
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
        "best_depth_search_wall_s": search_s,
        "rows": rows,
        "trends": pull_out_trends(base),
    }


def diameter_trend(
    model: FingerModel,
    diameters_m: Sequence[float] = PULL_DIAMETERS_M,
    pressures_pa: Sequence[float] = TREND_PRESSURES_PA,
    shears_pa: Sequence[float] = AREA_SHEAR_SWEEP_PA,
    jobs: int = 1,
    fidelity: str = AUTO,
) -> dict[str, Any]:
    """Full mode's pull-out against diameter at the fixed opening, with the area
    friction of a soft skin at each ``shears_pa`` (0: rigid Coulomb contact only)."""
    cases = [
        PullCase(
            model,
            FIXED_OPENING,
            d,
            p,
            0,
            opening_m=FIXED_OPENING_M,
            shear_pa=tau,
            fidelity=fidelity,
        )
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
    fig, axes = figure(1, len(setups), figsize=(4.2 * len(setups), 4), sharey=True)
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
    save(fig, path)


def plot_diameter_trend(result: dict[str, Any], path: Path) -> None:
    fig, axes = figure(1, 1, figsize=(6, 4))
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
    save(fig, path)
