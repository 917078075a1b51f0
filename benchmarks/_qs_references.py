"""The dynamic (pymunk) references of ``quasi_static.py``: the fine reference's run, the
scoring, the finer references (time step, iterations, a slow closing) and the reference
converged in its loading path (docs/quasi-static.md, "Accuracy protocol").

Here so that ``quasi_static.py`` stays one screenful of protocol; nothing in it changes
a result.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from _scenes import (
    GOAL_CONTACT_FORCE_ERROR_PCT,
    GOAL_CONTACT_POSITION_ERROR_MM,
    HOLD_CHUNKS,
    RAMP_CHUNK_S,
    ContactScene,
    contact_scene,
    ramp_scene,
    scene_world,
)

from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.resolution import Resolution
from vel_gripper_sim.scenes import SETTLE_TIMEOUT_S, close_on
from vel_gripper_sim.world import GripperWorld


def dynamic_run(
    model: Any,
    law: FoldLaw,
    scene: ContactScene,
    ramp: tuple[float, float] | None = None,
    release_s: float = 0.0,
) -> dict[str, Any]:
    """``scene`` in the pymunk world, timed, with each finger's force at every chunk;
    ``ramp`` (Pa, s): close raising the pressure that much every that long, then settle,
    instead of the scenes' ``close_on``; ``release_s`` > 0: the support gives way over
    that long (``slow_release``) instead of at once."""
    world = scene_world(model, law, scene)
    start = time.perf_counter()
    if ramp is None:
        close_on(world, scene.pressure_pa)
    else:
        p = 0.0
        while p < scene.pressure_pa:
            p = min(scene.pressure_pa, p + ramp[0])
            world.set_pressure(p)
            world.step(ramp[1])
        world.settle(SETTLE_TIMEOUT_S)
    if release_s > 0.0:
        slow_release(world, release_s)
    world.release_object()
    per = []
    for i in range(scene.chunks):
        if scene.object_force_n is not None:
            world.set_object_force(*scene.object_force_n(i))
        world.step(RAMP_CHUNK_S)
        per.append([f.normal_force_n for f in world.state().fingers])
    wall = time.perf_counter() - start
    st = world.state()
    assert st.object_pose is not None
    return {
        "resolution": vars(world.resolution),
        "sim_s": world.time_s,
        "wall_s": wall,
        "speedup_vs_real_time": world.time_s / wall,
        "finger_normal_force_n": np.mean(per, axis=0).tolist(),
        "object_xy_m": list(st.object_pose[:2]),
    }


def slow_release(world: GripperWorld, duration_s: float) -> None:
    """The support gives way over ``duration_s``: its strength (the world's
    ``set_support_strength``) falls linearly to 0 in RAMP_CHUNK_S chunks, as the
    quasi-static release ramps the support's reaction off; no physics changes."""
    n = max(1, round(duration_s / RAMP_CHUNK_S))
    for i in range(n):
        world.set_support_strength(1.0 - (i + 1) / n)
        world.step(RAMP_CHUNK_S)


def scored(run: dict[str, Any], ref: dict[str, Any]) -> dict[str, Any]:
    """Per-finger force error (%) and position error (mm) of ``run`` against ``ref``."""
    force = [
        100.0 * abs(a / b - 1.0)
        for a, b in zip(run["finger_normal_force_n"], ref["finger_normal_force_n"], strict=True)
    ]
    pos = 1e3 * math.dist(run["object_xy_m"], ref["object_xy_m"])
    return {"finger_force_error_pct": force, "object_position_error_mm": pos}


#: A box or polygon hold that misses the force or the position goal also runs in pymunk
#: at a finer step and at more iterations (which answer is right: docs/quasi-static.md),
#: as (the physical automatic dt divided by, iterations); one that misses the position
#: goal also closed slowly (SLOW_CLOSING: the pressure raised that much (Pa) every that
#: long (s), 10x slower than the scenes' 10 kPa / 50 ms) at the first two of them: a
#: friction-held grasp depends on its closing path.
FINER_REFERENCES = ((8.0, 100), (4.0, 200))
SLOW_CLOSING = (1e3, 0.02)
SLOW_REFERENCES = ((4.0, 40), (8.0, 100))


