"""The scenes the demo, the benchmarks and the lab share: how the gripper meets an object.

:data:`GRASP_PLANS` says how the sim grasps each of the paper's objects (mode, pressure,
kind, opening); :func:`plan_scene` turns a plan into its object and opening, and
:func:`close_on` closes the fingers on it. :func:`pull_out_grasp` places an object on the
table (:func:`table_top_depth_m`) and closes on it. The experiments that run these scenes
are :mod:`vel_gripper_sim.lab`'s. This module imports no ROS and no plotting.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from vel_gripper_common.lock import Lock
from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS, GripperMode
from vel_gripper_model import FingerModel
from vel_gripper_model.effective_length import TABLE_TOP_INSET_M
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.objects import PRESETS, ObjectSpec
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

#: Wide enough that the two curled fingers never touch (m).
FREE_OPENING_M = 0.25
#: Pressure ramp used to close on objects (Pa per step, s per step).
RAMP_STEP_PA = 10e3
RAMP_STEP_S = 0.05
SETTLE_TIMEOUT_S = 3.0
#: After release the object is held if, over the second half of HOLD_S, it
#: moved slower than HELD_SPEED_M_S on average and the fingers still press on it.
HOLD_S = 1.0
HELD_SPEED_M_S = 0.005
#: Pinch grasps: how far the free-bending fingertips would pass into the object (m).
PINCH_SQUEEZE_M = 0.003
#: Pull-out: the fingers start this far clear of the cylinder on each side (m).
PULL_CLEARANCE_M = 0.0005
#: Pull-out: the cylinder's bottom sits this far above the straight fingertips (m),
#: where both modes bend: the model's table-top placement, one value for both.
PULL_TIP_INSET_M = TABLE_TOP_INSET_M
#: One opening for every object, as on a real gripper: the widest of the paper's
#: objects and pull-out cylinders (60 mm) plus 1 mm a side.
FIXED_OPENING_M = 0.062


@dataclass(frozen=True)
class GraspPlan:
    """How to grasp one object: mode, pressure (Pa), grasp type and opening (m).

    ``opening_m`` None (pinch): the fingertips' free-bending reach at the
    pressure, from ``FingerModel.centerline``, minus PINCH_SQUEEZE_M a side.
    """

    obj: str
    mode: GripperMode
    pressure_pa: float
    kind: str  # pinch (fingertips) or power (wrapped)
    opening_m: float | None = None
    depth_m: float | None = None


#: The paper's objects and the grasps the sim holds them with (documented
#: in the README; sizes are placeholders, masses the paper's).
GRASP_PLANS = (
    GraspPlan("plate_22g", GripperMode.TIP, 100e3, "pinch"),
    GraspPlan("knife_78g", GripperMode.FULL, 100e3, "pinch", depth_m=0.11),
    GraspPlan("block_202g", GripperMode.FULL, 100e3, "power", 0.06),
    GraspPlan("block_207g", GripperMode.FULL, 100e3, "power", 0.055),
    GraspPlan("spray_bottle_435g", GripperMode.FULL, 120e3, "power", 0.066),
)


def pinch_opening_m(
    model: FingerModel,
    spec: ObjectSpec,
    mode: GripperMode | str,
    pressure_pa: float,
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS,
) -> float:
    """Opening at which free fingertips would squeeze PINCH_SQUEEZE_M into the object."""
    locked = Lock.for_mode(model.geometry.n_folds, mode, tip_free_folds).locked_folds
    reach = float(np.max(model.centerline(pressure_pa, locked)[:, 1]))
    return spec.extent_m[0] + 2.0 * max(reach - PINCH_SQUEEZE_M, 0.001)


def plan_scene(
    model: FingerModel, plan: GraspPlan, spec: ObjectSpec | None = None
) -> tuple[ObjectSpec, float]:
    """The plan's object (``spec`` or its preset, at the plan's depth if it sets one)
    and opening (m): the plan's fixed one, else the pinch opening."""
    spec = spec or PRESETS[plan.obj]
    if plan.depth_m is not None:
        spec = replace(spec, depth_m=plan.depth_m)
    return spec, plan.opening_m or pinch_opening_m(model, spec, plan.mode, plan.pressure_pa)


def close_on(world: GripperWorld, pressure_pa: float) -> None:
    """Ramp the pressure up from where it is in RAMP_STEP_PA steps, then let the
    fingers settle."""
    p = world.pressure_pa
    while p < pressure_pa:
        p = min(pressure_pa, p + RAMP_STEP_PA)
        world.set_pressure(p)
        world.step(RAMP_STEP_S)
    world.settle(SETTLE_TIMEOUT_S)


