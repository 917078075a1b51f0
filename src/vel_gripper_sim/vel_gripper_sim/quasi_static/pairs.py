"""The contact pairs of a polygon object and of the two fingers with each other, as a
slot table both the compiled evaluation (:mod:`.kernel_polygon`) and its numpy oracle
(:mod:`.polygon`) read.

A slot is one vertex of one body against the convex outline of another (pymunk's
polygon contacts, vertex against closest feature: an edge pressed on an edge carries
two slots, one at each end of the overlap, as pymunk's two contact points). Bodies are
coded as integers: the finger segments ``0 .. 2 n - 1`` (finger ``code // n``), the two
mounts ``2 n``, ``2 n + 1``, the palm ``2 n + 2``, the object ``2 n + 3``. Every slot
has a body ``a`` the force acts on as ``+f`` and a body ``b`` it acts on as ``-f``, the
normal pointing from ``b`` to ``a``; the vertex is ``a``'s or ``b``'s, the outline the
other's (its edge's normal turns with it). The object's convex parts are the world's
(:meth:`HeldObject._add_object`: pymunk's box, or :func:`outlines.convex_parts`), read
back from pymunk so both fidelities see one outline.
"""

from __future__ import annotations

import numpy as np
import pymunk
from numpy.typing import NDArray

from vel_gripper_sim import outlines
from vel_gripper_sim.chain import FINGER_FRICTION
from vel_gripper_sim.objects import BOX_SHAPES, ObjectSpec
from vel_gripper_sim.quasi_static.geometry import HandGeometry

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Slot table columns: a, b, whether the vertex is a's (1) or b's (0), the vertex's body
#: and index (a box corner 0-3, or part x MAX vertices + vertex), the outline's body and
#: index (the object's part; 0 for a box, the palm's capsule), the friction kind.
A, B, VERTEX_ON_A, VERTEX_BODY, VERTEX_INDEX, OUTLINE_BODY, OUTLINE_INDEX, KIND = range(8)
#: Friction kinds: the object's on a finger or mount, none (the palm), finger on finger.
KIND_OBJECT, KIND_NONE, KIND_FINGERS = 0, 1, 2


def object_parts(spec: ObjectSpec) -> tuple[FloatArray, IntArray]:
    """The object's convex parts in its body frame, as pymunk builds them (padded
    vertices (P, V, 2), and each part's vertex count (P,)), in pymunk's vertex order."""
    body = pymunk.Body()
    if spec.shape in BOX_SHAPES:
        shapes = [pymunk.Poly.create_box(body, spec.extent_m)]
    else:
        shapes = [pymunk.Poly(body, part) for part in outlines.convex_parts(spec.vertices_m)]
    verts = [[(float(v.x), float(v.y)) for v in s.get_vertices()] for s in shapes]
    size = max(len(v) for v in verts)
    parts = np.zeros((len(verts), size, 2))
    for i, v in enumerate(verts):
        parts[i, : len(v)] = v
        parts[i, len(v) :] = v[-1]  # padding: never an outline edge, never a vertex slot
    return parts, np.array([len(v) for v in verts], dtype=np.int64)


def slot_table(n: int, counts: IntArray, size: int, fingers: bool) -> IntArray:
    """Every slot (rows of the columns above): each object vertex against each finger
    box and mount and the palm, each box corner against each object part, and (with
    ``fingers``) each box corner of one finger against each box of the other."""
    obj, palm = 2 * n + 3, 2 * n + 2
    rows: list[tuple[int, ...]] = []
    for box in range(2 * n + 2):
        for p, count in enumerate(counts):
            for s in range(int(count)):
                rows.append((box, obj, 0, obj, p * size + s, box, 0, KIND_OBJECT))
            for k in range(4):
                rows.append((box, obj, 1, box, k, obj, p, KIND_OBJECT))
    for p, count in enumerate(counts):
        for s in range(int(count)):
            rows.append((palm, obj, 0, obj, p * size + s, palm, 0, KIND_NONE))
    if fingers:
        for f in range(2):
            mine = [*range(f * n, (f + 1) * n), 2 * n + f]
            theirs = [*range((1 - f) * n, (2 - f) * n), 2 * n + 1 - f]
            for box in mine:
                for other in theirs:
                    if box >= 2 * n and other >= 2 * n:
                        continue  # two static mounts
                    for k in range(4):
                        rows.append((box, other, 1, box, k, other, 0, KIND_FINGERS))
    return np.array(rows, dtype=np.int64)


def friction_table(mu_object: float) -> FloatArray:
    """Friction coefficient per kind: the object's (its friction x the fingers', as
    pymunk combines them and as ``ObjectSpec.friction`` states it), the palm's 0, and
    the fingers' on each other, FINGER_FRICTION x FINGER_FRICTION (1.0)."""
    return np.array([mu_object, 0.0, FINGER_FRICTION * FINGER_FRICTION])


def kernel_shapes(
    hand: HandGeometry,
    parts: FloatArray,
    counts: IntArray,
    palm: tuple[FloatArray, FloatArray, float],
    mu_object: float,
) -> tuple[FloatArray, FloatArray, FloatArray, IntArray, FloatArray, FloatArray]:
    """The polygon evaluation's ``shapes`` input: the finger boxes' body-frame corners
    (2 n, 4, 2), the mounts' world corners, the object's parts and vertex counts, the
    palm (ax, ay, bx, by, radius) and the friction per slot kind."""
    n = hand.fingers[0].n
    a, b, r = palm
    return (
        np.ascontiguousarray(hand.corner_local.reshape(2 * n, 4, 2)),
        np.ascontiguousarray(hand.mounts),
        np.ascontiguousarray(parts),
        counts.astype(np.int64),
        np.array([a[0], a[1], b[0], b[1], r], dtype=float),
        friction_table(mu_object),
    )


def empty_pair_memory(m: int) -> tuple[FloatArray, FloatArray, FloatArray, IntArray]:
    """No friction carried on ``m`` slots: stick forces zero, no donors."""
    return np.zeros((m, 2)), np.zeros((m, 2)), np.zeros((m, 2)), np.full(m, -1, dtype=np.int64)
