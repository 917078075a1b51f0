"""The status builder on hand-made snapshots: no rclpy node, no threads."""

from __future__ import annotations

import dataclasses
import math

from builtin_interfaces.msg import Time
from driver_snapshots import snapshot

from vel_gripper_common.lock import Lock
from vel_gripper_driver.hal import LockStatus
from vel_gripper_driver.state import (
    ControllerConfig,
    Fault,
    FaultCode,
    SetpointSource,
    tracking_band_kpa,
    within_band,
)
from vel_gripper_driver.status import build_status, status_key

STAMP = Time(sec=12, nanosec=345)
LOCK = LockStatus(
    homed=True,
    moving=False,
    engaged=True,
    stalled=False,
    position_mm=42.0,
    encoder_mm=42.0,
    target_mm=42.0,
)
TIP = snapshot(
    lock=Lock.tip(10, 4),
    setpoint_kpa=60.0,
    setpoint_source=SetpointSource.SERVICE,
    pressure_kpa=58.5,
    lock_status=LOCK,
    forced_vent_s=-math.inf,
    config=ControllerConfig(tip_free_folds=4),
)


def test_every_field_comes_from_the_snapshot():
    msg = build_status(TIP, STAMP)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 345)
    assert msg.header.frame_id == ""
    assert (msg.mode, msg.free_folds, msg.locked_folds) == ("tip", 4, 6)
    assert (msg.setpoint_kpa, msg.measured_kpa) == (60.0, 58.5)
    assert (msg.tendon_homed, msg.tendon_engaged, msg.tendon_moving) == (True, True, False)
    assert list(msg.faults) == []


def test_full_mode_locks_nothing_and_an_unpolled_lock_reads_false():
    full = dataclasses.replace(TIP, lock=Lock.full(10), lock_status=None)
    msg = build_status(full, STAMP, frame_id="x")
    assert (msg.mode, msg.free_folds, msg.locked_folds) == ("full", 10, 0)
    assert not (msg.tendon_homed or msg.tendon_engaged or msg.tendon_moving)
    assert msg.header.frame_id == "x"


def test_latched_faults_are_listed_by_name_and_a_nan_reading_stays_nan():
    faults = (
        Fault(FaultCode.TRACKING, "leak", 49.0),
        Fault(FaultCode.COMM_LOSS, "unplugged", 49.5),
    )
    msg = build_status(dataclasses.replace(TIP, faults=faults, pressure_kpa=math.nan), STAMP)
    assert list(msg.faults) == ["pressure_tracking", "comm_loss"]
    assert math.isnan(msg.measured_kpa)


def test_the_change_key_ignores_the_stamp_and_the_measured_pressure_only():
    base = status_key(build_status(TIP, STAMP))
    noisy = dataclasses.replace(TIP, pressure_kpa=59.1, stamp_s=51.0)
    assert status_key(build_status(noisy, Time(sec=13))) == base
    moving = dataclasses.replace(TIP, lock_status=dataclasses.replace(LOCK, moving=True))
    for changed in (
        dataclasses.replace(TIP, setpoint_kpa=61.0),
        dataclasses.replace(TIP, lock=Lock.full(10)),
        dataclasses.replace(TIP, faults=(Fault(FaultCode.WATCHDOG, "quiet", 49.0),)),
        moving,
    ):
        assert status_key(build_status(changed, STAMP)) != base


def test_the_tracking_band_is_the_larger_of_the_floor_and_the_fraction():
    cfg = ControllerConfig()  # 5 kPa or 5 %
    assert tracking_band_kpa(cfg, 60.0) == 5.0
    assert tracking_band_kpa(cfg, 120.0) == 6.0
    assert within_band(TIP, 60.0)  # 58.5 vs 60 +- 5
    assert not within_band(TIP, 64.0)
    assert not within_band(dataclasses.replace(TIP, pressure_kpa=math.nan), 60.0)
