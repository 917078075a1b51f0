"""The quasi-static fidelity's step bookkeeping: committing a converged equilibrium as
the next load step's friction reference (with the hand-over of a contact's stick state
across a hinge), the fresh memory, and the finger-finger overlap check. Compiled
(numba): run once a load step, their numpy form cost more than the step's Newton run."""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from vel_gripper_sim.quasi_static.geometry import FloatArray
from vel_gripper_sim.quasi_static.solver import (
    CONE_INSET,
    Contacts,
    Memory,
    Problem,
    Solution,
)


def commit(prob: Problem, sol: Solution, mem: Memory) -> Contacts:
    """Store the converged step's friction forces and contact material points in
    ``mem`` (the next step's stick reference); return the contacts."""
    contacts, geo = sol.contacts, sol.geo  # every candidate's, at sol.q
    _, pose = prob.split(sol.q)
    if len(mem.donor) != len(mem.force):
        mem.donor = np.full(len(mem.force), -1, dtype=np.int64)
    _store(
        geo["poses"],
        np.ascontiguousarray(pose, dtype=float),
        geo["point"],
        contacts.candidate.astype(np.int64),
        contacts.normal,
        contacts.friction_force,
        contacts.sliding,
        contacts.normal_force,
        (mem.force, mem.finger_local, mem.object_local, mem.donor),
        CONE_INSET,
    )
    return contacts


@numba.njit(cache=True)
def _store(
    poses: Any, pose: Any, pts: Any, cand: Any, normal: Any, ft: Any, sliding: Any, lam: Any,
    mem: Any, inset: float,
) -> None:  # fmt: skip
    """:func:`commit` in place on ``mem`` = (force, finger_local, object_local, donor)."""
    force, finger_local, object_local = mem[0], mem[1], mem[2]
    n = poses.shape[1]
    force[:] = 0.0
    for i in range(len(cand)):
        # A sliding contact starts the next step just inside the cone, so whether it
        # still slides is decided by the load, not by round-off at the cone's edge.
        f = (1.0 - inset) * ft[i] if sliding[i] else ft[i]
        force[cand[i], 0], force[cand[i], 1] = -f * normal[i, 1], f * normal[i, 0]
    c0, s0 = math.cos(pose[2]), math.sin(pose[2])
    for a in range(len(pts)):
        finger_local[a] = pts[a]  # mounts and palm: the world frame
        if a < 2 * n:
            finger_local[a] = _to_local(poses[a // n, a % n], pts[a])
        dx, dy = pts[a, 0] - pose[0], pts[a, 1] - pose[1]
        object_local[a, 0], object_local[a, 1] = c0 * dx + s0 * dy, -s0 * dx + c0 * dy
    _hand_over(poses, pts, cand, lam, mem)


@numba.njit(cache=True)
def _to_local(seg: Any, pt: Any) -> Any:
    """World point ``pt`` in the frame of the segment at pose ``seg``."""
    c, s = math.cos(seg[2]), math.sin(seg[2])
    dx, dy = pt[0] - seg[0], pt[1] - seg[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy])


@numba.njit(cache=True)
def _hand_over(poses: Any, pts: Any, cand: Any, lam: Any, mem: Any) -> None:
    """Give each idle finger segment next to a contact that contact's stick state (its
    force and material points, the finger's in the idle segment's frame): when the
    contact passes over the hinge to that segment, it keeps its friction."""
    force, finger_local, object_local, donor = mem
    n = poses.shape[1]
    donor[:] = -1
    active = np.zeros(len(donor), dtype=np.bool_)
    active[cand] = True
    # The stronger contact wins a shared idle one (a stable sort: ties in given order).
    for i in np.argsort(-lam, kind="mergesort"):
        a = cand[i]
        if a >= 2 * n:
            continue
        f, seg = a // n, a % n
        for nb in (seg - 1, seg + 1):
            idle = f * n + nb
            if not 0 <= nb < n or active[idle] or donor[idle] >= 0:
                continue
            donor[idle] = a
            force[idle] = force[a]
            object_local[idle] = object_local[a]
            finger_local[idle] = _to_local(poses[f, nb], pts[a])


def fingers_overlap(prob: Problem, poses: FloatArray) -> bool:
    """Whether a corner of one finger's boxes lies inside a box of the other (the
    fingers touch each other: finger-finger contact is not modelled here)."""
    return bool(_overlap(poses, np.ascontiguousarray(prob.hand.corner_local)))


@numba.njit(cache=True)
def _overlap(poses: Any, corner_local: Any) -> bool:
    """:func:`fingers_overlap` on the segment poses (2, n, 3) and the boxes' body-frame
    corners (2, n, 4, 2)."""
    n = poses.shape[1]
    world = np.empty((2, n, 4, 2))
    for f in range(2):
        for i in range(n):
            c, s = math.cos(poses[f, i, 2]), math.sin(poses[f, i, 2])
            for k in range(4):
                lx, ly = corner_local[f, i, k, 0], corner_local[f, i, k, 1]
                world[f, i, k, 0] = poses[f, i, 0] + c * lx - s * ly
                world[f, i, k, 1] = poses[f, i, 1] + s * lx + c * ly
    if np.max(world[0, :, :, 0]) < np.min(world[1, :, :, 0]):
        return False  # the left finger lies wholly left of the right one
    for mine in range(2):
        other = 1 - mine
        for i in range(n):
            for k in range(4):
                px, py = world[mine, i, k, 0], world[mine, i, k, 1]
                for b in range(n):
                    pos, neg = True, True
                    for e in range(4):
                        ax, ay = world[other, b, e, 0], world[other, b, e, 1]
                        bx, by = world[other, b, (e + 1) % 4, 0], world[other, b, (e + 1) % 4, 1]
                        side = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
                        pos, neg = pos and side > 0.0, neg and side < 0.0
                    if pos or neg:
                        return True
    return False


def empty_memory(prob: Problem) -> Memory:
    """No friction carried: every candidate's stick force zero."""
    m = 2 * prob.fingers[0].n + 2 + (1 if prob.palm is not None else 0)
    return Memory(np.zeros((m, 2)), np.zeros((m, 2)), np.zeros((m, 2)))
