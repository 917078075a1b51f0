"""Speed against accuracy of the planar pymunk gripper, with a MuJoCo peer.

Run with ``.venv/bin/python benchmarks/sim.py``. Writes
``benchmarks/results/sim.json`` (every figure below) and ``sim.png`` (wall time
per simulated second against error). ``--quick`` runs the same code path on a
few points of each sweep, once each, and writes to ``out/bench_quick`` (or
``--out``), never to ``benchmarks/results``: ``make test`` runs it so that a
refactor cannot silently break the benchmark.

All in one run, on this machine:

1. **Free bending** (gravity off, two fingers, no object): a pressure protocol
   0 -> 130 -> 50 kPa, error of the settled bending angle against
   ``FingerModel.angle``, across segments per fold, time step (fractions of the
   predicted stability bound), solver iterations and inertia scale.
2. **Baselines**: the bare pymunk loop on the same space (``Space.step`` only)
   shows what the world's health checks and spring refreshes cost; real time
   is 1 s per simulated second.
3. **The default gripper scene** (``SceneConfig()``, the node's defaults: 60 mm
   opening, gravity on, no object, automatic resolution and the automatic,
   quasi-static inertia scale) under a closing ramp to 100 kPa (the fingertips
   meet and press on each other from about 70 kPa), against the goal: >= 100x
   real time with free-bending error <= 1 %. Free-bending error: the same
   resolution and inertia scale in the free-bending protocol (fingers 250 mm
   apart) against ``FingerModel.angle``; trajectory error: its angle history
   against a physical (inertia x1), finely stepped reference. The same scene
   with physical inertia (x1) and x16 is timed alongside, and the C floor
   (``cpSpaceStep`` alone on the same space) shows what is left of the
   wrapper's overhead.
4. **A contact scene** (the 435 g bottle held under gravity) at a few
   resolutions against a finely resolved reference (4 segments per fold, a
   quarter of the automatic step, 40 iterations): error in the object's
   resting height and in the finger normal force. Then **every contact scene**
   (issue 14): each grasp plan closed on, let go and held under gravity, and one
   pull-out ramp, under both automatic rules (``fixed``: one resolution for the
   scene; ``adaptive``: ``SceneConfig(adaptive=True)``, quasi-static, dynamic or
   at rest by phase) against a fine reference in the same run as issue 14
   defines it (the fixed rule's segments per fold, a quarter of its physical
   step, 40 iterations, physical inertia): speed (x real time), the mean finger
   normal force's error and the object position's error, against the goals
   (>= 100x, <= 1 %, <= 0.5 mm), and the same errors against 4 segments per
   fold (the discretisation's share); chart ``sim_contact.png``.
5. **The peer engine**: the same two planar chains (same segment masses and
   inertias, the same secant fold springs refreshed every 10 ms, Rayleigh joint
   damping, contacts off) in MuJoCo, stepped in C with ``mj_step(nstep)``;
   speed and error side by side and their ratio. Then the **contact peer**
   (issue 14 item 2, ``mujoco_contact.py``): the bottle hold and the pull-out
   ramp in MuJoCo, read off the same pymunk world; each engine's candidate
   settings (pymunk: both automatic rules and a grid of steps and iterations;
   MuJoCo: steps, iterations and friction cones) against its own fine reference
   (pymunk's is section 4's), each engine's fastest setting within the bound
   (<= 1 % force, <= 0.5 mm) and their time ratio: ``contact_peer`` in
   ``sim.json``, and on each matching ``contact_scenes`` row (``mujoco_peer``).
"""

from __future__ import annotations

import argparse
import functools
import gc
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import mujoco
import mujoco_contact
import numpy as np
import pymunk
from _common import QUICK_OUT, machine_info
from _scenes import (
    CONTACT_REFERENCE,
    DAMPING_RATIO,
    GOAL_CONTACT_FORCE_ERROR_PCT,
    GOAL_CONTACT_POSITION_ERROR_MM,
    QUICK_CONTACT_REFERENCE,
    best_of,
    contact_errors,
    default_scene_ramp,
    grasp_hold_run,
    mujoco_fold_springs,
    mujoco_healthy,
    mujoco_rayleigh_beta_s,
    pull_ramp_run,
)

from vel_gripper_model import FingerModel
from vel_gripper_sim._chipmunk import step_raw
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.health import SimulationUnstableError
from vel_gripper_sim.resolution import (
    INPUT_TAU_S,
    QS_ERROR_MARGIN,
    QS_MODE_RATIO,
    QS_TRAJECTORY_TARGET_PCT,
    Resolution,
    chain_layout,
    chain_modes,
    choose_resolution,
    first_mode_rad_s,
    max_joint_stiffness,
    predicted_trajectory_error_pct,
    quasi_static_inertia_scale,
    segment_inertia,
    stable_dt_s,
)
from vel_gripper_sim.scenes import GRASP_PLANS
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import AUTO_INERTIA_SCALE, SceneConfig

matplotlib.use("Agg")
import matplotlib.pyplot as plt

