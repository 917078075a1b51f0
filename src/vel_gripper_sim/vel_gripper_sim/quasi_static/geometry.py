"""The quasi-static fidelity's geometry: the same chains, mounts, palm and object as the
pymunk world builds (:mod:`vel_gripper_sim.chain`, :mod:`vel_gripper_sim.world`), as
arrays, and the signed distance of a round object to every finger box.

The finger layout comes from the functions the world itself uses
(:func:`~vel_gripper_sim.resolution.chain_layout`,
:func:`~vel_gripper_sim.resolution.segment_inertia`), so both fidelities see one
geometry; ``tests/unit/test_sim_qs_geometry.py`` checks the poses against a pymunk world's
bodies. numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from vel_gripper_sim.fold_law import FingerDims
from vel_gripper_sim.resolution import chain_layout, segment_inertia

FloatArray = NDArray[np.float64]


def perp(v: FloatArray) -> FloatArray:
    """Each 2-vector (last axis) turned +90 degrees: (-y, x)."""
    return np.stack((-v[..., 1], v[..., 0]), axis=-1)


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """z of the planar cross product a x b (last axis)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


@dataclass(frozen=True)
class FingerGeometry:
    """One finger as the world builds it (:class:`~vel_gripper_sim.chain.FingerChain`):
    ``sign`` +1 left, -1 right; segment ``i`` hinges on joint ``i`` at its origin, its
    parent's inner edge ``anchor_x[i]`` along the parent (the mount for ``i = 0``)."""

    sign: int
    base_xy: FloatArray
    base_angle: float
    anchor_x: FloatArray
    lengths: FloatArray
    outer_y: float
    masses: FloatArray
    cog_local: FloatArray
    mount_length: float

    @cached_property
    def n(self) -> int:
        """Segments (= joints) of the chain."""
        return len(self.lengths)

    def poses(self, phi: FloatArray) -> FloatArray:
        """Rows (x, y, angle) of every segment's origin for joint angles ``phi`` (model
        sign), as :meth:`FingerChain.chain_poses`."""
        angles = self.base_angle + self.sign * np.cumsum(phi)
        parent = np.concatenate(([self.base_angle], angles[:-1]))
        steps = self.anchor_x[:, None] * np.column_stack((np.cos(parent), np.sin(parent)))
        xy = self.base_xy + np.cumsum(steps, axis=0)
        return np.column_stack((xy, angles))

    def to_world(self, poses: FloatArray, local: FloatArray) -> FloatArray:
        """Body-frame points ``local`` (..., n, 2) of each segment in the world."""
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        x, y = local[..., 0], local[..., 1]
        return np.stack((poses[:, 0] + c * x - s * y, poses[:, 1] + s * x + c * y), axis=-1)

    def to_local(self, poses: FloatArray, idx: NDArray[np.int_], pts: FloatArray) -> FloatArray:
        """World points ``pts`` (m, 2) in the frames of segments ``idx`` (m,)."""
        c, s = np.cos(poses[idx, 2]), np.sin(poses[idx, 2])
        d = pts - poses[idx, :2]
        return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))

    @cached_property
    def _local_corners(self) -> FloatArray:
        """Body-frame corners (4, n, 2) of every segment box, in the world's order."""
        ln, oy = self.lengths, self.outer_y
        zero, outer = np.zeros_like(ln), np.full_like(ln, oy)
        return np.stack(
            (
                np.column_stack((zero, zero)),
                np.column_stack((ln, zero)),
                np.column_stack((ln, outer)),
                np.column_stack((zero, outer)),
            ),
            axis=0,
        )

    def corners(self, poses: FloatArray) -> FloatArray:
        """World corners (n, 4, 2) of every segment box, in the world's vertex order."""
        local = self._local_corners
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        out = np.empty((self.n, 4, 2))
        lx, ly = local[..., 0].T, local[..., 1].T  # (n, 4)
        out[..., 0] = poses[:, 0, None] + c[:, None] * lx - s[:, None] * ly
        out[..., 1] = poses[:, 1, None] + s[:, None] * lx + c[:, None] * ly
        return out

    @cached_property
    def mount_box(self) -> FloatArray:
        """:meth:`mount_corners`, computed once."""
        return self.mount_corners()

    def mount_corners(self) -> FloatArray:
        """World corners (4, 2) of the static mount box (the rigid base)."""
        s0, oy = self.mount_length, self.outer_y
        local = np.array([[0.0, 0.0], [s0, 0.0], [s0, oy], [0.0, oy]])
        c, s = math.cos(self.base_angle), math.sin(self.base_angle)
        rot = np.array([[c, -s], [s, c]])
        return self.base_xy + local @ rot.T