def finer_references(
    model: Any, law: FoldLaw, name: str, fixed: Resolution, qs: dict[str, Any], slow: bool
) -> dict[str, Any]:
    """``name`` in pymunk at each FINER_REFERENCES resolution (and, with ``slow``, closed
    slowly at each SLOW_REFERENCES one), ``qs`` scored against it."""
    runs = [(d, i, None) for d, i in FINER_REFERENCES]
    runs += [(d, i, SLOW_CLOSING) for d, i in SLOW_REFERENCES] if slow else []
    out = {}
    for divisor, iterations, ramp in runs:
        res = Resolution(fixed.segments_per_fold, fixed.dt_s / divisor, iterations)
        ref = dynamic_run(model, law, any_scene(model, name, res), ramp)
        keep = {k: ref[k] for k in ("resolution", "finger_normal_force_n", "object_xy_m")}
        label = f"dt/{divisor:g}, {iterations} iterations"
        if ramp is not None:
            label = f"closed {ramp[0] / 1e3:g} kPa every {ramp[1] * 1e3:g} ms, " + label
        out[label] = keep | scored(qs, ref)
    return out


#: Beyond ``_scenes``' list, round-object holds: the name's prefix, the cylinder's mass
#: (kg): 2.9 N of weight on the ramp's grasp.
ROUND_HOLD = "hold cylinder_30mm 0.3 kg "
ROUND_HOLD_KG = 0.3


def round_hold_scene(model: Any, name: str, res: Resolution | None) -> ContactScene:
    """Beyond ``_scenes``' list, a round-object hold under gravity: the ramp's grasp (30 mm
    cylinder at the table top, D + 1 mm, 100 kPa) at ROUND_HOLD_KG, let go under gravity
    and held CONTACT_HOLD_S, in the mode the name ends with."""
    ramp = ramp_scene(model, res)
    assert ramp.config.obj is not None
    obj = replace(ramp.config.obj, mass_kg=ROUND_HOLD_KG)
    cfg = replace(ramp.config, gravity_m_s2=9.81, obj=obj)
    return ContactScene(name, cfg, name.removeprefix(ROUND_HOLD), ramp.pressure_pa, HOLD_CHUNKS)


def any_scene(model: Any, name: str, res: Resolution | None) -> ContactScene:
    """``_scenes.contact_scene`` or a ROUND_HOLD scene."""
    if name.startswith(ROUND_HOLD):
        return round_hold_scene(model, name, res)
    return contact_scene(model, name, res)


#: The loading path's refinement, fixed before its run (docs/quasi-static.md, "The
#: reference converged in its loading path"): level 0 is the scenes' ``close_on`` (10 kPa
#: every 50 ms), levels 1-3 raise the pressure (Pa) every (s) as below.
PATH_LEVELS = ((1e3, 0.02), (0.5e3, 0.02), (0.25e3, 0.02))
#: A level is converged when no finger's mean force moves more than this (%) and the
#: object's final position no more than this (mm) from the level before it.
PATH_FORCE_TOL_PCT = 0.2
PATH_POSITION_TOL_MM = 0.05


def meets(err: dict[str, Any]) -> dict[str, bool]:
    """The contact goals (1 % a finger, 0.5 mm) on a ``scored`` error."""
    return {
        "force": max(err["finger_force_error_pct"]) <= GOAL_CONTACT_FORCE_ERROR_PCT,
        "position": err["object_position_error_mm"] <= GOAL_CONTACT_POSITION_ERROR_MM,
    }


def _refine_until_settled(
    first: dict[str, Any],
    steps: list[tuple[dict[str, Any], Any]],
    run: Callable[[Any], dict[str, Any]],
    keys: tuple[str, ...],
) -> tuple[list[dict[str, Any]], dict[str, Any] | None, dict[str, Any]]:
    """Run ``steps`` (a level's label, the argument ``run`` takes) in turn until one moves
    less than the path tolerances from the one before (``first``: run already): their
    levels, the settled step's label (None: none settled) and the last run."""
    levels: list[dict[str, Any]] = []
    prev, settled = first, None
    for label, arg in steps:
        ref = run(arg)
        moved = scored(ref, prev)
        ok = (
            max(moved["finger_force_error_pct"]) < PATH_FORCE_TOL_PCT
            and moved["object_position_error_mm"] < PATH_POSITION_TOL_MM
        )
        levels.append(
            label | {k: ref[k] for k in keys} | {"moved_from_previous": moved, "converged": ok}
        )
        prev = ref
        if ok:
            settled = label
            break
    return levels, settled, prev