RESULTS = Path(__file__).resolve().parent / "results"
GOAL_SPEEDUP = 100.0
GOAL_ERROR_PCT = 1.0
#: (pressure Pa, hold s) of the free-bending protocol, reached through a
#: first-order lag like the driver's regulator (REGULATOR_TAU_S, updated every
#: INPUT_PERIOD_S).
PROTOCOL = ((130e3, 1.0), (50e3, 1.0))
REGULATOR_TAU_S = 0.15
INPUT_PERIOD_S = 0.01
FINAL_HOLD_S = 0.3
#: The figures of the previous version (commit 794915d, same benchmark, this box),
#: quoted for comparison; not measured in this run.
BEFORE = {
    "commit": "794915d",
    "default_scene_wall_per_sim_s": 0.0399,
    "default_scene_speedup_vs_real_time": 25.0,
    "inertia_scale": 1.0,
    "resolution": {"segments_per_fold": 1, "dt_s": 0.000249, "iterations": 10},
    "bare_pymunk_wall_per_sim_s": 0.0311,
    "note": "inertia x32 (opt-in then) gave 55x at 0.51 % trajectory error",
    "measured": "no: quoted from the earlier results file",
}
ERROR_FLOOR_PCT = 1e-4


@dataclass(frozen=True)
class Sweep:
    """How much of each experiment to run: the full benchmark or the ``--quick`` check."""

    #: Timings that the summary quotes are the best of this many runs (the box is shared).
    repeats: int = 3
    #: The default scene (the goal's figure) is timed more often: best of this many.
    default_scene_repeats: int = 5
    default_scene_sim_s: float = 5.0
    segments: tuple[int, ...] = (1, 2, 3)
    dt_fractions: tuple[float, ...] = (0.25, 0.5, 0.8, 1.2)
    iterations: tuple[int, ...] = (3, 5, 10, 20)
    inertia_scales: tuple[float, ...] = (1.0, 4.0, 16.0, 32.0)
    #: The default scene is timed at these scales (0: automatic, what SceneConfig() does).
    default_scene_scales: tuple[float, ...] = (AUTO_INERTIA_SCALE, 1.0, 16.0)
    #: Contact runs besides the automatic one and the fine reference:
    #: (segments per fold, auto dt divided by, iterations).
    contact_resolutions: tuple[tuple[int, float, int], ...] = (
        (1, 1.0, 10),
        (1, 1.0, 20),
        (2, 2.0, 20),
        (3, 3.0, 20),
    )
    #: The contact scenes timed against their reference: grasp plans by object name
    #: (None: all of GRASP_PLANS), and whether the pull-out ramp is one of them.
    contact_plans: tuple[str, ...] | None = None
    contact_ramp: bool = True
    #: The reference of those scenes, as issue 14 defines it (the rule's segments per
    #: fold, physical inertia): (the physical automatic dt divided by, iterations) ...
    contact_reference: tuple[float, int] = CONTACT_REFERENCE
    #: ... and the same at this many segments per fold (None: not run), which shows the
    #: discretisation's share apart from the time step's.
    contact_discretisation_k: int | None = 4
    peer_segments: tuple[int, ...] = (1, 2)
    peer_dt_fractions: tuple[float, ...] = (0.5, 0.8, 1.2, 2.0)
    peer_scaled_dt_fractions: tuple[float, ...] = (0.6, 1.2, 2.0, 3.0)


FULL = Sweep()
#: A point or two of every sweep, each run once: seconds, not minutes.
QUICK = Sweep(
    repeats=1,
    default_scene_repeats=1,
    default_scene_sim_s=1.0,
    segments=(1,),
    dt_fractions=(0.5,),
    iterations=(5,),
    inertia_scales=(1.0, 32.0),
    default_scene_scales=(AUTO_INERTIA_SCALE,),
    contact_resolutions=(),
    contact_plans=("plate_22g",),
    contact_ramp=True,
    contact_reference=QUICK_CONTACT_REFERENCE,
    contact_discretisation_k=None,
    peer_segments=(1,),
    peer_dt_fractions=(0.8,),
    peer_scaled_dt_fractions=(1.2,),
)


def divisor_dt(dt_s: float) -> float:
    """The largest step <= dt_s that divides INPUT_PERIOD_S (histories share a time grid)."""
    return INPUT_PERIOD_S / math.ceil(INPUT_PERIOD_S / dt_s - 1e-9)


def stable_bound_s(law: FoldLaw, k: int, inertia_scale: float) -> float:
    dims = finger_dims(law.model)
    layout = chain_layout(dims, k)
    omega = chain_modes(
        dims, layout, np.full(len(layout.joint_s_m), max_joint_stiffness(law, k)), inertia_scale
    )
    return stable_dt_s(omega, DAMPING_RATIO)


