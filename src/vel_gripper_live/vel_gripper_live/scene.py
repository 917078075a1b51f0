"""The live view's pure core: what the page draws, kept from the gripper's topics.

No ROS here: :mod:`vel_gripper_live.inputs` turns messages into the plain values these
methods take, and :meth:`LiveScene.frame` returns the JSON-ready mapping that the node
sends to the page (and to the Foxglove app) on each frame.

The fingers move at the joint states' rate (the sim: 100 Hz) though their boxes arrive
with the markers (the sim: 10 Hz): between two marker arrays, :func:`advance_boxes` turns
each segment about its hinge by the change of its fold's angle since that array
(forward kinematics on the segments' own shape; exact for one segment per fold, the
sim's default; with several it splits the change evenly over the fold's segments).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any

#: A finger segment: centre x, y (m), heading (rad), length (m), height (m), in the palm frame.
Box = tuple[float, float, float, float, float]
#: Fold angles (rad) of the left and right finger, in the model's sign convention.
Folds = tuple[tuple[float, ...], tuple[float, ...]]
#: +1 left (closes counter-clockwise), -1 right: the sim's ``FingerChain.sign``.
FINGER_SIGNS = (1, -1)
#: Joint states kept to find the angles at a marker array's stamp (the sim: 1 s at 100 Hz).
JOINT_HISTORY = 100
#: A marker array and a joint state of the same sim tick carry the same stamp; a marker
#: array matched to a joint state further off than this (ns) waits for the next one.
STAMP_MATCH_NS = 5_000_000
#: Decimals sent for lengths (0.01 mm) and angles (1e-5 rad): smaller frames, no visible loss.
DECIMALS = 5
#: diagnostic_msgs/DiagnosticStatus levels.
WARN, ERROR, STALE = 1, 2, 3


def _rot(angle_rad: float, x: float, y: float) -> tuple[float, float]:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return c * x - s * y, s * x + c * y


def _centre_offset(box: Box, sign: int) -> tuple[float, float]:
    """The box centre from its hinge, in the box's frame (the sim hinges each segment on
    its inner edge: the centre is half a length along and half a height outwards)."""
    return box[3] / 2.0, -sign * box[4] / 2.0


def hinges(boxes: list[Box], sign: int) -> list[tuple[float, float]]:
    """Each segment's hinge point (m) in the palm frame."""
    out = []
    for box in boxes:
        ox, oy = _rot(box[2], *_centre_offset(box, sign))
        out.append((box[0] - ox, box[1] - oy))
    return out


def advance_boxes(
    boxes: list[Box], sign: int, folds_then: tuple[float, ...], folds_now: tuple[float, ...]
) -> list[Box]:
    """The segments of one finger after its folds went from ``folds_then`` to ``folds_now``
    (rad): each hinge turns by its share of its fold's change, the distal segments ride on
    the proximal ones, the first hinge stays (the mount is fixed). ``boxes`` unchanged when
    the counts do not fit (segments not a whole multiple of the folds)."""
    n = len(folds_now)
    if not boxes or n == 0 or len(folds_then) != n or len(boxes) % n:
        return list(boxes)
    per_fold = len(boxes) // n
    pivots = hinges(boxes, sign)
    out: list[Box] = []
    turn = 0.0
    pivot = pivots[0]
    for j, box in enumerate(boxes):
        fold = j // per_fold
        turn += sign * (folds_now[fold] - folds_then[fold]) / per_fold
        angle = box[2] + turn
        if j:
            # The hinge-to-hinge step is rigid in the parent segment's frame.
            prev = boxes[j - 1]
            dx, dy = pivots[j][0] - pivots[j - 1][0], pivots[j][1] - pivots[j - 1][1]
            lx, ly = _rot(-prev[2], dx, dy)
            sx, sy = _rot(out[j - 1][2], lx, ly)
            pivot = (pivot[0] + sx, pivot[1] + sy)
        ox, oy = _rot(angle, *_centre_offset(box, sign))
        out.append((pivot[0] + ox, pivot[1] + oy, angle, box[3], box[4]))
    return out


