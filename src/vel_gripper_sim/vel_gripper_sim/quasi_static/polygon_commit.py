"""A converged load step's commit for the polygon contact, compiled: every slot's stick
force and material points, and the stick state's hand-over across a hinge
(:func:`commit_slots`). Called from Python only, so it may live apart from
:mod:`.kernel_polygon` (numba's cache tracks a compiled function's own file: nothing
here calls that file's code). Each body's frame is computed once a commit: a frame
with its cos and sin for each of the 1,140 slots' two bodies had made a commit 260 us,
12 us now (measured, the knife's hold; the same stored numbers, bit for bit).
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np


@numba.njit(cache=True)
def body_frames(poses: Any, pose: Any) -> Any:
    """Every body's frame by code (origin x, y, cos and sin of its angle): the finger
    segments' poses, the mounts and palm the world, the object ``pose``."""
    n = poses.shape[1]
    out = np.zeros((2 * n + 4, 4))
    for code in range(2 * n + 4):
        if code < 2 * n:
            seg = poses[code // n, code % n]
            ox, oy, th = seg[0], seg[1], seg[2]
        elif code == 2 * n + 3:
            ox, oy, th = pose[0], pose[1], pose[2]
        else:
            ox, oy, th = 0.0, 0.0, 0.0
        out[code, 0], out[code, 1], out[code, 2], out[code, 3] = ox, oy, math.cos(th), math.sin(th)
    return out


@numba.njit(cache=True)
def _local(frames: Any, code: int, px: float, py: float, out: Any) -> None:
    """World point (px, py) in body ``code``'s frame into ``out`` (2,)."""
    c, s = frames[code, 2], frames[code, 3]
    dx, dy = px - frames[code, 0], py - frames[code, 1]
    out[0], out[1] = c * dx + s * dy, -s * dx + c * dy


def to_body(code: int, poses: Any, pose: Any, px: float, py: float) -> tuple[float, float]:
    """A world point in body ``code``'s frame (the tests' commit of a state)."""
    out = np.empty(2)
    _local(body_frames(poses, np.asarray(pose, dtype=float)), code, px, py, out)
    return float(out[0]), float(out[1])


@numba.njit(cache=True)
def commit_slots(
    poses: Any, pose: Any, ev: Any, slots: Any, neighbours: Any, inset: float, mem: Any
) -> None:
    """Store a converged state's (``ev``: normal, vertex, touching, normal force,
    friction force and sliding of every slot, from the kernel's ``evaluate``) stick
    forces, a sliding one ``inset`` inside the cone, and every slot's vertex in a's and
    b's frames in ``mem``; an idle slot next to a touching one (``neighbours``: the same
    object vertex on the neighbouring segments) inherits its stick state, the stronger
    first."""
    force, a_local, b_local, donor = mem
    normal, point, touching, lam, ft, sliding = ev
    frames = body_frames(poses, pose)
    for i in range(len(slots)):
        f = ft[i] * (1.0 - inset) if sliding[i] else ft[i]
        f = f if touching[i] else 0.0
        force[i, 0], force[i, 1] = -f * normal[i, 1], f * normal[i, 0]
        _local(frames, slots[i, 0], point[i, 0], point[i, 1], a_local[i])
        _local(frames, slots[i, 1], point[i, 0], point[i, 1], b_local[i])
    donor[:] = -1
    touch = np.flatnonzero(touching)
    for a in touch[np.argsort(-lam[touch], kind="mergesort")]:  # the stronger first
        for idle in neighbours[a]:
            if idle < 0 or touching[idle] or donor[idle] >= 0:
                continue
            donor[idle] = a
            force[idle] = force[a]
            b_local[idle] = b_local[a]
            _local(frames, slots[idle, 0], point[a, 0], point[a, 1], a_local[idle])
