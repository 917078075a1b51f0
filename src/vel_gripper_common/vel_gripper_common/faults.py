"""Which of the driver's latched fault names (``GripperStatus.faults``) are warnings.

A warning is latched for the record and cleared by ``recover`` like any fault, but it does
not stop the gripper: the driver takes setpoints and motions while it is latched, and a
client (the controller's goals, a grasp) must not end on it. ``device_reset``: the device
reset in place and the driver restored its cap, lock and setpoint (docs/velg-protocol.md,
"Reset on open, and in place").
"""

from __future__ import annotations

from collections.abc import Iterable

#: Latched, reported at WARN on /diagnostics, never blocking.
WARNING_FAULTS = frozenset({"device_reset"})


def blocking(names: Iterable[str]) -> list[str]:
    """The fault names in ``names`` that stop the gripper."""
    return [n for n in names if n not in WARNING_FAULTS]
