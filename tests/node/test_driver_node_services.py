"""Driver node in-process: set_pressure, set_effective_length and the status topic.

Every refusal is checked for its reason (the value and the limit) and for an unchanged
state: the controller's snapshot, the latched status message and the parameters.
"""

from __future__ import annotations

import math
import threading
import time

import pytest
from driver_helpers import LATCHED, NS, Harness
from harness import WAIT_S

from vel_gripper_common.modes import GripperMode
from vel_gripper_driver.settle import MAX_SETTLE_TIMEOUT_S
from vel_gripper_driver.state import Activity, FaultCode, SetpointSource
from vel_gripper_interfaces.msg import GripperStatus

pytestmark = pytest.mark.node

N_FOLDS = 10
CAP_KPA = 130.0
#: The FAST mock settles a step in tens of ms; a settle wait gets ample time on a loaded box.
SETTLE_S = 5.0
#: A slow stepper, so that a motion is still running while the test sends a request.
SLOW = {"mock.speed_mm_per_s": 20.0, "motion_timeout_s": 10.0}


@pytest.fixture
def h():
    harness = Harness()
    yield harness
    harness.close()


def assert_pressure_state(h: Harness, setpoint_kpa: float) -> None:
    """The setpoint reads ``setpoint_kpa`` in the controller, the status and the parameter."""
    assert h.snapshot.setpoint_kpa == setpoint_kpa
    h.wait_status(lambda s: s.setpoint_kpa == setpoint_kpa, f"setpoint {setpoint_kpa}")
    assert h.get_param("pressure_kpa") == setpoint_kpa


def assert_lock_state(h: Harness, free_folds: int, tip_free_folds: int = 3) -> None:
    """The lock in force is ``free_folds``; the tip preset stays ``tip_free_folds``."""
    mode = "tip" if free_folds < N_FOLDS else "full"
    assert h.snapshot.free_folds == free_folds and h.snapshot.mode.value == mode
    status = h.wait_status(lambda s: s.free_folds == free_folds, f"{free_folds} free folds")
    assert (status.mode, status.locked_folds) == (mode, N_FOLDS - free_folds)
    assert h.get_param("tip_free_folds") == tip_free_folds


def test_names_and_types(h):
    services = h.discovered(
        h.client.get_service_names_and_types,
        {f"{NS}/set_pressure", f"{NS}/set_effective_length"},
    )
    assert services[f"{NS}/set_pressure"] == ["vel_gripper_interfaces/srv/SetPressure"]
    assert services[f"{NS}/set_effective_length"] == [
        "vel_gripper_interfaces/srv/SetEffectiveLength"
    ]
    topics = h.discovered(h.node.get_topic_names_and_types, {f"{NS}/status"})
    assert topics[f"{NS}/status"] == ["vel_gripper_interfaces/msg/GripperStatus"]
    # Every publisher of status (a departing earlier driver's too) is latched.
    infos = h.node.get_publishers_info_by_topic(f"{NS}/status")
    assert infos and all(i.qos_profile.durability == LATCHED.durability for i in infos)
    assert all(i.qos_profile.reliability == LATCHED.reliability for i in infos)


# -- set_pressure ------------------------------------------------------------------------
#: A regulator that slews 0.1 kPa/s: a reply given at once reads the vented pressure
#: however loaded the machine (with the fast mock, a reply that took 0.1 s on a run beside
#: the CI runs read 3.3 kPa), and a reply that waited for the setpoint would never come.
CRAWLING_REGULATOR = {"mock.slew_kpa_per_s": 0.1, "tracking_timeout_s": 60.0}


def test_set_pressure_at_once_replies_with_the_last_reading_and_updates_the_parameter():
    h = Harness(**CRAWLING_REGULATOR)
    try:
        before = h.snapshot.pressure_kpa
        reply = h.set_pressure(45.0)
        assert reply.success and reply.message == "setpoint 45.0 kPa", reply.message
        # Replied at once: the reading is the vented one, nowhere near 45 kPa.
        assert reply.measured_kpa == pytest.approx(before, abs=3.0)
        assert h.get_param("pressure_kpa") == 45.0  # already when the reply arrives
        assert h.snapshot.setpoint_source is SetpointSource.SERVICE
        assert_pressure_state(h, 45.0)
    finally:
        h.close()


