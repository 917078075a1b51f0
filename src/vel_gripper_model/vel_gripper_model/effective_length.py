"""Automatic effective length: the lock count and pressure the model expects to grasp best.

:func:`choose_effective_length` takes an object, as a cylinder's diameter or as a contour,
and the gripper's opening and pressure cap. It returns the number of locked folds
(0..n_folds - 1) and the pressure that maximise a stated criterion. It runs no
simulation: two table look-ups, one exact shape per lock count at the touch and
PATH_COARSE + PATH_FINE (48) along its escape path.

**Setting (planar, symmetric).** Each finger works in its own frame, the one of
:meth:`FingerModel.centerline`: the base (palm) is at the origin and the straight finger
runs along +x. The fold joints sit on the inner (contact) face, as in the sim, so the
centerline *is* the contact face. The finger bends toward +y, and the other finger's face
is at ``y = opening``. A cylinder of diameter D sits centred between the fingers, at
``y = opening / 2``. Its centre depth depends on the placement:

- ``"table-top"`` (the default): it rests on a table, with its bottom
  :data:`TABLE_TOP_INSET_M` above the straight fingertips. This is the sim's pull-out
  placement, and the one under which the paper's "the constrained length fails on a
  larger cylinder" holds (``shared/reviews/physics-review.md`` §3.2);
- ``"best-depth"``: centre depths from the palm (:data:`PALM_CLEARANCE_M`) down to the
  table-top depth in :data:`DEPTH_STEP_M` steps, and the best one is kept.

A contour is already placed: its points are in the frame of the finger at ``y = 0``. The
other finger sees the contour mirrored, ``y -> opening - y``. Each finger is evaluated
on its own: the squeeze is the weaker finger's, and the contact length is the two
fingers' mean.

**Reach.** In free bending every free fold turns by the same ``phi(P)`` (eq 10, with
eqs 16-18 solved by the model), and the locked proximal folds stay straight, so
``theta = n_free phi`` (eq 19). As the pressure rises the finger therefore sweeps a
one-parameter family of shapes, ``centerline(phi)``. The *contact angle* ``phi_c`` is the
first phi of that family at which the face touches the object. The finger reaches the
object within the cap if ``phi_c <= phi(P_cap)``. The *contact pressure* is
``P_c = pressure_for_angle(n_free phi_c, locked)``, the inverse of eq 19.

**The squeeze at touch (``squeeze_n``, N per finger).** Past contact the object blocks
the folds at ``phi_c``. The free fold then carries the net moment
``M(P, phi) = P A d - V_tt W'(l(phi)) / k`` (:meth:`FingerModel.fold_moment`: the
blocked moment ``P A d`` of eq 8, less the wall's moment of eq 18 at
``l = 1 + phi / k``, eq 10). With the lock rigid, the locked section passes any moment
to the mount, so the moment balance of the *proximal free fold* gives the normal force
at the contact:

    F = M(P, phi_c) / r,    r = |(q - j) x n|,

with j the proximal free fold's joint, q the contact point, and n the contact normal
(for a circle the radial direction; for a contour the normal of the touching segment).
The proximal free fold has the longest lever of all free folds (``physics-review.md``
§2, the "lever argument").

**Criterion ``hold`` (N): the pull-out force of the grasp.** The object is pulled out
of the hand, along +x. Where a contact's normal n makes the angle theta with the
across-the-finger direction (``sin theta = -n_x``, ``cos theta = n_y``; theta > 0: the
contact is below the object's equator), the face pushes the sliding object with
``N (n + mu t)`` (Coulomb, t the tangent against the slide), whose component against
the pull is ``N (sin theta + mu cos theta)`` (the review's ``2 N (sin theta + mu cos
theta)`` per grasp, §3.2). A wedge (theta > 0) raises N as it is pulled, until a free
fold gives way: the reaction opens fold j with the moment ``N arm_j``,

    arm_j = (q - p_j) x (n + mu t) = a (cos theta - mu sin theta) + b (sin theta + mu cos theta),

(a, b) = q - p_j, so the most the contact holds is

    T = M(P, phi) (sin theta + mu cos theta) / max_j arm_j

over the free joints p_j proximal of the contact (all free folds carry the same
``M(P, phi)`` in free bending, so the longest friction-aware arm gives way first). This
is the squeeze with friction in the moment and the wedge in the pull: for theta = 0 it
is ``mu M / (a + mu b)``, a little under mu times the squeeze. If every arm is <= 0 the
pull closes the finger instead (beyond the friction cone, ``tan theta > 1 / mu``, on the
joints' line): an interlock, T = inf.

The hold is not the touch alone: to leave, the object must push the fingers open. The
model follows that *escape path* through its own free-bending family: the free folds
open together from ``phi_c`` to straight (``phi = s phi_c``, s from 1 to 0); at each
step the object is moved along +x until it meets the face again (exactly, for a circle
and for a contour's vertices and edges), and T is evaluated there with ``M(P, phi)``,
which grows as the folds open (eqs 8, 18). The object escapes at the path's peak, so

    hold = 2 max(T_touch, max_s T(s))        (two fingers; a contour: the weaker one's)

with T_touch the contact at ``phi_c`` itself. So a lock count that must bend far to reach
(small ``squeeze_n``, the contact curled under the object) can still hold hardest: the
object has to open a short, stiff free section that its wedge loads through short arms.
T is affine in P with a positive slope at every step, so for a given lock the cap
maximises it, and the choice is the lock count. A lock count that does not reach scores
0. ``friction`` is mu, the finger-object Coulomb coefficient (default
:data:`DEFAULT_FRICTION`, the sim's; not measured on a printed finger).

**Criterion ``contact_length`` (m): conformity.** The length of inner face lying within
``tolerance_m`` of the outline when the finger lands on the object, i.e. in the shape
``centerline(phi_c)``. This is the "proximity" measure of ``physics-review.md`` §5. A
rigid-link finger adds no wrap by pressing harder, so the measure does not change with
P above ``P_c``. The pressure ties are broken by ``hold``, which gives the cap. The
straight section counts where it lies within the tolerance: keep ``tolerance_m`` below
the start clearance ``(opening - width) / 2`` so that resting flush is not counted.

**Placement error.** The object does not sit exactly where the request places it: a
gripper lowered on to a table meets it to about a millimetre. A lock count whose free
section only just reaches is then a bet: on a 20 mm cylinder at a D + 1 mm opening,
8 locked reaches at the table-top placement (hold 65 N, the best) and misses 1 mm
higher, and the sim agrees (pull-out 52 N there, 0 N 1 mm higher,
``benchmarks/results/sim_auto.json``). So every lock count is evaluated with the object
moved by ``-placement_error_m``, 0 and ``+placement_error_m`` along x, and rated by its
worst placement (per criterion; a placement it misses scores 0), and each candidate
reported (its pressures, hold and contact length) is that worst placement's;
``placement_error_m = 0`` rates the nominal placement alone. A move toward the palm
stops at :data:`PALM_CLEARANCE_M`.

**Assumptions and limits.** The object is rigid; Coulomb friction acts only in
``hold``'s pull (the squeeze is frictionless). The lock is rigid: it holds the locked
folds straight against the contact reaction (the tendon physics behind that is the sim's
decision, issue 11 item 1). Shapes are free bending up to the first touch (no wrap after
it: the folds distal of the contact do not curl further), and the escape path keeps
every free fold at one angle (it does not let the weakest fold open alone). One contact
per finger at a time. The finger's thickness and its tip face are not modelled (only the
inner face), so a hook of an object's corner in the notch of a fold past the first touch
(what makes tip mode hold a box in the sim) is not seen. For a contour, touching is
detected on the contour resampled every :data:`CONTOUR_SPACING_M`.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .bending import FingerModel
from .geometry import PAPER_TIP_FREE_FOLDS

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

HOLD: Final = "hold"
CONTACT_LENGTH: Final = "contact_length"
CRITERIA: Final = (HOLD, CONTACT_LENGTH)
#: The unit of each criterion's value.
CRITERION_UNITS: Final = {HOLD: "N", CONTACT_LENGTH: "m"}
TABLE_TOP: Final = "table-top"
BEST_DEPTH: Final = "best-depth"
PLACEMENTS: Final = (TABLE_TOP, BEST_DEPTH)

#: Table-top placement: the object's bottom sits this far above the straight fingertips
#: (the sim's ``scenes.PULL_TIP_INSET_M``, the fingertips' clearance over the table).
TABLE_TOP_INSET_M: Final = 5e-3
#: Least gap between the palm and the top of the object (the sim's ``OBJECT_CLEARANCE_M``).
PALM_CLEARANCE_M: Final = 2e-3
#: How far (m) along the finger the object may sit from where the request places it;
#: a choice is rated at its worst placement within it (module doc, **Placement error**).
#: A placeholder assumption (a gripper lowered on to a table meets the object to about a
#: millimetre), not a measured figure.
PLACEMENT_ERROR_M: Final = 1e-3
#: Step of the centre depths tried by the ``best-depth`` placement (the review's sweep).
DEPTH_STEP_M: Final = 5e-3
#: Default contact tolerance: below the sim's 0.5 mm start clearance, so that a straight
#: finger resting at its clearance is not counted as contact (physics-review.md §5).
CONTACT_TOLERANCE_M: Final = 0.25e-3
#: A contour is resampled to this spacing for the touch test (the error of phi_c is
#: about this much tip travel).
CONTOUR_SPACING_M: Final = 0.5e-3
#: The contact face is sampled this finely for a contour's contact length (a circle's is
#: exact).
FACE_SAMPLE_M: Final = 0.25e-3
#: A contour's edges are measured against the face samples this many at a time (the
#: arrays then fit the cache).
EDGE_BLOCK: Final = 16
#: Fold angles tabulated per lock count, over 0..phi(domain top). Linear interpolation
#: of the gap on this grid (step about 1.5 mrad) puts phi_c within ~1e-6 rad.
FINE_STEPS: Final = 1024
#: The coarse scan takes every COARSE_STRIDE-th fine angle. The fine angles are then
#: evaluated only within the bracket, which costs 2 x 64 shapes per lock count, not 1024.
COARSE_STRIDE: Final = 16
#: A contour's coarse scan takes this many angles at a time, so that a lock count stops
#: at its first touch (most touch within the first few). A circle's gap is cheap enough
#: to take them all at once.
CONTOUR_COARSE_CHUNK: Final = 8
#: Coulomb friction between the finger and the object that ``hold`` assumes by default:
#: the sim's (finger 1.0 x object 0.8). Not measured on a printed finger.
DEFAULT_FRICTION: Final = 0.8
#: Largest friction coefficient accepted (rubber on rubber is about 1-2).
MAX_FRICTION: Final = 2.0
#: The escape path (``hold``): the free folds open from phi_c to straight, phi = s phi_c
#: with s from 1 to 0. PATH_COARSE steps of s, then PATH_FINE steps across the coarse
#: peak's two neighbouring intervals: the peak is placed to 2 / (PATH_COARSE PATH_FINE).
PATH_COARSE: Final = 32
PATH_FINE: Final = 16
#: A pull contact up to this far (m) behind the start still counts: phi_c is interpolated,
#: so the touching shape may sit a hair inside the outline.
PULL_TOL_M: Final = 1e-6


@dataclass(frozen=True)
class Candidate:
    """One lock count: whether it reaches the object within the cap, and its criteria.

    ``contact_angle_rad`` is phi_c, the fold angle at first touch, and
    ``contact_pressure_pa`` is the free-bending pressure that reaches it. ``lever_m`` is
    the moment arm of the touch's normal force about the proximal free fold and
    ``squeeze_n`` that fold's normal force at ``pressure_pa`` (one finger). ``hold_n`` is
    the criterion ``hold``: the pull-out force of the two-finger grasp (N) at
    ``pressure_pa``, the pressure that maximises it (the cap, unless a brute-force grid
    says otherwise); ``pull_angle_rad`` is the angle of the contact normal against the
    pull where the escape path peaks (theta of the module docstring).
    ``contact_length_m`` is the face within the tolerance at touch. A lock that does not
    reach gives NaN angles, pressure and lever, and 0 for the forces and the length.
    """

    locked_folds: int
    free_folds: int
    reached: bool
    pressure_pa: float
    contact_angle_rad: float
    contact_pressure_pa: float
    lever_m: float
    hold_n: float
    contact_length_m: float
    squeeze_n: float = 0.0
    pull_angle_rad: float = math.nan


@dataclass(frozen=True)
class Choice:
    """The chosen effective length, and why.

    The command to send is ``locked_folds`` (``free_folds = n_folds - locked_folds``) and
    ``pressure_pa``. ``value`` is the criterion's value, in ``unit`` (N for ``hold``, m for
    ``contact_length``). ``contact_pressure_pa`` is where the model expects the finger to
    touch, which a contact detector can check. ``depth_m`` is the object's centre depth
    below the palm (None for a contour, which carries its own placement). ``candidates``
    holds every lock count 0..n_folds - 1, so full (index 0) and tip can be compared.
    """

    locked_folds: int
    free_folds: int
    pressure_pa: float
    criterion: str
    value: float
    unit: str
    hold_n: float
    contact_length_m: float
    contact_pressure_pa: float
    depth_m: float | None
    why: str
    candidates: tuple[Candidate, ...]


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


# -- the tables ---------------------------------------------------------------------------
class EffectiveLengthTables:
    """What every choice for one model reuses: the face shapes per lock count and angle.

    Built once per model by :func:`tables_for` (0.015-0.1 s measured), then cached. Shapes are
    :meth:`FingerModel.centerline` for a given fold angle rather than a given pressure.
    """

    def __init__(self, model: FingerModel) -> None:
        g = model.geometry
        self.model = model
        self.n_folds = g.n_folds
        self.locks: IntArray = np.arange(g.n_folds)  # 0..n-1: at least one fold bends
        self.free = g.n_folds - self.locks
        lengths = np.full(g.n_folds + 1, g.fold_pitch)
        lengths[0], lengths[-1] = g.base_length, g.tip_length
        self.seg_len = lengths
        self.inv_len2: FloatArray = lengths**-2
        # Joint j (1..n; 0 is the base, which never turns) is free when j > locked.
        joints = np.arange(g.n_folds + 1)
        self.free_mask = (joints[None, :] > self.locks[:, None]).astype(float)
        self.proximal_joint = self.locks + 1  # index into [base, fold_1..n, tip]
        self.blocked_moment_per_pa = g.A * g.d  # eq 8: P A d, per pascal (m^3)
        self.wall_moment_per_rate = g.V_tt / model.kinematic_ratio  # eq 18: V_tt W'(l) / k
        phi_top = float(model.fold_angle(model.domain.max_pressure_pa))
        self.phi_grid: FloatArray = np.linspace(0.0, phi_top, FINE_STEPS + 1)
        grid = np.broadcast_to(self.phi_grid, (self.locks.size, FINE_STEPS + 1))
        self.table = _Segments.of(self.shapes(grid), self.inv_len2)  # (K, FINE_STEPS + 1, S)
        self._phi_cap: dict[float, float] = {}

    def shapes(self, phi: FloatArray, rows: IntArray | None = None) -> FloatArray:
        """Face polylines [base, fold_1..n, tip] (K, ..., V, 2) for fold angles phi (K, ...),
        K the lock counts ``rows`` (default: every one)."""
        mask = self.free_mask if rows is None else self.free_mask[rows]
        turns = phi[..., None] * mask.reshape((mask.shape[0],) + (1,) * (phi.ndim - 1) + (-1,))
        heading = np.cumsum(turns, axis=-1)
        steps = self.seg_len[:, None] * np.stack((np.cos(heading), np.sin(heading)), axis=-1)
        pts = np.cumsum(steps, axis=-2)
        zero = np.zeros((*pts.shape[:-2], 1, 2))
        out: FloatArray = np.concatenate((zero, pts), axis=-2)
        return out

    def phi_at(self, pressure_pa: float) -> float:
        """phi(P) of one free fold (rad), memoised per pressure (a cap repeats)."""
        phi = self._phi_cap.get(pressure_pa)
        if phi is None:
            phi = self._phi_cap[pressure_pa] = float(self.model.fold_angle(pressure_pa))
        return phi

    def first_contact(self, outline: _Outline, phi_cap: float) -> FloatArray:
        """phi_c per lock count (rad), NaN where the face does not touch by phi_cap."""
        phi_c = np.full(self.locks.size, np.nan)
        # Only the coarse angles up to the first one past the cap can matter.
        step = self.phi_grid[1] * COARSE_STRIDE
        n_coarse = min(math.ceil(phi_cap / step) + 1, FINE_STEPS // COARSE_STRIDE) + 1
        coarse = np.arange(n_coarse) * COARSE_STRIDE  # their fine indices
        first = np.full(self.locks.size, -1)  # the first coarse angle that touches
        active = np.arange(self.locks.size)
        # A chunk of angles at a time; a lock count that has touched is done.
        for start in range(0, n_coarse, outline.coarse_chunk):
            cols = coarse[start : start + outline.coarse_chunk]
            hit = outline.gap(self.table.take((active[:, None], cols[None, :]))) <= 0.0
            found = hit.any(axis=1)
            first[active[found]] = start + hit[found].argmax(axis=1)
            active = active[~found]
            if not active.size:
                break
        rows = np.flatnonzero(first > 0)  # 0 would touch while straight: validation refuses
        if not rows.size:
            return phi_c
        idx = ((first[rows] - 1) * COARSE_STRIDE)[:, None] + np.arange(COARSE_STRIDE + 1)
        gap_f = outline.gap(self.table.take((rows[:, None], idx)))
        i = (gap_f <= 0.0).argmax(axis=1)  # >= 1, since the bracket starts clear
        r = np.arange(rows.size)
        g0, g1 = gap_f[r, i - 1], gap_f[r, i]
        p0, p1 = self.phi_grid[idx[r, i - 1]], self.phi_grid[idx[r, i]]
        phi_c[rows] = p0 + (p1 - p0) * g0 / (g0 - g1)  # linear in the last fine step
        phi_c[phi_c > phi_cap] = np.nan
        return phi_c

    def evaluate(
        self, outline: _Outline, phi_cap: float, cap_pa: float, tolerance_m: float, friction: float
    ) -> list[Candidate]:
        """Every lock count's reach and criteria for one outline in one finger's frame."""
        phi_c = self.first_contact(outline, phi_cap)
        reached = np.isfinite(phi_c)
        rows = np.flatnonzero(reached)
        nan = np.full(self.locks.size, np.nan)
        squeeze, hold, length = (np.zeros(self.locks.size) for _ in range(3))
        lever, p_c, theta = nan.copy(), nan.copy(), nan.copy()
        if rows.size:
            pts = self.shapes(np.where(reached, phi_c, 0.0))[rows]
            seg = _Segments.of(pts, self.inv_len2)
            q, n, s = outline.contact(seg)
            rel = q - pts[np.arange(rows.size), self.proximal_joint[rows]]
            lever[rows] = np.abs(rel[:, 0] * n[:, 1] - rel[:, 1] * n[:, 0])
            # FingerModel.fold_moment (eqs 8, 18) and pressure_for_angle (eqs 10, 16-19)
            # share W'(l) at l = 1 + phi_c / k: one evaluation gives both, without their
            # per-call validation (phi_c is in the domain by construction).
            rate = self.model.energy.rate(1.0 + phi_c[rows] / self.model.kinematic_ratio)
            moment = self._moment(cap_pa, rate)
            squeeze[rows] = np.maximum(moment, 0.0) / lever[rows]
            p_c[rows] = rate / self.model.load_per_pa
            length[rows] = outline.contact_length(seg, tolerance_m)
            touch = _PullContact(np.zeros(rows.size), q[:, 0], q[:, 1], n[:, 0], n[:, 1], s)
            held, angle = _pull_resistance(touch, pts, self.proximal_joint[rows], moment, friction)
            path, path_angle = self.escape(outline, rows, phi_c[rows], cap_pa, friction)
            first = 2.0 * held >= path
            hold[rows] = np.where(first, 2.0 * held, path)
            theta[rows] = np.where(first, angle, path_angle)
        cols = zip(
            self.locks.tolist(), self.free.tolist(), reached.tolist(), [cap_pa] * reached.size,
            phi_c.tolist(), p_c.tolist(), lever.tolist(), hold.tolist(), length.tolist(),
            squeeze.tolist(), theta.tolist(), strict=True,
        )  # fmt: skip
        return [Candidate(*c) for c in cols]

    def _moment(self, pressure_pa: float | FloatArray, rate: FloatArray) -> FloatArray:
        """M(P, phi) = P A d - V_tt W'(l) / k (eqs 8, 18), from W'(l) at l = 1 + phi / k."""
        out: FloatArray = (
            pressure_pa * self.blocked_moment_per_pa - self.wall_moment_per_rate * rate
        )
        return out

    def escape(
        self, outline: _Outline, rows: IntArray, phi_c: FloatArray, cap_pa: float, friction: float
    ) -> tuple[FloatArray, FloatArray]:
        """The escape path of the lock counts ``rows``: its peak pull (N, two fingers), theta.

        The free folds open from phi_c to straight, phi = s phi_c, in PATH_COARSE steps of
        s, then PATH_FINE steps across the coarse peak's neighbouring intervals.
        """
        coarse = np.linspace(1.0, 0.0, PATH_COARSE + 1)[:-1]
        pull, theta = self._path(outline, rows, phi_c[:, None] * coarse, cap_pa, friction)
        top = np.argmax(pull, axis=1)
        hi = coarse[np.maximum(top - 1, 0)]
        lo = coarse[np.minimum(top + 1, PATH_COARSE - 1)]
        fine = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, PATH_FINE + 1)
        pull_f, theta_f = self._path(outline, rows, phi_c[:, None] * fine, cap_pa, friction)
        both = np.concatenate((pull, pull_f), axis=1)
        best = np.argmax(both, axis=1)
        r = np.arange(rows.size)
        return 2.0 * both[r, best], np.concatenate((theta, theta_f), axis=1)[r, best]

    def _path(
        self, outline: _Outline, rows: IntArray, phi: FloatArray, cap_pa: float, friction: float
    ) -> tuple[FloatArray, FloatArray]:
        """One finger's pull resistance (N) and theta at fold angles phi (R, S) of ``rows``."""
        pts = self.shapes(phi, rows)
        contact = outline.pull_contact(_Segments.of(pts, self.inv_len2), pts)
        rate = self.model.energy.rate(1.0 + phi / self.model.kinematic_ratio)
        first_free = np.broadcast_to(self.proximal_joint[rows][:, None], phi.shape)
        return _pull_resistance(contact, pts, first_free, self._moment(cap_pa, rate), friction)


