"""The contact scenes of ``sim.py`` in MuJoCo: the peer on the bottle hold and the ramp.

Issue 14, item 2: the same contact scene in both engines, each at its fastest settings
that meet the same error bound (<= 1 % in the mean finger normal force, <= 0.5 mm in
the object's final position) against its own fine reference, computed in the same run.

The MuJoCo model is read off the pymunk world of the same scene (``_scenes.hold_scene``,
``_scenes.ramp_scene``), so the geometry cannot drift from what ``GripperWorld`` builds: the
two finger chains (box segments hinged on their inner edge, the world's masses, moments
and centres of gravity, the mount and the palm), the folds the mode locks welded (no
joint), the object (a sphere for a round section: at z = 0 its section is the circle and
sphere-box contact is analytic, a box for a box) on slide x, slide y and hinge z joints,
held by a weld until it is let go, and gravity. The collision filter is the world's
(fingers touch each other and the object, the palm only the object), and so are the
frictions: pymunk multiplies the two shapes' coefficients, so the object's geom carries
the product with a finger (priority over the finger's) and the palm's frictionless
condim 1 takes priority over the object's. The folds are driven as ``sim.mujoco_run``
drives them: secant springs refreshed every 10 ms, Rayleigh damping. The protocol is
the scene's ``_scenes.ContactScene``, as ``_scenes.contact_scene_run`` runs it:
``vel_gripper_sim.scenes.close_on`` (10 kPa every 50 ms, then settle), let go, then its chunks
(1 s of hold under gravity, or of pull: xfrc_applied). Both engines run the chain at
the fixed rule's segments per fold, and each is scored against its own reference at
that k (sim.py's for pymunk, MuJoCo's at a fine step), so neither is charged the
discretisation's share and both answer the same question: how coarse a step, how few
iterations, for the same model within the bound.

``sim.py`` runs ``contact_peer`` in its own run (``contact_peer`` in ``sim.json``);
``python benchmarks/mujoco_contact.py`` runs the peer alone.

Contact softness: MuJoCo's contacts are soft by default (solref 20 ms, solimp 0.9 to
0.95), which lets a finger sink millimetres into the object (its segments weigh about
1 g, so the squeeze accelerates them hard). CONTACT_SOLREF and CONTACT_SOLIMP make them
stiff (the reason is in their comments); the same contact model is used at every
setting, so a coarse step is scored against the same physics.
"""

from __future__ import annotations

import argparse
import functools
import gc
import json
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pymunk
from _common import QUICK_OUT, machine_info
from _scenes import (
    CONTACT_REFERENCE,
    GOAL_CONTACT_FORCE_ERROR_PCT,
    GOAL_CONTACT_POSITION_ERROR_MM,
    HOLD_PREFIX,
    PULL_RAMP,
    QUICK_CONTACT_REFERENCE,
    RAMP_CHUNK_S,
    ContactScene,
    best_of,
    contact_errors,
    contact_scene_run,
    mujoco_fold_springs,
    mujoco_healthy,
    mujoco_rayleigh_beta_s,
)
from _scenes import contact_scene as sim_contact_scene

from vel_gripper_model import FingerModel
from vel_gripper_sim.chain import FINGER_FRICTION
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.resolution import Resolution, chain_layout
from vel_gripper_sim.scenes import (
    HELD_SPEED_M_S,
    RAMP_STEP_PA,
    RAMP_STEP_S,
    SETTLE_TIMEOUT_S,
)
from vel_gripper_sim.world import SETTLE_CHUNK_S, SETTLED_RATE_RAD_S, GripperWorld