def test_set_pressure_with_a_settle_timeout_replies_once_within_the_band(h):
    reply = h.set_pressure(80.0, SETTLE_S)
    assert reply.success, reply.message
    assert "reached" in reply.message and "band ±5.0 kPa" in reply.message
    assert abs(reply.measured_kpa - 80.0) <= 5.0
    assert_pressure_state(h, 80.0)
    # Down again, to 0 (always accepted), with the same wait.
    reply = h.set_pressure(0.0, SETTLE_S)
    assert reply.success and reply.measured_kpa <= 5.0, reply.message
    assert_pressure_state(h, 0.0)


def test_set_pressure_settle_timeout_under_a_leak_names_the_timeout_and_the_reading():
    # A long tracking timeout: the leak keeps the pressure below the band without a fault,
    # so the wait runs into its own timeout.
    h = Harness(tracking_timeout_s=30.0)
    try:
        assert h.set_param("mock_faults", "leak").successful
        t0 = time.monotonic()
        reply = h.set_pressure(60.0, 0.5)
        elapsed = time.monotonic() - t0
        assert not reply.success
        assert "not reached within settle_timeout_s 0.5 s" in reply.message, reply.message
        assert f"measured {reply.measured_kpa:.1f} kPa" in reply.message
        assert 0.0 < reply.measured_kpa < 55.0  # the leak: 60 / (1 + 8 x 0.02) = 51.7 kPa
        assert 0.5 <= elapsed < 0.5 + WAIT_S / 2
        # The setpoint stays applied (the reply says so): the caller decides what next.
        assert_pressure_state(h, 60.0)
        assert not h.snapshot.faults
    finally:
        h.close()


def test_set_pressure_settle_wait_ends_early_when_a_fault_latches(h):
    # FAST: tracking_timeout_s 0.3, so the leak latches a tracking fault long before 5 s.
    assert h.set_param("mock_faults", "leak").successful
    t0 = time.monotonic()
    reply = h.set_pressure(60.0, SETTLE_S)
    assert not reply.success
    assert "pressure_tracking latched" in reply.message and "vented" in reply.message
    assert time.monotonic() - t0 < SETTLE_S
    assert_pressure_state(h, 0.0)  # the fault forced the setpoint to 0: the parameter too


@pytest.mark.parametrize(
    ("pressure", "settle", "words"),
    [
        (math.nan, 0.0, ["nan kPa is not finite", "[0, 130.0] kPa"]),
        (math.inf, 0.0, ["inf kPa is not finite", "[0, 130.0] kPa"]),
        (-math.inf, 0.0, ["-inf kPa is not finite", "[0, 130.0] kPa"]),
        (-1.0, 0.0, ["-1.0 kPa is negative", "[0, 130.0] kPa"]),
        (130.5, 0.0, ["130.5 kPa is above max_pressure_kpa 130.0 kPa"]),
        (60.0, -1.0, ["settle_timeout_s -1.0 s is negative", "[0, 60.0] s"]),
        (60.0, math.nan, ["settle_timeout_s nan s is not finite", "[0, 60.0] s"]),
        (60.0, math.inf, ["settle_timeout_s inf s is not finite", "[0, 60.0] s"]),
        (60.0, 61.0, ["settle_timeout_s 61.0 s is above the limit 60.0 s"]),
    ],
)
def test_bad_set_pressure_requests_are_refused_and_nothing_changes(h, pressure, settle, words):
    assert h.set_pressure(40.0, SETTLE_S).success
    seen = len(h.statuses)
    reply = h.set_pressure(pressure, settle)
    assert not reply.success
    for word in words:
        assert word in reply.message, reply.message
    assert reply.measured_kpa == pytest.approx(40.0, abs=5.0)  # the last reading
    assert_pressure_state(h, 40.0)
    assert h.snapshot.setpoint_source is SetpointSource.SERVICE and not h.snapshot.faults
    assert all(s.setpoint_kpa == 40.0 for s in h.statuses[seen:])
    assert MAX_SETTLE_TIMEOUT_S == 60.0


def test_set_pressure_is_refused_during_a_fault(h):
    assert h.set_param("mock_faults", "leak").successful
    assert not h.set_pressure(60.0, SETTLE_S).success  # latches pressure_tracking
    h.wait_status(lambda s: list(s.faults) == ["pressure_tracking"], "latched fault")
    reply = h.set_pressure(20.0)
    assert not reply.success
    assert "20.0 kPa refused: latched fault(s) pressure_tracking" in reply.message
    assert_pressure_state(h, 0.0)
    assert h.set_pressure(0.0).success  # 0 is always accepted, as for the parameter


