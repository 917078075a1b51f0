"""The quasi-static fidelity (issue 29) against the dynamic fine reference, in one run.

Run with ``.venv/bin/python benchmarks/quasi_static.py``. Writes
``benchmarks/results/quasi_static.json`` and ``quasi_static.png``; ``--quick`` runs the
same code on the pull-out ramp alone with the cheap reference and one pull-out, and
writes to ``out/bench-quick`` (or ``--out``), never to ``benchmarks/results``.

The accuracy protocol, fixed before the first comparison was run:

1. **Contact scenes** (``_scenes``: every grasp plan held under gravity, the pull-out
   ramp). The dynamic fine reference is ``sim.py``'s (the fixed rule's segments per fold,
   a quarter of its step, 40 iterations, physical inertia), run here. Both fidelities
   are scored as ``sim.py`` scores a dynamic run: each finger's normal force averaged
   over the scene's chunks (sampled at each chunk's end; the quasi-static answer at a
   chunk is the equilibrium under that chunk's load) and the object's final position;
   goals <= 1 % a finger and <= 0.5 mm. Speed: the reference's simulated time over the
   quasi-static wall time. A scene the quasi-static fidelity declines
   (``UnsupportedSceneError``) is reported with its reason: it falls back to dynamic.
2. **The statics check**: the pull-out ramp's grasp with friction 0 (statically
   determinate: one equilibrium), in both fidelities.
3. **Friction, which one is right**: the ramp's grasp with friction is statically
   indeterminate; the dynamic answer is re-run at 100 and 200 solver iterations and with a
   smooth pressure ramp, and MuJoCo (its fastest setting within its bound, and in the full
   run its fine reference) runs the ramp scene in the same run.
4. **Pull-out** (the lab's ``pull_out_force``: 5 N/s, escape at 10 mm) against the
   quasi-static limit load, on the findings' cylinders; goal 2 %; speed per answer
   (goal 50 ms).

Added 2026-12-25, fixed before its run (docs/quasi-static.md, "The reference converged in
its loading path"): 5. every answered hold and the ramp also against the fine reference
closed ever more slowly (``_qs_references.PATH_LEVELS``) until its answer stops moving.
Added after that run had been seen: at the converged closing, the release refined too
(the support giving way over ``RELEASE_LEVELS_S``), and a box hold that still misses a
goal against it run at dt/8, 100 iterations on that path (``FINER_CONVERGED``).
``--quick`` runs the first level of each alone on the ramp (the code path, no
measurement).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import matplotlib
import mujoco_contact
import numpy as np
from _common import QUICK_OUT, machine_info
from _qs_references import (
    PATH_LEVELS,
    RELEASE_LEVELS_S,
    ROUND_HOLD,
    any_scene,
    dynamic_run,
    finer_converged,
    finer_references,
    meets,
    path_converged_reference,
    release_refined,
    scored,
)
from _scenes import (
    CONTACT_REFERENCE,
    GOAL_CONTACT_FORCE_ERROR_PCT,
    PULL_RAMP,
    QUICK_CONTACT_REFERENCE,
    ContactScene,
    contact_scene,
    scene_world,
)

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.lab.pull_out import PULL_MAX_N, pull_out_force
from vel_gripper_sim.objects import ROUND_SHAPES
from vel_gripper_sim.quasi_static import (
    NoEquilibriumError,
    QuasiStaticGrasp,
    UnsupportedSceneError,
)
from vel_gripper_sim.resolution import Resolution
from vel_gripper_sim.scenes import (
    GRASP_PLANS,
    PULL_CLEARANCE_M,
    RAMP_STEP_PA,
    pull_cylinder,
    table_top_depth_m,
)
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

matplotlib.use("Agg")
import matplotlib.pyplot as plt

RESULTS = Path(__file__).resolve().parent / "results"
GOAL_SPEEDUP = 100.0
GOAL_PULL_OUT_PCT = 2.0
GOAL_PULL_OUT_MS = 50.0
GOAL_VS_MUJOCO = 10.0
#: A rising pull is solved every STRIDE-th chunk (the forces between interpolated; the
#: ramp's answer every chunk, in the same run, measures what that costs).
STRIDE = 25
#: The converged closing path: 1 kPa steps (0.5 kPa gives the same forces, measured),
#: run beside the scenes' 10 kPa protocol on these scenes.
FINE_STEP_PA = 1e3
#: The pull-out cases: (diameter m, pressure Pa, mode), from the findings' sweep.
PULL_CASES = ((0.03, 100e3, "tip"), (0.03, 100e3, "full"), (0.02, 100e3, "tip"))
QUICK_PULL_CASES = ((0.03, 100e3, "tip"),)
#: MuJoCo on the ramp: its fastest setting within its bound and its fine reference
#: (benchmarks/results/sim.json, contact_peer).
MUJOCO_RAMP_FASTEST = mujoco_contact.Setting(1e-4, 3, cone="pyramidal")
MUJOCO_RAMP_REFERENCE = mujoco_contact.Setting(2.5e-5, 100, cone="pyramidal", tolerance=1e-12)


def quasi_static_run(
    model: Any, law: FoldLaw, scene: ContactScene, stride: int = 1, step_pa: float = RAMP_STEP_PA
) -> dict[str, Any]:
    """``scene`` as a sequence of equilibria, timed; a declined scene gives its reason.
    ``stride`` > 1 solves every ``stride``-th chunk's load (and the last) and takes the
    forces between linearly (a rising pull: the protocol measures what that costs);
    ``step_pa``: the closing ramp's step (the scenes' RAMP_STEP_PA)."""
    start, cpu = time.perf_counter(), time.process_time()
    try:
        grasp = QuasiStaticGrasp(model, scene.config, law)
        grasp.set_mode(scene.mode)
        grasp.close_on(scene.pressure_pa, step_pa)
        grasp.release_object()
        solved = {-1: grasp.state().normal_force_n}
        for i in range(scene.chunks):
            if scene.object_force_n is not None and (
                (i + 1) % stride == 0 or i == scene.chunks - 1
            ):
                grasp.set_object_force(*scene.object_force_n(i))
                solved[i] = grasp.state().normal_force_n
            elif scene.object_force_n is None:
                solved[i] = solved[-1]
    except UnsupportedSceneError as exc:
        return {"declined": str(exc), "fallback": "dynamic"}
    except NoEquilibriumError as exc:  # the lab falls back to dynamic on it too
        return {"declined": f"no equilibrium: {exc}", "fallback": "dynamic"}
    wall = time.perf_counter() - start
    cpu = time.process_time() - cpu
    at = np.array(sorted(solved))
    forces = np.array([solved[i] for i in at])
    chunks = np.arange(scene.chunks)
    per = np.column_stack([np.interp(chunks, at, forces[:, f]) for f in range(2)])
    st = grasp.state()
    return {
        "chunk_stride": stride,
        "wall_s": wall,
        "cpu_s": cpu,
        "load_steps": grasp.steps,
        "newton_iterations": grasp.iterations,
        "residual_evaluations": grasp.evaluations,
        "finger_normal_force_n": per.mean(axis=0).tolist(),
        "object_xy_m": list(st.object_pose[:2]),
        "fold_angle_rad": [a.tolist() for a in st.fold_angle_rad],
    }


#: The scenes also run on the converged closing path.
FINE_PATH_SCENES = (PULL_RAMP, ROUND_HOLD + "tip")


def contact_scenes(model: Any, law: FoldLaw, quick: bool) -> list[dict[str, Any]]:
    """Every contact scene: the dynamic fine reference and the quasi-static answer."""
    names = [PULL_RAMP] if quick else [PULL_RAMP] + [f"hold {p.obj}" for p in GRASP_PLANS]
    if not quick:
        names += [ROUND_HOLD + "full", ROUND_HOLD + "tip"]
    divisor, iterations = QUICK_CONTACT_REFERENCE if quick else CONTACT_REFERENCE
    rows = []
    for name in names:
        fixed = scene_world(model, law, any_scene(model, name, None)).resolution
        res = Resolution(fixed.segments_per_fold, fixed.dt_s / divisor, iterations)
        ref = dynamic_run(model, law, any_scene(model, name, res))
        qs = quasi_static_run(model, law, any_scene(model, name, res), STRIDE)
        row: dict[str, Any] = {"scene": name, "reference": ref, "quasi_static": qs}
        if name == PULL_RAMP and "declined" not in qs:
            every = quasi_static_run(model, law, any_scene(model, name, res), 1)
            row["quasi_static_every_chunk"] = every
            row["stride_effect_pct"] = scored(qs, every)["finger_force_error_pct"]
        if name in FINE_PATH_SCENES and "declined" not in qs:
            # The closing path converged (1 kPa steps): a friction-held grasp's force
            # depends on it (docs/quasi-static.md), the scenes' 10 kPa is the protocol.
            fine = quasi_static_run(model, law, any_scene(model, name, res), STRIDE, FINE_STEP_PA)
            row["quasi_static_fine_path"] = fine | scored(fine, ref)
        if "declined" not in qs:
            err = scored(qs, ref)
            qs["speedup_vs_real_time"] = ref["sim_s"] / qs["wall_s"]
            qs["speedup_vs_real_time_cpu"] = ref["sim_s"] / qs["cpu_s"]
            row |= err
            row["meets"] = meets(err) | {"speed": qs["speedup_vs_real_time"] >= GOAL_SPEEDUP}
            obj = any_scene(model, name, res).config.obj
            boxy = obj is not None and obj.shape not in ROUND_SHAPES
            if boxy and not (row["meets"]["force"] and row["meets"]["position"]):
                slow = not row["meets"]["position"]
                row["finer_references"] = finer_references(model, law, name, fixed, qs, slow)
            converged_references(model, law, name, (res, fixed), row, quick, boxy)
            if not name.startswith(ROUND_HOLD):
                row["mujoco_side_by_side"] = mujoco_side_by_side(model, law, name, qs)
        rows.append(row)
        print(f"{name}: {json.dumps({k: v for k, v in row.items() if k != 'reference'})}")
    return rows


def converged_references(
    model: Any,
    law: FoldLaw,
    name: str,
    resolutions: tuple[Resolution, Resolution],
    row: dict[str, Any],
    quick: bool,
    boxy: bool,
) -> None:
    """Item 5 into ``row``: the reference converged in its closing path; added after
    seeing it, its release refined too and, for a box hold that still misses a goal, a
    finer step (docs/quasi-static.md). ``resolutions``: the reference's and the fixed
    rule's. --quick runs one level of each: the code path, no measurement."""
    res, fixed = resolutions
    answers = {"quasi_static": row["quasi_static"]}
    if "quasi_static_fine_path" in row:
        answers["quasi_static_fine_path"] = row["quasi_static_fine_path"]
    levels = PATH_LEVELS[:1] if quick else PATH_LEVELS
    path = path_converged_reference(model, law, name, res, row["reference"], answers, levels)
    releases = RELEASE_LEVELS_S[:1] if quick else RELEASE_LEVELS_S
    rel = release_refined(model, law, name, path, answers, releases)
    row["path_converged_reference"], row["release_refined"] = path, rel
    if boxy and not quick and not all(rel["quasi_static"]["meets"].values()):
        row["finer_converged"] = finer_converged(model, law, name, fixed, rel, answers)