def finger_geometry(dims: FingerDims, k: int, sign: int, opening_m: float) -> FingerGeometry:
    """The finger ``sign`` of a world with ``k`` segments per fold at ``opening_m``."""
    layout = chain_layout(dims, k)
    s0 = float(layout.joint_s_m[0])
    lengths = np.asarray(layout.segment_lengths_m, dtype=float)
    outer_y = -sign * dims.height_m
    masses, _ = segment_inertia(dims, lengths)
    return FingerGeometry(
        sign=sign,
        base_xy=np.array([-sign * opening_m / 2.0, 0.0]),
        base_angle=-math.pi / 2.0,
        anchor_x=np.concatenate(([s0], lengths[:-1])),
        lengths=lengths,
        outer_y=outer_y,
        masses=np.asarray(masses, dtype=float),
        cog_local=np.column_stack((lengths / 2.0, np.full(len(lengths), outer_y / 2.0))),
        mount_length=s0,
    )


def circle_polygons(
    centre: FloatArray, radius: float, polys: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Gap (m, < 0 overlapping), unit normal from the circle toward each polygon and the
    polygon's closest boundary point, for convex polygons ``polys`` (m, v, 2)."""
    gap, normal, point, _ = circle_polygon_features(centre, radius, polys)
    return gap, normal, point


def circle_polygon_features(
    centre: FloatArray, radius: float, polys: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`circle_polygons` and, per polygon, the radius (m) the normal turns about:
    the centre's distance to the closest point when that is a corner (the normal
    follows the corner round the centre), 0 on an edge (it turns with the edge)."""
    a = polys
    b = np.roll(polys, -1, axis=1)
    e = b - a
    rel = centre - a
    t = np.clip(np.sum(rel * e, axis=-1) / np.sum(e * e, axis=-1), 0.0, 1.0)
    near = a + t[..., None] * e
    dist = np.linalg.norm(centre - near, axis=-1)  # (m, v)
    best = np.argmin(dist, axis=1)
    rows = np.arange(len(polys))
    point = near[rows, best]
    d = dist[rows, best]
    side = cross(e, rel)
    inside = np.all(side > 0.0, axis=1) | np.all(side < 0.0, axis=1)
    safe = np.maximum(d, 1e-15)[:, None]
    normal = (point - centre) / safe
    normal = np.where(inside[:, None], -normal, normal)
    signed = np.where(inside, -d, d)
    t_best = t[rows, best]
    corner = ((t_best <= 0.0) | (t_best >= 1.0)) & ~inside
    return signed - radius, normal, point, np.where(corner, d, 0.0)


def circle_boxes(
    centre: FloatArray, radius: float, frames: FloatArray, extent: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`circle_polygon_features` for rectangles given by their frames (m, 3: the
    origin corner and angle) and local extents (m, 3: length, lowest and highest local
    y), in the rectangles' own frames: the centre clamped to each box is its closest
    point (the same answers, a third of the array operations)."""
    c, s = np.cos(frames[:, 2]), np.sin(frames[:, 2])
    dx, dy = centre[0] - frames[:, 0], centre[1] - frames[:, 1]
    u, v = c * dx + s * dy, c * dy - s * dx
    uc = np.minimum(np.maximum(u, 0.0), extent[:, 0])
    vc = np.minimum(np.maximum(v, extent[:, 1]), extent[:, 2])
    ru, rv = uc - u, vc - v  # centre to the closest point, box frame
    d = np.hypot(ru, rv)
    inside = d == 0.0
    sign = np.ones_like(d)
    if np.any(inside):
        # The centre inside a box: its nearest face, the normal pointing out of it.
        faces = np.stack((u, extent[:, 0] - u, v - extent[:, 1], extent[:, 2] - v))
        face = np.argmin(faces, axis=0)
        depth = faces[face, np.arange(len(u))]
        iu = inside & (face < 2)
        iv = inside & (face >= 2)
        uc = np.where(iu, np.where(face == 0, 0.0, extent[:, 0]), uc)
        vc = np.where(iv, np.where(face == 2, extent[:, 1], extent[:, 2]), vc)
        ru, rv = uc - u, vc - v
        d = np.where(inside, depth, d)
        sign = np.where(inside, -1.0, 1.0)
    safe = np.maximum(d, 1e-15)
    nu, nv = sign * ru / safe, sign * rv / safe
    normal = np.column_stack((c * nu - s * nv, s * nu + c * nv))
    point = np.column_stack((frames[:, 0] + c * uc - s * vc, frames[:, 1] + s * uc + c * vc))
    corner = (uc != u) & (vc != v) & ~inside
    return sign * d - radius, normal, point, np.where(corner, d, 0.0)


def circle_capsule(
    centre: FloatArray, radius: float, a: FloatArray, b: FloatArray, capsule_r: float
) -> tuple[float, FloatArray, FloatArray]:
    """Gap, normal from the circle toward the capsule and the capsule's closest point
    (scalar arithmetic: one capsule, called every evaluation)."""
    cx, cy = float(centre[0]), float(centre[1])
    ax, ay, ex, ey = float(a[0]), float(a[1]), float(b[0] - a[0]), float(b[1] - a[1])
    t = min(max(((cx - ax) * ex + (cy - ay) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
    px, py = ax + t * ex, ay + t * ey
    d = math.hypot(px - cx, py - cy)
    nx, ny = (px - cx) / max(d, 1e-15), (py - cy) / max(d, 1e-15)
    normal = np.array([nx, ny])
    return d - capsule_r - radius, normal, np.array([px - capsule_r * nx, py - capsule_r * ny])


@dataclass(frozen=True)
class HandGeometry:
    """Both fingers stacked (finger 0 left, 1 right) for one vectorised evaluation: the
    same poses and corners as :class:`FingerGeometry`, in (2, n, ...) arrays."""

    fingers: tuple[FingerGeometry, FingerGeometry]

    @cached_property
    def sign(self) -> FloatArray:
        """+1 left, -1 right, shape (2,)."""
        return np.array([float(f.sign) for f in self.fingers])

    @cached_property
    def base_xy(self) -> FloatArray:
        """Each finger's base point (2, 2)."""
        return np.stack([f.base_xy for f in self.fingers])

    @cached_property
    def anchor_x(self) -> FloatArray:
        """Each joint's anchor along its parent (2, n)."""
        return np.stack([f.anchor_x for f in self.fingers])

    @cached_property
    def corner_local(self) -> FloatArray:
        """Body-frame box corners (2, n, 4, 2), in the world's vertex order."""
        return np.stack([np.swapaxes(f._local_corners, 0, 1) for f in self.fingers])

    @cached_property
    def mounts(self) -> FloatArray:
        """The static mount boxes' world corners (2, 4, 2)."""
        return np.stack([f.mount_box for f in self.fingers])

    @cached_property
    def cog_x_local(self) -> tuple[FloatArray, FloatArray]:
        """Body-frame centre of mass (x, y) of every segment, each (2, n)."""
        cog = np.stack([f.cog_local for f in self.fingers])
        return cog[..., 0], cog[..., 1]

    @cached_property
    def mass_suffix(self) -> FloatArray:
        """Mass (kg) of each segment and all beyond it (2, n)."""
        m = np.stack([f.masses for f in self.fingers])
        return np.cumsum(m[:, ::-1], axis=1)[:, ::-1]

    @cached_property
    def masses(self) -> FloatArray:
        """Segment masses (2, n)."""
        return np.stack([f.masses for f in self.fingers])

    @cached_property
    def extents(self) -> FloatArray:
        """Every finger box's, then each mount's, local extent (2 n + 2, 3): length,
        lowest and highest local y (the boxes run from their inner edge, y = 0, to the
        outer one)."""
        rows = []
        for lengths, oy in [(f.lengths, f.outer_y) for f in self.fingers] + [
            (np.array([f.mount_length]), f.outer_y) for f in self.fingers
        ]:
            lo, hi = min(0.0, oy), max(0.0, oy)
            rows.append(
                np.column_stack((lengths, np.full(len(lengths), lo), np.full(len(lengths), hi)))
            )
        return np.concatenate(rows)

    @cached_property
    def mount_frames(self) -> FloatArray:
        """The mounts' frames (2, 3): origin corner and angle."""
        return np.array([[*f.base_xy, f.base_angle] for f in self.fingers])

    def frames(self, poses: FloatArray) -> FloatArray:
        """Every finger box's frame, then the mounts' (2 n + 2, 3)."""
        return np.concatenate((poses.reshape(-1, 3), self.mount_frames))

    def poses(self, phi: FloatArray) -> FloatArray:
        """Segment origins (x, y, angle), (2, n, 3), for joint angles ``phi`` (2, n)."""
        base = self.fingers[0].base_angle
        angles = base + self.sign[:, None] * np.cumsum(phi, axis=1)
        parent = np.empty_like(angles)
        parent[:, 0] = base
        parent[:, 1:] = angles[:, :-1]
        out = np.empty((*angles.shape, 3))
        out[..., 0] = self.base_xy[:, 0, None] + np.cumsum(self.anchor_x * np.cos(parent), axis=1)
        out[..., 1] = self.base_xy[:, 1, None] + np.cumsum(self.anchor_x * np.sin(parent), axis=1)
        out[..., 2] = angles
        return out

    def polygons(self, poses: FloatArray) -> FloatArray:
        """World corners of every finger box, then the two mounts: (2 n + 2, 4, 2)."""
        c, s = np.cos(poses[..., 2])[..., None], np.sin(poses[..., 2])[..., None]
        lx, ly = self.corner_local[..., 0], self.corner_local[..., 1]
        n = poses.shape[1]
        out = np.empty((2 * n + 2, 4, 2))
        out[: 2 * n, :, 0] = (poses[..., 0, None] + c * lx - s * ly).reshape(2 * n, 4)
        out[: 2 * n, :, 1] = (poses[..., 1, None] + s * lx + c * ly).reshape(2 * n, 4)
        out[2 * n :] = self.mounts
        return out
