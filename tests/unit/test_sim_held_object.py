"""The object's support weakened by a fraction (HeldObject.set_support_strength): what it
does to the support joints' max force and to the object, and the inputs it refuses."""

import math
from dataclasses import replace

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.held_object import SUPPORT_FLOOR_N, SUPPORT_FLOOR_N_M
from vel_gripper_sim.objects import PRESETS
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

MODEL = FingerModel()
LAW = FoldLaw(MODEL)
# The block hangs on its support under gravity, fingers open and unpressurised.
BLOCK = SceneConfig(opening_m=0.06, obj=PRESETS["block_202g"], adaptive=False)


def held_block() -> GripperWorld:
    world = GripperWorld(MODEL, BLOCK, LAW)
    world.step(0.05)  # the support carries the block's weight
    return world


def test_strength_scales_the_support_from_twice_its_load_at_the_first_call():
    world = held_block()
    pivot, gear = world._support
    dt = world.resolution.dt_s
    weight_n = PRESETS["block_202g"].mass_kg * 9.81
    assert pivot.impulse / dt == pytest.approx(weight_n, rel=0.01)
    full = (max(2.0 * pivot.impulse / dt, SUPPORT_FLOOR_N), SUPPORT_FLOOR_N_M)
    assert gear.impulse / dt < SUPPORT_FLOOR_N_M  # a level block: the gear's floor holds
    world.set_support_strength(0.5)
    assert (pivot.max_force, gear.max_force) == (0.5 * full[0], 0.5 * full[1])
    world.set_support_strength(1.0)
    world.set_object_force(0.0, -1.0)
    world.step(0.01)
    assert pivot.impulse / dt == pytest.approx(weight_n + 1.0, rel=0.01)
    # Later calls scale the same full strength, not what the support carries now.
    world.set_support_strength(0.25)
    assert (pivot.max_force, gear.max_force) == (0.25 * full[0], 0.25 * full[1])


def test_full_strength_holds_and_none_lets_the_object_fall():
    held, let_go = held_block(), held_block()
    y0 = held.state().object_pose[1]
    held.set_support_strength(1.0)
    let_go.set_support_strength(0.0)
    held.step(0.2)
    let_go.step(0.2)
    assert held.state().object_pose[1] == pytest.approx(y0, abs=1e-5)
    # No contact on the way down: free fall, y0 - g t^2 / 2.
    assert let_go.state().object_pose[1] == pytest.approx(y0 - 0.5 * 9.81 * 0.2**2, abs=2e-3)


@pytest.mark.parametrize("fraction", [-0.1, 1.5, math.nan, math.inf])
def test_a_fraction_outside_0_1_is_refused_support_unchanged(fraction):
    world = held_block()
    with pytest.raises(ValueError, match=rf"fraction = {fraction!r} must be in \[0, 1\]"):
        world.set_support_strength(fraction)
    assert all(j.max_force == math.inf for j in world._support)


def test_no_support_is_refused():
    world = held_block()
    world.release_object()
    with pytest.raises(ValueError, match="has released its object: there is no support"):
        world.set_support_strength(0.5)
    empty = GripperWorld(MODEL, SceneConfig(opening_m=0.06, adaptive=False), LAW)
    with pytest.raises(ValueError, match="has no object: there is no support"):
        empty.set_support_strength(0.5)


def test_an_adaptive_world_is_refused():
    """Its rule would rest the world while the weakened support let the block fall."""
    world = GripperWorld(MODEL, replace(BLOCK, adaptive=True), LAW)
    with pytest.raises(ValueError, match=r"needs SceneConfig\(adaptive=False\)"):
        world.set_support_strength(0.5)
    assert all(j.max_force == math.inf for j in world._support)
