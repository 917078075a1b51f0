"""What ``vel-gripper`` prints: pure text from the client's plain data (no ROS).

The vocabulary is the effective length's: a lock is stated as free and locked folds per
finger ("7 free, 3 locked folds"); "full mode" is the free tendon (no fold locked).
"""

from __future__ import annotations

import math

from vel_gripper_common.names import FINGERS

from .state import Contacts, DriverStatus, GripperState, JointSample, LengthReply

#: Diagnostic levels as words (diagnostic_msgs/DiagnosticStatus).
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
#: The sim's ``object`` parameter for an empty scene.
NO_OBJECT = "none"
#: Width of the labels in the ``state`` block.
_LABEL = 10


def degrees(angle_rad: float | None) -> str:
    """An angle for display: degrees with one decimal, or '-' if unknown."""
    return "-" if angle_rad is None or math.isnan(angle_rad) else f"{math.degrees(angle_rad):.1f}"


def lock_text(free_folds: int, locked_folds: int) -> str:
    """A lock in the effective length's words: ``7 free, 3 locked folds``; no fold locked
    adds ``(full mode)``."""
    text = f"{free_folds} free, {locked_folds} locked folds"
    return f"{text} (full mode)" if locked_folds == 0 else text


def length_reply_text(reply: LengthReply) -> str:
    """``vel-gripper length``'s answer: the lock now, or the driver's refusal and the lock
    that stays (the driver's reason names the value and its limit)."""
    lock = lock_text(reply.free_folds, reply.locked_folds)
    if not reply.success:
        reason = reply.message if "refused" in reply.message else f"refused: {reply.message}"
        return f"{reason}; the lock stays at {lock}"
    already = reply.message.startswith("already")
    return f"{'already' if already else 'now'} {lock}"


def _number(value: float, spec: str) -> str:
    return "nan" if math.isnan(value) else format(value, spec)


def joints_text(sample: JointSample) -> str:
    """One ``joint_states`` message as a table, as ``ros2 topic echo`` would show it:
    name, position (rad and deg), velocity (rad/s) and effort (N*m) of every joint."""
    stamp = "-" if sample.stamp_s is None else f"{sample.stamp_s:.3f} s"
    lines = [
        f"joint_states  stamp {stamp} (sim time)  {len(sample.joints)} joints",
        f"{'name':<16}{'position [rad]':>15}{'[deg]':>8}{'velocity [rad/s]':>18}"
        f"{'effort [N*m]':>14}",
    ]
    for j in sample.joints:
        lines.append(
            f"{j.name:<16}{_number(j.position_rad, '.4f'):>15}{degrees(j.position_rad):>8}"
            f"{_number(j.velocity_rad_s, '.4f'):>18}{_number(j.effort_nm, '.4f'):>14}"
        )
    return "\n".join(lines)


def _tendon_text(status: DriverStatus) -> str:
    homed = "homed" if status.tendon_homed else "NOT homed"
    engaged = "clamp engaged" if status.tendon_engaged else "clamp open"
    moving = "moving" if status.tendon_moving else "still"
    return f"tendon {homed}, {engaged}, {moving}"


def contacts_text(contacts: Contacts) -> str:
    """The contacts as far as the sim reports them (see :class:`Contacts`)."""
    if not contacts.reported:
        return "- (no sim physics diagnostic: is the sim running?)"
    lengths = [
        f"{f} {'-' if v is None else f'{1e3 * v:.1f} mm'}"
        for f, v in contacts.object_contact_m.items()
    ]
    name = contacts.object_name or "?"
    if name == NO_OBJECT:
        parts = [f"no object ({', '.join(lengths)})"]
    else:
        touched = "touched" if contacts.touching else "not touched"
        parts = [f"object {name} {touched} ({', '.join(lengths)})"]
    if contacts.object_force_n is not None:
        fx, fy = contacts.object_force_n
        parts.append(f"force on the object {math.hypot(fx, fy):.2f} N (x {fx:.2f}, y {fy:.2f})")
    if contacts.finger_force_n is not None:
        parts.append(
            f"fingers press on each other with {contacts.finger_force_n:.2f} N"
            if contacts.finger_force_n > 0.0
            else "fingers apart"
        )
    parts += [f"{k} {v}" for k, v in sorted(contacts.other.items())]
    return "; ".join(parts)


def faults_text(state: GripperState) -> list[str]:
    """The latched faults (driver ``status``), then every diagnostic at WARN or worse."""
    status = state.status
    if status is None:
        latched = "- (no driver status)"
    else:
        latched = ", ".join(status.faults) + "; `vel-gripper recover`" if status.faults else "none"
    lines = [f"latched {latched}"]
    warnings = state.warnings()
    if not warnings and state.diagnostic_count:
        lines.append("diagnostics all OK")
    for name, entry in sorted(warnings.items()):
        lines.append(f"{LEVELS.get(entry.level, entry.level)} {name}: {entry.message}")
    return lines


def state_text(state: GripperState) -> str:
    """``vel-gripper state``: pressure and mode, the lock, the tip angles, the contacts and
    the faults, one labelled line each (the faults may take several)."""
    p = "-" if state.pressure_kpa is None else f"{state.pressure_kpa:.1f}"
    status = state.status
    setpoint = "" if status is None else f" (setpoint {status.setpoint_kpa:.1f} kPa)"
    if status is None:
        lock = "- (no driver status)"
    else:
        lock = f"{lock_text(status.free_folds, status.locked_folds)}; {_tendon_text(status)}"
    angles = "  ".join(f"{f} {degrees(state.finger_angle_rad(f))} deg" for f in FINGERS)
    rows = [
        ("pressure", f"{p} kPa{setpoint}  mode {state.mode or '-'}"),
        ("lock", lock),
        ("tip angle", angles if state.joint_state_count else "- (no joint_states)"),
        ("contacts", contacts_text(state.contacts())),
        *(("faults" if i == 0 else "", line) for i, line in enumerate(faults_text(state))),
    ]
    return "\n".join(f"{label:<{_LABEL}}{text}".rstrip() for label, text in rows)