def mujoco_side_by_side(model: Any, law: FoldLaw, name: str, qs: dict[str, Any]) -> dict[str, Any]:
    """``name`` in MuJoCo at the ramp's fastest within-bound setting (MUJOCO_RAMP_FASTEST:
    its bound was found on the ramp, not on this scene), timed in this run beside the
    quasi-static answer: the speed ratio, whether it held the object, and its answer
    scored against the quasi-static one."""
    run = MUJOCO_RAMP_FASTEST.run(model, law, name)
    out = {"setting": vars(MUJOCO_RAMP_FASTEST), "stable": run["stable"]}
    if run["stable"]:
        out |= {
            "held": run["held"],  # not held: its speed is no like-for-like figure
            "speedup_vs_real_time": run["speedup_vs_real_time"],
            "finger_normal_force_n": run["finger_normal_force_n"],
            "object_xy_m": run["object_xy_m"],
            "quasi_static_faster_x": qs["speedup_vs_real_time"] / run["speedup_vs_real_time"],
            "quasi_static_against_it": scored(qs, run),
        }
    return out


def ramp_grasp_config(model: Any, friction: float) -> SceneConfig:
    d = 0.03
    spec = replace(pull_cylinder(d, friction), depth_m=table_top_depth_m(model, d))
    return SceneConfig(opening_m=d + 2 * PULL_CLEARANCE_M, gravity_m_s2=0.0, obj=spec)