def free_bending_run(
    model: Any, law: FoldLaw, res: Resolution, inertia_scale: float
) -> dict[str, Any]:
    cfg = SceneConfig(
        opening_m=0.25,
        gravity_m_s2=0.0,
        resolution=res,
        inertia_scale=inertia_scale,
        on_instability="raise",
    )
    world = GripperWorld(model, cfg, law)
    errors = []
    trajectory: list[float] = []
    sim_s = 0.0
    pressure = 0.0
    gain = 1.0 - math.exp(-INPUT_PERIOD_S / REGULATOR_TAU_S)
    start = time.perf_counter()
    try:
        for p, hold in PROTOCOL:
            for _ in range(round(hold / INPUT_PERIOD_S)):
                pressure += gain * (p - pressure)
                world.set_pressure(pressure)
                world.step(INPUT_PERIOD_S)
                trajectory.append(world.state(with_contacts=False).fingers[0].bend_angle_rad)
            world.set_pressure(p)  # the regulator's last 0.1 %
            world.step(FINAL_HOLD_S)
            sim_s += hold + FINAL_HOLD_S
            theta = world.state(with_contacts=False).fingers[0].bend_angle_rad
            ref = float(model.angle(p))
            errors.append(100.0 * abs(theta - ref) / ref)
    except SimulationUnstableError as exc:
        return {"stable": False, "reason": str(exc)[:120]}
    wall = time.perf_counter() - start
    return {
        "stable": True,
        "wall_per_sim_s": wall / sim_s,
        "error_pct": max(errors),
        "trajectory_rad": trajectory,
    }


def trajectory_error_pct(run: dict[str, Any], reference: dict[str, Any]) -> float:
    """RMS difference of the bending-angle history from the reference's, % of its peak."""
    a = np.array(run["trajectory_rad"])
    b = np.array(reference["trajectory_rad"])
    return float(100.0 * np.sqrt(np.mean((a - b) ** 2)) / np.max(np.abs(b)))


def trajectory_max_error_pct(run: dict[str, Any], reference: dict[str, Any]) -> float:
    """Largest difference of the bending-angle history from the reference's, % of its peak."""
    a = np.array(run["trajectory_rad"])
    b = np.array(reference["trajectory_rad"])
    return float(100.0 * np.max(np.abs(a - b)) / np.max(np.abs(b)))


def bare_pymunk_per_sim_s(model: Any, law: FoldLaw, res: Resolution) -> float:
    """Space.step alone on the world's own space: the floor the world's loop adds to."""
    world = GripperWorld(model, SceneConfig(opening_m=0.25, gravity_m_s2=0.0, resolution=res), law)
    world.set_pressure(130e3)
    n = round(1.0 / res.dt_s)
    space: pymunk.Space = world.space
    start = time.perf_counter()
    for _ in range(n):
        space.step(res.dt_s)
    return time.perf_counter() - start


def default_scene(
    model: Any, law: FoldLaw, inertia_scale: float, scope: Sweep = FULL
) -> dict[str, Any]:
    """The node's default scene under a closing ramp, then the free-bending error."""
    walls = []
    sim_s = scope.default_scene_sim_s
    for _ in range(scope.default_scene_repeats):
        world = GripperWorld(model, SceneConfig(inertia_scale=inertia_scale), law)
        # Collect the earlier runs' garbage (pymunk spaces hold reference
        # cycles) now, not in the middle of the timed loop; gc stays enabled.
        gc.collect()
        start = time.perf_counter()
        default_scene_ramp(world, sim_s)
        walls.append(time.perf_counter() - start)
    wall = min(walls)
    assert world.instability_events == 0
    # The C floor: cpSpaceStep alone for 1 s on the same (bent, touching) space.
    n = round(1.0 / world.resolution.dt_s)
    floors = []
    for _ in range(scope.default_scene_repeats):
        start = time.perf_counter()
        step_raw(world.space, world.resolution.dt_s, n)
        floors.append(time.perf_counter() - start)
    free = free_bending_run(model, law, world.resolution, world.inertia_scale)
    return {
        "trajectory_rad": free["trajectory_rad"],
        "inertia_scale_requested": "auto" if inertia_scale == AUTO_INERTIA_SCALE else inertia_scale,
        "inertia_scale": world.inertia_scale,
        "resolution": vars(world.resolution),
        "wall_per_sim_s": wall / sim_s,
        "c_floor_wall_per_sim_s": min(floors),
        "wrapper_overhead_ratio": wall / sim_s / min(floors),
        "speedup_vs_real_time": sim_s / wall,
        "free_bending_error_pct": free["error_pct"],
    }


def inertia_rule(model: Any, law: FoldLaw) -> dict[str, Any]:
    """The quasi-static rule's inputs and verdict for the default finger."""
    dims = finger_dims(model)
    omega_1 = first_mode_rad_s(law, dims)
    scale = quasi_static_inertia_scale(law, dims)
    omega_s = first_mode_rad_s(law, dims, 1, scale)
    return {
        "chosen_inertia_scale": scale,
        "why": (
            "largest candidate scale whose first bending mode stays >= "
            f"{QS_MODE_RATIO:g}/tau above the regulator lag (tau = {INPUT_TAU_S} s) and whose "
            "predicted trajectory error (first mode behind the lag, 0 -> 130 -> 50 kPa) is "
            f"<= {QS_ERROR_MARGIN:g} x the {QS_TRAJECTORY_TARGET_PCT:g} % target; only the "
            "rotational inertia is scaled (mass, gravity and statics are physical), and only "
            "in scenes without an object (with one, held/dropped outcomes are unchanged at "
            "x32 but the sag changes by up to 3.9 mm)"
        ),
        "regulator_tau_s": INPUT_TAU_S,
        "first_mode_physical_rad_s": omega_1,
        "first_mode_scaled_rad_s": omega_s,
        "first_mode_times_tau": omega_s * INPUT_TAU_S,
        "predicted_trajectory_error_pct": predicted_trajectory_error_pct(omega_1, omega_s),
        "trajectory_error_target_pct": QS_TRAJECTORY_TARGET_PCT,
        "next_scale_predicted_error_pct": {
            str(s): predicted_trajectory_error_pct(omega_1, first_mode_rad_s(law, dims, 1, s))
            for s in (48.0, 64.0)
        },
    }


