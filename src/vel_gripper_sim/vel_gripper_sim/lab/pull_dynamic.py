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
from vel_gripper_sim.lab.pull_ramp import (
    FINE,
    Pull,
    coarse_then_fine,
    fine_ramp,
)
from vel_gripper_sim.objects import ObjectSpec
from vel_gripper_sim.quasi_static.handoff import HandOff, handed_world
from vel_gripper_sim.scenes import SETTLE_TIMEOUT_S, PullSetup, pull_out_config, pull_out_grasp
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

#: Pull-out: give-up force (N); the ramp's rate, chunk and escape are lab.pull_ramp's.
PULL_MAX_N = 40.0
#: "Touching" is decided on the normal forces averaged over TOUCH_WINDOW_S (sampled
#: every TOUCH_SAMPLE_S) before the release: both fingers above TOUCH_MIN_N.
TOUCH_WINDOW_S = 0.1
TOUCH_SAMPLE_S = 0.005
TOUCH_MIN_N = 0.05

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
    ramp: str = FINE,
) -> dict[str, Any]:
    """Ramp a pull along -y (out of the hand) on :func:`pull_out_grasp` until the object
    escapes: PULL_SLIP_M down *or* sideways (a sideways escape is a pull-out too).
    "Touching" is on the forces time-averaged on the support (:func:`mean_grasp`); the
    area friction is re-measured every PULL_CHUNK_S. ``start``: the closed grasp handed
    over by the quasi-static fidelity (:func:`handed_grasp`) instead of the closing.
    ``ramp``: FINE, the reference at PULL_RATE_N_PER_S, or COARSE_THEN_FINE, the
    fallback's cheap ramp (:func:`~vel_gripper_sim.lab.pull_ramp.coarse_then_fine`)."""
    if start is None:
        world = pull_out_grasp(model, spec, pressure_pa, lock, setup)
    else:
        world = handed_grasp(model, spec, setup, start)
    forces, contact = mean_grasp(world)  # still on its support: the grasp before any load
    touching = min(forces) > TOUCH_MIN_N
    origin = world.state(with_contacts=False).object_pose
    assert origin is not None
    world.release_object()
    pull = Pull(world, origin, shear_pa, finger_dims(model).width_m)
    critical: float | None = 0.0
    escape: str | None = None
    info: dict[str, Any] = {"ramp": FINE if touching else None}
    if touching and ramp == FINE:
        critical, escape = fine_ramp(pull, max_pull_n)
    elif touching:
        pull, critical, escape, info = coarse_then_fine(pull, max_pull_n)
    return {
        **scene_row(spec, pressure_pa, lock, setup, pull.world.config),
        "touching": touching,
        "normal_force_n": forces,
        "contact_length_mm": contact * 1e3,
        "shear_pa": shear_pa,
        "max_pull_n": max_pull_n,
        "pull_out_force_n": critical,
        "escape": escape,
        "handed_off": None if start is None else start.describe(),
        "pull_ramp": info,
    }
