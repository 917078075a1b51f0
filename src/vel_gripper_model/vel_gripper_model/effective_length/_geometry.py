"""The object as a finger meets it: a circle or a polygon (:data:`_Outline`), its gap to
the face segments, the first touch, the contact length and the pull's resistance at the
contact (docs/effective-length.md: the criteria ``hold`` and ``contact_length``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._common import (
    COARSE_STRIDE,
    CONTOUR_COARSE_CHUNK,
    CONTOUR_SPACING_M,
    EDGE_BLOCK,
    FACE_SAMPLE_M,
    FINE_STEPS,
    PULL_TOL_M,
    FloatArray,
    IntArray,
)


# -- the object ---------------------------------------------------------------------------
@dataclass(frozen=True)
class _Segments:
    """Face segments a + t d, t in [0, 1], as components (..., S): fast on small arrays."""

    ax: FloatArray
    ay: FloatArray
    dx: FloatArray
    dy: FloatArray
    inv_len2: FloatArray  # (S,), fixed by the geometry

    @classmethod
    def of(cls, pts: FloatArray, inv_len2: FloatArray) -> _Segments:
        """From polylines (..., V, 2)."""
        d = pts[..., 1:, :] - pts[..., :-1, :]
        return cls(pts[..., :-1, 0], pts[..., :-1, 1], d[..., 0], d[..., 1], inv_len2)

    def take(self, index: tuple[IntArray | slice, ...]) -> _Segments:
        return _Segments(
            self.ax[index], self.ay[index], self.dx[index], self.dy[index], self.inv_len2
        )

    def part(self, s: slice) -> _Segments:
        """The segments ``s`` alone (a slice of the last axis)."""
        return _Segments(self.ax[..., s], self.ay[..., s], self.dx[..., s], self.dy[..., s],
                         self.inv_len2[s])  # fmt: skip

    def segment(self, i: int) -> _Segments:
        """Segment ``i`` alone, shaped (..., 1) to broadcast against points (C,)."""
        return self.part(slice(i, i + 1))

    def nearest(self, px: FloatArray, py: FloatArray) -> tuple[FloatArray, ...]:
        """Per point (broadcast against the segments): parameter t (unclipped), offset."""
        rx, ry = px - self.ax, py - self.ay
        t = (rx * self.dx + ry * self.dy) * self.inv_len2
        tc = np.clip(t, 0.0, 1.0)
        return t, rx - tc * self.dx, ry - tc * self.dy


@dataclass(frozen=True)
class _PullContact:
    """Where the object, moved along +x (out of the hand), first meets each polyline (...).

    ``delta`` is how far it moves first (m; inf: it leaves without touching), ``q`` the
    contact point in the moved pose and ``n`` the unit contact normal, the direction the
    face pushes the object (n_x < 0: it opposes the pull). ``last`` is the index into the
    polyline [base, fold_1..n, tip] of the last joint proximal of the contact.
    """

    delta: FloatArray
    qx: FloatArray
    qy: FloatArray
    nx: FloatArray
    ny: FloatArray
    last: IntArray


def _first_smallest(d: FloatArray) -> tuple[IntArray, FloatArray]:
    """The index and value of the smallest of ``d`` along its last axis (the first of equal
    ones, as argmin)."""
    i = np.argmin(d, axis=-1)
    return i, np.take_along_axis(d, i[..., None], axis=-1)[..., 0]


def _first_hit(side: tuple[FloatArray, ...], vertex: tuple[FloatArray, ...]) -> _PullContact:
    """The nearest of the side hits and the vertex hits, per polyline.

    ``side`` and ``vertex`` are (delta, qx, qy, nx, ny), shaped (..., S) and (..., V): a side
    i has the last proximal joint i, a vertex v has v (its own lever is zero).
    """
    n_side = side[0].shape[-1]
    shape = np.broadcast_shapes(*(a.shape[:-1] for a in (*side, *vertex)))
    both = np.concatenate(
        (
            np.stack([np.broadcast_to(a, (*shape, n_side)) for a in side]),
            np.stack([np.broadcast_to(a, (*shape, vertex[0].shape[-1])) for a in vertex]),
        ),
        axis=-1,
    )
    i = np.argmin(both[0], axis=-1)
    delta, qx, qy, nx, ny = np.take_along_axis(both, i[None, ..., None], axis=-1)[..., 0]
    return _PullContact(delta, qx, qy, nx, ny, np.where(i < n_side, i, i - n_side))


def _pull_resistance(
    c: _PullContact,
    pts: FloatArray,
    first_free: IntArray,
    moment_nm: FloatArray,
    friction: float,
) -> tuple[FloatArray, FloatArray]:
    """Pull (N, one finger) at which the escape contact opens a free fold, and its angle.

    The object is pulled along +x and slides on the face, so the face pushes it with
    ``N (n + mu t)``, t the tangent against the slide: its component against the pull is
    ``N (sin theta + mu cos theta)``, theta the angle of n against the pull
    (sin theta = -n_x, cos theta = n_y). The reaction opens free fold j (joint p_j) with
    the moment ``N arm_j``, ``arm_j = (q - p_j) x (n + mu t)``; the fold gives way at
    ``N arm_j = M(P, phi)``. So the pull it holds is ``M (sin theta + mu cos theta) /
    max_j arm_j`` over the free joints proximal of the contact. If no joint has a positive
    arm the pull closes the finger (an interlock): inf. If ``sin theta + mu cos theta <= 0``
    or nothing is touched: 0. ``first_free`` (...) is the pts index of the proximal free
    fold, ``moment_nm`` (...) the free folds' moment M(P, phi) (eq 8 less eq 18).
    """
    fac = -c.nx + friction * c.ny
    fx, fy = c.nx - friction * c.ny, c.ny + friction * c.nx
    ax, ay = c.qx[..., None] - pts[..., 0], c.qy[..., None] - pts[..., 1]  # q - p_j
    arm = ax * fy[..., None] - ay * fx[..., None]
    j = np.arange(pts.shape[-2])
    proximal = (j >= first_free[..., None]) & (j <= c.last[..., None])
    arm_max = np.where(proximal, arm, -np.inf).max(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        held = np.where(arm_max > 0.0, np.maximum(moment_nm, 0.0) * fac / arm_max, np.inf)
    touching = np.isfinite(c.delta) & (fac > 0.0)
    out: FloatArray = np.where(touching, held, 0.0)
    theta: FloatArray = np.arctan2(-c.nx, c.ny)
    return out, theta


class _Circle:
    """A cylinder's cross-section: centre (m) and radius (m)."""

    coarse_chunk = FINE_STEPS // COARSE_STRIDE + 1  # every coarse angle at once

    def __init__(self, centre: FloatArray, radius_m: float) -> None:
        self.cx, self.cy = float(centre[0]), float(centre[1])
        self.radius_m = radius_m

    def gap(self, seg: _Segments) -> FloatArray:
        """Clearance (m) of each polyline (segments (..., S)) to the circle."""
        _, ox, oy = seg.nearest(np.asarray(self.cx), np.asarray(self.cy))
        out: FloatArray = np.sqrt((ox * ox + oy * oy).min(axis=-1)) - self.radius_m
        return out

    def contact(self, seg: _Segments) -> tuple[FloatArray, FloatArray, IntArray]:
        """Nearest face point q (K, 2), unit normal n toward the object (K, 2), segment (K,)."""
        _, ox, oy = seg.nearest(np.asarray(self.cx), np.asarray(self.cy))
        dist = np.hypot(ox, oy)
        s = np.argmin(dist, axis=-1)
        r = np.arange(s.size)
        ox, oy, dist = ox[r, s], oy[r, s], dist[r, s]
        q = np.column_stack((self.cx - ox, self.cy - oy))
        return q, np.column_stack((ox / dist, oy / dist)), s

    def pull_contact(self, seg: _Segments, pts: FloatArray) -> _PullContact:
        """The circle moved along +x until it meets each polyline, exactly.

        Its centre meets a side's line offset by R along the side's inner normal m, or
        comes within R of a vertex: ``delta = p_x - c_x - sqrt(R^2 - (p_y - c_y)^2)``.
        A side counts only if m opposes the pull (m_x < 0): otherwise the circle meets
        one of its vertices first.
        """
        r = self.radius_m
        inv_len = np.sqrt(seg.inv_len2)
        mx, my = -seg.dy * inv_len, seg.dx * inv_len
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (self.cy - seg.ay - r * my) / seg.dy
            d_side = seg.ax + r * mx + t * seg.dx - self.cx
            ok = (mx < 0.0) & (t >= 0.0) & (t <= 1.0) & (d_side >= -PULL_TOL_M)
            t = np.where(ok, t, 0.0)
        d_side = np.where(ok, d_side, np.inf)
        side = (d_side, seg.ax + t * seg.dx, seg.ay + t * seg.dy, mx, my)
        dy = pts[..., 1] - self.cy
        root = np.sqrt(np.maximum(r * r - dy * dy, 0.0))
        d_vert = pts[..., 0] - self.cx - root
        d_vert = np.where((np.abs(dy) <= r) & (d_vert >= -PULL_TOL_M), d_vert, np.inf)
        vertex = (d_vert, pts[..., 0], pts[..., 1], -root / r, -dy / r)
        return _first_hit(side, vertex)

    def contact_length(self, seg: _Segments, tolerance_m: float) -> FloatArray:
        """Face length (m) within the tolerance of the circle, exactly, per polyline.

        On a segment, |p(t) - c|^2 = A t^2 + B t + C is a convex quadratic, so the part
        within R + tol is one interval of t, and the part closer than R - tol is another
        inside it. The length is |d| times the difference of their overlaps with [0, 1].
        """
        rx, ry = seg.ax - self.cx, seg.ay - self.cy
        a = 1.0 / seg.inv_len2
        b = 2.0 * (rx * seg.dx + ry * seg.dy)
        c = rx * rx + ry * ry

        def within(radius: float) -> FloatArray:
            disc = b * b - 4.0 * a * (c - radius * radius)
            root = np.sqrt(np.maximum(disc, 0.0))
            lo = np.clip((-b - root) / (2.0 * a), 0.0, 1.0)
            hi = np.clip((-b + root) / (2.0 * a), 0.0, 1.0)
            out: FloatArray = np.where(disc > 0.0, hi - lo, 0.0)
            return out

        inner = within(self.radius_m - tolerance_m) if self.radius_m > tolerance_m else 0.0
        out: FloatArray = (np.sqrt(a) * (within(self.radius_m + tolerance_m) - inner)).sum(-1)
        return out


