"""The private-API fast path (vel_gripper_sim._chipmunk) against pymunk's public API.

This is the guard behind the pymunk pin in requirements.txt: if a pymunk
release changes what Space.step does around cpSpaceStep, or how bodies are
stored, these fail.
"""

import numpy as np
import pymunk
import pytest

from vel_gripper_sim._chipmunk import read_bodies, step_many, step_raw

STEP_S = 1e-3
N_STEPS = 500


def scene() -> tuple[pymunk.Space, list[pymunk.Body]]:
    """A sprung two-link pendulum that swings into a box resting on a floor."""
    space = pymunk.Space()
    space.gravity = (0.0, -9.81)
    space.damping = 0.9
    space.iterations = 10
    space.collision_slop = 1e-4
    floor = pymunk.Segment(space.static_body, (-1.0, -0.3), (1.0, -0.3), 0.01)
    floor.friction = 0.8
    space.add(floor)
    bodies = []
    parent = space.static_body
    for i in range(2):
        body = pymunk.Body(0.1, 1e-3)
        body.position = (0.1 * (i + 1), 0.0)
        shape = pymunk.Poly.create_box(body, (0.1, 0.02))
        shape.friction = 0.5
        pivot = pymunk.PivotJoint(parent, body, (0.1 * i + 0.05, 0.0))
        pivot.collide_bodies = False
        spring = pymunk.DampedRotarySpring(parent, body, 0.2, 0.5, 0.0)
        space.add(body, shape, pivot, spring)
        bodies.append(body)
        parent = body
    box = pymunk.Body(0.2, pymunk.moment_for_box(0.2, (0.05, 0.05)))
    box.position = (0.15, -0.27)
    box_shape = pymunk.Poly.create_box(box, (0.05, 0.05))
    box_shape.friction = 0.6
    space.add(box, box_shape)
    bodies.append(box)
    return space, bodies


def public_rows(bodies: list[pymunk.Body]) -> np.ndarray:
    return np.array(
        [(*b.position, b.angle, *b.velocity, b.angular_velocity) for b in bodies], dtype=float
    )


def test_step_many_matches_space_step():
    reference, ref_bodies = scene()
    for _ in range(N_STEPS):
        reference.step(STEP_S)
    fast, fast_bodies = scene()
    step_many(fast, STEP_S, N_STEPS)
    expected = public_rows(ref_bodies)
    assert np.abs(expected).max() > 0.05  # the scene moved
    assert np.array_equal(public_rows(fast_bodies), expected)


def test_step_raw_after_a_public_step_matches_space_step():
    reference, ref_bodies = scene()
    for _ in range(N_STEPS):
        reference.step(STEP_S)
    fast, fast_bodies = scene()
    fast.step(STEP_S)
    step_raw(fast, STEP_S, N_STEPS - 1)
    assert np.array_equal(public_rows(fast_bodies), public_rows(ref_bodies))


@pytest.mark.parametrize("n", [0, -3])
def test_step_many_of_nothing_does_nothing(n):
    space, bodies = scene()
    before = public_rows(bodies)
    step_many(space, STEP_S, n)
    assert np.array_equal(public_rows(bodies), before)


def test_read_bodies_matches_the_properties():
    space, bodies = scene()
    step_many(space, STEP_S, N_STEPS // 2)
    rows = read_bodies(bodies)
    assert rows.shape == (len(bodies), 6)
    assert np.array_equal(rows, public_rows(bodies))
