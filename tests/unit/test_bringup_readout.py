"""What vel-gripper prints, from plain data (no ROS): the lock, joints, state, contacts,
faults and the controller's reason for a rejected GripperCommand goal."""

from __future__ import annotations

import math

import pytest

from vel_gripper_bringup.goal_check import command_check
from vel_gripper_bringup.readout import (
    contacts_text,
    joints_text,
    length_reply_text,
    lock_text,
    state_text,
)
from vel_gripper_bringup.state import (
    DiagnosticEntry,
    DriverStatus,
    GripperState,
    LengthReply,
)

PHYSICS = "/vel_gripper/sim: physics"


def status(free: int = 7, locked: int = 3, faults: tuple[str, ...] = ()) -> DriverStatus:
    return DriverStatus(
        mode="tip" if locked else "full",
        free_folds=free,
        locked_folds=locked,
        setpoint_kpa=60.0,
        measured_kpa=59.8,
        tendon_homed=True,
        tendon_engaged=bool(locked),
        tendon_moving=False,
        faults=faults,
        stamp_s=12.0,
    )


def physics(**values: str) -> DiagnosticEntry:
    return DiagnosticEntry(0, "running", values)


def test_a_lock_is_free_and_locked_folds():
    assert lock_text(6, 4) == "6 free, 4 locked folds"
    assert lock_text(10, 0) == "10 free, 0 locked folds (full mode)"
    assert "tip" not in lock_text(6, 4)  # a 6-free lock is not "tip mode"


def test_length_reply_states_the_lock_or_the_refusal_and_the_lock_that_stays():
    done = LengthReply(True, "now at an effective length (6 free, 4 locked of 10)", 6, 4)
    assert length_reply_text(done) == "now 6 free, 4 locked folds"
    same = LengthReply(True, "already at an effective length (6 free, 4 locked of 10)", 6, 4)
    assert length_reply_text(same) == "already 6 free, 4 locked folds"
    bad = LengthReply(False, "free_folds 0 must be in [1, 10] for 10 folds (...)", 10, 0)
    assert length_reply_text(bad) == (
        "refused: free_folds 0 must be in [1, 10] for 10 folds (...); "
        "the lock stays at 10 free, 0 locked folds (full mode)"
    )
    # The driver's own "refused" is not said twice.
    busy = LengthReply(False, "lock at 5 of 10 folds refused: pressurised (limit 3.0 kPa)", 8, 2)
    assert length_reply_text(busy).startswith("lock at 5 of 10 folds refused: pressurised")
    assert length_reply_text(busy).count("refused") == 1


def test_joints_are_a_table_of_rad_deg_velocity_and_effort():
    state = GripperState(
        joint_names=["left_fold_1", "left_fold_2"],
        joint_positions_rad=[math.pi / 6, 0.0],
        joint_velocities_rad_s=[0.01],  # shorter than the names: the rest is nan
        joint_efforts_nm=[0.099, 0.004],
        joint_stamp_s=3.25,
        joint_state_count=7,
    )
    sample = state.joint_sample()
    assert sample.count == 7 and len(sample.joints) == 2
    assert math.isnan(sample.joints[1].velocity_rad_s)
    lines = joints_text(sample).splitlines()
    assert lines[0] == "joint_states  stamp 3.250 s (sim time)  2 joints"
    header = "name position [rad] [deg] velocity [rad/s] effort [N*m]"
    assert lines[1].split() == header.split()
    assert lines[2].split() == ["left_fold_1", "0.5236", "30.0", "0.0100", "0.0990"]
    assert lines[3].split() == ["left_fold_2", "0.0000", "0.0", "nan", "0.0040"]


def test_state_shows_pressure_mode_lock_angles_contacts_and_faults():
    state = GripperState(
        pressure_kpa=59.8,
        mode="tip",
        joint_names=["left_fold_1", "right_fold_1"],
        joint_positions_rad=[0.5, 0.5],
        joint_state_count=1,
        diagnostics={PHYSICS: physics(object="block_202g", left_contact_length_m="0.00250")},
        diagnostic_count=1,
        status=status(),
        wrench=(0.0, 2.12, 0.0),
    )
    lines = state_text(state).splitlines()
    assert lines[0] == "pressure  59.8 kPa (setpoint 60.0 kPa)  mode tip"
    assert lines[1] == "lock      7 free, 3 locked folds; tendon homed, clamp engaged, still"
    assert lines[2] == "tip angle left 28.6 deg  right 28.6 deg"
    assert lines[3] == (
        "contacts  object block_202g touched (left 2.5 mm, right -); "
        "force on the object 2.12 N (x 0.00, y 2.12)"
    )
    assert lines[4:] == ["faults    latched none", "          diagnostics all OK"]


def test_state_names_latched_faults_and_warnings_and_what_is_missing():
    warn = DiagnosticEntry(1, "running at 0.45x real time, 1.0x requested", {})
    state = GripperState(
        pressure_kpa=0.0,
        mode="full",
        diagnostics={PHYSICS: warn},
        diagnostic_count=1,
        status=status(10, 0, faults=("leak",)),
    )
    text = state_text(state)
    assert "faults    latched leak; `vel-gripper recover`" in text
    assert f"WARN {PHYSICS}: running at 0.45x real time" in text
    assert "tip angle - (no joint_states)" in text
    bare = state_text(GripperState())
    assert "lock      - (no driver status)" in bare
    assert "contacts  - (no sim physics diagnostic: is the sim running?)" in bare


def test_contacts_show_the_fingers_pressing_on_each_other_and_other_contact_keys():
    entry = physics(
        object="none",
        left_contact_length_m="0.00000",
        right_contact_length_m="0.00000",
        finger_contact_force_n="0.840",
        finger_contacts="1",
        palm_contact_n="2.0",
        mode="full",
    )
    contacts = GripperState(diagnostics={PHYSICS: entry}).contacts()
    assert contacts.finger_force_n == 0.84
    assert contacts.other == {"palm_contact_n": "2.0"}  # a key the sim adds appears unchanged
    assert not contacts.touching and contacts.object_force_n is None
    assert contacts_text(contacts) == (
        "no object (left 0.0 mm, right 0.0 mm); fingers press on each other with 0.84 N; "
        "palm_contact_n 2.0"
    )
    apart = physics(object="none", finger_contact_force_n="0.000", mode="full")
    text = contacts_text(GripperState(diagnostics={PHYSICS: apart}).contacts())
    assert text.endswith("; fingers apart")


@pytest.mark.parametrize(
    ("position", "effort", "locked", "words"),
    [
        (5.0, 0.0, 0, "position 5.0 rad is outside the reachable range [0, 3.2"),
        (5.0, 0.0, 0, "(10 free folds, cap 130 kPa)"),
        (2.0, 0.0, 7, "(3 free folds, cap 130 kPa)"),
        (math.nan, 0.0, 0, "position nan rad is not finite"),
        (0.5, -1.0, 0, "max_effort -1.0 N*m is negative; the limit is 0 (none)"),
    ],
)
def test_the_controller_s_reason_for_a_rejected_goal_names_value_and_limit(
    position, effort, locked, words
):
    reason = command_check(position, effort, locked, 130.0)
    assert reason is not None and words in reason


def test_a_goal_the_controller_accepts_has_no_reason():
    assert command_check(0.5, 0.0, 0, 130.0) is None
    # A lower cap narrows the range: the same goal is then out of reach.
    assert command_check(3.0, 0.0, 0, 130.0) is None
    reason = command_check(3.0, 0.0, 0, 40.0)
    assert reason is not None and "cap 40 kPa" in reason
