"""The settle policy of ``set_pressure``: when a wait for the pressure ends, and its verdict.

Pure, over the controller's snapshots: the node only waits on the worker with
:func:`settle_ended` and replies with :func:`settle_result`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from vel_gripper_driver.state import Result, Snapshot, tracking_band_kpa, within_band

#: Longest settle wait set_pressure accepts (it holds one of the service pool's threads).
MAX_SETTLE_TIMEOUT_S = 60.0


def check_settle_timeout(settle_timeout_s: float) -> str | None:
    """Why a set_pressure ``settle_timeout_s`` would be refused, or None."""
    limit = f"range [0, {MAX_SETTLE_TIMEOUT_S}] s; 0 replies at once"
    if not math.isfinite(settle_timeout_s):
        return f"settle_timeout_s {settle_timeout_s!r} s is not finite ({limit})"
    if settle_timeout_s < 0.0:
        return f"settle_timeout_s {settle_timeout_s!r} s is negative ({limit})"
    if settle_timeout_s > MAX_SETTLE_TIMEOUT_S:
        return (
            f"settle_timeout_s {settle_timeout_s!r} s is above the limit "
            f"{MAX_SETTLE_TIMEOUT_S} s ({limit})"
        )
    return None


def settle_ended(target_kpa: float) -> Callable[[Snapshot], bool]:
    """The wait ends when the pressure is in the tracking band, or early, failed, when a
    fault latches or another source changes the setpoint."""

    def ended(s: Snapshot) -> bool:
        return bool(s.blocking_faults) or s.setpoint_kpa != target_kpa or within_band(s, target_kpa)

    return ended


def settle_result(
    snap: Snapshot, target_kpa: float, timeout_s: float, elapsed_s: float, done: bool
) -> Result:
    """The reply to a settle wait that ended with ``snap`` after ``elapsed_s`` (``done``:
    :func:`settle_ended` held before the timeout)."""
    band = tracking_band_kpa(snap.config, target_kpa)
    reading = f"measured {snap.pressure_kpa:.1f} kPa"
    if snap.blocking_faults:
        names = ", ".join(f.code.value for f in snap.blocking_faults)
        return Result(
            False,
            f"setpoint {target_kpa} kPa not reached: fault(s) {names} latched after "
            f"{elapsed_s:.2f} s ({reading}; the driver vented)",
        )
    if snap.setpoint_kpa != target_kpa:
        return Result(
            False,
            f"setpoint {target_kpa} kPa not reached: replaced by {snap.setpoint_kpa} kPa "
            f"({snap.setpoint_source.value}) after {elapsed_s:.2f} s ({reading})",
        )
    if done:
        return Result(
            True,
            f"setpoint {target_kpa} kPa reached in {elapsed_s:.2f} s "
            f"({reading}, band ±{band:.1f} kPa)",
        )
    return Result(
        False,
        f"setpoint {target_kpa} kPa not reached within settle_timeout_s {timeout_s} s: "
        f"{reading} (band ±{band:.1f} kPa); the setpoint stays applied",
    )