HOLD_BOTTLE = HOLD_PREFIX + "spray_bottle_435g"
#: The scenes issue 14 item 2 names: the bottle hold and the pull-out ramp.
SCENES = (HOLD_BOTTLE, PULL_RAMP)
#: Contact reference (time constant s, damping ratio). The squeeze force of these grasps
#: depends on how much the contacts give (the grasps are statically indeterminate: a
#: softer contact lets the fingers sink in and relaxes their springs), so MuJoCo is made
#: about as stiff as pymunk's rigid contacts: the time constant is the largest whose fine
#: reference sinks no deeper than pymunk leaves uncorrected (COLLISION_SLOP_M, 0.1 mm);
#: 2 ms went to 0.14-0.2 mm in the ramp. MuJoCo keeps it at >= 2 steps (refsafe), so
#: steps above 0.5 ms simulate softer contacts and are scored as they are.
CONTACT_SOLREF = (0.001, 1.0)
#: Impedance (d at 0 and at width penetration, width m, midpoint, power): 0.99 rather than
#: the default 0.9-0.95, which sank ~10x deeper in the ramp (k = 1, time constant 0.5 ms)
#: and cut its mean normal force by 16 %.
CONTACT_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
#: The reference's solver tolerance: effectively run every iteration.
REFERENCE_TOLERANCE = 1e-12
#: Collision bits: each finger touches the other finger and the object, the palm only the
#: object (the world's filter: a finger's own segments never touch each other).
BIT_LEFT, BIT_RIGHT, BIT_OBJECT, BIT_PALM = 1, 2, 4, 8
#: Geom priorities: the palm's frictionless contact over the object's, the object's
#: friction (the product with a finger's) over a finger's.
PRIORITY_OBJECT, PRIORITY_PALM = 1, 2
FINGER_TAGS = ("left", "right")


def contact_scene(model: Any, law: FoldLaw, name: str) -> ContactScene:
    """``_scenes.contact_scene(name)`` at the fixed rule's segments per fold: the chain both
    engines run (issue 14's references keep the rule's k; the discretisation's own share
    is ``sim.py``'s ``against_finer_discretisation``)."""
    sc = sim_contact_scene(model, name, None)
    k = GripperWorld(model, sc.config, law).resolution.segments_per_fold
    # Only k shapes the model; MuJoCo's step and iterations are its own.
    return replace(sc, config=replace(sc.config, resolution=Resolution(segments_per_fold=k)))


def _xml_floats(values: Any) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _box_xml(shape: pymunk.Poly, depth_m: float, attrs: str) -> str:
    """A pymunk box (any rectangle aligned with its body) as a MuJoCo box geom."""
    verts = np.array([(v.x, v.y) for v in shape.get_vertices()])
    lo, hi = verts.min(axis=0), verts.max(axis=0)
    centre, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    return (
        f'<geom type="box" pos="{_xml_floats([*centre, 0.0])}" '
        f'size="{_xml_floats([*half, depth_m / 2.0])}" {attrs}/>'
    )


def _finger_xml(world: GripperWorld, f: int) -> str:
    """One finger: its mount (palm-fixed) and chain, welded segments without a joint."""
    finger = world.fingers[f]
    depth = world.dims.width_m
    bit = (BIT_LEFT, BIT_RIGHT)[f]
    other = (BIT_RIGHT, BIT_LEFT)[f]
    geom = f'contype="{bit}" conaffinity="{other | BIT_OBJECT}" friction="{FINGER_FRICTION**2} 0 0"'
    xml = ""
    for i in reversed(range(len(finger.bodies))):
        joint = (
            f'<joint name="fold_{FINGER_TAGS[f]}_{i}" type="hinge" axis="0 0 {finger.sign}"/>'
            if i >= finger.welded
            else ""
        )
        moment = float(finger.moments[i])
        xml = (
            f'<body pos="{float(finger.anchor_x[i]):.9g} 0 0">{joint}'
            f'<inertial pos="{_xml_floats([*finger.cog_local[i], 0.0])}" '
            f'mass="{float(finger.masses[i]):.9g}" diaginertia="{_xml_floats([moment] * 3)}"/>'
            + _box_xml(finger.shapes[i], depth, f'name="seg_{FINGER_TAGS[f]}_{i}" {geom}')
            + f"{xml}</body>"
        )
    (mount,) = finger.mount.shapes
    return (
        f'<body pos="{_xml_floats([*finger.base_xy, 0.0])}" euler="0 0 {finger.base_angle:.9g}">'
        + _box_xml(mount, depth, geom)
        + f"{xml}</body>"
    )


