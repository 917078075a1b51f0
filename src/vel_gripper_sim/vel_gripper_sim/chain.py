"""One finger as a pymunk chain: bodies, pivots, fold springs and tendon locks.

Each finger is ``n_folds * segments_per_fold`` rigid box segments hinged on
their inner edge (the inextensible strain-limiting layer), on a static mount
that carries the rigid base. Every joint is a ``PivotJoint`` plus a
``DampedRotarySpring`` whose rest angle and stiffness the world sets from the
fold law; each joint also has a ``RotaryLimitJoint`` (min = max = 0), the
tendon lock, which the world adds to the space only while tip mode locks it.
pymunk plumbing only: no stepping, no fold law.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from vel_gripper_sim.fold_law import FingerDims
from vel_gripper_sim.resolution import ChainLayout, Resolution, chain_layout, segment_inertia

#: Speed the tendon lock may straighten a bent fold at (rad/s).
RELOCK_RATE_RAD_S = 2.0
#: Fraction of a lock's angle error left after 1 s (pymunk error_bias); the
#: default (0.0018) lets a loaded lock give way ~0.6 degree, this ~0.17 (measured).
LOCK_ERROR_BIAS = 1e-12
#: Finger friction coefficient; pymunk multiplies it with the object's.
FINGER_FRICTION = 1.0
#: Spacing of the points that measure contact length (m).
CONTACT_SAMPLE_M = 0.5e-3
#: Collision categories: fingers touch fingers and the object; the palm only the object.
CAT_FINGER, CAT_PALM, CAT_OBJECT = 0b001, 0b010, 0b100


class FingerChain:
    """One finger chain in the space; ``sign`` +1 left (closes counter-clockwise), -1 right."""

    def __init__(
        self,
        space: pymunk.Space,
        dims: FingerDims,
        res: Resolution,
        sign: int,
        opening_m: float,
        group: int,
        inertia_scale: float,
    ) -> None:
        self.sign = sign
        self.layout: ChainLayout = chain_layout(dims, res.segments_per_fold)
        outer_y = -sign * dims.height_m  # the outer (fold wall) side in body coords
        self.base_xy = (-sign * opening_m / 2.0, 0.0)
        self.base_angle = -math.pi / 2.0
        filt = pymunk.ShapeFilter(group=group, categories=CAT_FINGER, mask=CAT_FINGER | CAT_OBJECT)
        self.mount = pymunk.Body(body_type=pymunk.Body.STATIC)
        self.mount.angle = self.base_angle
        self.mount.position = self.base_xy
        s0 = float(self.layout.joint_s_m[0])
        mount_shape = pymunk.Poly(self.mount, [(0, 0), (s0, 0), (s0, outer_y), (0, outer_y)])
        mount_shape.filter = filt
        mount_shape.friction = FINGER_FRICTION
        space.add(self.mount, mount_shape)

        masses, moments = segment_inertia(dims, self.layout.segment_lengths_m, inertia_scale)
        self.masses, self.moments = masses, moments
        self.bodies: list[pymunk.Body] = []
        self.shapes: list[pymunk.Poly] = []
        self.pivots: list[pymunk.PivotJoint] = []
        self.springs: list[pymunk.DampedRotarySpring] = []
        parent: pymunk.Body = self.mount
        for s, length, mass, moment in zip(
            self.layout.joint_s_m, self.layout.segment_lengths_m, masses, moments, strict=True
        ):
            body = pymunk.Body(float(mass), float(moment))
            body.center_of_gravity = (float(length) / 2.0, outer_y / 2.0)
            # Angle before position: pymunk rotates a body about its centre of gravity.
            body.angle = self.base_angle
            body.position = (self.base_xy[0], -float(s))
            shape = pymunk.Poly(
                body, [(0, 0), (float(length), 0), (float(length), outer_y), (0, outer_y)]
            )
            shape.filter = filt
            shape.friction = FINGER_FRICTION
            pivot = pymunk.PivotJoint(parent, body, (self.base_xy[0], -float(s)))
            pivot.collide_bodies = False
            spring = pymunk.DampedRotarySpring(parent, body, 0.0, 0.0, 0.0)
            space.add(body, shape, pivot, spring)
            self.bodies.append(body)
            self.shapes.append(shape)
            self.pivots.append(pivot)
            self.springs.append(spring)
            parent = body
        self.locks: list[pymunk.RotaryLimitJoint] = []
        for i, body in enumerate(self.bodies):
            lock = pymunk.RotaryLimitJoint(self.bodies[i - 1] if i else self.mount, body, 0.0, 0.0)
            lock.max_bias = RELOCK_RATE_RAD_S
            lock.error_bias = LOCK_ERROR_BIAS
            self.locks.append(lock)
        #: Pivot anchors on the parent, in the parent's frame (for the separation check).
        self.anchor_x = np.concatenate(([s0], self.layout.segment_lengths_m[:-1]))
        #: Sample points along each segment's inner face (body frame), for contact length.
        self.edge_points = [
            [(float(x), 0.0) for x in np.arange(CONTACT_SAMPLE_M / 2, float(ln), CONTACT_SAMPLE_M)]
            for ln in self.layout.segment_lengths_m
        ]

    def write(self, state: np.ndarray) -> None:
        """Set every segment from rows (x, y, angle, vx, vy, w)."""
        for b, row in zip(self.bodies, state, strict=True):
            write_body(b, row)

    def joint_angles(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint angles (rad) and rates (rad/s) in the model's sign convention.

        ``state`` holds this finger's rows (x, y, angle, vx, vy, w), proximal first;
        a joint's angle is its segment's angle relative to its parent (the mount for
        the first).
        """
        parent_angle = np.concatenate(([self.base_angle], state[:-1, 2]))
        parent_w = np.concatenate(([0.0], state[:-1, 5]))
        return self.sign * (state[:, 2] - parent_angle), self.sign * (state[:, 5] - parent_w)

    def tip_xy(self, state: np.ndarray) -> tuple[float, float]:
        """The fingertip's inner corner in the world (m)."""
        ln = float(self.layout.segment_lengths_m[-1])
        x, y, a = state[-1, :3]
        return float(x + ln * math.cos(a)), float(y + ln * math.sin(a))


def write_body(body: pymunk.Body, row: np.ndarray) -> None:
    """Set a body from a row (x, y, angle, vx, vy, w); angle first (pymunk turns about the COG)."""
    body.angle = float(row[2])
    body.position = (float(row[0]), float(row[1]))
    body.velocity = (float(row[3]), float(row[4]))
    body.angular_velocity = float(row[5])
