"""The driver's ``status`` message: a pure function of a snapshot (no rclpy node).

:func:`build_status` turns one controller :class:`~.state.Snapshot` into a
``vel_gripper_interfaces/msg/GripperStatus``, so it is unit-tested without a ROS graph.
:func:`status_key` is what "changed" means for the on-change publication: every field except
the header and the measured pressure (a noisy reading would otherwise make "on change" mean
"at the control rate"; the measured value is on ``pressure`` at ``publish_rate_hz`` and in
every status message at ``status_rate_hz``).
"""

from __future__ import annotations

from typing import Any

from vel_gripper_driver.state import Snapshot
from vel_gripper_interfaces.msg import GripperStatus

#: GripperStatus.msg: "frame_id: empty" (the status is not a spatial quantity).
STATUS_FRAME_ID = ""


def build_status(snap: Snapshot, stamp: Any, frame_id: str = STATUS_FRAME_ID) -> GripperStatus:
    """The status for ``snap``; ``stamp`` is a builtin_interfaces/Time (the node's clock)."""
    msg = GripperStatus()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.mode = snap.mode.value
    msg.free_folds = snap.lock.free_folds
    msg.locked_folds = snap.lock.locked_folds
    msg.setpoint_kpa = float(snap.setpoint_kpa)
    msg.measured_kpa = float(snap.pressure_kpa)
    lock = snap.lock_status
    msg.tendon_homed = bool(lock and lock.homed)
    msg.tendon_engaged = bool(lock and lock.engaged)
    msg.tendon_moving = bool(lock and lock.moving)
    msg.faults = [f.code.value for f in snap.faults]
    return msg


def status_key(msg: GripperStatus) -> tuple[object, ...]:
    """The fields whose change publishes a status at once (all but header and measured_kpa)."""
    return (
        msg.mode,
        msg.free_folds,
        msg.locked_folds,
        msg.setpoint_kpa,
        msg.tendon_homed,
        msg.tendon_engaged,
        msg.tendon_moving,
        tuple(msg.faults),
    )