def _object_xml(world: GripperWorld) -> str:
    """The object on planar joints (slide x, slide y, hinge z), its mass and moment."""
    body = world.object_body
    assert body is not None and world.config.obj is not None
    (shape,) = world.object_shapes
    attrs = (
        f'name="object" contype="{BIT_OBJECT}" conaffinity="{BIT_LEFT | BIT_RIGHT | BIT_PALM}" '
        f'priority="{PRIORITY_OBJECT}" friction="{shape.friction * FINGER_FRICTION:.9g} 0 0"'
    )
    if isinstance(shape, pymunk.Circle):
        geom = (
            f'<geom type="sphere" pos="{_xml_floats([*shape.offset, 0.0])}" '
            f'size="{shape.radius:.9g}" {attrs}/>'
        )
    elif isinstance(shape, pymunk.Poly) and len(shape.get_vertices()) == 4:
        geom = _box_xml(shape, world.dims.width_m, attrs)
    else:
        raise ValueError(f"object {world.config.obj.shape!r}: only circles and boxes are built")
    return (
        f'<body name="object" pos="{_xml_floats([*body.position, 0.0])}">'
        '<joint name="object_x" type="slide" axis="1 0 0"/>'
        '<joint name="object_y" type="slide" axis="0 1 0"/>'
        '<joint name="object_rz" type="hinge" axis="0 0 1"/>'
        f'<inertial pos="{_xml_floats([*body.center_of_gravity, 0.0])}" mass="{body.mass:.9g}" '
        f'diaginertia="{_xml_floats([body.moment] * 3)}"/>{geom}</body>'
    )


def contact_scene_xml(
    model: Any,
    law: FoldLaw,
    scene: ContactScene,
    dt_s: float,
    iterations: int,
    integrator: str = "implicitfast",
    cone: str = "pyramidal",
    tolerance: float | None = None,
) -> str:
    """The scene as MJCF, read off the pymunk world that ``sim.py`` would build for it."""
    world = GripperWorld(model, scene.config, law)
    world.set_mode(scene.mode)  # welds the locked folds (straight now: no relock drive)
    (palm,) = world.space.static_body.shapes
    gravity = world.space.gravity
    option = (
        f'timestep="{dt_s:.9g}" iterations="{iterations}" integrator="{integrator}" '
        f'cone="{cone}" gravity="{gravity.x:.9g} {gravity.y:.9g} 0"'
        + ("" if tolerance is None else f' tolerance="{tolerance:g}"')
    )
    return (
        '<mujoco><compiler angle="radian"/>'
        f"<option {option}/>"
        f'<default><geom condim="3" solref="{_xml_floats(CONTACT_SOLREF)}" '
        f'solimp="{_xml_floats(CONTACT_SOLIMP)}"/></default>'
        "<worldbody>"
        f'<geom name="palm" type="capsule" fromto="{_xml_floats([*palm.a, 0.0, *palm.b, 0.0])}" '
        f'size="{palm.radius:.9g}" contype="{BIT_PALM}" conaffinity="{BIT_OBJECT}" '
        f'condim="1" priority="{PRIORITY_PALM}"/>'
        + _finger_xml(world, 0)
        + _finger_xml(world, 1)
        + _object_xml(world)
        + "</worldbody>"
        # Held in place (as on a table) until let go, like the world's support joints.
        + f'<equality><weld name="support" body1="object" solref="{_xml_floats(CONTACT_SOLREF)}" '
        f'solimp="{_xml_floats(CONTACT_SOLIMP)}"/></equality>'
        "</mujoco>"
    )


class _UnstableError(RuntimeError):
    """The MuJoCo run blew up (non-finite, flying apart, or MuJoCo reset a bad state)."""


