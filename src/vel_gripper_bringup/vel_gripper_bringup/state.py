"""What a :class:`~vel_gripper_bringup.client.GripperClient` hands back: plain data, no ROS.

The latest of every followed stream (:class:`GripperState`), the driver's latched status
(:class:`DriverStatus`), one ``joint_states`` sample (:class:`JointSample`), the contacts
as far as the sim reports them (:class:`Contacts`) and the replies of commands. Pure, so
the CLI's formatting (:mod:`vel_gripper_bringup.readout`) is tested without ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from vel_gripper_common import names
from vel_gripper_common.lock import Lock
from vel_gripper_common.names import FINGERS, parse_joint_name

#: The sim's physics diagnostic, ``<namespace>/sim: physics``: its name after the namespace.
SIM_PHYSICS_DIAGNOSTIC = f"/{names.SIM_NODE}: physics"
#: Its keys for each finger's contact length with the object (m).
OBJECT_CONTACT_KEY = "{finger}_contact_length_m"
#: Its key for the normal force between the fingers (N; 0 while apart).
FINGER_CONTACT_KEY = "finger_contact_force_n"


@dataclass(frozen=True)
class Reply:
    """Outcome of a command: accepted or not, and the node's reason."""

    success: bool
    message: str


@dataclass(frozen=True)
class LengthReply:
    """``set_effective_length``'s answer: done or refused, the driver's message, and the
    lock it leaves (free and locked folds per finger)."""

    success: bool
    message: str
    free_folds: int
    locked_folds: int


@dataclass(frozen=True)
class GoalOutcome:
    """How an action goal went: rejected (``accepted`` False, no result), or its final
    status (``GOAL_STATUS`` names it), its result message and the feedback received."""

    accepted: bool
    status: str
    result: Any
    feedback: list[Any]


@dataclass(frozen=True)
class DiagnosticEntry:
    """The latest status of one diagnostic name (level 0 OK, 1 WARN, 2 ERROR, 3 STALE)."""

    level: int
    message: str
    values: dict[str, str]


@dataclass(frozen=True)
class DriverStatus:
    """The driver's latched ``status`` topic (vel_gripper_interfaces/GripperStatus)."""

    mode: str
    free_folds: int
    locked_folds: int
    setpoint_kpa: float
    measured_kpa: float
    tendon_homed: bool
    tendon_engaged: bool
    tendon_moving: bool
    faults: tuple[str, ...]
    stamp_s: float

    @property
    def n_folds(self) -> int:
        """Folds per finger: free plus locked."""
        return self.free_folds + self.locked_folds

    @property
    def lock(self) -> Lock:
        """The lock in force, as one value (``locked_folds`` is its canonical field)."""
        return Lock(self.n_folds, self.locked_folds)


@dataclass(frozen=True)
class JointReading:
    """One fold joint of ``joint_states``: angle (rad), velocity (rad/s), effort (N*m);
    NaN where the message has no value."""

    name: str
    position_rad: float
    velocity_rad_s: float
    effort_nm: float


@dataclass(frozen=True)
class JointSample:
    """One ``joint_states`` message: its stamp (s, the sim's clock) and every joint."""

    stamp_s: float | None
    joints: tuple[JointReading, ...]
    count: int  # messages received so far


@dataclass(frozen=True)
class Contacts:
    """Contacts as the sim reports them today, from its physics diagnostic and
    ``grasp_wrench``.

    ``object_name``: the sim's object (its ``object`` parameter; ``none``: no object).
    ``object_contact_m``: each finger's contact length with the object (m; None when the
    sim has not said). ``object_force_n``: the force on the object from ``grasp_wrench``
    (x, y in the palm frame, N; None without an object or a message). ``other``: every
    other key of the sim's physics diagnostic that names a contact, shown as it comes.
    ``finger_force_n``: the normal force between the fingers (N; 0 while apart, None when
    the sim has not said).
    """

    object_name: str | None
    object_contact_m: dict[str, float | None]
    object_force_n: tuple[float, float] | None
    other: dict[str, str]
    reported: bool  # the sim's physics diagnostic was seen at all
    finger_force_n: float | None = None

    @property
    def touching(self) -> bool:
        """Some finger touches the object."""
        return any(v is not None and v > 0.0 for v in self.object_contact_m.values())