@dataclass(frozen=True)
class ObjectShape:
    """The object as the markers draw it: ``kind`` round (``size_m`` = diameter, height),
    box (width, height) or outline (``outline_m``: polygons in the object's own frame)."""

    kind: str
    size_m: tuple[float, float] = (0.0, 0.0)
    outline_m: tuple[tuple[tuple[float, float], ...], ...] = ()


@dataclass(frozen=True)
class Contact:
    """A contact point (m) and its force arrow's tip (m), both in the palm frame;
    ``between_fingers``: the left finger's push on the right, else a finger's on the object."""

    point_m: tuple[float, float]
    arrow_tip_m: tuple[float, float]
    between_fingers: bool


@dataclass(frozen=True)
class MarkerScene:
    """What one marker array says: palm size, segment boxes per finger, the object's shape
    and its pose then (x, y, heading), the contacts; ``stamp_ns`` its header stamp."""

    stamp_ns: int
    palm_m: tuple[float, float] | None
    boxes: tuple[list[Box], list[Box]]
    obj: ObjectShape | None
    object_pose: tuple[float, float, float] | None
    contacts: tuple[Contact, ...]
    frame_id: str = ""


@dataclass
class Driver:
    """The driver's state from its status (setpoint, folds, lock, faults) and mode topic."""

    mode: str | None = None
    setpoint_kpa: float | None = None
    free_folds: int | None = None
    locked_folds: int = 0
    tendon_engaged: bool = False
    tendon_moving: bool = False
    faults: tuple[str, ...] = ()


