"""The contact scenes and the MuJoCo fold springs, shared by ``sim.py`` and
``mujoco_contact.py`` (both engines build and run one scene definition from here), and
the default scene's protocol, which ``sim.py`` times and the tests replay.

A contact scene (issue 14) is a grasp plan closed on, let go and held under gravity, or
the pull-out ramp; both are scored by the mean finger normal force and the object's
final position against a fine reference of the same run.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.resolution import Resolution, first_mode_rad_s
from vel_gripper_sim.scenes import (
    GRASP_PLANS,
    PULL_CLEARANCE_M,
    close_on,
    plan_scene,
    table_top_depth_m,
)
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

CONTACT_HOLD_S = 1.0
#: Issue 14's goals for every contact scene, against the fine reference of the same run.
GOAL_CONTACT_FORCE_ERROR_PCT = 1.0
GOAL_CONTACT_POSITION_ERROR_MM = 0.5
#: The contact scenes' pull-out ramp: the 30 mm cylinder in tip mode at 100 kPa, gravity
#: off, pulled out of the hand at the experiments' rate up to this (N; it escapes near
#: 47 N at 130 kPa, so the ramp stays a hold under a rising load).
RAMP_CYLINDER_M = 0.03
RAMP_PRESSURE_PA = 100e3
RAMP_PULL_N = 10.0
RAMP_RATE_N_PER_S = 10.0
RAMP_CHUNK_S = 0.01
RAMP_MODE = "tip"
#: The ramp's pull rises this much a chunk (N), over this many chunks (to RAMP_PULL_N);
#: a hold is this many chunks.
RAMP_STEP_N = RAMP_RATE_N_PER_S * RAMP_CHUNK_S
RAMP_CHUNKS = round(RAMP_PULL_N / RAMP_STEP_N)
HOLD_CHUNKS = round(CONTACT_HOLD_S / RAMP_CHUNK_S)
#: The fine reference of every contact scene, as issue 14 defines it (the rule's segments
#: per fold, physical inertia): (the physical automatic dt divided by, iterations); and a
#: cheap one for ``--quick``.
CONTACT_REFERENCE = (4.0, 40)
QUICK_CONTACT_REFERENCE = (2.0, 20)
DAMPING_RATIO = SceneConfig().damping_ratio
#: A MuJoCo joint faster than this (m/s or rad/s) has blown up.
MUJOCO_MAX_SPEED = 1e4


#: The default scene's protocol: the pressure ramps to DEFAULT_SCENE_PA over the first
#: half of DEFAULT_SCENE_STEPS equal steps, then holds.
DEFAULT_SCENE_PA = 100e3
DEFAULT_SCENE_STEPS = 20


def default_scene_ramp(world: GripperWorld, sim_s: float) -> None:
    """Run the default scene's protocol on ``world`` for ``sim_s`` of sim time."""
    ramp_steps = DEFAULT_SCENE_STEPS / 2
    for i in range(DEFAULT_SCENE_STEPS):
        world.set_pressure(DEFAULT_SCENE_PA * min(1.0, (i + 1) / ramp_steps))
        world.step(sim_s / DEFAULT_SCENE_STEPS)


def timed_contact_scene(
    world: GripperWorld,
    pressure_pa: float,
    chunks: int,
    object_force_n: Callable[[int], tuple[float, float]] | None = None,
) -> dict[str, Any]:
    """Close ``world`` on its object at ``pressure_pa``, let it go and run ``chunks``
    RAMP_CHUNK_S chunks, with ``object_force_n(i)`` on the object in chunk ``i``: the
    wall time of all of it, the mean finger normal force over the chunks (sampled at
    each chunk's end) and the object's final position."""
    start = time.perf_counter()
    t0 = world.time_s
    close_on(world, pressure_pa)
    world.release_object()
    forces = []
    for i in range(chunks):
        if object_force_n is not None:
            world.set_object_force(*object_force_n(i))
        world.step(RAMP_CHUNK_S)
        forces.append(np.mean([f.normal_force_n for f in world.state().fingers]))
    wall_s = time.perf_counter() - start
    st = world.state()
    assert st.object_pose is not None
    return {
        "resolution": vars(world.resolution),
        "fidelity": None if world.fidelity is None else vars(world.fidelity),
        "wall_per_sim_s": wall_s / (world.time_s - t0),
        "speedup_vs_real_time": (world.time_s - t0) / wall_s,
        "object_xy_m": [st.object_pose[0], st.object_pose[1]],
        "normal_force_n": float(np.mean(forces)),
    }


@dataclass(frozen=True)
class ContactScene:
    """One contact scene, all that defines it (both engines build and run it from this):
    the world's config, the mode, the pressure closed at, and the protocol after the
    object is let go: ``chunks`` RAMP_CHUNK_S chunks with ``object_force_n(chunk)`` (N) on
    the object (None: none)."""

    name: str
    config: SceneConfig
    mode: str
    pressure_pa: float
    chunks: int
    object_force_n: Callable[[int], tuple[float, float]] | None = None


PULL_RAMP = "pull-out ramp"
HOLD_PREFIX = "hold "