@dataclass
class GripperState:
    """The latest of every stream the client follows (None until first received)."""

    pressure_kpa: float | None = None
    mode: str | None = None
    joint_names: list[str] = field(default_factory=list)
    joint_positions_rad: list[float] = field(default_factory=list)
    joint_velocities_rad_s: list[float] = field(default_factory=list)
    joint_efforts_nm: list[float] = field(default_factory=list)
    joint_stamp_s: float | None = None
    joint_state_count: int = 0
    diagnostics: dict[str, DiagnosticEntry] = field(default_factory=dict)
    diagnostic_count: int = 0  # DiagnosticArray messages with a status of this gripper's
    status: DriverStatus | None = None
    status_count: int = 0
    #: The latest ``grasp_wrench`` force (x, y; N) and torque about z (N*m).
    wrench: tuple[float, float, float] | None = None

    def copy(self) -> GripperState:
        """A copy whose lists and dicts are its own (the entries are immutable)."""
        return GripperState(**{k: _copy(v) for k, v in vars(self).items()})

    def finger_angle_rad(self, finger: str) -> float | None:
        """Sum of the fold angles of ``finger`` ("left" or "right"): its tip angle."""
        values = self.fold_angles_rad(finger)
        return sum(values) if values else None

    def fold_angles_rad(self, finger: str) -> list[float]:
        """Fold angles of ``finger``, proximal first."""
        pairs = []
        for name, pos in zip(self.joint_names, self.joint_positions_rad, strict=False):
            parsed = parse_joint_name(name)
            if parsed is not None and parsed[0] == finger:
                pairs.append((parsed[1], pos))
        return [pos for _, pos in sorted(pairs)]

    def joint_sample(self) -> JointSample:
        """The latest ``joint_states`` as one reading per joint, in the message's order."""

        def at(values: list[float], i: int) -> float:
            return float(values[i]) if i < len(values) else math.nan

        joints = tuple(
            JointReading(
                name,
                at(self.joint_positions_rad, i),
                at(self.joint_velocities_rad_s, i),
                at(self.joint_efforts_nm, i),
            )
            for i, name in enumerate(self.joint_names)
        )
        return JointSample(self.joint_stamp_s, joints, self.joint_state_count)

    def worst_diagnostic_level(self) -> int:
        """Highest level over the diagnostics seen (0 OK, 1 WARN, 2 ERROR, 3 STALE)."""
        return max((d.level for d in self.diagnostics.values()), default=0)

    def diagnostic_value(self, key: str) -> str | None:
        """A key's value from whichever diagnostic status reports it (None if none does)."""
        for entry in self.diagnostics.values():
            if key in entry.values:
                return entry.values[key]
        return None

    def sim_physics(self) -> DiagnosticEntry | None:
        """The sim's physics diagnostic (None until seen)."""
        return next(
            (e for n, e in self.diagnostics.items() if n.endswith(SIM_PHYSICS_DIAGNOSTIC)), None
        )

    def contacts(self) -> Contacts:
        """The contacts as far as the sim reports them (:class:`Contacts`)."""
        physics = self.sim_physics()
        values = physics.values if physics is not None else {}
        keys = {f: OBJECT_CONTACT_KEY.format(finger=f) for f in FINGERS}
        lengths = {f: _float(values.get(k)) for f, k in keys.items()}
        known = {*keys.values(), FINGER_CONTACT_KEY, "finger_contacts"}
        other = {k: v for k, v in values.items() if "contact" in k and k not in known}
        force = None if self.wrench is None else (self.wrench[0], self.wrench[1])
        return Contacts(
            values.get("object"),
            lengths,
            force,
            other,
            physics is not None,
            _float(values.get(FINGER_CONTACT_KEY)),
        )

    def warnings(self) -> dict[str, DiagnosticEntry]:
        """This gripper's diagnostics at WARN or worse, by name."""
        return {n: e for n, e in self.diagnostics.items() if e.level > 0}


def _float(text: str | None) -> float | None:
    try:
        return None if text is None else float(text)
    except ValueError:
        return None


def _copy(value: Any) -> Any:
    if isinstance(value, list):
        return list(value)
    if isinstance(value, dict):
        return dict(value)
    return value