def contact_scenes(model: Any, law: FoldLaw, scope: Sweep) -> list[dict[str, Any]]:
    """Every contact scene under both automatic rules (fixed, adaptive) against its fine
    reference, and against the finer discretisation where the scope runs it."""
    plans = scope.contact_plans or tuple(p.obj for p in GRASP_PLANS)
    runs: list[Any] = [functools.partial(grasp_hold_run, model, law, obj) for obj in plans]
    if scope.contact_ramp:
        runs.append(functools.partial(pull_ramp_run, model, law))
    divisor, iterations = scope.contact_reference
    rows = []
    for run in runs:
        fixed = run(None)
        k, dt = fixed["resolution"]["segments_per_fold"], fixed["resolution"]["dt_s"]
        ref = run(Resolution(k, dt / divisor, iterations))
        finer = (
            None
            if scope.contact_discretisation_k is None
            else run(Resolution(scope.contact_discretisation_k, dt / divisor, iterations))
        )
        for rule, auto in (("fixed", fixed), ("adaptive", run(None, adaptive=True))):
            force_err, pos_err = contact_errors(auto, ref)
            row = {
                **auto,
                "rule": rule,
                "reference": ref,
                "normal_force_error_pct": force_err,
                "object_position_error_mm": pos_err,
                "meets": {
                    "speed": auto["speedup_vs_real_time"] >= GOAL_SPEEDUP,
                    "force": force_err <= GOAL_CONTACT_FORCE_ERROR_PCT,
                    "position": pos_err <= GOAL_CONTACT_POSITION_ERROR_MM,
                },
            }
            if finer is not None:
                f_err, p_err = contact_errors(auto, finer)
                row["against_finer_discretisation"] = {
                    "reference": finer,
                    "normal_force_error_pct": f_err,
                    "object_position_error_mm": p_err,
                }
            rows.append(row)
    return rows


def contact_peer(
    model: Any, law: FoldLaw, scope: Sweep, rows: list[dict[str, Any]], quick: bool
) -> dict[str, Any]:
    """The MuJoCo peer on the contact scenes (``mujoco_contact.contact_peer``), in this
    run, scored against the pymunk references ``rows`` (``contact_scenes``) already ran;
    each of those rows of a peer scene gets its rule's figures and time ratio."""
    sweep = mujoco_contact.PEER_QUICK if quick else mujoco_contact.PEER_FULL
    references = {r["scene"]: r["reference"] for r in rows if r["rule"] == "fixed"}
    peer = mujoco_contact.contact_peer(model, law, sweep, scope.contact_reference, references)
    for sc in peer["scenes"]:
        fastest = sc["mujoco"]["fastest"] or {}  # None where no setting meets the bound
        for row in (r for r in rows if r["scene"] == sc["scene"]):
            row["mujoco_peer"] = {
                **sc["rules"][row["rule"]],
                "mujoco_fastest_wall_per_sim_s": fastest.get("wall_per_sim_s"),
                "mujoco_fastest_resolution": fastest.get("resolution"),
            }
    return peer


