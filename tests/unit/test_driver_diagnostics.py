"""The diagnostics builder on hand-made snapshots: no rclpy node, no threads."""

from __future__ import annotations

import dataclasses

from diagnostic_msgs.msg import DiagnosticStatus
from driver_snapshots import HEALTHY

from vel_gripper_driver.diagnostics import (
    WORKER_STALE_S,
    BackendInfo,
    Consumers,
    build_statuses,
)
from vel_gripper_driver.state import Fault, FaultCode, SetpointSource

T_S = HEALTHY.stamp_s
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
INFO = BackendInfo("serial /dev/ttyX", {"rejected_crc": 2})
ONE_CONSUMER = Consumers(["/vel_gripper/sim"], 1)


def by_name(statuses):
    return {s.name.removeprefix("/vel_gripper/driver: "): s for s in statuses}


def values(status):
    return {kv.key: kv.value for kv in status.values}


def test_a_healthy_snapshot_is_all_ok():
    statuses = build_statuses(HEALTHY, INFO, ONE_CONSUMER, T_S)
    assert list(by_name(statuses)) == [
        "regulator",
        "tendon lock",
        "setpoint watchdog",
        "faults",
        "consumers",
    ]
    assert {s.level for s in statuses} == {OK}
    assert all(s.hardware_id == "serial /dev/ttyX" for s in statuses)
    regulator = by_name(statuses)["regulator"]
    assert values(regulator)["setpoint_source"] == "param"
    assert values(regulator)["pressure_kpa"] == "39.50"
    assert values(by_name(statuses)["faults"])["rejected_crc"] == "2"


def test_a_reading_above_the_cap_inside_the_fault_margin_warns():
    snap = dataclasses.replace(HEALTHY, pressure_kpa=135.0)
    regulator = by_name(build_statuses(snap, INFO, ONE_CONSUMER, T_S))["regulator"]
    assert regulator.level == WARN
    assert regulator.message == (
        "pressure 135.0 kPa above max_pressure_kpa 130 kPa; overpressure fault above 140 kPa"
    )
    at_cap = dataclasses.replace(HEALTHY, pressure_kpa=130.0)
    assert by_name(build_statuses(at_cap, INFO, ONE_CONSUMER, T_S))["regulator"].level == OK


def test_a_fault_is_an_error_on_its_device_and_in_faults():
    fault = Fault(FaultCode.STEPPER_STALL, "stepper stalled during move", T_S - 2.0)
    snap = dataclasses.replace(HEALTHY, faults=(fault,))
    s = by_name(build_statuses(snap, INFO, ONE_CONSUMER, T_S))
    assert s["tendon lock"].level == ERROR
    assert s["tendon lock"].message == "stepper_stall: stepper stalled during move"
    assert s["regulator"].level == OK
    assert s["faults"].level == ERROR
    assert values(s["faults"])["stepper_stall"] == "stepper stalled during move (latched 2.0 s ago)"


def test_a_stale_snapshot_marks_the_regulator_stalled():
    now = T_S + WORKER_STALE_S + 0.5
    s = by_name(build_statuses(HEALTHY, INFO, ONE_CONSUMER, now))
    assert s["regulator"].level == ERROR
    assert s["regulator"].message == "hardware loop stalled: no update for 2.5 s"
    assert s["tendon lock"].level == OK


def test_losing_every_consumer_warns_but_never_having_one_does_not():
    never = by_name(build_statuses(HEALTHY, INFO, Consumers([], 0), T_S))["consumers"]
    assert never.level == OK and never.message == "0 on pressure"
    lost = by_name(build_statuses(HEALTHY, INFO, Consumers([], 2), T_S))["consumers"]
    assert lost.level == WARN and lost.message == "every subscriber of pressure went away"
    assert values(lost)["subscriber_nodes"] == "none"


def test_the_watchdog_status_shows_the_stream_age():
    snap = dataclasses.replace(
        HEALTHY, watchdog_armed=True, stream_age_s=0.125, setpoint_source=SetpointSource.STREAM
    )
    watchdog = by_name(build_statuses(snap, INFO, ONE_CONSUMER, T_S))["setpoint watchdog"]
    assert watchdog.message == "armed" and values(watchdog)["stream_age_s"] == "0.125"
