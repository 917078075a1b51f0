"""Position/effort statics, goal checks, the ParallelGripperCommand mapping, the estimate."""

from __future__ import annotations

import math

import pytest

from vel_gripper_common.names import joint_names
from vel_gripper_controller import (
    CommandParams,
    GripperCommandCore,
    JointStateData,
    Measurement,
    PositionGoal,
    Rejection,
    estimate_joint_positions,
    parallel_goal,
    parallel_state,
)
from vel_gripper_controller.statics import (
    blocked_moment_nm,
    contact_moment_nm,
    pressure_for_effort_kpa,
    reachable_range_rad,
)
from vel_gripper_model import FingerModel

MODEL = FingerModel()
N = MODEL.geometry.n_folds
CAP_KPA = 130.0
TOP_FULL = float(MODEL.angle(CAP_KPA * 1e3, 0))
TOP_TIP = float(MODEL.angle(CAP_KPA * 1e3, 7))


# -- goal rejection: each reason names the value and the limit ------------------------
@pytest.mark.parametrize(
    ("position", "effort", "field", "texts"),
    [
        (math.nan, 0.0, "position", ["nan", "not finite"]),
        (math.inf, 0.0, "position", ["inf", "not finite"]),
        (-math.inf, 0.0, "position", ["-inf"]),
        (-0.1, 0.0, "position", ["-0.1", f"[0, {TOP_FULL:.6g}] rad", "cap 130 kPa"]),
        (TOP_FULL + 0.01, 0.0, "position", [f"{TOP_FULL + 0.01!r}", f"{TOP_FULL:.6g}"]),
        (1.0, math.nan, "max_effort", ["nan", "not finite"]),
        (1.0, math.inf, "max_effort", ["inf"]),
        (1.0, -0.5, "max_effort", ["-0.5", "negative", "limit is 0"]),
    ],
)
def test_goal_rejections(position, effort, field, texts):
    core = GripperCommandCore(MODEL, clock=lambda: 0.0)
    before = core.setpoint_kpa
    rejection = core.accept(PositionGoal(position, effort))
    assert isinstance(rejection, Rejection) and rejection.field == field
    for text in texts:
        assert text in rejection.reason, (text, rejection.reason)
    assert core.active_goal is None and core.setpoint_kpa == before


def test_range_edges_are_accepted():
    core = GripperCommandCore(MODEL, clock=lambda: 0.0)
    assert core.check(PositionGoal(0.0)) is None
    assert core.check(PositionGoal(TOP_FULL)) is None
    assert reachable_range_rad(MODEL, 7, CAP_KPA) == (0.0, pytest.approx(TOP_TIP))


def test_tip_mode_range_is_shorter():
    core = GripperCommandCore(MODEL, clock=lambda: 0.0, locked_folds=7)
    rejection = core.check(PositionGoal(TOP_TIP + 0.01))
    assert rejection is not None and f"{TOP_TIP:.6g}" in rejection.reason
    assert "3 free folds" in rejection.reason


def test_lower_cap_shrinks_the_range():
    core = GripperCommandCore(MODEL, CommandParams(max_pressure_kpa=50.0), clock=lambda: 0.0)
    top = float(MODEL.angle(50e3, 0))
    assert core.check(PositionGoal(top)) is None
    rejection = core.check(PositionGoal(top + 0.01))
    assert rejection is not None and "cap 50 kPa" in rejection.reason


@pytest.mark.parametrize(
    ("kwargs", "text"),
    [
        ({"goal_tolerance_rad": 0.0}, "goal_tolerance_rad = 0.0 rad must be in [0.0001, 0.5]"),
        ({"goal_tolerance_rad": math.nan}, "goal_tolerance_rad = nan"),
        ({"stall_velocity_threshold_rad_s": -1.0}, "stall_velocity_threshold_rad_s = -1.0"),
        ({"stall_timeout_s": math.inf}, "stall_timeout_s = inf s must be in [0, 60] s"),
        ({"max_pressure_kpa": 0.0}, "max_pressure_kpa = 0.0 kPa must be in [1, 470] kPa"),
    ],
)
def test_params_are_validated(kwargs, text):
    with pytest.raises(ValueError, match=None) as info:
        CommandParams(**kwargs)
    assert text in str(info.value)


def test_cap_above_the_model_domain_is_refused():
    small = FingerModel(max_fold_angle_rad=0.1)  # domain ends far below 130 kPa
    with pytest.raises(ValueError, match="above the model's domain limit"):
        GripperCommandCore(small)