def closed_grasp(
    model: Any, law: FoldLaw, cfg: SceneConfig, res: Resolution, ramp: tuple[float, float]
) -> dict[str, Any]:
    """The ramp's grasp closed on at 100 kPa in the pymunk world at ``res``, the pressure
    raised ``ramp`` = (Pa, s) a step, then settled: each finger's normal force."""
    world = GripperWorld(model, replace(cfg, resolution=res), law)
    world.set_mode("tip")
    p = 0.0
    while p < 100e3:
        p = min(100e3, p + ramp[0])
        world.set_pressure(p)
        world.step(ramp[1])
    world.settle(3.0)
    st = world.state()
    return {
        "iterations": res.iterations,
        "ramp_pa_per_step": ramp[0],
        "ramp_step_s": ramp[1],
        "finger_normal_force_n": [f.normal_force_n for f in st.fingers],
        "friction_force_n": [f.friction_force_n for f in st.fingers],
        "fold_angle_rad": [f.fold_angle_rad.tolist() for f in st.fingers],
    }


def qs_closed(
    model: Any, law: FoldLaw, cfg: SceneConfig, step_pa: float = RAMP_STEP_PA
) -> dict[str, Any]:
    grasp = QuasiStaticGrasp(model, cfg, law)
    grasp.set_mode("tip")
    grasp.close_on(100e3, step_pa)
    st = grasp.state()
    return {
        "finger_normal_force_n": list(st.normal_force_n),
        "friction_force_n": [
            sum(c["friction_force_n"] for c in st.contacts if c["body"] == b)
            for b in ("left", "right")
        ],
        "fold_angle_rad": [a.tolist() for a in st.fold_angle_rad],
    }