def pull_cylinder(diameter_m: float, friction: float = 0.8) -> ObjectSpec:
    """The pull-out cylinder (0.1 kg; its mass does not matter with gravity off)."""
    return ObjectSpec("cylinder", 0.1, friction, diameter_m=diameter_m)


def table_top_depth_m(model: FingerModel, height_m: float) -> float:
    """Centre depth of an object resting on the table: its bottom PULL_TIP_INSET_M above
    the straight fingertips, as a table-top object meets a gripper lowered onto it."""
    return finger_dims(model).length_m - height_m / 2.0 - PULL_TIP_INSET_M


def lock_setting(model: FingerModel, locked: int) -> tuple[GripperMode, int]:
    """Deprecated: pass ``Lock(n_folds, locked)`` to the scene (:func:`pull_out_grasp`).

    (mode, tip_free_folds) that lock ``locked`` proximal folds (0: full mode)."""
    warnings.warn(
        "scenes.lock_setting is deprecated; pass Lock(n_folds, locked_folds) as the scene's lock",
        DeprecationWarning,
        stacklevel=2,
    )
    lock = Lock(model.geometry.n_folds, locked)
    free = lock.free_folds if lock.locked_folds else DEFAULT_TIP_FREE_FOLDS
    return lock.mode, free


def as_lock(
    model: FingerModel, lock: Lock | GripperMode | str, tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS
) -> Lock:
    """``lock`` itself, or the lock of a mode (full, or tip at ``tip_free_folds``)."""
    if isinstance(lock, Lock):
        return lock
    return Lock.for_mode(model.geometry.n_folds, lock, tip_free_folds)


@dataclass(frozen=True)
class PullSetup:
    """How a pull-out grasp is set up around its object, whatever pulls on it afterwards:
    where the object sits, how wide the hand opens, and how the fingers are modelled.

    ``depth_m`` None: the table-top placement (:func:`table_top_depth_m`); ``opening_m``
    None: the object's width plus PULL_CLEARANCE_M a side; ``tip_free_folds``: the tip of a
    lock given as a mode (``"tip"``); ``law`` None: the fold law fitted to the model.
    """

    depth_m: float | None = None
    opening_m: float | None = None
    tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS
    law: FoldLaw | None = None
    lock_law: str = SceneConfig.lock_law


#: The table-top placement, the object's width plus clearance, the model's fold law.
TABLE_TOP_SETUP = PullSetup()


def pull_out_grasp(
    model: FingerModel,
    spec: ObjectSpec,
    pressure_pa: float,
    lock: Lock | GripperMode | str,
    setup: PullSetup = TABLE_TOP_SETUP,
) -> GripperWorld:
    """An object closed on at ``pressure_pa``, still on its support, gravity off, set up
    as ``setup`` says (:func:`pull_out_config`). ``lock``: a :class:`Lock`, or a mode
    (tip at the setup's ``tip_free_folds``)."""
    world = GripperWorld(model, pull_out_config(model, spec, setup), setup.law)
    world.set_lock(as_lock(model, lock, setup.tip_free_folds))
    close_on(world, pressure_pa)
    return world


def pull_out_config(
    model: FingerModel, spec: ObjectSpec, setup: PullSetup = TABLE_TOP_SETUP
) -> SceneConfig:
    """The scene of a pull-out grasp of ``spec`` set up as ``setup`` says: gravity off, the
    object at the setup's depth (table-top if None), the setup's opening (the object's
    width plus PULL_CLEARANCE_M a side if None). Both fidelities take it."""
    width, height = spec.extent_m
    depth = table_top_depth_m(model, height) if setup.depth_m is None else setup.depth_m
    opening = width + 2.0 * PULL_CLEARANCE_M if setup.opening_m is None else setup.opening_m
    return SceneConfig(
        opening_m=opening,
        gravity_m_s2=0.0,
        obj=replace(spec, depth_m=depth),
        lock_law=setup.lock_law,
        tip_free_folds=setup.tip_free_folds,
    )


def pull_out_scene(
    model: FingerModel,
    diameter_m: float,
    pressure_pa: float,
    mode: GripperMode | str,
    friction: float = 0.8,
    law: FoldLaw | None = None,
    lock_law: str = SceneConfig.lock_law,
) -> GripperWorld:
    """The pull-out grasp of a cylinder at the table-top placement and D + 1 mm opening."""
    setup = PullSetup(law=law, lock_law=lock_law)
    return pull_out_grasp(model, pull_cylinder(diameter_m, friction), pressure_pa, mode, setup)