def contact_chart(rows: list[dict[str, Any]], path: Path) -> None:
    """Speed against accuracy for every contact scene, with the goal lines."""
    fig, (ax_f, ax_p) = plt.subplots(1, 2, figsize=(12, 5))
    scenes = list(dict.fromkeys(row["scene"] for row in rows))
    for row in rows:
        i = scenes.index(row["scene"])
        adaptive = row["rule"] == "adaptive"
        for ax, key in ((ax_f, "normal_force_error_pct"), (ax_p, "object_position_error_mm")):
            ax.scatter(
                max(row[key], ERROR_FLOOR_PCT),
                row["speedup_vs_real_time"],
                color=f"C{i}",
                marker="o" if adaptive else "s",
                label=f"{row['scene']} ({row['rule']})",
                s=60,
            )
    ax_f.axvline(GOAL_CONTACT_FORCE_ERROR_PCT, color="k", ls=":", lw=1, label="1 % force error")
    ax_p.axvline(GOAL_CONTACT_POSITION_ERROR_MM, color="k", ls=":", lw=1, label="0.5 mm")
    for ax in (ax_f, ax_p):
        ax.axhline(GOAL_SPEEDUP, color="k", ls="--", lw=1, label="100x real time")
        ax.set(
            xscale="log", yscale="log", ylabel="speed (x real time; square fixed, disc adaptive)"
        )
    ax_f.set(
        xlabel="mean finger normal force error vs fine reference (%)",
        title="Contact scenes: speed against force error",
    )
    ax_p.set(
        xlabel="object position error vs fine reference (mm)",
        title="Contact scenes: speed against position error",
    )
    # Below the panels: inside either one it hides a point (the scenes span both axes).
    handles, labels = ax_f.get_legend_handles_labels()
    position_handles, position_labels = ax_p.get_legend_handles_labels()
    goal = position_labels.index("0.5 mm")
    handles.append(position_handles[goal])
    labels.append("0.5 mm position error")
    fig.legend(handles, labels, loc="lower center", ncol=5, fontsize=7)
    fig.tight_layout(rect=(0.0, 0.16, 1.0, 1.0))
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- MuJoCo peer ---------------------------------------------------------------------
def mujoco_chains_xml(model: Any, k: int, dt: float, inertia_scale: float = 1.0) -> str:
    dims = finger_dims(model)
    layout = chain_layout(dims, k)
    mass, moment = segment_inertia(dims, layout.segment_lengths_m, inertia_scale)
    chains = []
    for f, x0 in enumerate((-0.1, 0.1)):
        xml = ""
        for i in reversed(range(len(layout.joint_s_m))):
            ln = float(layout.segment_lengths_m[i])
            pos = float(layout.joint_s_m[0]) if i == 0 else float(layout.segment_lengths_m[i - 1])
            xml = (
                f'<body pos="{pos} 0 0"><joint name="f{f}j{i}" type="hinge" axis="0 0 1"/>'
                f'<inertial pos="{ln / 2} {-dims.height_m / 2} 0" mass="{mass[i]}" '
                f'diaginertia="{moment[i]} {moment[i]} {moment[i]}"/>{xml}</body>'
            )
        chains.append(f'<body pos="{x0} 0 0">{xml}</body>')
    return (
        '<mujoco><compiler angle="radian"/>'
        f'<option timestep="{dt}" gravity="0 0 0" integrator="implicitfast">'
        '<flag contact="disable"/></option>'
        f"<worldbody>{''.join(chains)}</worldbody></mujoco>"
    )


def mujoco_run(
    model: Any, law: FoldLaw, k: int, dt: float, inertia_scale: float = 1.0
) -> dict[str, Any]:
    """The free-bending protocol in MuJoCo with the world's secant spring scheme."""
    mj = mujoco.MjModel.from_xml_string(mujoco_chains_xml(model, k, dt, inertia_scale))
    data = mujoco.MjData(mj)
    beta = mujoco_rayleigh_beta_s(law, k, inertia_scale)
    per_refresh = max(1, round(INPUT_PERIOD_S / dt))
    n = len(chain_layout(finger_dims(model), k).joint_s_m)  # the first finger's joints
    errors = []
    trajectory: list[float] = []
    sim_s = 0.0
    start = time.perf_counter()
    pressure = 0.0
    gain = 1.0 - math.exp(-per_refresh * dt / REGULATOR_TAU_S)

    def advance(p_pa: float) -> bool:
        mujoco_fold_springs(mj, data, law, k, p_pa, beta, mj.njnt)
        mujoco.mj_step(mj, data, nstep=per_refresh)
        return mujoco_healthy(data)

    for p, hold in PROTOCOL:
        for _ in range(round(hold / INPUT_PERIOD_S)):
            pressure += gain * (p - pressure)
            if not advance(pressure):
                return {"stable": False}
            trajectory.append(float(np.sum(data.qpos[:n])))
        for _ in range(round(FINAL_HOLD_S / INPUT_PERIOD_S)):
            if not advance(p):
                return {"stable": False}
        sim_s += hold + FINAL_HOLD_S
        ref = float(model.angle(p))
        errors.append(100.0 * abs(float(np.sum(data.qpos[:n])) - ref) / ref)
    wall = time.perf_counter() - start
    return {
        "stable": True,
        "wall_per_sim_s": wall / sim_s,
        "error_pct": max(errors),
        "trajectory_rad": trajectory,
    }