def friction_study(model: Any, law: FoldLaw, quick: bool) -> dict[str, Any]:
    """Items 2 and 3 of the protocol: the grasp frictionless and with friction, the
    dynamic answer at more iterations and a smoother ramp, and MuJoCo on the ramp."""
    fixed = scene_world(model, law, contact_scene(model, PULL_RAMP, None)).resolution
    k, dt = fixed.segments_per_fold, fixed.dt_s / CONTACT_REFERENCE[0]
    out: dict[str, Any] = {"frictionless": {}, "friction": {"dynamic": []}}
    cfg0, cfg = ramp_grasp_config(model, 0.0), ramp_grasp_config(model, 0.8)
    out["frictionless"]["quasi_static"] = qs_closed(model, law, cfg0)
    out["frictionless"]["dynamic"] = closed_grasp(
        model, law, cfg0, Resolution(k, dt, 40), (10e3, 0.05)
    )
    out["friction"]["quasi_static"] = qs_closed(model, law, cfg)
    # The closing path converged in the step (1 and 0.5 kPa agree): beside pymunk's slow
    # 1 kPa / 20 ms ramp below, the same path both ways.
    out["friction"]["quasi_static_fine_path"] = {
        f"{s:g}": qs_closed(model, law, cfg, s) for s in (FINE_STEP_PA, FINE_STEP_PA / 2.0)
    }
    variants = (
        [(40, (10e3, 0.05))]
        if quick
        else [(40, (10e3, 0.05)), (100, (10e3, 0.05)), (200, (10e3, 0.05)), (40, (1e3, 0.02))]
    )
    for its, ramp in variants:
        out["friction"]["dynamic"].append(
            closed_grasp(model, law, cfg, Resolution(k, dt, its), ramp)
        )
    settings = [("fastest", MUJOCO_RAMP_FASTEST)] + (
        [] if quick else [("reference", MUJOCO_RAMP_REFERENCE)]
    )
    out["mujoco_ramp"] = {}
    for label, setting in settings:
        start = time.perf_counter()
        run = setting.run(model, law, PULL_RAMP)
        run["wall_s_measured"] = time.perf_counter() - start
        out["mujoco_ramp"][label] = run
    return out