def path_converged_reference(
    model: Any,
    law: FoldLaw,
    name: str,
    res: Resolution,
    level0: dict[str, Any],
    answers: dict[str, dict[str, Any]],
    path_levels: tuple[tuple[float, float], ...] = PATH_LEVELS,
) -> dict[str, Any]:
    """``name`` in pymunk at ``res`` closed along ``path_levels`` in turn until a level
    moves less than the tolerances from the one before (``level0``: the scenes' closing,
    run already), or the last; each of ``answers`` (label -> a quasi-static run) scored
    against that reference and against level 0."""
    keys = ("finger_normal_force_n", "object_xy_m", "sim_s", "wall_s")
    levels = [
        {"level": 0, "closing": "close_on: 10 kPa every 50 ms"} | {k: level0[k] for k in keys}
    ]
    steps = [
        ({"level": i, "closing": f"{pa / 1e3:g} kPa every {s * 1e3:g} ms"}, (pa, s))
        for i, (pa, s) in enumerate(path_levels, start=1)
    ]
    refined, settled, prev = _refine_until_settled(
        level0, steps, lambda c: dynamic_run(model, law, any_scene(model, name, res), c), keys
    )
    levels += refined
    out: dict[str, Any] = {
        "resolution": level0["resolution"],
        "levels": levels,
        # None: no level converged, the finest is used
        "converged_level": None if settled is None else settled["level"],
        "reference_level": levels[-1]["level"],
        "wall_s": sum(lv["wall_s"] for lv in levels[1:]),
    }
    for label, run in answers.items():
        err = scored(run, prev)
        out[label] = err | {"meets": meets(err), "against_level_0": scored(run, level0)}
    return out


#: Added after the path-converged run had been seen (docs/quasi-static.md): the release
#: refined at the converged closing, the support giving way over each of these (s) after
#: the scenes' instant release (level 0), converged by the same tolerances; and, for a
#: box hold that still misses a goal against it, pymunk at dt/8, 100 iterations on that
#: closing and release.
RELEASE_LEVELS_S = (1.0, 2.0)
FINER_CONVERGED = (8.0, 100)


def release_refined(
    model: Any,
    law: FoldLaw,
    name: str,
    path: dict[str, Any],
    answers: dict[str, dict[str, Any]],
    release_levels_s: tuple[float, ...] = RELEASE_LEVELS_S,
) -> dict[str, Any]:
    """``name`` in pymunk at ``path``'s resolution and reference closing (its
    ``path_converged_reference``), released over each of ``release_levels_s`` in turn until
    one moves less than the tolerances from the one before; ``answers`` scored against
    the last run."""
    res = Resolution(**path["resolution"])
    chosen = path["levels"][-1]
    closing = PATH_LEVELS[chosen["level"] - 1] if chosen["level"] > 0 else None
    keys = ("finger_normal_force_n", "object_xy_m", "sim_s", "wall_s")
    levels = [{"release_s": 0.0} | {k: chosen[k] for k in keys}]
    refined, settled, prev = _refine_until_settled(
        chosen,
        [({"release_s": r}, r) for r in release_levels_s],
        lambda r: dynamic_run(model, law, any_scene(model, name, res), closing, r),
        keys,
    )
    levels += refined
    out: dict[str, Any] = {
        "closing_level": chosen["level"],
        "levels": levels,
        # None: none converged, the slowest is used
        "converged_release_s": None if settled is None else settled["release_s"],
        "wall_s": sum(lv["wall_s"] for lv in levels[1:]),
    }
    for label, run in answers.items():
        err = scored(run, prev)
        out[label] = err | {"meets": meets(err)}
    return out


def finer_converged(
    model: Any, law: FoldLaw, name: str, fixed: Resolution, rel: dict[str, Any],
    answers: dict[str, dict[str, Any]],
) -> dict[str, Any]:  # fmt: skip
    """``name`` in pymunk at FINER_CONVERGED (dt divisor, iterations) of ``fixed`` on
    ``rel``'s (``release_refined``) closing and slowest release run; ``answers`` scored."""
    divisor, iterations = FINER_CONVERGED
    res = Resolution(fixed.segments_per_fold, fixed.dt_s / divisor, iterations)
    level = rel["closing_level"]
    closing = PATH_LEVELS[level - 1] if level > 0 else None
    release_s = rel["levels"][-1]["release_s"]
    ref = dynamic_run(model, law, any_scene(model, name, res), closing, release_s)
    out = {"closing_level": level, "release_s": release_s} | {
        k: ref[k] for k in ("resolution", "finger_normal_force_n", "object_xy_m", "wall_s")
    }
    for label, run in answers.items():
        err = scored(run, ref)
        out[label] = err | {"meets": meets(err)}
    return out