def test_set_pressure_is_refused_during_a_motion():
    h = Harness(**SLOW)
    try:
        motion = threading.Thread(target=lambda: h.set_effective_length(3))
        motion.start()
        h.wait_for(lambda: h.snapshot.activity is Activity.SWITCHING, "motion running")
        reply = h.set_pressure(20.0, 1.0)
        assert not reply.success
        assert "20.0 kPa refused: busy switching to tip mode" in reply.message
        assert h.snapshot.setpoint_kpa == 0.0 and h.get_param("pressure_kpa") == 0.0
        motion.join(WAIT_S)
        assert h.snapshot.activity is Activity.IDLE
        assert_pressure_state(h, 0.0)
    finally:
        h.close()


def test_pressure_kpa_follows_every_source_of_the_setpoint(h):
    assert h.set_param("setpoint_timeout_s", 0.0).successful  # no watchdog on the stream
    assert h.set_param("pressure_kpa", 30.0).successful
    assert h.set_pressure(35.0).success
    assert h.get_param("pressure_kpa") == 35.0
    # The stream drives the setpoint: the parameter follows (within a publish period).
    from std_msgs.msg import Float64  # noqa: PLC0415

    h.setpoint_pub.publish(Float64(data=42.5))
    h.wait_for(lambda: h.get_param("pressure_kpa") == 42.5, "pressure_kpa follows the stream")
    assert h.snapshot.setpoint_source is SetpointSource.STREAM  # not re-applied as PARAM
    assert h.trigger("vent").success
    assert h.get_param("pressure_kpa") == 0.0  # updated before the vent reply


# -- set_effective_length ----------------------------------------------------------------
def test_set_effective_length_at_every_valid_fold_count(h):
    for free in (*range(1, N_FOLDS), N_FOLDS, 3):  # every lock, full, and back to a lock
        reply = h.set_effective_length(free)
        assert reply.success, (free, reply.message)
        assert (reply.free_folds, reply.locked_folds) == (free, N_FOLDS - free)
        mode = "tip" if free < N_FOLDS else "full"
        word = {3: "in tip mode", N_FOLDS: "in full mode"}.get(free, "at an effective length")
        assert f"now {word} ({free} free, {N_FOLDS - free} locked of {N_FOLDS})" in reply.message
        h.wait_for(lambda m=mode: h.modes[-1:] == [m], f"mode {mode}")
        # The tip preset stays 3 whatever lock is in force (issue 31: no 6-fold "tip mode").
        assert_lock_state(h, free)
    status = h.status()
    assert status is not None and status.tendon_engaged and not status.tendon_moving
    # The same fold again needs no motion.
    reply = h.set_effective_length(3)
    assert reply.success and "already in tip mode (3 free, 7 locked of 10)" in reply.message


@pytest.mark.parametrize("free", [0, N_FOLDS + 1, 255])
def test_out_of_range_fold_counts_are_refused(h, free):
    assert h.set_effective_length(5).success
    reply = h.set_effective_length(free)
    assert not reply.success
    assert f"free_folds {free} must be in [1, {N_FOLDS}] for {N_FOLDS} folds" in reply.message
    assert (reply.free_folds, reply.locked_folds) == (5, 5)
    assert_lock_state(h, 5)


def test_set_effective_length_is_refused_while_pressurised(h):
    assert h.set_effective_length(4).success
    assert h.set_pressure(50.0, SETTLE_S).success
    reply = h.set_effective_length(6)
    assert not reply.success
    assert "lock at 6 free, 4 locked of 10 refused: pressurised" in reply.message
    assert "setpoint 50.0 kPa, limit 3.0 kPa" in reply.message
    assert (reply.free_folds, reply.locked_folds) == (4, 6)
    assert_lock_state(h, 4)
    assert_pressure_state(h, 50.0)