# -- effort --------------------------------------------------------------------------
def test_effort_is_the_blocked_moment_when_held_straight_and_zero_when_free():
    p_kpa = 80.0
    phi_free = float(MODEL.fold_angle(p_kpa * 1e3))
    assert contact_moment_nm(MODEL, p_kpa, 0.0) == pytest.approx(blocked_moment_nm(MODEL, p_kpa))
    assert contact_moment_nm(MODEL, p_kpa, phi_free) == pytest.approx(0.0, abs=1e-12)
    # Between the two it falls monotonically: the wall takes up more of the air moment.
    mid = [contact_moment_nm(MODEL, p_kpa, f * phi_free) for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
    assert mid == sorted(mid, reverse=True)


def test_max_effort_bounds_every_fold_moment():
    effort = 0.15
    p_kpa = pressure_for_effort_kpa(MODEL, effort)
    for phi in (0.0, 0.05, 0.1, 0.2):
        assert contact_moment_nm(MODEL, p_kpa, phi) <= effort + 1e-12
    assert pressure_for_effort_kpa(MODEL, 0.0) == math.inf


# -- the model-based estimate ---------------------------------------------------------
@pytest.mark.parametrize("locked", [0, 7, N])
def test_estimate_joint_positions(locked):
    est = estimate_joint_positions(MODEL, 100.0, locked)
    assert list(est) == joint_names(N)
    phi = float(MODEL.fold_angle(100e3))
    for finger in ("left", "right"):
        folds = [est[f"{finger}_fold_{i + 1}"] for i in range(N)]
        assert folds[:locked] == [0.0] * locked
        assert folds[locked:] == pytest.approx([phi] * (N - locked))
        assert sum(folds) == pytest.approx(float(MODEL.angle(100e3, locked)))


def test_estimate_clamps_noise_and_rejects_bad_values():
    assert set(estimate_joint_positions(MODEL, -0.3, 0).values()) == {0.0}
    with pytest.raises(ValueError, match="nan"):
        estimate_joint_positions(MODEL, math.nan, 0)
    with pytest.raises(ValueError, match="locked_folds = 11"):
        estimate_joint_positions(MODEL, 10.0, 11)


def test_measurement_from_joint_state():
    names = [*joint_names(N), "other_joint"]
    positions = [0.1] * (2 * N) + [5.0]
    m = Measurement.from_joint_state(50.0, 7, names, positions, N)
    assert m.tip_angles_rad() == (pytest.approx(0.1 * N), pytest.approx(0.1 * N))
    assert m.base_fold_angle_rad("left") == pytest.approx(0.1)
    partial = Measurement.from_joint_state(50.0, 0, names[:N], positions[:N], N)
    assert partial.right_folds_rad is None and partial.tip_angles_rad() is None


# -- ParallelGripperCommand -------------------------------------------------------------
def test_parallel_single_position_without_names_drives_both():
    goal = parallel_goal(JointStateData((), (1.2,)), 0.02, "p")
    assert isinstance(goal, PositionGoal)
    assert goal.fingers == ("left", "right") and goal.position_rad == 1.2 and goal.goal_id == "p"


def test_parallel_named_fingers_and_effort():
    cmd = JointStateData(("left_finger", "right_finger"), (1.0, 1.01), (), (0.2, 0.1))
    goal = parallel_goal(cmd, 0.02)
    assert isinstance(goal, PositionGoal)
    assert goal.position_rad == pytest.approx(1.005) and goal.max_effort_nm == 0.1
    one = parallel_goal(JointStateData(("right_finger",), (0.5,)), 0.02)
    assert isinstance(one, PositionGoal) and one.fingers == ("right",)


@pytest.mark.parametrize(
    ("cmd", "field", "text"),
    [
        (JointStateData(("left_finger", "right_finger"), (0.5, 1.5)), "position",
         "differ by 1 rad, more than the goal tolerance 0.02 rad: one pressure feeds both"),
        (JointStateData(("left_fold_1",), (0.5,)), "name", "['left_finger', 'right_finger']"),
        (JointStateData(("left_finger", "left_finger"), (0.5, 0.5)), "name", "distinct"),
        (JointStateData(("left_finger",), (0.5, 0.6)), "position", "2 positions for 1"),
        (JointStateData((), (0.5, 0.6)), "position", "exactly 1 position"),
        (JointStateData((), ()), "position", "got 0"),
        (JointStateData((), (math.nan,)), "position", "[nan] rad is not finite"),
        (JointStateData((), (0.5,), (), (-1.0,)), "effort", "[-1.0] must be finite and >= 0"),
        (JointStateData((), (0.5,), (math.inf,)), "velocity", "[inf]"),
    ],
)  # fmt: skip
def test_parallel_rejections(cmd, field, text):
    rejection = parallel_goal(cmd, 0.02)
    assert isinstance(rejection, Rejection) and rejection.field == field
    assert text in rejection.reason, rejection.reason


def test_parallel_out_of_range_is_refused_by_the_core():
    goal = parallel_goal(JointStateData(("left_finger",), (TOP_FULL + 1.0,)), 0.02)
    assert isinstance(goal, PositionGoal)
    rejection = GripperCommandCore(MODEL, clock=lambda: 0.0).check(goal)
    assert rejection is not None and "outside the reachable range" in rejection.reason


def test_parallel_state_lists_the_goal_fingers():
    core = GripperCommandCore(MODEL, clock=lambda: 0.0)
    goal = PositionGoal(1.0, fingers=("right",))
    core.accept(goal)
    fb = core.step(Measurement.from_model(MODEL, 40.0, 0), now=0.1).feedback
    assert fb is not None
    state, stalled, reached = parallel_state(fb, goal)
    assert state.name == ("right_finger",) and state.position == (fb.positions_rad["right"],)
    assert not stalled and not reached