def pull_outs(model: Any, law: FoldLaw, quick: bool) -> list[dict[str, Any]]:
    """Item 4: the lab's dynamic pull-out against the quasi-static limit load."""
    rows = []
    for d, p, mode in QUICK_PULL_CASES if quick else PULL_CASES:
        cfg = replace(ramp_grasp_config(model, 0.8), opening_m=d + 2 * PULL_CLEARANCE_M)
        cfg = replace(cfg, obj=replace(pull_cylinder(d), depth_m=table_top_depth_m(model, d)))
        start, cpu = time.perf_counter(), time.process_time()
        grasp = QuasiStaticGrasp(model, cfg, law)
        grasp.set_mode(mode)
        grasp.close_on(p)
        grasp.release_object()
        closed = time.perf_counter()
        qs_force = grasp.pull_out_force(PULL_MAX_N)
        qs_wall, qs_cpu = time.perf_counter() - start, time.process_time() - cpu
        row: dict[str, Any] = {
            "diameter_mm": d * 1e3,
            "pressure_kpa": p / 1e3,
            "mode": mode,
            "quasi_static_n": qs_force,
            "quasi_static_wall_ms": 1e3 * qs_wall,
            "quasi_static_cpu_ms": 1e3 * qs_cpu,
            "quasi_static_search_wall_ms": 1e3 * (qs_wall - (closed - start)),
            "quasi_static_evaluations": grasp.evaluations,
        }
        if not quick:
            start = time.perf_counter()
            dyn = pull_out_force(model, d, p, mode, law=law)
            row["dynamic_n"] = dyn["pull_out_force_n"]
            row["dynamic_wall_ms"] = 1e3 * (time.perf_counter() - start)
            if qs_force is not None and dyn["pull_out_force_n"]:
                row["error_pct"] = 100.0 * (qs_force / dyn["pull_out_force_n"] - 1.0)
        rows.append(row)
        print(f"pull-out: {json.dumps(row)}")
    return rows


def against_mujoco(out: dict[str, Any]) -> dict[str, Any]:
    """The pull-out ramp, side by side in this run: the quasi-static fidelity's speed
    over MuJoCo's fastest within-bound setting's (goal >= GOAL_VS_MUJOCO)."""
    ramp = next(r for r in out["contact_scenes"] if r["scene"] == PULL_RAMP)
    qs = ramp["quasi_static"]
    if "declined" in qs:
        return {"declined": qs["declined"]}
    mj = out["friction_study"]["mujoco_ramp"]["fastest"]["speedup_vs_real_time"]
    ratio = qs["speedup_vs_real_time"] / mj
    return {
        "scene": PULL_RAMP,
        "quasi_static_speedup": qs["speedup_vs_real_time"],
        "mujoco_fastest_speedup": mj,
        "ratio": ratio,
        "meets": ratio >= GOAL_VS_MUJOCO,
    }