def _normal_forces_n(mj: Any, data: Any, owner: dict[int, int], object_geom: int) -> list:
    """Each finger's total normal force on the object (N), its segments' contacts summed."""
    per_finger = [0.0, 0.0]
    force = np.zeros(6)
    for i in range(data.ncon):
        g1, g2 = int(data.contact.geom1[i]), int(data.contact.geom2[i])
        other = g2 if g1 == object_geom else g1 if g2 == object_geom else -1
        if other in owner:
            mujoco.mj_contactForce(mj, data, i, force)
            per_finger[owner[other]] += float(force[0])
    return per_finger


def mujoco_contact_run(
    model: Any,
    law: FoldLaw,
    scene: str,
    dt_s: float,
    iterations: int,
    integrator: str = "implicitfast",
    cone: str = "pyramidal",
    tolerance: float | None = None,
) -> dict[str, Any]:
    """``scene`` in MuJoCo, run as ``_scenes.contact_scene_run`` runs it in pymunk (closed on,
    let go, its chunks with its object force): the same keys, plus ``stable``, whether
    it held and the deepest finger-object penetration."""
    sc = contact_scene(model, law, scene)
    k = sc.config.resolution.segments_per_fold  # type: ignore[union-attr]
    mj = mujoco.MjModel.from_xml_string(
        contact_scene_xml(model, law, sc, dt_s, iterations, integrator, cone, tolerance)
    )
    data = mujoco.MjData(mj)
    resolution = {
        "segments_per_fold": k,
        "dt_s": dt_s,
        "iterations": iterations,
        "integrator": integrator,
        "cone": cone,
        **({} if tolerance is None else {"tolerance": tolerance}),
    }
    n_fold = mj.njnt - 3  # the object's three joints come last
    beta = mujoco_rayleigh_beta_s(law, k)
    per_chunk = max(1, round(RAMP_CHUNK_S / dt_s))
    object_body = mj.body("object").id
    object_geom = mj.geom("object").id
    owner = {
        mj.geom(f"seg_{tag}_{i}").id: f
        for f, tag in enumerate(FINGER_TAGS)
        for i in range(len(chain_layout(finger_dims(model), k).joint_s_m))
    }
    bad_qacc = mujoco.mjtWarning.mjWARN_BADQACC

    def advance(p_pa: float, chunks: int = 1) -> None:
        for _ in range(chunks):
            mujoco_fold_springs(mj, data, law, k, p_pa, beta, n_fold)
            mujoco.mj_step(mj, data, nstep=per_chunk)
        if not mujoco_healthy(data) or data.warning[bad_qacc].number:
            raise _UnstableError(f"blew up at t = {data.time:.3f} s")

    forces = []
    deepest_m = 0.0
    start = time.perf_counter()
    try:
        p = 0.0  # vel_gripper_sim.scenes.close_on: the ramp, then settle
        while p < sc.pressure_pa:
            p = min(sc.pressure_pa, p + RAMP_STEP_PA)
            advance(p, round(RAMP_STEP_S / RAMP_CHUNK_S))
        deadline = data.time + SETTLE_TIMEOUT_S
        while data.time < deadline:
            advance(p, round(SETTLE_CHUNK_S / RAMP_CHUNK_S))
            rates = data.qvel[:n_fold].reshape(2, -1, k).sum(axis=2)
            if np.max(np.abs(rates)) < SETTLED_RATE_RAD_S:
                break
        data.eq_active[mj.equality("support").id] = 0  # let go
        for i in range(sc.chunks):
            if sc.object_force_n is not None:
                data.xfrc_applied[object_body, :2] = sc.object_force_n(i)
            advance(p)
            forces.append(_normal_forces_n(mj, data, owner, object_geom))
            if i == sc.chunks // 2 - 1:
                mid_xy = data.xpos[object_body, :2].copy()
            c = data.contact
            on_object = (c.geom1 == object_geom) | (c.geom2 == object_geom)
            deepest_m = max(deepest_m, -float(np.min(c.dist[on_object], initial=0.0)))
    except _UnstableError as exc:
        return {"scene": scene, "resolution": resolution, "stable": False, "reason": str(exc)}
    wall = time.perf_counter() - start
    xy = data.xpos[object_body, :2]
    # lab.grasp.grasp_experiment's verdict: slower than HELD_SPEED_M_S over the second
    # half (chatter is not sliding) and both fingers still pressing.
    speed = math.dist(xy, mid_xy) / (RAMP_CHUNK_S * (sc.chunks - sc.chunks // 2))
    return {
        "scene": scene,
        "resolution": resolution,
        "stable": True,
        "wall_per_sim_s": wall / data.time,
        "speedup_vs_real_time": data.time / wall,
        "object_xy_m": [float(v) for v in xy],
        "normal_force_n": float(np.mean(forces)),
        "finger_normal_force_n": [float(v) for v in np.mean(forces, axis=0)],
        "held": bool(speed < HELD_SPEED_M_S and min(forces[-1]) > 0.0),
        "max_penetration_mm": 1e3 * deepest_m,
    }


# -- the peer: each engine's candidates against its own fine reference, per scene ------
@dataclass(frozen=True)
class Setting:
    """One MuJoCo setting (at the scene's segments per fold): step (s), solver
    iterations, integrator, cone, solver tolerance (None: MuJoCo's)."""

    dt_s: float
    iterations: int
    integrator: str = "implicitfast"
    cone: str = "pyramidal"
    tolerance: float | None = None

    def run(self, model: Any, law: FoldLaw, scene: str) -> dict[str, Any]:
        return mujoco_contact_run(
            model,
            law,
            scene,
            self.dt_s,
            self.iterations,
            self.integrator,
            self.cone,
            self.tolerance,
        )


@dataclass(frozen=True)
class PymunkSetting:
    """One pymunk candidate: an automatic rule (``fixed``: the world's resolution for the
    scene; ``adaptive``: ``SceneConfig(adaptive=True)``), or the fixed rule's segments per
    fold at its step divided by ``dt_divisor`` with ``iterations``."""

    rule: str
    dt_divisor: float | None = None
    iterations: int | None = None

    def resolution(self, fixed: Resolution) -> Resolution | None:
        if self.dt_divisor is None or self.iterations is None:
            return None
        return Resolution(fixed.segments_per_fold, fixed.dt_s / self.dt_divisor, self.iterations)

    def run(self, model: Any, law: FoldLaw, scene: str, fixed: Resolution) -> dict[str, Any]:
        adaptive = self.rule == "adaptive"
        sc = sim_contact_scene(model, scene, self.resolution(fixed), adaptive)
        return {"rule": self.rule, **contact_scene_run(model, law, sc)}


PYMUNK_FIXED = PymunkSetting("fixed")
PYMUNK_ADAPTIVE = PymunkSetting("adaptive")


@dataclass(frozen=True)
class PeerSweep:
    """What the peer runs: its scenes, MuJoCo's reference and grid of settings, pymunk's
    candidates, and how often a setting within the bound is timed (pymunk's reference
    is sim.py's: ``sim.Sweep.contact_reference``, passed in as ``reference_setting``)."""

    scenes: tuple[str, ...]
    reference: Setting
    dt_s: tuple[float, ...]
    iterations: tuple[int, ...]
    integrators: tuple[str, ...]
    cones: tuple[str, ...]
    pymunk: tuple[PymunkSetting, ...]
    repeats: int

    def settings(self) -> list[Setting]:
        return [
            Setting(dt, it, integrator, cone)
            for dt in self.dt_s
            for it in self.iterations
            for integrator in self.integrators
            for cone in self.cones
        ]


#: pymunk at the fixed rule's k, its step divided by these, at these iterations (the
#: reference is a quarter of it at 40): what lies between the fixed rule and the reference.
PYMUNK_GRID_DIVISORS = (1.5, 2.0, 3.0, 4.0)
PYMUNK_GRID_ITERATIONS = (10, 20, 30)
PEER_FULL = PeerSweep(
    scenes=SCENES,
    reference=Setting(2.5e-5, 100, "implicitfast", "elliptic", REFERENCE_TOLERANCE),
    dt_s=(1e-4, 2.5e-4, 5e-4, 1e-3),
    iterations=(3, 10),
    # Euler gave bit-identical results at all 95 stable points of a sweep with it (MuJoCo
    # 3.17): with no actuators both integrate only the joint damping implicitly.
    integrators=("implicitfast",),
    cones=("pyramidal", "elliptic"),
    pymunk=(
        PYMUNK_FIXED,
        PYMUNK_ADAPTIVE,
        *(
            PymunkSetting("swept", d, it)
            for d in PYMUNK_GRID_DIVISORS
            for it in PYMUNK_GRID_ITERATIONS
        ),
    ),
    repeats=3,
)
#: ``--quick``: sim.py's quick scenes (a hold and the ramp), one MuJoCo setting against a
#: cheap reference and pymunk's two rules, each run once: a smoke test of the code.
PEER_QUICK = PeerSweep(
    scenes=(HOLD_PREFIX + "plate_22g", PULL_RAMP),
    reference=Setting(1e-4, 30, "implicitfast", "elliptic", REFERENCE_TOLERANCE),
    dt_s=(2.5e-4,),
    iterations=(10,),
    integrators=("implicitfast",),
    cones=("elliptic",),
    pymunk=(PYMUNK_FIXED, PYMUNK_ADAPTIVE),
    repeats=1,
)


def timed(func: Callable[[], dict[str, Any]], repeats: int) -> dict[str, Any]:
    """``_scenes.best_of`` by wall time, with the garbage collector off while it runs."""
    gc.collect()
    gc.disable()
    try:
        return best_of(func, "wall_per_sim_s", repeats)
    finally:
        gc.enable()


def errors(run: dict[str, Any], reference: dict[str, Any]) -> dict[str, Any]:
    """``_scenes.contact_errors`` against a reference, and whether both meet the bound."""
    force_pct, position_mm = contact_errors(run, reference)
    return {
        "normal_force_error_pct": force_pct,
        "object_position_error_mm": position_mm,
        "meets_bound": bool(
            force_pct <= GOAL_CONTACT_FORCE_ERROR_PCT
            and position_mm <= GOAL_CONTACT_POSITION_ERROR_MM
        ),
    }


def _scored(run: Callable[[], dict[str, Any]], reference: dict[str, Any], repeats: int) -> dict:
    """``run()`` scored against ``reference``; timed best of ``repeats`` if it meets the
    bound (the figure a verdict quotes), once otherwise (both engines are deterministic:
    repeats differ only in wall time)."""
    row = timed(run, 1)
    if not row.get("stable", True):  # pymunk recovers (substeps) rather than failing
        return row
    row.update(errors(row, reference))
    row["timed_runs"] = 1
    if row["meets_bound"] and repeats > 1:
        best = timed(run, repeats - 1)
        if best["wall_per_sim_s"] < row["wall_per_sim_s"]:
            row["wall_per_sim_s"] = best["wall_per_sim_s"]
            row["speedup_vs_real_time"] = best["speedup_vs_real_time"]
        row["timed_runs"] = repeats
    return row


def _fastest(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    passing = [r for r in rows if r.get("meets_bound")]
    return min(passing, key=lambda r: r["wall_per_sim_s"], default=None)


def _closest(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The scored row nearest the bound (the larger of its two errors over its bound)."""
    scored = [r for r in rows if "meets_bound" in r]
    return min(
        scored,
        key=lambda r: max(
            r["normal_force_error_pct"] / GOAL_CONTACT_FORCE_ERROR_PCT,
            r["object_position_error_mm"] / GOAL_CONTACT_POSITION_ERROR_MM,
        ),
        default=None,
    )


def pymunk_side(
    model: Any,
    law: FoldLaw,
    scene: str,
    sweep: PeerSweep,
    reference_setting: tuple[float, int],
    reference: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """pymunk's candidates (both automatic rules, the grid) scored and timed like MuJoCo's
    settings against its fine reference (``reference_setting``: the step divisor and the
    iterations, as sim.py's contact scenes define it; ``reference``: that run already,
    None: run it here), and the fastest within the bound."""
    fixed_world = GripperWorld(model, sim_contact_scene(model, scene, None).config, law)
    fixed = fixed_world.resolution
    if reference is None:
        divisor, iterations = reference_setting
        ref_res = Resolution(fixed.segments_per_fold, fixed.dt_s / divisor, iterations)
        reference = contact_scene_run(model, law, sim_contact_scene(model, scene, ref_res))
    rows = [
        _scored(functools.partial(s.run, model, law, scene, fixed), reference, sweep.repeats)
        for s in sweep.pymunk
    ]
    return {"reference": reference, "rows": rows, "fastest": _fastest(rows)}


def mujoco_side(model: Any, law: FoldLaw, scene: str, sweep: PeerSweep) -> dict[str, Any]:
    """MuJoCo's fine reference (one per friction cone: the cone is part of the contact
    model: the two references are 2.7-4.2 % apart in force), every setting scored
    against its cone's, and the fastest within the bound."""
    references = {}
    for cone in sweep.cones:
        ref = replace(sweep.reference, cone=cone).run(model, law, scene)
        if not ref["stable"]:
            raise RuntimeError(f"{scene}: the MuJoCo reference blew up ({ref['reason']})")
        references[cone] = ref
    rows = [
        _scored(functools.partial(s.run, model, law, scene), references[s.cone], sweep.repeats)
        for s in sweep.settings()
    ]
    return {"references": references, "rows": rows, "fastest": _fastest(rows)}


def _references_compared(mujoco_ref: dict[str, Any], pymunk_ref: dict[str, Any]) -> dict:
    """Whether the two engines model the same scene: their fine references side by side."""
    return {
        "mujoco_normal_force_n": mujoco_ref["normal_force_n"],
        "pymunk_normal_force_n": pymunk_ref["normal_force_n"],
        "normal_force_difference_pct": 100.0
        * (mujoco_ref["normal_force_n"] / pymunk_ref["normal_force_n"] - 1.0),
        "mujoco_object_xy_m": mujoco_ref["object_xy_m"],
        "pymunk_object_xy_m": pymunk_ref["object_xy_m"],
        "object_position_difference_mm": 1e3
        * math.dist(mujoco_ref["object_xy_m"], pymunk_ref["object_xy_m"]),
        "mujoco_max_penetration_mm": mujoco_ref["max_penetration_mm"],
    }


def _ratio(pymunk_row: dict | None, mujoco_row: dict | None) -> float | None:
    """pymunk's wall time over MuJoCo's (below 1: pymunk is faster), if both exist."""
    if pymunk_row is None or mujoco_row is None:
        return None
    return float(pymunk_row["wall_per_sim_s"] / mujoco_row["wall_per_sim_s"])


def contact_peer(
    model: Any,
    law: FoldLaw,
    sweep: PeerSweep,
    reference_setting: tuple[float, int],
    pymunk_references: dict[str, dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """Per scene of ``sweep``: both engines' sides (``mujoco_side``, ``pymunk_side``;
    ``pymunk_references`` by scene name, where sim.py has already run them at
    ``reference_setting``), the time
    ratio of their fastest settings within the bound, each pymunk rule's ratio to
    MuJoCo's fastest, and how the two engines' references compare."""
    out: dict[str, Any] = {
        "bound": {
            "normal_force_error_pct": GOAL_CONTACT_FORCE_ERROR_PCT,
            "object_position_error_mm": GOAL_CONTACT_POSITION_ERROR_MM,
        },
        "contact_model": {"solref": CONTACT_SOLREF, "solimp": CONTACT_SOLIMP},
        "mujoco_reference_setting": vars(sweep.reference),
        "pymunk_reference": {
            "segments_per_fold": "the fixed rule's",
            "dt_divisor": reference_setting[0],
            "iterations": reference_setting[1],
        },
        "scenes": [],
    }
    for scene in sweep.scenes:
        mj = mujoco_side(model, law, scene, sweep)
        ref = (pymunk_references or {}).get(scene)
        pm = pymunk_side(model, law, scene, sweep, reference_setting, ref)
        rules = {r["rule"]: r for r in pm["rows"] if r["rule"] != "swept"}
        out["scenes"].append(
            {
                "scene": scene,
                "mujoco": mj,
                "pymunk": pm,
                "pymunk_over_mujoco_time": _ratio(pm["fastest"], mj["fastest"]),
                "rules": {
                    rule: {
                        "wall_per_sim_s": row["wall_per_sim_s"],
                        "meets_bound": row["meets_bound"],
                        "over_mujoco_fastest_time": _ratio(row, mj["fastest"]),
                    }
                    for rule, row in rules.items()
                },
                "closest": {"mujoco": _closest(mj["rows"]), "pymunk": _closest(pm["rows"])},
                "references_compared": {
                    cone: _references_compared(r, pm["reference"])
                    for cone, r in mj["references"].items()
                },
            }
        )
    return out


def _setting(row: dict[str, Any]) -> str:
    res = row["resolution"]
    text = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in res.items())
    return f"{row['rule']}: {text}" if "rule" in row else text


def _describe(engine: str, row: dict[str, Any] | None, what: str) -> str:
    if row is None:
        return f"  {engine}: no setting scored"
    return (
        f"  {engine} {what} ({_setting(row)}): "
        f"{row['wall_per_sim_s'] * 1e3:.1f} ms/sim-s ({row['speedup_vs_real_time']:.2f}x), "
        f"force {row['normal_force_error_pct']:.2f} %, "
        f"position {row['object_position_error_mm']:.3f} mm"
    )


def summary(out: dict[str, Any]) -> None:
    for sc in out["scenes"]:
        print(f"{sc['scene']}:")
        for engine, side in (("MuJoCo", sc["mujoco"]), ("pymunk", sc["pymunk"])):
            if side["fastest"] is not None:
                print(_describe(engine, side["fastest"], "fastest within the bound"))
            else:
                closest = sc["closest"][engine.lower()]
                print(_describe(engine, closest, "meets the bound nowhere; closest"))
        ratio = sc["pymunk_over_mujoco_time"]
        print(f"  pymunk / MuJoCo time: {'n/a' if ratio is None else f'{ratio:.2f}'}")
        for rule, r in sc["rules"].items():
            ratio = r["over_mujoco_fastest_time"]
            print(
                f"  pymunk {rule} rule: {r['wall_per_sim_s'] * 1e3:.1f} ms/sim-s, "
                f"{'within' if r['meets_bound'] else 'outside'} the bound, "
                f"{'n/a' if ratio is None else f'{ratio:.2f}'} x MuJoCo's fastest"
            )
        for cone, c in sc["references_compared"].items():
            print(
                f"  references ({cone}): MuJoCo {c['mujoco_normal_force_n']:.3f} N vs pymunk "
                f"{c['pymunk_normal_force_n']:.3f} N ({c['normal_force_difference_pct']:+.1f} %), "
                f"positions {c['object_position_difference_mm']:.2f} mm apart, MuJoCo "
                f"penetration {c['mujoco_max_penetration_mm']:.3f} mm"
            )


def main(argv: list[str] | None = None) -> int:
    """The peer alone (``sim.py`` runs it too, in its own run, into ``sim.json``)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="sim.py --quick's peer")
    parser.add_argument("--out", type=Path, help=f"output directory (default {QUICK_OUT})")
    args = parser.parse_args(argv)
    model = FingerModel()
    out = {
        "machine": machine_info(),
        **contact_peer(
            model,
            FoldLaw(model),
            PEER_QUICK if args.quick else PEER_FULL,
            QUICK_CONTACT_REFERENCE if args.quick else CONTACT_REFERENCE,
        ),
        "quick": args.quick,
    }
    out_dir = args.out or QUICK_OUT
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "mujoco_contact.json").write_text(json.dumps(out, indent=1, default=float))
    summary(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
