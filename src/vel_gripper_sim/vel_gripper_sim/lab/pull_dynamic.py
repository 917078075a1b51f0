"""The dynamic world's pull-out protocol: close on the object on its support (or start
from an equilibrium the quasi-static fidelity hands over, :mod:`~vel_gripper_sim.
quasi_static.handoff`), decide "touching" on the time-averaged forces, release, ramp the
pull until the object escapes. :mod:`~vel_gripper_sim.lab.pull_out` routes the rows."""

from __future__ import annotations

from typing import Any

import numpy as np

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import finger_dims
from vel_gripper_sim.lab.common import KPA
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.quasi_static.handoff import HandOff, handed_world
from vel_gripper_sim.scenes import SETTLE_TIMEOUT_S, PullSetup, pull_out_config, pull_out_grasp
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

#: Pull-out: ramp rate (N/s), give-up force (N), escape distance down or sideways (m)
#: and how often the load (and the area friction) is updated (s).
PULL_RATE_N_PER_S = 5.0
PULL_MAX_N = 40.0
PULL_SLIP_M = 0.01
PULL_CHUNK_S = 0.01
#: "Touching" is decided on the normal forces averaged over TOUCH_WINDOW_S (sampled
#: every TOUCH_SAMPLE_S) before the release: both fingers above TOUCH_MIN_N.
TOUCH_WINDOW_S = 0.1
TOUCH_SAMPLE_S = 0.005
TOUCH_MIN_N = 0.05
#: The area friction's skin depth (m): pull_out.py's AREA_SHEAR_SWEEP_PA says why.
SKIN_DEPTH_M = 1e-3


#: The stage of the protocol the quasi-static fidelity hands over at (:func:`handed_grasp`).
CLOSED = "closed on its support"


def no_hand_off(lock: Lock) -> str | None:
    """Why a release past a limit point is not handed off (its dynamic world runs from
    scratch), or None: it is. Drawn from a sample against the dynamic rows from scratch
    (docs/quasi-static.md, "The hand-off"): full mode within -1.6 to +0.3 % (15 rows);
    with folds locked the closed grasps' forces were up to 20 % apart, one row +4.0 %."""
    if lock.locked_folds:
        return (
            "the dynamic world from scratch: with folds locked the quasi-static closing is "
            "not the dynamic one's (no hand-off)"
        )
    return None


def scene_row(
    spec: ObjectSpec, pressure_pa: float, lock: Lock, setup: PullSetup, config: SceneConfig
) -> dict[str, Any]:
    """A pull-out row's description of its scene."""
    assert config.obj is not None and config.obj.depth_m is not None
    return {
        "object": spec.name or spec.shape,
        "pressure_kpa": pressure_pa / KPA,
        "mode": lock.mode,
        "locked_folds": lock.locked_folds,
        "lock_law": setup.lock_law,
        "opening_mm": config.opening_m * 1e3,
        "depth_mm": config.obj.depth_m * 1e3,
    }


def mean_grasp(world: GripperWorld) -> tuple[list[float], float]:
    """Each finger's normal force (N) and the mean contact length (m), averaged over
    TOUCH_WINDOW_S: one step's impulses chatter, so one snapshot can read 0."""
    forces, lengths = [], []
    for _ in range(round(TOUCH_WINDOW_S / TOUCH_SAMPLE_S)):
        world.step(TOUCH_SAMPLE_S)
        st = world.state()
        forces.append([f.normal_force_n for f in st.fingers])
        lengths.append(np.mean([f.contact_length_m for f in st.fingers]))
    return [float(f) for f in np.mean(forces, axis=0)], float(np.mean(lengths))


def handed_grasp(
    model: FingerModel, spec: ObjectSpec, setup: PullSetup, state: HandOff
) -> GripperWorld:
    """:func:`~vel_gripper_sim.scenes.pull_out_grasp`'s world started at ``state`` (the
    closed grasp on its support), then let settle as the scenes' closing ends
    (``scenes.close_on``): the cold start of pymunk's contact and pivot impulses rings
    the chain by a few mrad a fold (measured; docs/quasi-static.md, "The hand-off")."""
    world = handed_world(model, pull_out_config(model, spec, setup), state, setup.law)
    world.settle(SETTLE_TIMEOUT_S)
    return world


def dynamic_pull_out(
    model: FingerModel,
    spec: ObjectSpec,
    pressure_pa: float,
    lock: Lock,
    setup: PullSetup,
    *,
    shear_pa: float,
    max_pull_n: float,
    start: HandOff | None = None,
) -> dict[str, Any]:
    """Ramp a pull along -y (out of the hand) on :func:`pull_out_grasp` until the object
    escapes: PULL_SLIP_M down *or* sideways (a sideways escape is a pull-out too).
    "Touching" is on the forces time-averaged on the support (:func:`mean_grasp`); the
    area friction is re-measured every PULL_CHUNK_S. ``start``: the closed grasp handed
    over by the quasi-static fidelity (:func:`handed_grasp`) instead of the closing."""
    if start is None:
        world = pull_out_grasp(model, spec, pressure_pa, lock, setup)
    else:
        world = handed_grasp(model, spec, setup, start)
    forces, contact = mean_grasp(world)  # still on its support: the grasp before any load
    touching = min(forces) > TOUCH_MIN_N
    origin = world.state(with_contacts=False).object_pose
    assert origin is not None
    world.release_object()
    depth_of_finger_m = finger_dims(model).width_m
    force = 0.0
    critical: float | None = None if touching else 0.0
    escape: str | None = None
    while touching and force < max_pull_n:
        force += PULL_RATE_N_PER_S * PULL_CHUNK_S
        world.set_object_force(0.0, -force)
        if shear_pa:
            near = sum(world.face_length_near_object_m(SKIN_DEPTH_M))
            world.set_object_shear(shear_pa * depth_of_finger_m * near)
        world.step(PULL_CHUNK_S)
        pose = world.state(with_contacts=False).object_pose
        assert pose is not None
        escape = escape_direction(origin, pose)
        if escape is not None:
            critical = force
            break
    return {
        **scene_row(spec, pressure_pa, lock, setup, world.config),
        "touching": touching,
        "normal_force_n": forces,
        "contact_length_mm": contact * 1e3,
        "shear_pa": shear_pa,
        "max_pull_n": max_pull_n,
        "pull_out_force_n": critical,
        "escape": escape,
        "handed_off": None if start is None else start.describe(),
    }


def escape_direction(
    start: tuple[float, float, float], pose: tuple[float, float, float]
) -> str | None:
    """``down`` or ``sideways`` once the object has moved PULL_SLIP_M either way from
    ``start`` (x, y, angle), else None; settling up into the hand is no escape."""
    down, sideways = start[1] - pose[1], abs(pose[0] - start[0])
    if max(down, sideways) <= PULL_SLIP_M:
        return None
    return "down" if down >= sideways else "sideways"