@dataclass
class LiveScene:
    """The latest state of each topic and when it came (``now_s``: a monotonic clock)."""

    stale_after_s: float = 1.0
    markers: MarkerScene | None = None
    folds: Folds | None = None
    joint_stamp_ns: int = 0
    object_pose: tuple[float, float, float] | None = None
    grasp_force_n: float = 0.0
    finger_force_n: float = 0.0
    pressure_kpa: float | None = None
    driver: Driver = field(default_factory=Driver)
    #: name -> (level, message) of every diagnostic status at WARN or above, latest first.
    diagnostics: dict[str, tuple[int, str]] = field(default_factory=dict)
    #: child frame -> (parent, x, y, heading) from /tf.
    frames: dict[str, tuple[str, float, float, float]] = field(default_factory=dict)
    heard_s: dict[str, float] = field(default_factory=dict)
    _history: deque[tuple[int, Folds]] = field(default_factory=lambda: deque(maxlen=JOINT_HISTORY))
    _poses: deque[tuple[int, tuple[float, float, float]]] = field(
        default_factory=lambda: deque(maxlen=JOINT_HISTORY)
    )
    _marker_folds: Folds | None = None

    def on_joints(self, stamp_ns: int, folds: Folds, now_s: float) -> None:
        self.folds, self.joint_stamp_ns = folds, stamp_ns
        self._history.append((stamp_ns, folds))
        self.heard_s["joint_states"] = now_s
        if self.markers is not None and self._marker_folds is None:
            self._marker_folds = self._folds_at(self.markers.stamp_ns)

    def on_object_pose(self, stamp_ns: int, pose: tuple[float, float, float], now_s: float) -> None:
        self.object_pose = pose
        self._poses.append((stamp_ns, pose))
        self.heard_s["object_pose"] = now_s

    def on_markers(self, scene: MarkerScene, now_s: float) -> None:
        obj = scene.obj
        if obj is not None and obj.kind == "outline" and scene.object_pose is None:
            pose = _at(self._poses, scene.stamp_ns)
            if pose is not None:  # palm frame -> the object's, which the pose then moves
                local = tuple(tuple(_to_local(pose, p) for p in poly) for poly in obj.outline_m)
                scene = replace(scene, obj=replace(obj, outline_m=local), object_pose=pose)
        self.markers = scene
        self._marker_folds = self._folds_at(scene.stamp_ns)
        self.heard_s["markers"] = now_s

    def _folds_at(self, stamp_ns: int) -> Folds | None:
        folds: Folds | None = _at(self._history, stamp_ns)
        return folds

    def heard(self, topic: str, now_s: float) -> None:
        self.heard_s[topic] = now_s

    def on_diagnostic(self, name: str, level: int, message: str) -> None:
        if level >= WARN:
            self.diagnostics[name] = (level, message)
        else:
            self.diagnostics.pop(name, None)

    def stale(self, now_s: float) -> bool:
        """No joint states for ``stale_after_s`` (or never): the picture is old."""
        last = self.heard_s.get("joint_states")
        return last is None or now_s - last > self.stale_after_s

    def finger_boxes(self) -> tuple[list[Box], list[Box]]:
        """Each finger's segments now: the markers' boxes moved by the joints since then."""
        if self.markers is None:
            return [], []
        boxes = self.markers.boxes
        then, now = self._marker_folds, self.folds
        if then is None or now is None:
            return boxes
        return (
            advance_boxes(boxes[0], FINGER_SIGNS[0], then[0], now[0]),
            advance_boxes(boxes[1], FINGER_SIGNS[1], then[1], now[1]),
        )

    def _object(self) -> dict[str, Any] | None:
        m = self.markers
        if m is None or m.obj is None:
            return None
        # An outline not yet in the object's frame is drawn as it came.
        pose = (0.0, 0.0, 0.0) if m.object_pose is None else self.object_pose or m.object_pose
        return {
            "kind": m.obj.kind,
            "x": _r(pose[0]),
            "y": _r(pose[1]),
            "angle": _r(pose[2]),
            "size": [_r(v) for v in m.obj.size_m],
            "outline": [[[_r(x), _r(y)] for x, y in poly] for poly in m.obj.outline_m],
        }

    def frame(self, now_s: float) -> dict[str, Any]:
        """The page's frame: everything it draws, JSON-ready, lengths in m, angles in rad."""
        d = self.driver
        locked = d.locked_folds if d.tendon_engaged or d.mode == "tip" else 0
        fingers = []
        for boxes in self.finger_boxes():
            per_fold = max(1, len(boxes) // max(1, len(self.folds[0]) if self.folds else 1))
            fingers.append(
                [[*(_r(v) for v in box), j // per_fold < locked] for j, box in enumerate(boxes)]
            )
        m = self.markers
        faults = sorted({*d.faults, *(n for n, (lv, _) in self.diagnostics.items() if lv >= ERROR)})
        return {
            "joint_stamp_ns": self.joint_stamp_ns,
            "stale": self.stale(now_s),
            "age_s": {k: round(now_s - v, 3) for k, v in sorted(self.heard_s.items())},
            "palm": None if m is None or m.palm_m is None else [_r(v) for v in m.palm_m],
            "fingers": fingers,
            "folds_rad": [[_r(a) for a in f] for f in self.folds] if self.folds else None,
            "object": self._object(),
            "contacts": [_contact_row(c) for c in (m.contacts if m is not None else ())],
            "grasp_force_n": round(self.grasp_force_n, 3),
            "finger_force_n": round(self.finger_force_n, 3),
            "pressure_kpa": None if self.pressure_kpa is None else round(self.pressure_kpa, 3),
            "setpoint_kpa": None if d.setpoint_kpa is None else round(d.setpoint_kpa, 3),
            "mode": d.mode,
            "free_folds": d.free_folds,
            "locked_folds": locked,
            "tendon_moving": d.tendon_moving,
            "faults": faults,
            "warnings": sorted(f"{n}: {msg}" for n, (lv, msg) in self.diagnostics.items()),
            "frames": [
                [child, parent, _r(x), _r(y), _r(yaw)]
                for child, (parent, x, y, yaw) in sorted(self.frames.items())
            ],
        }


def _contact_row(c: Contact) -> list[Any]:
    """point x, y, arrow tip x, y (m), between the fingers."""
    return [*(_r(v) for v in (*c.point_m, *c.arrow_tip_m)), c.between_fingers]


def _at(history: deque[tuple[int, Any]], stamp_ns: int) -> Any:
    """The entry of ``history`` (stamp ns, value) at ``stamp_ns``, or None."""
    for stamp, value in reversed(history):
        if abs(stamp - stamp_ns) <= STAMP_MATCH_NS:
            return value
    return None


def _to_local(pose: tuple[float, float, float], p: tuple[float, float]) -> tuple[float, float]:
    return _rot(-pose[2], p[0] - pose[0], p[1] - pose[1])


def _r(value: float) -> float:
    return round(float(value), DECIMALS)