class _Polygon:
    """A closed contour (m), resampled for the touch test."""

    coarse_chunk = CONTOUR_COARSE_CHUNK

    def __init__(self, points: FloatArray) -> None:
        d = np.roll(points, -1, axis=0) - points
        len2 = np.einsum("ij,ij->i", d, d)
        if not np.all(len2 > 0.0):
            raise ValueError("contour_m repeats a point: neighbouring points must differ")
        self.points = points
        self.edges = _Segments(points[:, 0], points[:, 1], d[:, 0], d[:, 1], 1.0 / len2)
        # The force of a face on the object points into it: minus the outward normal,
        # which is (d_y, -d_x) / |d| on a counter-clockwise outline.
        area2 = float(
            np.sum(
                points[:, 0] * np.roll(points[:, 1], -1) - np.roll(points[:, 0], -1) * points[:, 1]
            )
        )
        sign = 1.0 if area2 > 0.0 else -1.0
        inv = 1.0 / np.sqrt(len2)
        self.inward_x, self.inward_y = -sign * d[:, 1] * inv, sign * d[:, 0] * inv
        n_sub = np.maximum(np.ceil(np.sqrt(len2) / CONTOUR_SPACING_M), 1).astype(int)
        t = np.concatenate([np.arange(n) / n for n in n_sub])
        edge = np.repeat(np.arange(points.shape[0]), n_sub)
        samples = points[edge] + t[:, None] * d[edge]
        self.sx, self.sy = samples[:, 0], samples[:, 1]  # (C,)

    def _signed(self, seg: _Segments) -> tuple[FloatArray, IntArray, FloatArray]:
        """Signed distance of every sample to its nearest segment (..., C), that segment,
        and the clipped parameter of its nearest point.

        Positive on the face's inner side (+y of a segment along +x). A sample whose
        nearest point is a segment's end keeps its unsigned distance, so that points past
        the tip are never taken for points behind the face. One segment at a time, the
        first of equal distances winning as in argmin: (..., C) arrays stay in the cache
        where (..., C, S) ones did not (the same values; measured 1.3x faster on an idle
        machine, 4x with the cache shared by other jobs).
        """

        def to(i: int) -> tuple[FloatArray, FloatArray, FloatArray]:
            one = seg.segment(i)
            t, ox, oy = one.nearest(self.sx, self.sy)
            dist = np.hypot(ox, oy)
            cross = one.dx * (self.sy - one.ay) - one.dy * (self.sx - one.ax)
            behind = (t > 0.0) & (t < 1.0) & (cross < 0.0)
            return dist, np.where(behind, -dist, dist), np.clip(t, 0.0, 1.0)

        best, signed, t_best = to(0)
        index = np.zeros(best.shape, dtype=np.intp)
        for i in range(1, seg.ax.shape[-1]):
            dist, here, t_here = to(i)
            closer = dist < best
            best = np.where(closer, dist, best)
            signed = np.where(closer, here, signed)
            t_best = np.where(closer, t_here, t_best)
            index = np.where(closer, i, index)
        return signed, index, t_best

    def gap(self, seg: _Segments) -> FloatArray:
        signed, _, _ = self._signed(seg)
        out: FloatArray = signed.min(axis=-1)
        return out

    def contact(self, seg: _Segments) -> tuple[FloatArray, FloatArray, IntArray]:
        """Touching face point (K, 2), the inner normal of its segment (K, 2), the segment."""
        signed, seg_of, t_of = self._signed(seg)
        c = np.argmin(signed, axis=-1)
        r = np.arange(c.size)
        s, t = seg_of[r, c], t_of[r, c]
        dx, dy = seg.dx[r, s], seg.dy[r, s]
        q = np.column_stack((seg.ax[r, s] + t * dx, seg.ay[r, s] + t * dy))
        norm = np.sqrt(seg.inv_len2[s])
        return q, np.column_stack((-dy * norm, dx * norm)), s

    def pull_contact(self, seg: _Segments, pts: FloatArray) -> _PullContact:
        """The outline moved along +x until it meets each polyline, exactly.

        Two polylines under translation first touch vertex to edge: a contour point runs
        onto a face side whose inner normal opposes the pull (normal: the side's), or a
        face vertex (a fold joint or the tip) runs onto a contour edge whose inward normal
        opposes it (normal: the edge's, into the object). Contour points above the face's
        highest reach cannot touch and are left out.
        """
        reach = float(pts[..., 1].max()) + PULL_TOL_M
        keep = self.points[:, 1] <= reach
        vx, vy = self.points[keep, 0], self.points[keep, 1]  # (C,)
        inv_len = np.sqrt(seg.inv_len2)
        mx, my = -seg.dy * inv_len, seg.dx * inv_len  # (..., S)
        # One side, then one face vertex, at a time: cache-sized arrays, as in _signed.
        sides = []
        for i in range(seg.ax.shape[-1]):
            one = seg.segment(i)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (vy - one.ay) / one.dy  # (..., C)
                d = one.ax + t * one.dx - vx
                ok = (mx[..., i, None] < 0.0) & (t >= 0.0) & (t <= 1.0) & (d >= -PULL_TOL_M)
            sides.append(_first_smallest(np.where(ok, d, np.inf)))  # the first point to reach it
        c = np.stack([i for i, _ in sides], axis=-1)  # (..., S)
        d_side = np.stack([d for _, d in sides], axis=-1)
        hit = np.isfinite(d_side)
        qx = np.where(hit, vx[c] + np.where(hit, d_side, 0.0), 0.0)
        side = (d_side, qx, vy[c], mx, my)
        e = self.edges
        vertices = []
        for v in range(pts.shape[-2]):
            px, py = pts[..., v, 0, None], pts[..., v, 1, None]  # (..., 1)
            with np.errstate(divide="ignore", invalid="ignore"):
                u = (py - e.ay) / e.dy  # (..., E)
                dv = px - (e.ax + u * e.dx)
                ok_v = (self.inward_x < 0.0) & (u >= 0.0) & (u <= 1.0) & (dv >= -PULL_TOL_M)
            vertices.append(_first_smallest(np.where(ok_v, dv, np.inf)))
        k = np.stack([i for i, _ in vertices], axis=-1)  # (..., V)
        d_vert = np.stack([d for _, d in vertices], axis=-1)
        vertex = (d_vert, pts[..., 0], pts[..., 1], self.inward_x[k], self.inward_y[k])
        return _first_hit(side, vertex)

    def contact_length(self, seg: _Segments, tolerance_m: float) -> FloatArray:
        """Face length (m) within the tolerance of the outline, sampled every FACE_SAMPLE_M."""
        lengths = 1.0 / np.sqrt(seg.inv_len2)
        n_s = np.maximum(np.ceil(lengths / FACE_SAMPLE_M), 1).astype(int)
        t = np.concatenate([(np.arange(n) + 0.5) / n for n in n_s])
        s = np.repeat(np.arange(lengths.size), n_s)
        fx = (seg.ax[..., s] + t * seg.dx[..., s])[..., None]
        fy = (seg.ay[..., s] + t * seg.dy[..., s])[..., None]
        d2 = np.full(fx.shape[:-1], np.inf)
        for start in range(0, self.points.shape[0], EDGE_BLOCK):  # cache-sized, as _signed
            _, ox, oy = self.edges.part(slice(start, start + EDGE_BLOCK)).nearest(fx, fy)
            d2 = np.minimum(d2, (ox * ox + oy * oy).min(axis=-1))
        near = d2 <= tolerance_m * tolerance_m
        out: FloatArray = (near * np.repeat(lengths / n_s, n_s)).sum(axis=-1)
        return out


_Outline = _Circle | _Polygon