_TABLES: weakref.WeakKeyDictionary[FingerModel, EffectiveLengthTables] = weakref.WeakKeyDictionary()


def tables_for(model: FingerModel) -> EffectiveLengthTables:
    """The cached tables of ``model``; call it at start-up so the first choice is fast."""
    tables = _TABLES.get(model)
    if tables is None:
        tables = _TABLES[model] = EffectiveLengthTables(model)
    return tables


# -- validation ---------------------------------------------------------------------------
def _number(name: str, value: float, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise ValueError(f"{name} = {value!r} must be a number ({unit})")
    return float(value)


def _finite_positive(name: str, value: float, unit: str) -> float:
    if not math.isfinite(v := _number(name, value, unit)) or v <= 0.0:
        raise ValueError(f"{name} = {value!r} {unit} must be finite and > 0")
    return v


def _friction(value: float) -> float:
    v = _number("friction", value, "Coulomb coefficient")
    if not (math.isfinite(v) and 0.0 <= v <= MAX_FRICTION):
        raise ValueError(f"friction = {value!r} must be finite and in [0, {MAX_FRICTION:g}]")
    return v


def check_placement_error(value: float) -> float:
    """``value`` as a placement error (m), or ValueError naming it and the limits."""
    v = _number("placement_error_m", value, "m")
    if not (math.isfinite(v) and 0.0 <= v < TABLE_TOP_INSET_M):
        raise ValueError(
            f"placement_error_m = {value!r} m must be finite and in [0, {TABLE_TOP_INSET_M:g}) "
            "(below the table-top inset, the fingertips' clearance over the table)"
        )
    return v


def _contour(contour_m: ArrayLike, opening_m: float) -> FloatArray:
    pts = np.asarray(contour_m, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 3:
        raise ValueError(
            f"contour_m has shape {pts.shape}: it needs at least 3 points (x, y) in m, "
            "shape (n, 2) with n >= 3"
        )
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"contour_m has a non-finite point {pts[~np.isfinite(pts).all(1)][0]}")
    bad_x = pts[:, 0] <= 0.0
    if bad_x.any():
        raise ValueError(
            f"contour point {tuple(pts[bad_x][0])} m is at or above the palm: x must be > 0 "
            "(x runs from the finger base along the straight finger)"
        )
    bad_y = (pts[:, 1] <= 0.0) | (pts[:, 1] >= opening_m)
    if bad_y.any():
        raise ValueError(
            f"contour point {tuple(pts[bad_y][0])} m does not fit between the open fingers: "
            f"y must be in (0, opening_m = {opening_m:.6g}) m"
        )
    return pts


# -- the brute-force reference -----------------------------------------------------------
#: Pressure step of the brute-force reference (Pa): the "fine pressure grid".
BRUTE_FORCE_STEP_PA: Final = 500.0
#: Bisections of the touch pressure within its grid step: 500 Pa / 2^30, below 1 uPa.
BRUTE_FORCE_BISECTIONS: Final = 30
#: Uniform steps of the reference's escape path (s from 1 to 0), one solve each.
BRUTE_FORCE_PATH_STEPS: Final = 512


def _refine_touch(
    model: FingerModel,
    outline: _Outline,
    locked: int,
    inv_len2: FloatArray,
    pressures: FloatArray,
    first: int,
) -> tuple[float, FloatArray, _Segments]:
    """Bisect the touch pressure between the last clear grid pressure and the first touching
    one, so that the reference's contact shape is exact, not up to a step too far."""
    lo = float(pressures[first - 1]) if first > 0 else 0.0
    hi = float(pressures[first])
    for _ in range(BRUTE_FORCE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        seg = _Segments.of(model.centerline(mid, locked)[None], inv_len2)
        lo, hi = (mid, hi) if outline.gap(seg)[0] > 0.0 else (lo, mid)
    pts = model.centerline(hi, locked)
    return hi, pts, _Segments.of(pts[None], inv_len2)


def _brute_evaluate(
    model: FingerModel,
    outline: _Outline,
    cap_pa: float,
    tolerance_m: float,
    friction: float,
    step_pa: float,
) -> list[Candidate]:
    """Every lock count x every pressure of a grid, through the model's public maps only.

    At each grid pressure the free shape is :meth:`FingerModel.centerline` (a solve per
    pressure). The first pressure whose shape touches the object brackets the contact
    pressure, which bisection then pins down. The escape path is BRUTE_FORCE_PATH_STEPS
    shapes, each ``centerline`` at the pressure that bends the free folds to s phi_c
    (:meth:`FingerModel.pressure_for_angle`). The criteria are evaluated at every grid
    pressure from the touch up to the cap, with :meth:`FingerModel.fold_moment`. It uses
    the same geometry primitives as the tables, but none of their search.
    """
    g = model.geometry
    lengths = np.full(g.n_folds + 1, g.fold_pitch)
    lengths[0], lengths[-1] = g.base_length, g.tip_length
    inv_len2 = lengths**-2
    pressures = np.append(np.arange(step_pa, cap_pa, step_pa), cap_pa)
    path = np.linspace(1.0, 0.0, BRUTE_FORCE_PATH_STEPS + 1)[:-1]
    out = []
    for k in range(g.n_folds):
        n_free = g.n_folds - k
        shapes = [model.centerline(float(p), k) for p in pressures]
        segs = [_Segments.of(pts[None], inv_len2) for pts in shapes]
        touch = np.array([outline.gap(seg)[0] <= 0.0 for seg in segs])
        if not touch.any():
            nan = math.nan
            out.append(Candidate(k, n_free, False, nan, nan, nan, nan, 0.0, 0.0))
            continue
        i = int(touch.argmax())
        p_c, pts, seg = _refine_touch(model, outline, k, inv_len2, pressures, i)
        phi_c = float(model.fold_angle(p_c))
        q, n, s_c = outline.contact(seg)
        rel = q[0] - pts[k + 1]
        lever = abs(rel[0] * n[0, 1] - rel[1] * n[0, 0])
        reached = pressures[i:]
        moment_c = np.asarray(model.fold_moment(reached, phi_c))
        squeeze = np.maximum(moment_c, 0.0) / lever
        at_touch = _PullContact(np.zeros(1), q[:, 0], q[:, 1], n[:, 0], n[:, 1], s_c)
        held, angle = _pull_resistance(at_touch, pts[None], np.array([k + 1]), moment_c, friction)
        p_path = [float(model.pressure_for_angle(n_free * s * phi_c, k)) for s in path]
        path_pts = np.stack([model.centerline(p, k) for p in p_path])
        phi_path = np.asarray(model.fold_angle(np.array(p_path)))
        contact = outline.pull_contact(_Segments.of(path_pts, inv_len2), path_pts)
        moment = np.asarray(model.fold_moment(reached[:, None], phi_path[None, :]))
        first_free = np.full(path.size, k + 1)
        pull, theta = _pull_resistance(contact, path_pts, first_free, moment, friction)
        # The touch contact is the path's first point (s = 1), the pull contacts the rest.
        pull = np.concatenate((held[:, None], pull), axis=1)
        theta = np.concatenate(
            (np.broadcast_to(angle, held.shape)[:, None], np.broadcast_to(theta, moment.shape)),
            axis=1,
        )
        hold = 2.0 * pull.max(axis=1)
        best = int(np.argmax(hold))
        length = float(outline.contact_length(seg, tolerance_m)[0])
        out.append(
            Candidate(
                k,
                n_free,
                True,
                float(reached[best]),
                phi_c,
                p_c,
                float(lever),
                float(hold[best]),
                length,
                float(squeeze[best]),
                float(theta[best, int(np.argmax(pull[best]))]),
            )
        )
    return out


# -- the choice ---------------------------------------------------------------------------
#: Relative difference below which two lock counts' criteria tie (see _best).
TIE_REL: Final = 1e-6


def _value(c: Candidate, criterion: str) -> float:
    return c.hold_n if criterion == HOLD else c.contact_length_m


def _best(candidates: list[Candidate], criterion: str) -> Candidate:
    """The best criterion; ties by the hold, then by fewer locks (less stepper travel).

    Values within TIE_REL of the best tie: a flat segment tangent to a circle gives the
    same contact length whichever lock it belongs to, up to rounding noise.
    """
    top = max(_value(c, criterion) for c in candidates)
    tied = [c for c in candidates if _value(c, criterion) >= top * (1.0 - TIE_REL)]
    return max(tied, key=lambda c: (c.hold_n, -c.locked_folds))


def _worst(placements: list[list[Candidate]], criterion: str) -> list[Candidate]:
    """Per lock count, the candidate of the placement that rates it lowest (a placement
    it does not reach scores 0, like an unreached candidate)."""
    return [
        min(per_lock, key=lambda c: _value(c, criterion) if c.reached else 0.0)
        for per_lock in zip(*placements, strict=True)
    ]


def _combine(left: list[Candidate], right: list[Candidate]) -> list[Candidate]:
    """Two fingers: the weaker one's hold and squeeze, the mean contact length; both must
    reach. A finger's ``hold_n`` is already for two fingers like it, so the grasp's is the
    weaker finger's: the object escapes past the finger that gives first."""
    out = []
    for a, b in zip(left, right, strict=True):
        if not (a.reached and b.reached):
            out.append(a if not a.reached else b)
            continue
        weak = a if a.hold_n <= b.hold_n else b
        out.append(
            Candidate(
                locked_folds=a.locked_folds,
                free_folds=a.free_folds,
                reached=True,
                pressure_pa=weak.pressure_pa,
                contact_angle_rad=max(a.contact_angle_rad, b.contact_angle_rad),
                contact_pressure_pa=max(a.contact_pressure_pa, b.contact_pressure_pa),
                lever_m=weak.lever_m,
                hold_n=weak.hold_n,
                contact_length_m=(a.contact_length_m + b.contact_length_m) / 2.0,
                squeeze_n=min(a.squeeze_n, b.squeeze_n),
                pull_angle_rad=weak.pull_angle_rad,
            )
        )
    return out


def _why(best: Candidate, candidates: list[Candidate], criterion: str, within: str) -> str:
    scale, unit = (1.0, "N") if criterion == HOLD else (1e3, "mm")
    n = len(candidates)
    name = "hold (pull-out)" if criterion == HOLD else criterion
    head = (
        f"{best.locked_folds} locked ({best.free_folds} free): {name} "
        f"{_value(best, criterion) * scale:.3g} {unit} at {best.pressure_pa / 1e3:.4g} kPa"
    )
    others = [("full", candidates[0])]
    if n > PAPER_TIP_FREE_FOLDS:
        others.append((f"tip ({PAPER_TIP_FREE_FOLDS} free)", candidates[n - PAPER_TIP_FREE_FOLDS]))
    refs = [f"{name} {_value(c, criterion) * scale:.3g} {unit}" for name, c in others if c != best]
    why = head + (f", against {', '.join(refs)}" if refs else "")
    missing = [c.locked_folds for c in candidates if not c.reached]
    if missing:
        span = f"{missing[0]}" if len(missing) == 1 else f"{missing[0]}-{missing[-1]}"
        why += f"; {span} locked do not reach it {within}"
    return why


#: One placement of the object: its outline as each finger sees it.
_Placement = tuple[_Outline, ...]


@dataclass(frozen=True)
class _Problem:
    """A validated request: the scenes to try, each a depth and its placements within the
    placement error (each the outline per finger)."""

    cap_pa: float
    tolerance_m: float
    friction: float
    criterion: str
    scenes: list[tuple[float | None, list[_Placement]]]
    what: str
    opening_m: float
    placement_error_m: float

    def within(self) -> str:
        """Where "reach" is asked: within the cap, at every placement of the error."""
        cap = f"within the cap {self.cap_pa / 1e3:.6g} kPa"
        if self.placement_error_m == 0.0:
            return cap
        return f"{cap} at every placement within +-{self.placement_error_m * 1e3:.3g} mm"


def _problem(
    model: FingerModel,
    opening_m: float,
    max_pressure_pa: float,
    width_m: float | None,
    contour_m: ArrayLike | None,
    criterion: str,
    placement: str,
    tolerance_m: float,
    friction: float,
    placement_error_m: float,
) -> _Problem:
    """Validate a request (choose_effective_length's arguments) into the scenes to try."""
    if criterion not in CRITERIA:
        raise ValueError(f"criterion {criterion!r} must be one of {list(CRITERIA)}")
    if placement not in PLACEMENTS:
        raise ValueError(f"placement {placement!r} must be one of {list(PLACEMENTS)}")
    if (width_m is None) == (contour_m is None):
        raise ValueError("give exactly one of width_m (a cylinder) or contour_m (an outline)")
    opening = _finite_positive("opening_m", opening_m, "m")
    cap = _finite_positive("max_pressure_pa", max_pressure_pa, "Pa")
    tol = _finite_positive("tolerance_m", tolerance_m, "m")
    mu = _friction(friction)
    error = check_placement_error(placement_error_m)
    top = model.domain.max_pressure_pa
    if cap > top:
        raise ValueError(
            f"max_pressure_pa = {cap:.6g} Pa is above the model's domain limit {top:.6g} Pa"
        )
    if contour_m is not None:
        pts = _contour(contour_m, opening)
        # The other finger sees the outline mirrored (reversed to keep its orientation).
        mirrored = (pts * np.array([1.0, -1.0]) + np.array([0.0, opening]))[::-1]
        headroom = float(pts[:, 0].min()) - PALM_CLEARANCE_M
        placements: list[_Placement] = [
            (_Polygon(pts + move), _Polygon(mirrored + move))
            for move in (np.array([dx, 0.0]) for dx in _shifts(error, headroom))
        ]
        return _Problem(
            cap,
            tol,
            mu,
            criterion,
            [(None, placements)],
            f"the contour ({len(pts)} points)",
            opening,
            error,
        )
    assert width_m is not None  # exactly one of the two was given
    width = _finite_positive("width_m", width_m, "m")
    if width >= opening:
        raise ValueError(
            f"width_m = {width:.6g} m does not fit between the open fingers: it must be "
            f"below opening_m = {opening:.6g} m"
        )
    radius = width / 2.0
    length = model.geometry.length
    table_top = length - radius - TABLE_TOP_INSET_M
    highest = radius + PALM_CLEARANCE_M
    if table_top < highest:
        limit = length - TABLE_TOP_INSET_M - PALM_CLEARANCE_M
        raise ValueError(
            f"width_m = {width:.6g} m is too large for a {length:.4g} m finger: resting on "
            f"the table it would reach above the palm (limit {limit:.6g} m)"
        )
    depths = [table_top]
    if placement == BEST_DEPTH:
        depths = np.arange(table_top, highest - 1e-12, -DEPTH_STEP_M).tolist()
    scenes: list[tuple[float | None, list[_Placement]]] = [
        (
            z,
            [
                (_Circle(np.array([z + dx, opening / 2.0]), radius),)
                for dx in _shifts(error, z - highest)
            ],
        )
        for z in depths
    ]
    return _Problem(cap, tol, mu, criterion, scenes, f"width {width:.6g} m", opening, error)


def _shifts(error_m: float, headroom_m: float) -> list[float]:
    """The placements' moves along x (m): toward the palm by error_m but at most the
    headroom left under the palm's clearance, none, and away by error_m."""
    return sorted({-min(error_m, max(headroom_m, 0.0)), 0.0, error_m})


def _decide(
    model: FingerModel, problem: _Problem, evaluate: Callable[[_Outline], list[Candidate]]
) -> Choice:
    """Evaluate every scene (a circle: one finger, by symmetry; a contour: both)."""
    criterion = problem.criterion

    def placed(outlines: _Placement) -> list[Candidate]:
        per_finger = [evaluate(o) for o in outlines]
        return per_finger[0] if len(per_finger) == 1 else _combine(*per_finger)

    scenes = []
    for z, placements in problem.scenes:
        cands = _worst([placed(p) for p in placements], criterion)
        scenes.append((_best(cands, criterion), cands, z))
    best = _best([b for b, _, _ in scenes], criterion)
    _, candidates, depth = next(s for s in scenes if s[0] is best)
    if not best.reached:
        reach = float(np.max(model.centerline(problem.cap_pa, 0)[:, 1]))
        raise ValueError(
            f"{problem.what} at opening_m = {problem.opening_m:.6g} m: no lock count "
            f"0..{len(candidates) - 1} reaches it {problem.within()} "
            f"(the full finger's tip reaches {reach * 1e3:.3g} mm inward)"
        )
    return Choice(
        locked_folds=best.locked_folds,
        free_folds=best.free_folds,
        pressure_pa=best.pressure_pa,
        criterion=criterion,
        value=_value(best, criterion),
        unit=CRITERION_UNITS[criterion],
        hold_n=best.hold_n,
        contact_length_m=best.contact_length_m,
        contact_pressure_pa=best.contact_pressure_pa,
        depth_m=depth,
        why=_why(best, candidates, criterion, problem.within()),
        candidates=tuple(candidates),
    )


class Search(Protocol):
    """How a choice evaluates the lock counts for one outline: :class:`TableSearch` (the
    fast default) or :class:`BruteForceSearch` (the reference)."""

    def evaluator(
        self, model: FingerModel, problem: _Problem
    ) -> Callable[[_Outline], list[Candidate]]: ...


@dataclass(frozen=True)
class TableSearch:
    """The fast search: the cached shape tables of :func:`tables_for`, the touch angle
    bracketed on them, the escape path in PATH_COARSE + PATH_FINE steps."""

    def evaluator(
        self, model: FingerModel, problem: _Problem
    ) -> Callable[[_Outline], list[Candidate]]:
        tables = tables_for(model)
        phi_cap = tables.phi_at(problem.cap_pa)
        return lambda o: tables.evaluate(
            o, phi_cap, problem.cap_pa, problem.tolerance_m, problem.friction
        )


@dataclass(frozen=True)
class BruteForceSearch:
    """The reference: every lock x a pressure grid of ``pressure_step_pa``, one
    :meth:`FingerModel.centerline` per point and per escape-path step, maximised over the
    grid rather than relying on the hold's monotonicity in P. Slow (about 10^4 solves):
    for the benchmark and the tests."""

    pressure_step_pa: float = BRUTE_FORCE_STEP_PA

    def __post_init__(self) -> None:
        _finite_positive("pressure_step_pa", self.pressure_step_pa, "Pa")

    def evaluator(
        self, model: FingerModel, problem: _Problem
    ) -> Callable[[_Outline], list[Candidate]]:
        return lambda o: _brute_evaluate(
            model, o, problem.cap_pa, problem.tolerance_m, problem.friction,
            self.pressure_step_pa,
        )  # fmt: skip


TABLES: Final = TableSearch()


def choose_effective_length(
    model: FingerModel,
    *,
    opening_m: float,
    max_pressure_pa: float,
    width_m: float | None = None,
    contour_m: ArrayLike | None = None,
    criterion: str = HOLD,
    placement: str = TABLE_TOP,
    tolerance_m: float = CONTACT_TOLERANCE_M,
    friction: float = DEFAULT_FRICTION,
    placement_error_m: float = PLACEMENT_ERROR_M,
    search: Search = TABLES,
) -> Choice:
    """The lock count (0..n_folds - 1) and pressure that maximise ``criterion``.

    Give exactly one of ``width_m`` (a cylinder's diameter, placed by ``placement``) or
    ``contour_m`` (outline points (n, 2), in the frame of the finger at y = 0, which
    carries its own placement). The module docstring states the criteria, their
    derivation (paper eqs 8, 10, 16-19) and the assumptions. ``opening_m`` is the gap
    between the straight fingers' faces, and ``max_pressure_pa`` the cap, which must lie
    within the model's domain. ``friction`` is the finger-object Coulomb coefficient of
    ``hold``. Each lock count is rated at its worst placement within
    ``placement_error_m`` of the request's (module doc; 0: the request's alone).
    ``search`` evaluates the lock counts: the tables (default; the first call for a model
    builds them, :func:`tables_for`) or :class:`BruteForceSearch`.

    ValueError names the bad value and its limit: non-finite or non-positive numbers; a
    friction outside [0, MAX_FRICTION]; a placement error outside [0, TABLE_TOP_INSET_M);
    a width not below the opening; a width too large
    for the finger at the placement; a contour that is empty, non-finite, above the palm
    or outside the open fingers; an unknown criterion or placement; an object that no
    lock count reaches within the cap.
    """
    problem = _problem(
        model,
        opening_m,
        max_pressure_pa,
        width_m,
        contour_m,
        criterion,
        placement,
        tolerance_m,
        friction,
        placement_error_m,
    )
    return _decide(model, problem, search.evaluator(model, problem))


def brute_force_choice(
    model: FingerModel, *, pressure_step_pa: float = BRUTE_FORCE_STEP_PA, **request: Any
) -> Choice:
    """:func:`choose_effective_length` with ``search=BruteForceSearch(pressure_step_pa)``:
    the same request, the same criterion and the same validation."""
    return choose_effective_length(model, search=BruteForceSearch(pressure_step_pa), **request)
