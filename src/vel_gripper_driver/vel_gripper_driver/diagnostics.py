"""The driver's ``/diagnostics`` content: a pure function of a snapshot (no rclpy node).

:func:`build_statuses` turns one controller :class:`~.state.Snapshot`, what the
backend reports and who consumes ``pressure`` into the status list, so it is unit-tested
without ROS graph or threads.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from vel_gripper_driver.state import (
    LOCK_FAULTS,
    REGULATOR_FAULTS,
    WARNING_FAULTS,
    FaultCode,
    Snapshot,
)

#: A snapshot older than this means the hardware loop hangs (> worst-case step: a few serial
#: calls x (1 + retries) x reply timeout).
WORKER_STALE_S = 2.0


@dataclass(frozen=True)
class BackendInfo:
    """What the backend adds to the diagnostics."""

    hardware_id: str
    link_stats: Mapping[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class Consumers:
    """Subscribers of ``pressure`` now, and the most there have been since start-up."""

    nodes: Sequence[str]
    most_seen: int

    @property
    def lost(self) -> bool:
        """Every subscriber went away (none since start-up is normal: nothing asked yet)."""
        return not self.nodes and self.most_seen > 0


def _status(
    level: bytes, name: str, message: str, hardware_id: str, values: Mapping[str, Any]
) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
    )


def _fault_status(
    snap: Snapshot,
    relevant: frozenset[FaultCode],
    name: str,
    ok: str,
    hardware_id: str,
    values: Mapping[str, Any],
) -> DiagnosticStatus:
    hit = [f for f in snap.faults if f.code in relevant]
    message = "; ".join(f"{f.code.value}: {f.cause}" for f in hit) or ok
    level = DiagnosticStatus.OK
    if hit:  # a warning alone (device_reset) blocks nothing: WARN, not ERROR
        warn_only = all(f.code in WARNING_FAULTS for f in hit)
        level = DiagnosticStatus.WARN if warn_only else DiagnosticStatus.ERROR
    return _status(level, name, message, hardware_id, values)


def build_statuses(
    snapshot: Snapshot,
    backend_info: BackendInfo,
    consumers: Consumers,
    now: float,
    name: str = "/vel_gripper/driver",
) -> list[DiagnosticStatus]:
    """Regulator, tendon lock, setpoint watchdog, faults and consumers, in that order,
    each named ``<name>: <what>``; ``name`` is the node's fully qualified name, so two
    grippers' statuses differ (named by the bare node name, a fault in
    ``/g2`` failed a grasp on ``/g1``).

    ``now`` is on the snapshot's clock (monotonic): a snapshot older than
    :data:`WORKER_STALE_S` turns the regulator status into an ERROR, because a hung
    hardware loop (a blocked port, a bug) must not look healthy.
    """
    snap, hw = snapshot, backend_info.hardware_id
    return [
        _regulator_status(snap, now, f"{name}: regulator", hw),
        _tendon_status(snap, f"{name}: tendon lock", hw),
        _watchdog_status(snap, f"{name}: setpoint watchdog", hw),
        _faults_status(snap, backend_info, f"{name}: faults", hw),
        _consumers_status(consumers, f"{name}: consumers", hw),
    ]


def _regulator_status(snap: Snapshot, now: float, name: str, hw: str) -> DiagnosticStatus:
    regulator_values = {
        "pressure_kpa": f"{snap.pressure_kpa:.2f}",
        "setpoint_kpa": f"{snap.setpoint_kpa:.2f}",
        "setpoint_source": snap.setpoint_source.value,
        "max_pressure_kpa": snap.config.max_pressure_kpa,
    }
    age_s = now - snap.stamp_s
    if age_s > WORKER_STALE_S:
        return _status(
            DiagnosticStatus.ERROR,
            name,
            f"hardware loop stalled: no update for {age_s:.1f} s",
            hw,
            regulator_values,
        )
    regulator = _fault_status(snap, REGULATOR_FAULTS, name, "ok", hw, regulator_values)
    cap = snap.config.max_pressure_kpa
    if regulator.level == DiagnosticStatus.OK and snap.pressure_kpa > cap:
        # Inside the overpressure margin: noise or a regulator's overshoot on a step to
        # the cap, not yet a fault (the setpoint itself can never exceed the cap), but not
        # "ok" either (135 kPa was once published at OK).
        regulator.level = DiagnosticStatus.WARN
        regulator.message = (
            f"pressure {snap.pressure_kpa:.1f} kPa above max_pressure_kpa {cap:g} kPa; "
            f"overpressure fault above {cap + snap.config.overpressure_margin_kpa:g} kPa"
        )
    return regulator


def _tendon_status(snap: Snapshot, name: str, hw: str) -> DiagnosticStatus:
    lock_values: dict[str, Any] = {
        "mode": snap.mode.value,
        "activity": snap.activity.value,
        "free_folds": snap.free_folds,
    }
    status = snap.lock_status
    if status:
        lock_values.update(
            homed=status.homed,
            engaged=status.engaged,
            position_mm=f"{status.position_mm:.3f}",
            encoder_mm=f"{status.encoder_mm:.3f}",
        )
    ok = f"{snap.mode.value} mode, {snap.activity.value}"
    return _fault_status(snap, LOCK_FAULTS, name, ok, hw, lock_values)


def _watchdog_status(snap: Snapshot, name: str, hw: str) -> DiagnosticStatus:
    return _fault_status(
        snap,
        frozenset({FaultCode.WATCHDOG}),
        name,
        "armed" if snap.watchdog_armed else "idle",
        hw,
        {
            "armed": snap.watchdog_armed,
            "stream_age_s": "none" if snap.stream_age_s is None else f"{snap.stream_age_s:.3f}",
            "setpoint_timeout_s": snap.config.setpoint_timeout_s,
        },
    )


def _faults_status(
    snap: Snapshot, backend_info: BackendInfo, name: str, hw: str
) -> DiagnosticStatus:
    fault_values: dict[str, Any] = {
        f.code.value: f"{f.cause} (latched {snap.stamp_s - f.stamp_s:.1f} s ago)"
        for f in snap.faults
    }
    fault_values["last_rejection"] = snap.last_rejection or "none"
    fault_values.update(backend_info.link_stats)
    codes = frozenset(f.code for f in snap.faults)
    return _fault_status(snap, codes, name, "no latched faults", hw, fault_values)


def _consumers_status(consumers: Consumers, name: str, hw: str) -> DiagnosticStatus:
    return _status(
        DiagnosticStatus.WARN if consumers.lost else DiagnosticStatus.OK,
        name,
        "every subscriber of pressure went away"
        if consumers.lost
        else f"{len(consumers.nodes)} on pressure",
        hw,
        {
            "pressure_subscribers": len(consumers.nodes),
            "subscriber_nodes": ", ".join(consumers.nodes) or "none",
        },
    )


def lifecycle_status(
    state: str, last_error: str, name: str = "/vel_gripper/driver", hardware_id: str = "none"
) -> DiagnosticStatus:
    """The managed node's state: OK when ``active``; WARN in any other state (commands are
    refused); ERROR while the last failed transition (``last_error``) is unresolved."""
    if state == "active":
        level, message = DiagnosticStatus.OK, "active: accepting setpoints and commands"
    elif last_error:
        level, message = DiagnosticStatus.ERROR, f"{state}: last transition failed: {last_error}"
    else:
        level, message = DiagnosticStatus.WARN, f"{state}: commands refused"
    return _status(
        level,
        f"{name}: lifecycle",
        message,
        hardware_id,
        {"state": state, "last_error": last_error or "none"},
    )