def main(argv: list[str] | None = None) -> int:  # noqa: PLR0912, PLR0915
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a short run of the same code")
    parser.add_argument("--out", type=Path, help=f"output directory (default {RESULTS})")
    args = parser.parse_args(argv)
    scope = QUICK if args.quick else FULL
    out_dir = args.out or (QUICK_OUT if args.quick else RESULTS)
    model = FingerModel()
    law = FoldLaw(model)
    dims = finger_dims(model)
    out: dict[str, Any] = {
        "machine": machine_info(),
        "versions": {"pymunk": pymunk.version, "mujoco": mujoco.__version__},
        "goal": {"speedup": GOAL_SPEEDUP, "free_bending_error_pct": GOAL_ERROR_PCT},
    }

    # The dynamic reference: physical inertia, an eighth of the bound, 40 iterations.
    reference = free_bending_run(
        model, law, Resolution(1, divisor_dt(stable_bound_s(law, 1, 1.0) / 8.0), 40), 1.0
    )
    sweep = []
    for k in scope.segments:
        for scale in scope.inertia_scales:
            bound = stable_bound_s(law, k, scale)
            for frac in scope.dt_fractions:
                for it in scope.iterations:
                    res = Resolution(k, divisor_dt(frac * bound), it)
                    row = {
                        "segments_per_fold": k,
                        "inertia_scale": scale,
                        "dt_s": res.dt_s,
                        "dt_fraction_of_bound": frac,
                        "iterations": it,
                    }
                    row.update(free_bending_run(model, law, res, scale))
                    if row["stable"]:
                        row["trajectory_error_pct"] = trajectory_error_pct(row, reference)
                        del row["trajectory_rad"]
                    sweep.append(row)
    out["free_bending_sweep"] = sweep

    auto = choose_resolution(law, dims, None)
    bare = min(bare_pymunk_per_sim_s(model, law, auto) for _ in range(scope.repeats))
    world_run = best_of(
        lambda: free_bending_run(model, law, auto, 1.0), "wall_per_sim_s", scope.repeats
    )
    del world_run["trajectory_rad"]
    out["baselines"] = {
        "real_time_wall_per_sim_s": 1.0,
        "bare_pymunk_wall_per_sim_s": bare,
        "world_wall_per_sim_s": world_run["wall_per_sim_s"],
        "world_overhead_ratio": world_run["wall_per_sim_s"] / bare,
        "note": (
            "physical inertia, the automatic free-bending resolution; the world figure is the "
            "free-bending protocol, which sets the pressure and reads the full state every "
            "10 ms (100 Hz, like the node), so it costs more than the default scene's loop"
        ),
        "resolution": vars(auto),
    }
    out["inertia_rule"] = inertia_rule(model, law)
    out["default_scene"] = [default_scene(model, law, s, scope) for s in scope.default_scene_scales]
    for d in out["default_scene"]:
        d["trajectory_error_pct"] = trajectory_error_pct(d, reference)
        d["trajectory_max_error_pct"] = trajectory_max_error_pct(d, reference)
        d["meets_goal"] = bool(
            d["speedup_vs_real_time"] >= GOAL_SPEEDUP
            and d["free_bending_error_pct"] <= GOAL_ERROR_PCT
            and d["trajectory_error_pct"] <= QS_TRAJECTORY_TARGET_PCT
        )
        del d["trajectory_rad"]
    default = out["default_scene"][0]
    out["goal_verdict"] = {
        "default_scene_wall_per_sim_s": default["wall_per_sim_s"],
        "speedup_vs_real_time": default["speedup_vs_real_time"],
        "free_bending_error_pct": default["free_bending_error_pct"],
        "trajectory_error_pct": default["trajectory_error_pct"],
        "trajectory_max_error_pct": default["trajectory_max_error_pct"],
        "inertia_scale": default["inertia_scale"],
        "met": default["meets_goal"],
        "before": BEFORE,
    }

    bottle = functools.partial(grasp_hold_run, model, law, "spray_bottle_435g")
    ref = bottle(None)
    fine = Resolution(4, ref["resolution"]["dt_s"] / 4.0, 40)  # the finely resolved reference
    contact_ref = bottle(fine)
    contact = []
    for res in (
        None,
        *(Resolution(k, auto.dt_s / d, it) for k, d, it in scope.contact_resolutions),
    ):
        r = ref if res is None else bottle(res)
        r["auto"] = res is None
        r["object_y_error_mm"] = 1e3 * abs(r["object_xy_m"][1] - contact_ref["object_xy_m"][1])
        r["normal_force_error_pct"] = 100.0 * abs(
            r["normal_force_n"] / contact_ref["normal_force_n"] - 1.0
        )
        contact.append(r)
    out["contact_scene"] = {"reference": contact_ref, "runs": contact}
    scenes = contact_scenes(model, law, scope)
    out["contact_scenes"] = {
        "goal": {
            "speedup": GOAL_SPEEDUP,
            "normal_force_error_pct": GOAL_CONTACT_FORCE_ERROR_PCT,
            "object_position_error_mm": GOAL_CONTACT_POSITION_ERROR_MM,
        },
        "reference": {
            "segments_per_fold": "the fixed rule's",
            "dt_divisor": scope.contact_reference[0],
            "iterations": scope.contact_reference[1],
            "inertia_scale": 1.0,
            "finer_discretisation_segments_per_fold": scope.contact_discretisation_k,
        },
        "rows": scenes,
        "all_met": {
            rule: all(all(r["meets"].values()) for r in scenes if r["rule"] == rule)
            for rule in ("fixed", "adaptive")
        },
    }

    out["contact_peer"] = contact_peer(model, law, scope, scenes, args.quick)

    peer = []
    for k in scope.peer_segments:
        bound = stable_bound_s(law, k, 1.0)
        for frac in scope.peer_dt_fractions:
            dt = divisor_dt(frac * bound)
            mj_row = {"segments_per_fold": k, "dt_s": dt, "dt_fraction_of_bound": frac}
            mj = best_of(
                lambda k=k, dt=dt: mujoco_run(model, law, k, dt), "wall_per_sim_s", scope.repeats
            )
            if mj["stable"]:
                mj["trajectory_error_pct"] = trajectory_error_pct(mj, reference)
                del mj["trajectory_rad"]
            mj_row.update({f"mujoco_{a}": b for a, b in mj.items()})
            pm = best_of(
                lambda k=k, dt=dt: free_bending_run(model, law, Resolution(k, dt, 10), 1.0),
                "wall_per_sim_s",
                scope.repeats,
            )
            if pm["stable"]:
                pm["trajectory_error_pct"] = trajectory_error_pct(pm, reference)
            mj_row.update(
                {f"pymunk_{a}": b for a, b in pm.items() if a not in ("reason", "trajectory_rad")}
            )
            if mj_row.get("mujoco_stable") and mj_row.get("pymunk_stable"):
                mj_row["pymunk_over_mujoco_time"] = (
                    mj_row["pymunk_wall_per_sim_s"] / mj_row["mujoco_wall_per_sim_s"]
                )
            peer.append(mj_row)
    out["peer_mujoco"] = peer

    def fastest(prefix: str) -> float:
        ok = [
            r[f"{prefix}_wall_per_sim_s"]
            for r in peer
            if r.get(f"{prefix}_stable") and r[f"{prefix}_error_pct"] <= GOAL_ERROR_PCT
        ]
        return min(ok) if ok else math.nan

    # The default scene's chain (its inertia scale) in both engines, free bending.
    scale = out["default_scene"][0]["inertia_scale"]
    pm_default = out["default_scene"][0]
    peer_scaled = []
    for frac in scope.peer_scaled_dt_fractions:
        dt = divisor_dt(frac * stable_bound_s(law, 1, scale))
        mj = best_of(
            lambda dt=dt: mujoco_run(model, law, 1, dt, scale), "wall_per_sim_s", scope.repeats
        )
        row = {"inertia_scale": scale, "dt_s": dt, "dt_fraction_of_bound": frac}
        if mj["stable"]:
            mj["trajectory_error_pct"] = trajectory_error_pct(mj, reference)
            del mj["trajectory_rad"]
        row.update({f"mujoco_{a}": b for a, b in mj.items()})
        peer_scaled.append(row)
    out["peer_mujoco_scaled_chain"] = {
        "pymunk_default_scene_wall_per_sim_s": pm_default["wall_per_sim_s"],
        "pymunk_free_bending_error_pct": pm_default["free_bending_error_pct"],
        "pymunk_trajectory_error_pct": pm_default["trajectory_error_pct"],
        "mujoco": peer_scaled,
        "note": (
            "MuJoCo runs the free-bending protocol (no contacts); pymunk's figure is the "
            "default scene (fingertips touching from ~70 kPa)"
        ),
    }

    out["peer_best"] = {
        "pymunk_wall_per_sim_s": fastest("pymunk"),
        "mujoco_wall_per_sim_s": fastest("mujoco"),
        "pymunk_over_mujoco_time": fastest("pymunk") / fastest("mujoco"),
        "note": "each engine at its fastest stable step with error <= 1 %",
    }

    out["quick"] = args.quick
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "sim.json").write_text(json.dumps(out, indent=1, default=float))
    chart(out, out_dir / "sim.png")
    contact_chart(out["contact_scenes"]["rows"], out_dir / "sim_contact.png")
    summary(out)
    for row in out["contact_scenes"]["rows"]:
        missed = [k for k, v in row["meets"].items() if not v]
        print(
            f"contact {row['scene']} ({row['rule']}): "
            f"{row['speedup_vs_real_time']:.1f}x real time, force "
            f"{row['normal_force_error_pct']:.2f} %, position "
            f"{row['object_position_error_mm']:.3f} mm vs the reference "
            f"({'missed: ' + ', '.join(missed) if missed else 'all goals met'})"
        )
    print("contact scenes against the MuJoCo peer:")
    mujoco_contact.summary(out["contact_peer"])
    return 0