def chart(out: dict[str, Any], path: Path) -> None:
    """The pull-out ramp: the quasi-static force error against the pymunk reference, the
    MuJoCo reference and (friction 0) pymunk; speed of each; the goals; declined scenes."""
    ramp = next(r for r in out["contact_scenes"] if r["scene"] == PULL_RAMP)
    fs = out["friction_study"]
    qs = float(np.mean(ramp["quasi_static"]["finger_normal_force_n"]))
    errors = {"vs pymunk fine ref": max(ramp["finger_force_error_pct"])}
    mj = fs["mujoco_ramp"].get("reference") or fs["mujoco_ramp"]["fastest"]
    errors["vs MuJoCo ref"] = 100.0 * abs(qs / mj["normal_force_n"] - 1.0)
    f0 = fs["frictionless"]
    errors["friction 0, vs pymunk"] = max(
        100.0 * abs(a / b - 1.0)
        for a, b in zip(
            f0["quasi_static"]["finger_normal_force_n"],
            f0["dynamic"]["finger_normal_force_n"],
            strict=True,
        )
    )
    speeds = {
        "quasi-static": ramp["quasi_static"]["speedup_vs_real_time"],
        "pymunk fine ref": ramp["reference"]["speedup_vs_real_time"],
        "MuJoCo fastest": fs["mujoco_ramp"]["fastest"]["speedup_vs_real_time"],
    }
    fig, ((ax1, ax2), (ax3, ax4)) = plt.subplots(2, 2, figsize=(11, 8))
    scenes_chart(out["contact_scenes"], ax3, ax4)
    ax1.bar(list(errors), list(errors.values()), color="tab:blue")
    ax1.axhline(GOAL_CONTACT_FORCE_ERROR_PCT, color="k", ls="--", label="goal 1 %")
    ax1.set_ylabel("pull-out ramp: quasi-static finger force error (%)")
    ax1.legend()
    ax2.bar(list(speeds), list(speeds.values()), color="tab:green")
    ax2.axhline(GOAL_SPEEDUP, color="k", ls="--", label="goal 100x")
    ax2.set_yscale("log")
    ax2.set_ylabel("pull-out ramp: x real time (this run)")
    ax2.legend()
    declined = [r["scene"] for r in out["contact_scenes"] if "finger_force_error_pct" not in r]
    fig.suptitle(
        "quasi-static fidelity; declined (fall back to dynamic): " + ", ".join(declined),
        fontsize=8,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


#: The converged references' markers and labels (item 5).
CONVERGED_MARKERS = {
    "path_converged_reference": "s",
    "release_refined": "D",
    "finer_converged": "*",
}
CONVERGED_LABELS = {
    "path_converged_reference": "vs converged in its closing",
    "release_refined": "vs converged in closing and release",
    "finer_converged": "the same at dt/8, 100 it.",
}


def scenes_chart(rows: list[dict[str, Any]], ax_err: Any, ax_speed: Any) -> None:
    """Every answered contact scene: its force error against the fine reference (and the
    finer references' where run) and its speed, with MuJoCo's side by side."""
    rows = [r for r in rows if "finger_force_error_pct" in r]
    names = [r["scene"].removeprefix("hold ") for r in rows]
    x = np.arange(len(rows))
    ax_err.bar(x, [max(r["finger_force_error_pct"]) for r in rows], color="tab:blue",
               label="vs fine reference (dt/4, 10 kPa steps)")  # fmt: skip
    for i, r in enumerate(rows):
        for label, ref in r.get("finer_references", {}).items():
            slow = label.startswith("closed")
            ax_err.plot(i, max(ref["finger_force_error_pct"]), "v" if slow else "o",
                        color="tab:orange" if slow else "k", ms=4)  # fmt: skip
        for key, marker in CONVERGED_MARKERS.items():
            conv = r.get(key, {}).get("quasi_static")
            if conv is not None:
                ax_err.plot(i, max(conv["finger_force_error_pct"]), marker, color="tab:red")
    ax_err.plot([], [], "ok", ms=4, label="vs finer (dt/8 or 200 it.)")
    for key, marker in CONVERGED_MARKERS.items():
        ax_err.plot([], [], marker, color="tab:red", label=CONVERGED_LABELS[key])
    ax_err.plot([], [], "v", color="tab:orange", ms=4, label="vs closed slowly")
    ax_err.axhline(GOAL_CONTACT_FORCE_ERROR_PCT, color="k", ls="--")
    ax_err.set_ylabel("finger force error (%)")
    ax_speed.bar(x - 0.2, [r["quasi_static"]["speedup_vs_real_time"] for r in rows], 0.4,
                 color="tab:green", label="quasi-static (wall)")  # fmt: skip
    mj = [r.get("mujoco_side_by_side", {}).get("speedup_vs_real_time", 0.0) for r in rows]
    ax_speed.bar(x + 0.2, mj, 0.4, color="tab:purple", label="MuJoCo, the ramp's fastest")
    ax_speed.axhline(GOAL_SPEEDUP, color="k", ls="--")
    ax_speed.set_yscale("log")
    ax_speed.set_ylabel("x real time (this run)")
    for ax in (ax_err, ax_speed):
        ax.set_xticks(x, names, rotation=30, ha="right", fontsize=7)
        ax.legend(fontsize=7)


def first_use(model: Any, law: FoldLaw) -> dict[str, float]:
    """Wall and CPU time (s) of the quasi-static fidelity's first use in a process: a
    closing step, the release and a pull, which call every compiled function (numba
    compiles them, or loads them from its cache)."""
    start, cpu = time.perf_counter(), time.process_time()
    grasp = QuasiStaticGrasp(model, ramp_grasp_config(model, 0.8), law)
    grasp.close_on(RAMP_STEP_PA)
    grasp.release_object()
    grasp.set_object_force(0.0, -0.1)
    # A box object runs the polygon contact's compiled code; its release too (without it
    # the plate's first hold in a process loaded that code, 30 ms of its 35, measured).
    box = contact_scene(model, f"hold {GRASP_PLANS[0].obj}", None)
    grasp = QuasiStaticGrasp(model, box.config, law)
    grasp.set_mode(box.mode)
    grasp.close_on(box.pressure_pa)
    grasp.release_object()
    return {"wall_s": time.perf_counter() - start, "cpu_s": time.process_time() - cpu}


def start_up(quick: bool) -> dict[str, Any]:
    """The compiled kernel's start-up, each in a fresh process: cold (an empty numba
    cache, as in a fresh clone: it compiles, ~80 s wall here) and warm (that cache
    filled); not in --quick. Every timing after this is taken after this process's own
    first use."""
    out: dict[str, Any] = {}
    code = (
        "import json, quasi_static as b; from vel_gripper_model import FingerModel; "
        "from vel_gripper_sim.fold_law import FoldLaw; m = FingerModel(); "
        "print(json.dumps(b.first_use(m, FoldLaw(m))))"
    )
    labels = () if quick else ("cold_compile", "warm_cache")
    with tempfile.TemporaryDirectory() as cache:
        for label in labels:
            run = subprocess.run(
                [sys.executable, "-c", code],
                cwd=Path(__file__).resolve().parent,
                env=os.environ | {"NUMBA_CACHE_DIR": cache},
                capture_output=True,
                text=True,
                check=True,
            )
            out[label] = json.loads(run.stdout.splitlines()[-1])
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    out_dir = args.out or (QUICK_OUT if args.quick else RESULTS)
    out_dir.mkdir(parents=True, exist_ok=True)
    model = FingerModel()
    law = FoldLaw(model)
    start = time.perf_counter()
    out: dict[str, Any] = {
        "machine": machine_info(),
        "load_average_at_start": os.getloadavg(),
        "quick": args.quick,
        "quasi_static_start_up": start_up(args.quick) | {"this_process": first_use(model, law)},
        "contact_scenes": contact_scenes(model, law, args.quick),
        "friction_study": friction_study(model, law, args.quick),
        "pull_out": pull_outs(model, law, args.quick),
    }
    out["against_mujoco"] = against_mujoco(out)
    out["load_average_at_end"] = os.getloadavg()
    out["wall_s"] = time.perf_counter() - start
    (out_dir / "quasi_static.json").write_text(json.dumps(out, indent=1, default=str))
    chart(out, out_dir / "quasi_static.png")
    print(f"wrote {out_dir / 'quasi_static.json'} in {out['wall_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