def test_set_effective_length_is_refused_during_a_fault(h):
    assert h.set_param("mock_faults", "leak").successful
    assert not h.set_pressure(60.0, SETTLE_S).success
    h.wait_for(lambda: h.snapshot.faults, "latched fault")
    assert h.set_param("mock_faults", "none").successful
    h.wait_for(lambda: h.device.true_pressure_kpa() < 1.0, "vented")
    reply = h.set_effective_length(5)
    assert not reply.success and "latched fault(s) pressure_tracking" in reply.message
    assert_lock_state(h, N_FOLDS, 3)
    h.wait_for(lambda: h.trigger("recover").success, "recover", 5.0)
    assert h.set_effective_length(5).success


def test_set_effective_length_is_refused_while_another_motion_runs():
    h = Harness(**SLOW)
    try:
        first = []
        motion = threading.Thread(target=lambda: first.append(h.set_effective_length(2)))
        motion.start()
        h.wait_for(lambda: h.snapshot.activity is Activity.SWITCHING, "motion running")
        reply = h.set_effective_length(6)
        assert not reply.success and "busy switching to tip mode" in reply.message
        motion.join(WAIT_S)
        assert first and first[0].success, first
        assert_lock_state(h, 2)  # the first request's lock, not the refused one
    finally:
        h.close()


def test_set_tip_mode_locks_at_the_preset_not_at_the_last_effective_length(h):
    # Issue 31 item 8: a 6-free-fold lock is not "tip mode" and leaves the preset alone.
    reply = h.set_effective_length(6)
    assert reply.message == "now at an effective length (6 free, 4 locked of 10)"
    assert h.get_param("tip_free_folds") == 3
    assert h.set_tip_mode(True).message == "now in tip mode (3 free, 7 locked of 10)"
    assert_lock_state(h, 3)
    assert h.set_tip_mode(False).success


# -- status ------------------------------------------------------------------------------
def test_a_late_subscriber_gets_the_current_status(h):
    assert h.set_effective_length(4).success
    assert h.set_pressure(2.0).success
    late: list[GripperStatus] = []
    h.client.create_subscription(GripperStatus, f"{NS}/status", late.append, LATCHED)
    h.wait_for(lambda: late, "latched status")
    first = late[0]
    assert (first.mode, first.free_folds, first.locked_folds) == ("tip", 4, 6)
    assert first.setpoint_kpa == 2.0 and first.tendon_homed and first.tendon_engaged
    assert list(first.faults) == []


def test_status_is_published_on_change_between_steady_messages():
    h = Harness(status_rate_hz=0.1)  # steady messages 10 s apart
    try:
        h.wait_for(lambda: h.statuses, "initial status")
        t0 = time.monotonic()
        assert h.set_pressure(25.0).success
        h.wait_status(lambda s: s.setpoint_kpa == 25.0, "the change, long before 10 s")
        assert time.monotonic() - t0 < 5.0
        assert h.set_param("mock_faults", "leak").successful
        assert not h.set_pressure(60.0, SETTLE_S).success  # the leak latches a fault
        h.wait_status(lambda s: list(s.faults) == ["pressure_tracking"], "the fault")
        assert time.monotonic() - t0 < 9.0  # still before the first steady message
    finally:
        h.close()


def test_status_rate_parameter_sets_the_steady_rate(h):
    result = h.set_param("status_rate_hz", 1000.0)
    assert not result.successful and "1000.0" in result.reason
    assert h.set_param("status_rate_hz", 50.0).successful
    start = len(h.statuses)
    t0 = time.monotonic()
    h.wait_for(lambda: len(h.statuses) >= start + 25, "25 steady status messages")
    # 25 messages at 50 Hz take 0.5 s, at the default 10 Hz 2.5 s; the margin is for load.
    assert time.monotonic() - t0 < 2.0
    stamps = [s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in h.statuses[start:]]
    assert stamps == sorted(stamps)


def test_a_status_reports_a_latched_fault_and_its_clearing(h):
    assert h.set_param("mock_faults", "leak").successful
    assert h.set_param("pressure_kpa", 60.0).successful
    status = h.wait_status(lambda s: len(s.faults) > 0, "fault in status")
    assert list(status.faults) == [FaultCode.TRACKING.value] and status.setpoint_kpa == 0.0
    assert h.set_param("mock_faults", "none").successful
    h.wait_for(lambda: h.device.true_pressure_kpa() < 1.0, "vented")
    h.wait_for(lambda: h.trigger("recover").success, "recover", 5.0)
    h.wait_status(lambda s: list(s.faults) == [], "faults cleared")
    assert h.snapshot.mode is GripperMode.FULL