def chart(out: dict[str, Any], path: Path) -> None:
    fig, (ax_s, ax_d, ax_c) = plt.subplots(1, 3, figsize=(17, 5.5))
    markers = {1.0: "o", 4.0: "s", 16.0: "^", 32.0: "v"}
    colors = {1: "tab:blue", 2: "tab:orange", 3: "tab:green"}
    for ax, key in ((ax_s, "error_pct"), (ax_d, "trajectory_error_pct")):
        for row in out["free_bending_sweep"]:
            if row["stable"]:
                ax.scatter(
                    max(row[key], ERROR_FLOOR_PCT),
                    row["wall_per_sim_s"] * 1e3,
                    marker=markers[row["inertia_scale"]],
                    color=colors[row["segments_per_fold"]],
                    s=10 + 4 * row["iterations"],
                    alpha=0.6,
                )
        for d in out["default_scene"]:
            ax.scatter(
                max(d["free_bending_error_pct" if key == "error_pct" else key], ERROR_FLOOR_PCT),
                d["wall_per_sim_s"] * 1e3,
                marker="*",
                s=250,
                color="red",
                edgecolor="k",
            )
            ax.annotate(
                f"default x{d['inertia_scale']:g}"
                + (" (auto)" if d["inertia_scale_requested"] == "auto" else ""),
                (
                    max(
                        d["free_bending_error_pct" if key == "error_pct" else key], ERROR_FLOOR_PCT
                    ),
                    d["wall_per_sim_s"] * 1e3,
                ),
                fontsize=7,
                xytext=(6, -10),
                textcoords="offset points",
            )
        for row in out["peer_mujoco"]:
            if row.get("mujoco_stable"):
                ax.scatter(
                    max(row[f"mujoco_{key}"], ERROR_FLOOR_PCT),
                    row["mujoco_wall_per_sim_s"] * 1e3,
                    marker="D",
                    color="purple",
                    s=40,
                )
        for row in out["peer_mujoco_scaled_chain"]["mujoco"]:
            if row.get("mujoco_stable"):
                ax.scatter(
                    max(row[f"mujoco_{key}"], ERROR_FLOOR_PCT),
                    row["mujoco_wall_per_sim_s"] * 1e3,
                    marker="P",
                    color="purple",
                    s=50,
                )
        ax.axhline(1e3 / GOAL_SPEEDUP, color="k", ls="--", lw=1)
        ax.axvline(GOAL_ERROR_PCT, color="k", ls=":", lw=1)
        ax.set(xscale="log", yscale="log", ylabel="wall time per simulated second (ms)")
    for k, c in colors.items():
        ax_s.scatter([], [], color=c, label=f"{k} segment(s)/fold")
    for sc, m in markers.items():
        ax_s.scatter([], [], marker=m, color="k", label=f"inertia x{sc:g}")
    ax_s.scatter([], [], marker="*", s=120, color="red", edgecolor="k", label="default scene")
    ax_s.scatter([], [], marker="D", color="purple", label="MuJoCo peer")
    ax_s.scatter([], [], marker="P", color="purple", label="MuJoCo peer, x32 chain")
    ax_s.plot([], [], "k--", lw=1, label="100x real time")
    ax_s.plot([], [], "k:", lw=1, label="1 % error")
    ax_s.legend(fontsize=7, loc="upper right")
    ax_s.set(
        xlabel=f"settled angle error vs FingerModel.angle (%, floor {ERROR_FLOOR_PCT:g})",
        title="Free bending: statics (marker size: iterations)",
    )
    ax_d.set(
        xlabel="RMS angle-history error vs fine reference (% of peak)",
        title="Free bending: dynamics (closing through the regulator lag)",
    )
    for r in out["contact_scene"]["runs"]:
        res = r["resolution"]
        label = f"k={res['segments_per_fold']}, it={res['iterations']}" + (
            " (auto)" if r["auto"] else ""
        )
        xy = (max(r["normal_force_error_pct"], ERROR_FLOOR_PCT), r["wall_per_sim_s"] * 1e3)
        ax_c.scatter(*xy)
        ax_c.annotate(label, xy, fontsize=7, xytext=(4, 4), textcoords="offset points")
    ax_c.set(
        xscale="log",
        yscale="log",
        xlabel="mean finger normal force error vs fine reference (%)",
        ylabel="wall time per simulated second (ms)",
        title="Contact: 435 g bottle held under gravity",
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summary(out: dict[str, Any]) -> None:
    b = out["baselines"]
    print(
        f"bare pymunk {b['bare_pymunk_wall_per_sim_s'] * 1e3:.1f} ms/sim-s, world "
        f"{b['world_wall_per_sim_s'] * 1e3:.1f} ms/sim-s (x{b['world_overhead_ratio']:.2f})"
    )
    for d in out["default_scene"]:
        print(
            f"default scene, inertia {d['inertia_scale_requested']} (x{d['inertia_scale']:g}): "
            f"{d['wall_per_sim_s'] * 1e3:.2f} ms/sim-s, {d['speedup_vs_real_time']:.0f}x "
            f"real time (C floor {d['c_floor_wall_per_sim_s'] * 1e3:.2f} ms, wrapper "
            f"x{d['wrapper_overhead_ratio']:.2f}), free-bending error "
            f"{d['free_bending_error_pct']:.4f} %, history error {d['trajectory_error_pct']:.2f} % "
            f"(max {d['trajectory_max_error_pct']:.2f} %), "
            f"goal {'met' if d['meets_goal'] else 'NOT met'}"
        )
    for r in out["peer_mujoco"]:
        ratio = r.get("pymunk_over_mujoco_time")
        print(
            f"k={r['segments_per_fold']} dt={r['dt_s'] * 1e3:.3f} ms: mujoco "
            f"{'stable' if r.get('mujoco_stable') else 'UNSTABLE'}"
            + (
                f" {r['mujoco_wall_per_sim_s'] * 1e3:.1f} ms/sim-s"
                if r.get("mujoco_stable")
                else ""
            )
            + f", pymunk {'stable' if r.get('pymunk_stable') else 'UNSTABLE'}"
            + (f", pymunk/mujoco time {ratio:.1f}" if ratio else "")
        )
    pb = out["peer_best"]
    print(
        f"peer, each at its fastest stable step: pymunk {pb['pymunk_wall_per_sim_s'] * 1e3:.1f}, "
        f"mujoco {pb['mujoco_wall_per_sim_s'] * 1e3:.1f} ms/sim-s "
        f"(pymunk/mujoco {pb['pymunk_over_mujoco_time']:.1f})"
    )
    for r in out["contact_scene"]["runs"]:
        print(
            f"contact {r['resolution']}: {r['wall_per_sim_s'] * 1e3:.1f} ms/sim-s, "
            f"y error {r['object_y_error_mm']:.2f} mm, "
            f"force error {r['normal_force_error_pct']:.1f} %"
        )


if __name__ == "__main__":
    sys.exit(main())
