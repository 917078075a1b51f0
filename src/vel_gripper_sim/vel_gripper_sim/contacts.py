"""What the fingers do to the object and to each other, read from pymunk's arbiters.

:func:`measure_contacts` turns the contact impulses of the last step into
forces (impulse / step), per contact, per finger and as the wrench on the
object, and measures how much of each finger's inner face lies on the object.
:func:`measure_finger_contacts` does the same for the fingers pressing on each other
(with no object between them, a full finger curls into the other one long before
130 kPa, and then its tip angle is the contact's, not the model's free bend).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import pymunk

from vel_gripper_sim.chain import CONTACT_SAMPLE_M, FingerChain

#: A finger surface point closer to the object than this is in contact (m).
CONTACT_GAP_M = 0.5e-3
FINGER_NAMES = ("left", "right")


@dataclass(frozen=True)
class Contact:
    """One finger segment touching the object: mean contact point (m), forces on it (N),
    and the contact normal, a unit vector from the object toward the finger (the finger
    pushes the object along its negative)."""

    finger: str
    segment: int
    point_m: tuple[float, float]
    normal_force_n: float
    friction_force_n: float
    normal: tuple[float, float] = (0.0, 0.0)


@dataclass
class ContactReport:
    """Every contact, the per-finger sums, and the wrench on the object.

    Per-finger lists are indexed like :data:`FINGER_NAMES`; forces in N, lengths
    in m, the wrench (fx, fy, tz) in N and N m about the object's centre.
    """

    contacts: list[Contact] = field(default_factory=list)
    normal_force_n: list[float] = field(default_factory=lambda: [0.0, 0.0])
    friction_force_n: list[float] = field(default_factory=lambda: [0.0, 0.0])
    contact_length_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    wrench: tuple[float, float, float] = (0.0, 0.0, 0.0)


def measure_contacts(
    body: pymunk.Body,
    object_shapes: Sequence[pymunk.Shape],
    fingers: Sequence[FingerChain],
    shape_owner: Mapping[pymunk.Shape, tuple[int, int]],
    step_s: float,
) -> ContactReport:
    """Contact forces on the object from the last step of ``step_s`` seconds.

    ``shape_owner`` maps a finger segment's shape to (finger index, segment index).
    """
    report = ContactReport()
    centre = body.local_to_world(body.center_of_gravity)
    touching: list[set[int]] = [set() for _ in fingers]
    fx = fy = tz = 0.0

    def visit(arb: pymunk.Arbiter) -> None:
        nonlocal fx, fy, tz
        owner = shape_owner.get(arb.shapes[1])
        if owner is None:
            return
        f_idx, seg = owner
        force = arb.total_impulse / step_s  # on the object
        normal = arb.normal  # from the object toward the finger
        f_n = -force.dot(normal)
        f_t = (force + normal * f_n).length
        points = arb.contact_point_set.points
        if not points:
            return
        at = sum((p.point_a for p in points), pymunk.Vec2d(0, 0)) / len(points)
        report.normal_force_n[f_idx] += f_n
        report.friction_force_n[f_idx] += f_t
        fx += force.x
        fy += force.y
        tz += (at - centre).cross(force)
        touching[f_idx].add(seg)
        report.contacts.append(
            Contact(
                finger=FINGER_NAMES[f_idx],
                segment=seg,
                point_m=(float(at.x), float(at.y)),
                normal_force_n=float(f_n),
                friction_force_n=float(f_t),
                normal=(float(normal.x), float(normal.y)),
            )
        )

    body.each_arbiter(visit)
    report.wrench = (float(fx), float(fy), float(tz))
    for f_idx, finger in enumerate(fingers):
        report.contact_length_m[f_idx] = contact_length(finger, touching[f_idx], object_shapes)
    return report


def contact_length(
    finger: FingerChain,
    segments: Iterable[int],
    object_shapes: Sequence[pymunk.Shape],
    gap_m: float = CONTACT_GAP_M,
) -> float:
    """Length of the finger's inner face on ``segments`` lying within ``gap_m`` of the
    object (m)."""
    hits = 0
    for seg in segments:
        b = finger.bodies[seg]
        for pt in finger.edge_points[seg]:
            world = b.local_to_world(pt)
            if min(s.point_query(world).distance for s in object_shapes) < gap_m:
                hits += 1
    return hits * CONTACT_SAMPLE_M


def face_length_near(
    finger: FingerChain, object_shapes: Sequence[pymunk.Shape], gap_m: float
) -> float:
    """Length of the whole inner face within ``gap_m`` of the object (m), touching or not:
    the proximity measure (``physics-review.md`` §5), not gated by arbiters."""
    return contact_length(finger, range(len(finger.bodies)), object_shapes, gap_m)


@dataclass(frozen=True)
class FingerContact:
    """The two fingers touching: which segments, the mean contact point (m) and the
    normal force between them (N), which acts on the right finger along ``normal``
    (a unit vector from the left finger toward the right one) and on the left against it."""

    left_segment: int
    right_segment: int
    point_m: tuple[float, float]
    normal: tuple[float, float]
    normal_force_n: float


def measure_finger_contacts(
    left: FingerChain,
    shape_owner: Mapping[pymunk.Shape, tuple[int, int]],
    step_s: float,
) -> list[FingerContact]:
    """Every contact between the left finger (index 0) and the right (index 1) in the
    last step of ``step_s`` seconds, from the left finger's arbiters."""
    found: list[FingerContact] = []

    def visit(arb: pymunk.Arbiter) -> None:
        a, b = (shape_owner.get(s) for s in arb.shapes)
        if a is None or b is None or a[0] == b[0]:
            return
        (_, seg_l), (_, seg_r) = (a, b) if a[0] == 0 else (b, a)
        points = arb.contact_point_set.points
        if not points:
            return
        # arb.normal points from shapes[0] to shapes[1]; make it left -> right.
        normal = arb.normal if a[0] == 0 else -arb.normal
        at = sum((p.point_a for p in points), pymunk.Vec2d(0, 0)) / len(points)
        f_n = abs((arb.total_impulse / step_s).dot(normal))
        found.append(
            FingerContact(
                seg_l, seg_r, (float(at.x), float(at.y)), (float(normal.x), float(normal.y)), f_n
            )
        )

    for body in left.bodies:
        body.each_arbiter(visit)
    return found
