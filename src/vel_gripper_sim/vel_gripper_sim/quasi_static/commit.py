"""The quasi-static fidelity's step bookkeeping: committing a converged equilibrium as
the next load step's friction reference (with the hand-over of a contact's stick state
across a hinge), the fresh memory, and the finger-finger overlap check. numpy only."""

from __future__ import annotations

import numpy as np

from vel_gripper_sim.quasi_static.geometry import FloatArray, cross, perp
from vel_gripper_sim.quasi_static.solver import (
    CONE_INSET,
    Contacts,
    Geometry,
    Memory,
    Problem,
    Solution,
)


def commit(prob: Problem, sol: Solution, mem: Memory) -> Contacts:
    """Store the converged step's friction forces and contact material points in
    ``mem`` (the next step's stick reference); return the contacts."""
    contacts, geo = sol.contacts, sol.geo  # every candidate's, at sol.q
    _, pose = prob.split(sol.q)
    tangent = perp(contacts.normal)
    mem.force[:] = 0.0
    # A sliding contact starts the next step just inside the cone, so whether it
    # still slides is decided by the load, not by round-off at the cone's edge.
    ft = contacts.friction_force
    ft = np.where(contacts.sliding, (1.0 - CONE_INSET) * ft, ft)
    mem.force[contacts.candidate] = ft[:, None] * tangent
    n = prob.fingers[0].n
    pts = geo["point"]
    finger_local = pts.copy()  # mounts and palm: the world frame
    seg = geo["poses"].reshape(-1, 3)  # the 2 n finger segments' frames
    cs, sn = np.cos(seg[:, 2]), np.sin(seg[:, 2])
    dx, dy = pts[: 2 * n, 0] - seg[:, 0], pts[: 2 * n, 1] - seg[:, 1]
    finger_local[: 2 * n, 0] = cs * dx + sn * dy
    finger_local[: 2 * n, 1] = cs * dy - sn * dx
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = pts - pose[:2]
    mem.finger_local[:] = finger_local
    mem.object_local[:] = np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))
    _hand_over(prob, contacts, geo, mem)
    return contacts


def _hand_over(prob: Problem, contacts: Contacts, geo: Geometry, mem: Memory) -> None:
    """Give each idle finger segment next to a contact that contact's stick state (its
    force and material points, the finger's in the idle segment's frame): when the
    contact passes over the hinge to that segment, it keeps its friction."""
    n = prob.fingers[0].n
    mem.donor = np.full(len(mem.force), -1, dtype=int)
    active = set(contacts.candidate.tolist())
    order = np.argsort(-contacts.normal_force)  # the stronger contact wins a shared idle one
    for a in contacts.candidate[order]:
        if a >= 2 * n:
            continue
        f, seg = divmod(int(a), n)
        for nb in (seg - 1, seg + 1):
            idle = f * n + nb
            if not 0 <= nb < n or idle in active or mem.donor[idle] >= 0:
                continue
            mem.donor[idle] = a
            mem.force[idle] = mem.force[a]
            mem.object_local[idle] = mem.object_local[a]
            world_pt = geo["point"][a][None, :]
            mem.finger_local[idle] = prob.fingers[f].to_local(
                geo["poses"][f], np.array([nb]), world_pt
            )[0]


def fingers_overlap(prob: Problem, poses: FloatArray) -> bool:
    """Whether a corner of one finger's boxes lies inside a box of the other (the
    fingers touch each other: finger-finger contact is not modelled here)."""
    boxes = [f.corners(poses[i]) for i, f in enumerate(prob.fingers)]
    if np.max(boxes[0][..., 0]) < np.min(boxes[1][..., 0]):
        return False  # the left finger lies wholly left of the right one
    for mine, other in ((0, 1), (1, 0)):
        pts = boxes[mine].reshape(-1, 2)  # (4n, 2)
        a = boxes[other]  # (n, 4, 2)
        e = np.roll(a, -1, axis=1) - a
        rel = pts[:, None, None, :] - a[None]  # (4n, n, 4, 2)
        side = cross(np.broadcast_to(e, rel.shape), rel)
        if np.any(np.all(side > 0.0, axis=2) | np.all(side < 0.0, axis=2)):
            return True
    return False


def empty_memory(prob: Problem) -> Memory:
    """No friction carried: every candidate's stick force zero."""
    m = 2 * prob.fingers[0].n + 2 + (1 if prob.palm is not None else 0)
    return Memory(np.zeros((m, 2)), np.zeros((m, 2)), np.zeros((m, 2)))