def hold_scene(
    model: Any, obj: str, res: Resolution | None, adaptive: bool = False
) -> ContactScene:
    """``obj``'s grasp plan (``scenes.plan_scene``) closed on, let go and held
    CONTACT_HOLD_S under gravity."""
    plan = next(p for p in GRASP_PLANS if p.obj == obj)
    spec, opening = plan_scene(model, plan)
    cfg = SceneConfig(opening_m=opening, obj=spec, resolution=res, adaptive=adaptive)
    return ContactScene(HOLD_PREFIX + obj, cfg, plan.mode, plan.pressure_pa, HOLD_CHUNKS)


def ramp_pull_n(chunk: int) -> tuple[float, float]:
    """The pull-out ramp's force on the object in chunk ``chunk`` (N): RAMP_STEP_N more
    each chunk, from the first."""
    return (0.0, -RAMP_STEP_N * (chunk + 1))


def ramp_scene(model: Any, res: Resolution | None, adaptive: bool = False) -> ContactScene:
    """The pull-out ramp: the cylinder closed on at the table top (gravity off), then
    pulled out of the hand at RAMP_RATE_N_PER_S up to RAMP_PULL_N."""
    d = RAMP_CYLINDER_M
    spec = ObjectSpec("cylinder", 0.1, diameter_m=d, depth_m=table_top_depth_m(model, d))
    cfg = SceneConfig(
        opening_m=d + 2.0 * PULL_CLEARANCE_M,
        gravity_m_s2=0.0,
        obj=spec,
        resolution=res,
        adaptive=adaptive,
    )
    return ContactScene(PULL_RAMP, cfg, RAMP_MODE, RAMP_PRESSURE_PA, RAMP_CHUNKS, ramp_pull_n)


def contact_scene(
    model: Any, name: str, res: Resolution | None, adaptive: bool = False
) -> ContactScene:
    """The scene a contact row's ``scene`` names: PULL_RAMP or ``hold <grasp plan object>``."""
    if name == PULL_RAMP:
        return ramp_scene(model, res, adaptive)
    if name.startswith(HOLD_PREFIX):
        return hold_scene(model, name.removeprefix(HOLD_PREFIX), res, adaptive)
    raise ValueError(f"scene {name!r} is neither {PULL_RAMP!r} nor '{HOLD_PREFIX}<object>'")


def scene_world(model: Any, law: FoldLaw, scene: ContactScene) -> GripperWorld:
    """The pymunk world of ``scene``, in its mode, not yet run."""
    world = GripperWorld(model, scene.config, law)
    world.set_mode(scene.mode)
    return world


def contact_scene_run(model: Any, law: FoldLaw, scene: ContactScene) -> dict[str, Any]:
    """``scene`` in the pymunk world, timed (``timed_contact_scene``)."""
    world = scene_world(model, law, scene)
    result = timed_contact_scene(world, scene.pressure_pa, scene.chunks, scene.object_force_n)
    return {"scene": scene.name, **result}


def grasp_hold_run(
    model: Any, law: FoldLaw, obj: str, res: Resolution | None, adaptive: bool = False
) -> dict[str, Any]:
    """One grasp plan closed on, let go and held CONTACT_HOLD_S under gravity."""
    return contact_scene_run(model, law, hold_scene(model, obj, res, adaptive))


def pull_ramp_run(
    model: Any, law: FoldLaw, res: Resolution | None, adaptive: bool = False
) -> dict[str, Any]:
    """The pull-out ramp (``ramp_scene``)."""
    return contact_scene_run(model, law, ramp_scene(model, res, adaptive))


def contact_errors(run: dict[str, Any], ref: dict[str, Any]) -> tuple[float, float]:
    """(mean normal force error %, object position error mm) of ``run`` against ``ref``."""
    force = 100.0 * abs(run["normal_force_n"] / ref["normal_force_n"] - 1.0)
    return force, 1e3 * math.dist(run["object_xy_m"], ref["object_xy_m"])


def best_of(func: Any, key: str, repeats: int) -> dict[str, Any]:
    """The run with the smallest ``key`` of ``repeats`` runs of ``func()``."""
    runs = [func() for _ in range(repeats)]
    return min(runs, key=lambda r: r.get(key, math.inf))


# -- MuJoCo fold springs (the world's secant scheme) ------------------------------------
def mujoco_rayleigh_beta_s(law: FoldLaw, k: int, inertia_scale: float = 1.0) -> float:
    """Joint damping per unit stiffness (s) that damps the first bending mode DAMPING_RATIO."""
    return 2.0 * DAMPING_RATIO / first_mode_rad_s(law, finger_dims(law.model), k, inertia_scale)


def mujoco_fold_springs(
    mj: Any, data: Any, law: FoldLaw, k: int, p_pa: float, beta_s: float, n_joints: int
) -> None:
    """The world's secant spring scheme on the first ``n_joints`` (fold) joints: rest at
    the model equilibrium, secant stiffness at the current angle, Rayleigh damping."""
    mj.qpos_spring[:n_joints] = law.equilibrium_angle(p_pa) / k
    stiff = k * law.secant_stiffness(p_pa, k * data.qpos[:n_joints])
    mj.jnt_stiffness[:n_joints] = stiff
    mj.dof_damping[:n_joints] = beta_s * stiff


def mujoco_healthy(data: Any) -> bool:
    """Finite and not flying apart: the peer's stand-in for the world's health check."""
    return bool(np.all(np.isfinite(data.qpos)) and np.max(np.abs(data.qvel)) < MUJOCO_MAX_SPEED)
