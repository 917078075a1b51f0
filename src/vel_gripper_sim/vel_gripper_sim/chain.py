"""One finger as a pymunk chain: bodies, pivots, fold springs and the tendon weld.

Each finger is ``n_folds * segments_per_fold`` rigid box segments hinged on
their inner edge (the inextensible strain-limiting layer), on a static mount
that carries the rigid base. Joint ``i`` joins segment ``i`` to its parent
(segment ``i - 1``, or the mount): a ``PivotJoint`` plus a
``DampedRotarySpring`` whose rest angle and stiffness the world sets from the
fold law. The tendon lock makes the proximal segments kinematic and takes
their joints out of the space (:meth:`FingerChain.weld`), so the locked
section moves only as the world drives it (:meth:`FingerChain.drive`) and
is otherwise part of the mount: exact, with no constraint for the solver to
give on. pymunk plumbing only: no stepping, no fold law.
"""

from __future__ import annotations

import math

import numpy as np
import pymunk

from vel_gripper_sim.fold_law import FingerDims
from vel_gripper_sim.resolution import ChainLayout, Resolution, chain_layout, segment_inertia

#: Fraction of a bare tendon's angle error left after 1 s (pymunk error_bias); the
#: default (0.0018) lets a loaded limit give way ~0.6 degree, this ~0.17 (measured).
TENDON_ERROR_BIAS = 1e-12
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

        masses, physical = segment_inertia(dims, self.layout.segment_lengths_m)
        self._physical_moments = physical
        moments = physical * inertia_scale
        self.masses, self.moments = masses, moments
        #: Each segment's centre of gravity in its body frame (m).
        self.cog_local = np.column_stack(
            (self.layout.segment_lengths_m / 2.0, np.full(len(masses), outer_y / 2.0))
        )
        #: Pivot anchors on the parent, in the parent's frame (m): x along it, on its inner edge.
        self.anchor_x = np.concatenate(([s0], self.layout.segment_lengths_m[:-1]))
        self.space = space
        self.bodies: list[pymunk.Body] = []
        self.shapes: list[pymunk.Poly] = []
        for s, length, mass, moment, cog in zip(
            self.layout.joint_s_m,
            self.layout.segment_lengths_m,
            masses,
            moments,
            self.cog_local,
            strict=True,
        ):
            body = pymunk.Body(float(mass), float(moment))
            body.center_of_gravity = (float(cog[0]), float(cog[1]))
            # Angle before position: pymunk rotates a body about its centre of gravity.
            body.angle = self.base_angle
            body.position = (self.base_xy[0], -float(s))
            shape = pymunk.Poly(
                body, [(0, 0), (float(length), 0), (float(length), outer_y), (0, outer_y)]
            )
            shape.filter = filt
            shape.friction = FINGER_FRICTION
            space.add(body, shape)
            self.bodies.append(body)
            self.shapes.append(shape)
        joints = [self._new_joint(i) for i in range(len(self.bodies))]
        self.pivots: list[pymunk.PivotJoint] = [pivot for pivot, _ in joints]
        self.springs: list[pymunk.DampedRotarySpring] = [spring for _, spring in joints]
        #: Segments welded to the mount now (the proximal ones, kinematic).
        self.welded = 0
        #: Sample points along each segment's inner face (body frame), for contact length.
        self.edge_points = [
            [(float(x), 0.0) for x in np.arange(CONTACT_SAMPLE_M / 2, float(ln), CONTACT_SAMPLE_M)]
            for ln in self.layout.segment_lengths_m
        ]

    def set_inertia_scale(self, scale: float) -> None:
        """Rotational inertia ``scale`` x physical from now on, mass unchanged (the
        adaptive contact rule switches it); a welded segment takes it when freed."""
        self.moments = self._physical_moments * scale
        for body, moment in zip(
            self.bodies[self.welded :], self.moments[self.welded :], strict=True
        ):
            body.moment = float(moment)

    def _parent(self, i: int) -> pymunk.Body:
        return self.bodies[i - 1] if i else self.mount

    def _new_joint(self, i: int) -> tuple[pymunk.PivotJoint, pymunk.DampedRotarySpring]:
        """A fresh pivot and slack spring for joint ``i``, added to the space (a re-added
        old one would warm-start from the impulse it carried when it was taken out)."""
        parent = self._parent(i)
        pivot = pymunk.PivotJoint(parent, self.bodies[i], (float(self.anchor_x[i]), 0.0), (0, 0))
        pivot.collide_bodies = False
        spring = pymunk.DampedRotarySpring(parent, self.bodies[i], 0.0, 0.0, 0.0)
        self.space.add(pivot, spring)
        return pivot, spring

    def weld(self, n_segments: int, state: np.ndarray) -> None:
        """Weld the first ``n_segments`` segments to the mount, free the rest.

        A welded segment is kinematic and its joint is out of the space (a constraint
        between two bodies of infinite mass has no solution). A freed one gets its
        mass back, keeps its pose and velocity from ``state`` (this finger's rows),
        and gets a fresh joint with zero stiffness (the world sets its spring).
        """
        for i in range(n_segments, self.welded):
            body = self.bodies[i]
            body.body_type = pymunk.Body.DYNAMIC  # pymunk re-derives mass from the shapes...
            body.mass, body.moment = float(self.masses[i]), float(self.moments[i])
            body.center_of_gravity = (float(self.cog_local[i, 0]), float(self.cog_local[i, 1]))
            write_body(body, state[i])  # ...and the centre of gravity moved the pose
            self.pivots[i], self.springs[i] = self._new_joint(i)
        for i in range(self.welded, n_segments):
            self.space.remove(self.pivots[i], self.springs[i])
            self.bodies[i].body_type = pymunk.Body.KINEMATIC
        self.welded = n_segments

    def tendon_limits(self, n_joints: int, rate_rad_s: float) -> list[pymunk.RotaryLimitJoint]:
        """A bare tendon on the first ``n_joints`` joints: one-sided limits that keep
        each from closing past straight (model angle <= 0; pymunk limits
        ``b.angle - a.angle``), pulling a closed one open at ``rate_rad_s``.
        Not in the space: the world adds them."""
        low, high = (-math.pi, 0.0) if self.sign > 0 else (0.0, math.pi)
        limits = []
        for i in range(n_joints):
            limit = pymunk.RotaryLimitJoint(self._parent(i), self.bodies[i], low, high)
            limit.max_bias = rate_rad_s
            limit.error_bias = TENDON_ERROR_BIAS
            limits.append(limit)
        return limits

    def chain_poses(self, joint_angles_rad: np.ndarray) -> np.ndarray:
        """Rows (x, y, angle) of the first ``len(joint_angles_rad)`` segments' origins
        for those joint angles (model sign), from the mount out."""
        angles = self.base_angle + self.sign * np.cumsum(joint_angles_rad)
        parent = np.concatenate(([self.base_angle], angles[:-1]))
        n = len(joint_angles_rad)
        steps = self.anchor_x[:n, None] * np.column_stack((np.cos(parent), np.sin(parent)))
        xy = np.asarray(self.base_xy) + np.cumsum(steps, axis=0)
        return np.column_stack((xy, angles))

    def drive(self, start_rad: np.ndarray, end_rad: np.ndarray, duration_s: float) -> None:
        """Put the welded segments at joint angles ``start_rad`` and move them so they
        reach ``end_rad`` after ``duration_s`` (0: put them at ``end_rad`` at rest).

        pymunk moves a kinematic body's centre of gravity along a straight line, so
        a segment is exactly on the chain at both ends of the motion only: keep
        ``duration_s`` short.
        """
        start, end = self.chain_poses(start_rad), self.chain_poses(end_rad)
        if duration_s <= 0.0:
            start, rate = end, np.zeros_like(end)
        else:
            rate = (self._cog(end) - self._cog(start)) / duration_s
            rate = np.column_stack((rate, (end[:, 2] - start[:, 2]) / duration_s))
        for body, pose, vel in zip(self.bodies[: len(start)], start, rate, strict=True):
            write_body(body, np.concatenate((pose, vel)))

    def snap_to_pivots(self, state: np.ndarray) -> None:
        """Put every segment on its parent's pivot at its joint angle now, and stop it.

        ``state`` holds this finger's rows (x, y, angle, vx, vy, w).
        """
        poses = self.chain_poses(self.joint_angles(state)[0])
        for body, pose in zip(self.bodies, poses, strict=True):
            write_body(body, np.concatenate((pose, np.zeros(3))))

    def _cog(self, poses: np.ndarray) -> np.ndarray:
        """World centres of gravity (x, y) of segments at origin poses (x, y, angle)."""
        n = len(poses)
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        cx, cy = self.cog_local[:n, 0], self.cog_local[:n, 1]
        return poses[:, :2] + np.column_stack((c * cx - s * cy, s * cx + c * cy))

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
