"""Hand-made driver snapshots for the pure builders (diagnostics, status): one healthy
base, varied per test with :func:`dataclasses.replace`."""

from __future__ import annotations

import dataclasses
from typing import Any

from vel_gripper_common.lock import Lock
from vel_gripper_driver.state import Activity, ControllerConfig, SetpointSource, Snapshot

#: A full-mode driver holding 40 kPa from its parameter, no faults, no lock status.
HEALTHY = Snapshot(
    stamp_s=50.0,
    lock=Lock.full(10),
    activity=Activity.IDLE,
    target=None,
    setpoint_kpa=40.0,
    setpoint_source=SetpointSource.PARAM,
    pressure_kpa=39.5,
    faults=(),
    lock_status=None,
    watchdog_armed=False,
    stream_age_s=None,
    last_rejection="",
    forced_vent_s=0.0,
    config=ControllerConfig(),
)


def snapshot(**changes: Any) -> Snapshot:
    """:data:`HEALTHY` with ``changes``."""
    return dataclasses.replace(HEALTHY, **changes)
