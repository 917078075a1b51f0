"""GripperCommandCore and GraspCore, stepped against a simulated plant on a fake clock.

The plant: a first-order regulator (optionally leaking: it settles at a fraction of the
command), fingers that bend as the model says for the measured pressure, and optionally
an object that stops a finger's tip at a given angle (its folds share the shortfall).
A lagging plant runs its own clock slower than the wall (a sim behind real time) and its
fingers follow the pressure with a time constant on that clock; it stamps its angles.
"""

from __future__ import annotations

import math

import pytest
from harness import FakeClock

from vel_gripper_common.modes import GripperMode
from vel_gripper_controller import (
    CommandParams,
    GraspCore,
    GraspGoal,
    GraspParams,
    GraspPhase,
    GripperCommandCore,
    Measurement,
    Outcome,
    PositionGoal,
)
from vel_gripper_controller.statics import blocked_moment_nm, pressure_for_effort_kpa
from vel_gripper_model import FingerModel, choose_effective_length

DT_S = 0.02
MODEL = FingerModel()
N = MODEL.geometry.n_folds


class Plant:
    """Regulator + fingers. ``leak``: the fraction of the command the pressure settles at."""

    def __init__(
        self,
        tau_s: float = 0.15,
        leak: float = 1.0,
        block_rad: dict[str, float] | None = None,
        locked: int = 0,
        plant_rate: float | None = None,
        finger_tau_s: float = 0.05,
    ) -> None:
        """``plant_rate``: plant seconds per wall second for a lagging plant (None: the
        fingers follow the pressure at once and the angles are unstamped)."""
        self.tau_s, self.leak, self.block = tau_s, leak, block_rad or {}
        self.setpoint_kpa = 0.0
        self.pressure_kpa = 0.0
        self.locked = locked
        self.plant_rate, self.finger_tau_s = plant_rate, finger_tau_s
        self.plant_s = 0.0
        self.fold_rad = 0.0  # a free fold's angle, lagging plant only

    def advance(self, dt: float) -> None:
        target = self.leak * self.setpoint_kpa
        self.pressure_kpa += (target - self.pressure_kpa) * (1.0 - math.exp(-dt / self.tau_s))
        if self.plant_rate is not None:
            dt_plant = self.plant_rate * dt
            self.plant_s += dt_plant
            gap = self._free_fold_rad() - self.fold_rad
            self.fold_rad += gap * (1.0 - math.exp(-dt_plant / self.finger_tau_s))

    def _free_fold_rad(self) -> float:
        return float(MODEL.fold_angle(max(self.pressure_kpa, 0.0) * 1e3))

    def folds(self, finger: str) -> tuple[float, ...]:
        free = N - self.locked
        phi = self._free_fold_rad() if self.plant_rate is None else self.fold_rad
        if finger in self.block:
            phi = min(phi, self.block[finger] / free)
        return tuple(0.0 if i < self.locked else phi for i in range(N))

    def measure(self) -> Measurement:
        stamp = None if self.plant_rate is None else self.plant_s
        return Measurement(
            self.pressure_kpa, self.locked, self.folds("left"), self.folds("right"), stamp_s=stamp
        )


def run_command(core: GripperCommandCore, plant: Plant, clock: FakeClock, max_s: float = 10.0):
    """Step until a result comes out; the (results, last feedback)."""
    fb = None
    for _ in range(int(max_s / DT_S)):
        out = core.step(plant.measure())
        plant.setpoint_kpa = out.setpoint_kpa
        fb = out.feedback or fb
        if out.results:
            return out.results, fb
        clock.advance(DT_S)
        plant.advance(DT_S)
    raise AssertionError(f"no result within {max_s} s; last feedback {fb}")


@pytest.fixture
def core(fake_clock):
    return GripperCommandCore(MODEL, CommandParams(), clock=fake_clock)


# -- GripperCommand ----------------------------------------------------------------------
def test_reached_goal_within_tolerance(core, fake_clock):
    plant = Plant()
    goal = PositionGoal(1.5, goal_id="g1")
    assert core.accept(goal) is None
    expected_kpa = float(MODEL.pressure_for_angle(1.5, 0)) / 1e3
    assert core.setpoint_kpa == pytest.approx(expected_kpa)
    (result,), fb = run_command(core, plant, fake_clock)
    assert result.goal_id == "g1"
    assert result.outcome is Outcome.SUCCEEDED and result.reached_goal and not result.stalled
    assert abs(result.position_rad - 1.5) < core.params.goal_tolerance_rad
    assert abs(fb.positions_rad["left"] - 1.5) < core.params.goal_tolerance_rad
    assert fb.effort_nm == pytest.approx(0.0, abs=1e-9)  # free bending presses on nothing


def test_not_reached_until_within_tolerance(fake_clock):
    """A tight tolerance is not met while the regulator still lags."""
    core = GripperCommandCore(MODEL, CommandParams(goal_tolerance_rad=1e-3), clock=fake_clock)
    plant = Plant()
    core.accept(PositionGoal(1.0))
    out = core.step(plant.measure())
    assert out.feedback is not None and not out.feedback.reached_goal and not out.results
    (result,), _ = run_command(core, plant, fake_clock)
    assert result.outcome is Outcome.SUCCEEDED
    assert abs(result.position_rad - 1.0) < 1e-3


def test_stall_on_a_blocked_finger(core, fake_clock):
    """An object stops the left finger at 0.8 rad short of a 2.0 rad goal: stalled, aborted,
    with an effort (contact moment) that only a blocked fold gives."""
    plant = Plant(block_rad={"left": 0.8})
    core.accept(PositionGoal(2.0, goal_id="s"))
    (result,), fb = run_command(core, plant, fake_clock)
    assert result.outcome is Outcome.ABORTED
    assert result.stalled and not result.reached_goal
    assert "stalled" in result.reason and "short of the goal 2.0000 rad" in result.reason
    assert fb.positions_rad["left"] == pytest.approx(0.8)
    assert fb.efforts_nm["left"] > 0.05 and fb.efforts_nm["right"] == pytest.approx(0, abs=1e-9)
    # The setpoint stays at the goal's pressure: it keeps squeezing, as upstream.
    assert core.setpoint_kpa == pytest.approx(float(MODEL.pressure_for_angle(2.0, 0)) / 1e3)


class JitteryPlant(Plant):
    """The sim's contact jitter: the blocked tip angle wanders by +-3 mrad from step to step
    (measured there at 100 kPa with 0.2 kPa of pressure noise)."""

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self.step = 0

    def folds(self, finger: str) -> tuple[float, ...]:
        self.step += 1
        jitter = 0.003 * (1 if self.step % 4 < 2 else -1) / (N - self.locked)
        return tuple(f + jitter for f in super().folds(finger))


def test_a_stall_is_found_through_contact_jitter(fake_clock):
    """Step-to-step the jitter reads as 0.3 rad/s, far above the threshold; over the
    velocity window it averages out."""
    core = GripperCommandCore(MODEL, CommandParams(), clock=fake_clock)
    core.accept(PositionGoal(2.0))
    (result,), _ = run_command(core, JitteryPlant(block_rad={"left": 0.8}), fake_clock)
    assert result.stalled and result.outcome is Outcome.ABORTED
    one_step = GripperCommandCore(MODEL, CommandParams(velocity_window_s=0.0), clock=fake_clock)
    one_step.accept(PositionGoal(2.0))
    with pytest.raises(AssertionError, match="no result within"):
        run_command(one_step, JitteryPlant(block_rad={"left": 0.8}), fake_clock, max_s=5.0)


def test_stall_waits_for_the_timeout(fake_clock):
    core = GripperCommandCore(MODEL, CommandParams(stall_timeout_s=3.0), clock=fake_clock)
    plant = Plant(block_rad={"left": 0.3, "right": 0.3})
    start = fake_clock()
    core.accept(PositionGoal(2.0))
    run_command(core, plant, fake_clock)
    assert fake_clock() - start > 3.0


def test_allow_stalling_succeeds(fake_clock):
    core = GripperCommandCore(MODEL, CommandParams(allow_stalling=True), clock=fake_clock)
    core.accept(PositionGoal(2.0))
    (result,), _ = run_command(core, Plant(block_rad={"right": 0.5}), fake_clock)
    assert result.outcome is Outcome.SUCCEEDED and result.stalled


def test_max_effort_limits_the_pressure_and_stalls(core, fake_clock):
    max_effort = 0.1  # N*m: below the 2.0 rad goal's blocked moment
    limit_kpa = pressure_for_effort_kpa(MODEL, max_effort)
    assert blocked_moment_nm(MODEL, limit_kpa) == pytest.approx(max_effort)
    core.accept(PositionGoal(2.0, max_effort_nm=max_effort))
    assert core.setpoint_kpa == pytest.approx(limit_kpa)
    (result,), _ = run_command(core, Plant(), fake_clock)
    assert result.outcome is Outcome.ABORTED and result.stalled
    assert "max_effort 0.1 N*m limits the pressure" in result.reason


def test_preemption_aborts_the_old_goal(core, fake_clock):
    plant = Plant()
    core.accept(PositionGoal(2.0, goal_id="old"))
    for _ in range(5):
        plant.setpoint_kpa = core.step(plant.measure()).setpoint_kpa
        fake_clock.advance(DT_S)
        plant.advance(DT_S)
    assert core.accept(PositionGoal(0.5, goal_id="new")) is None
    out = core.step(plant.measure())
    (old,) = out.results
    assert old.goal_id == "old" and old.outcome is Outcome.ABORTED
    assert "preempted by goal new" in old.reason
    assert core.active_goal is not None and core.active_goal.goal_id == "new"
    (new,), _ = run_command(core, plant, fake_clock)
    assert new.goal_id == "new" and new.outcome is Outcome.SUCCEEDED


def test_refused_goal_does_not_preempt(core):
    core.accept(PositionGoal(1.0, goal_id="a"))
    assert core.accept(PositionGoal(math.nan, goal_id="b")) is not None
    assert core.active_goal is not None and core.active_goal.goal_id == "a"


def test_cancel_holds_the_pressure_now(core, fake_clock):
    plant = Plant()
    core.accept(PositionGoal(2.5, goal_id="c"))
    for _ in range(10):
        plant.setpoint_kpa = core.step(plant.measure()).setpoint_kpa
        fake_clock.advance(DT_S)
        plant.advance(DT_S)
    now_kpa = plant.pressure_kpa
    core.step(plant.measure())
    result = core.cancel("c")
    assert result is not None and result.outcome is Outcome.CANCELED
    assert core.setpoint_kpa == pytest.approx(now_kpa)
    assert core.setpoint_kpa < float(MODEL.pressure_for_angle(2.5, 0)) / 1e3 - 10.0
    assert core.active_goal is None
    assert core.step(plant.measure()).feedback is None  # no goal: no feedback
    assert core.cancel("c") is None  # nothing left to cancel


def test_cancel_of_another_goal_changes_nothing(core):
    core.accept(PositionGoal(1.0, goal_id="a"))
    before = core.setpoint_kpa
    assert core.cancel("other") is None
    assert core.active_goal is not None and core.setpoint_kpa == before


def test_lock_change_aborts(core, fake_clock):
    plant = Plant()
    core.accept(PositionGoal(1.0, goal_id="l"))
    plant.locked = 7
    (result,) = core.step(plant.measure()).results
    assert result.outcome is Outcome.ABORTED and "from 0 to 7 locked folds" in result.reason


def test_tip_mode_goal_uses_the_lock(fake_clock):
    core = GripperCommandCore(MODEL, clock=fake_clock, locked_folds=7)
    rejection = core.accept(PositionGoal(1.5))  # beyond 3 free folds at 130 kPa
    assert rejection is not None and "3 free folds" in rejection.reason
    assert core.accept(PositionGoal(0.6)) is None
    assert core.setpoint_kpa == pytest.approx(float(MODEL.pressure_for_angle(0.6, 7)) / 1e3)
    (result,), _ = run_command(core, Plant(locked=7), fake_clock)
    assert result.outcome is Outcome.SUCCEEDED


def test_hardware_without_angles_uses_the_estimate(core, fake_clock):
    """No joint states: position from the model at the measured pressure (effort 0)."""
    plant = Plant()
    core.accept(PositionGoal(1.2))
    for _ in range(200):
        out = core.step(Measurement(plant.pressure_kpa, 0))
        plant.setpoint_kpa = out.setpoint_kpa
        if out.results:
            break
        fake_clock.advance(DT_S)
        plant.advance(DT_S)
    assert out.feedback is not None and out.feedback.estimated
    assert out.results[0].outcome is Outcome.SUCCEEDED


# -- Grasp -------------------------------------------------------------------------------
def run_grasp(core: GraspCore, plant: Plant, clock: FakeClock, max_s: float = 40.0):
    """Drive the plant as the node would; the (result, the steps seen)."""
    steps = []
    for _ in range(int(max_s / DT_S)):
        step = core.step(plant.measure())
        steps.append(step)
        c = step.commands
        if c.vent:
            plant.setpoint_kpa = 0.0
        if c.free_folds is not None:
            plant.locked = N - c.free_folds
        if c.setpoint_kpa is not None:
            plant.setpoint_kpa = c.setpoint_kpa
        if step.result is not None:
            return step.result, steps
        clock.advance(DT_S)
        plant.advance(DT_S)
    raise AssertionError(f"no grasp result within {max_s} s; phase {core.phase}")


def phases(steps) -> list[GraspPhase]:
    seen: list[GraspPhase] = []
    for s in steps:
        if not seen or seen[-1] != s.feedback.phase:
            seen.append(s.feedback.phase)
    return seen


@pytest.fixture
def grasp(fake_clock):
    return GraspCore(MODEL, GraspParams(), clock=fake_clock)


def test_grasp_full_mode_holds(grasp, fake_clock):
    plant = Plant(block_rad={"left": 1.0, "right": 1.0}, locked=7)  # starts in tip mode
    plant.pressure_kpa = 40.0
    assert grasp.accept(GraspGoal("full", hold_margin_kpa=15.0, goal_id="G")) is None
    result, steps = run_grasp(grasp, plant, fake_clock)
    assert result.held, result.message
    assert phases(steps) == [
        GraspPhase.VENT, GraspPhase.MODE, GraspPhase.RAMP, GraspPhase.CONFIRM,
        GraspPhase.CONTACT, GraspPhase.HOLD,
    ]  # fmt: skip
    assert result.mode is GripperMode.FULL and result.free_folds == N and result.locked_folds == 0
    assert result.contact_pressure_kpa is not None and result.hold_pressure_kpa is not None
    assert result.hold_pressure_kpa == pytest.approx(result.contact_pressure_kpa + 15.0)
    # Contact came after the free angle exceeded the block by the deficit rule, not before.
    free = float(MODEL.angle(result.contact_pressure_kpa * 1e3, 0))
    assert free - 1.0 > 0.08
    assert any(s.feedback.left_contact and s.feedback.right_contact for s in steps)
    assert plant.setpoint_kpa == pytest.approx(result.hold_pressure_kpa)
    assert result.goal_id == "G"


def test_grasp_lagging_plant_is_not_contact(grasp, fake_clock):
    """A plant at a fifth of real time lags the ramp by ~0.16 rad, more than the contact
    limit below ~60 kPa: the shortfall must be confirmed on the plant's clock, so the
    fingers catch up and the ramp goes on (without CONFIRM: 'contact' at a few kPa)."""
    plant = Plant(plant_rate=0.2)
    grasp.accept(GraspGoal("full", max_pressure_kpa=60.0))
    result, steps = run_grasp(grasp, plant, fake_clock, max_s=30.0)
    assert not result.held and result.message == "no contact up to 60 kPa"
    assert GraspPhase.CONFIRM in phases(steps)  # the lag did look like contact


def test_grasp_lagging_plant_finds_the_real_contact(grasp, fake_clock):
    plant = Plant(plant_rate=0.2, block_rad={"left": 1.0, "right": 1.0})
    grasp.accept(GraspGoal("full"))
    result, _ = run_grasp(grasp, plant, fake_clock, max_s=30.0)
    assert result.held, result.message
    assert result.contact_pressure_kpa is not None
    # The blocked tips fall short of free bending by the rule's limit: the confirmed
    # contact pressure is past the one that bends a free tip to the block.
    free = float(MODEL.angle(result.contact_pressure_kpa * 1e3, 0))
    assert free - 1.0 > 0.08


def test_grasp_tip_mode_holds(grasp, fake_clock):
    plant = Plant(block_rad={"left": 0.4, "right": 0.4})
    grasp.accept(GraspGoal("tip"))
    result, steps = run_grasp(grasp, plant, fake_clock)
    assert result.held, result.message
    assert result.mode is GripperMode.TIP and result.free_folds == 3 and result.locked_folds == 7
    assert plant.locked == 7
    assert [s.commands.free_folds for s in steps if s.commands.free_folds is not None] == [3]


@pytest.mark.parametrize("width_m", [0.01, 0.02, 0.03, 0.05])
def test_auto_takes_the_models_lock_choice(grasp, width_m):
    lock = grasp.resolve(GraspGoal("auto", object_width_m=width_m))
    choice = choose_effective_length(
        MODEL, opening_m=grasp.params.opening_m, max_pressure_pa=130e3, width_m=width_m
    )
    assert lock.locked_folds == choice.locked_folds > 0  # at a 60 mm opening: never full
    assert lock.mode is GripperMode.TIP
    assert lock.why.startswith("auto: ") and f"{choice.locked_folds} locked" in lock.why


def test_auto_uses_the_placement_error_it_is_given(fake_clock):
    """At a 60 mm opening a 55 mm object takes 5 locked at the model's placement alone and
    6 within the default 1 mm (5 locked rates lower 1 mm off); a bad error is refused."""
    goal = GraspGoal("auto", object_width_m=0.055)
    exact = GraspCore(MODEL, GraspParams(placement_error_m=0.0), clock=fake_clock)
    assert exact.resolve(goal).locked_folds == 5
    robust = GraspCore(MODEL, GraspParams(), clock=fake_clock).resolve(goal)
    assert robust.locked_folds == 6 and "at every placement within +-1 mm" in robust.why
    for bad in (-1e-3, 5e-3, math.nan):
        with pytest.raises(
            ValueError, match=r"placement_error_m = .* must be finite and in \[0, 0.005\)"
        ):
            GraspParams(placement_error_m=bad)


@pytest.mark.parametrize(
    ("width_m", "words"), [(0.0, "width unknown"), (0.07, "full mode (")]
)  # fmt: skip
def test_auto_falls_back_to_full_mode_with_the_reason(grasp, width_m, words):
    lock = grasp.resolve(GraspGoal("auto", object_width_m=width_m))
    assert (lock.mode, lock.locked_folds) == (GripperMode.FULL, 0) and words in lock.why


def test_a_fixed_mode_ignores_the_width(grasp):
    assert grasp.resolve(GraspGoal("tip", object_width_m=0.07)).locked_folds == N - 3
    assert grasp.resolve(GraspGoal("full", object_width_m=0.01)).locked_folds == 0


def test_grasp_auto_locks_as_the_model_chose_and_says_why(grasp, fake_clock):
    plant = Plant(block_rad={"left": 0.4, "right": 0.4})
    grasp.accept(GraspGoal("auto", object_width_m=0.02))
    result, _ = run_grasp(grasp, plant, fake_clock)
    assert result.held, result.message
    assert result.mode is GripperMode.TIP and plant.locked == result.locked_folds
    assert grasp.lock is not None and grasp.lock.locked_folds == plant.locked
    assert "; auto: " in result.message and f"{plant.locked} locked" in result.message


def test_grasp_fails_on_a_leak(grasp, fake_clock):
    """The pressure settles at half its command: the grasp fails at the lag timeout, vents."""
    plant = Plant(leak=0.5, block_rad={"left": 1.0, "right": 1.0})
    grasp.accept(GraspGoal("full"))
    start = fake_clock()
    result, steps = run_grasp(grasp, plant, fake_clock)
    assert not result.held
    assert "lags its command" in result.message and "leak" in result.message
    assert fake_clock() - start > grasp.params.lag_timeout_s
    assert steps[-1].commands.vent and steps[-1].commands.setpoint_kpa == 0.0
    assert grasp.phase is GraspPhase.FAILED


def test_grasp_fails_without_contact(fake_clock):
    core = GraspCore(MODEL, GraspParams(), clock=fake_clock)
    core.accept(GraspGoal("full", max_pressure_kpa=40.0))
    result, _ = run_grasp(core, Plant(), fake_clock)
    assert not result.held and result.message == "no contact up to 40 kPa"


def _grasp_with_gap(grasp, fake_clock, plant, gap_from_kpa, gap_s):
    """Step a grasp; from ``gap_from_kpa`` on, the fold angles are missing (the model's
    estimate) for ``gap_s``. Returns the result and the setpoints during the gap."""
    gap_start = None
    during_gap = []
    for _ in range(4000):
        missing = plant.pressure_kpa >= gap_from_kpa and (
            gap_start is None or fake_clock.t - gap_start < gap_s
        )
        if missing and gap_start is None:
            gap_start = fake_clock.t
        m = Measurement.from_model(MODEL, plant.pressure_kpa, plant.locked) if missing else None
        step = grasp.step(m or plant.measure())
        if step.commands.setpoint_kpa is not None:
            plant.setpoint_kpa = step.commands.setpoint_kpa
            if missing:
                during_gap.append(step.commands.setpoint_kpa)
        if step.result:
            return step.result, during_gap, fake_clock.t - (gap_start or fake_clock.t)
        fake_clock.advance(DT_S)
        plant.advance(DT_S)
    raise AssertionError("no grasp result")


def test_grasp_fails_without_measured_angles(grasp, fake_clock):
    grasp.accept(GraspGoal("full"))
    result, _, after_s = _grasp_with_gap(grasp, fake_clock, Plant(), 0.0, math.inf)
    assert "no measured joint states for 2 s" in result.message
    assert after_s >= grasp.params.joint_state_wait_s  # it waited for them first


def test_a_short_gap_in_the_joint_states_holds_the_ramp_and_the_grasp_goes_on(grasp, fake_clock):
    """Under load the sim's stream paused while a first grasp ramped, and the grasp
    failed "no measured joint states" at once."""
    grasp.accept(GraspGoal("full"))
    plant = Plant(block_rad={"left": 1.0, "right": 1.0})
    result, during_gap, _ = _grasp_with_gap(grasp, fake_clock, plant, 10.0, 1.0)
    assert result.held, result.message
    assert len(during_gap) > 10 and max(during_gap) - min(during_gap) < 1e-9  # held


def test_grasp_mode_refused_and_fault(grasp, fake_clock):
    grasp.accept(GraspGoal("tip"))
    plant = Plant()
    grasp.step(plant.measure())
    fake_clock.advance(DT_S)
    grasp.refused("tendon not homed")
    step = grasp.step(plant.measure())
    assert step.result is not None and "refused: tendon not homed" in step.result.message
    grasp.accept(GraspGoal("full"))
    step = grasp.step(Measurement(0.0, 0, fault="regulator: overpressure"))
    assert step.result is not None and step.result.message == "fault: regulator: overpressure"


def test_grasp_vent_timeout(grasp, fake_clock):
    grasp.accept(GraspGoal("full"))
    for _ in range(int(grasp.params.mode_timeout_s / DT_S) + 5):
        step = grasp.step(Measurement(50.0, 0))  # the pressure never drops
        if step.result:
            break
        fake_clock.advance(DT_S)
    assert step.result is not None and "vent: no pressure below 2 kPa" in step.result.message


def test_grasp_cancel_and_preempt(grasp, fake_clock):
    plant = Plant()
    grasp.accept(GraspGoal("full", goal_id="one"))
    for _ in range(100):
        step = grasp.step(plant.measure())
        if step.commands.free_folds is not None:
            plant.locked = N - step.commands.free_folds
        if step.commands.setpoint_kpa is not None:
            plant.setpoint_kpa = step.commands.setpoint_kpa
        fake_clock.advance(DT_S)
        plant.advance(DT_S)
    assert grasp.phase is GraspPhase.RAMP
    grasp.step(plant.measure())
    now_kpa = plant.pressure_kpa
    result = grasp.cancel()
    assert result is not None and not result.held and "canceled" in result.message
    assert grasp.step(plant.measure()).commands.setpoint_kpa == pytest.approx(now_kpa)
    grasp.accept(GraspGoal("full", goal_id="two"))
    grasp.accept(GraspGoal("tip", goal_id="three"))
    assert grasp.preempted is not None and "preempted by grasp three" in grasp.preempted.message


@pytest.mark.parametrize(
    ("goal", "field", "text"),
    [
        (GraspGoal("pinch"), "mode", "'pinch'"),
        (GraspGoal("auto", object_width_m=math.nan), "object_width_m", "nan"),
        (GraspGoal("full", object_width_m=-0.01), "object_width_m", "-0.01"),
        (GraspGoal("full", max_pressure_kpa=200.0), "max_pressure_kpa", "[0, 130] kPa"),
        (GraspGoal("full", max_pressure_kpa=math.inf), "max_pressure_kpa", "inf"),
        (GraspGoal("full", hold_margin_kpa=-1.0), "hold_margin_kpa", "-1.0"),
    ],
)
def test_grasp_goal_rejections(grasp, goal, field, text):
    rejection = grasp.accept(goal)
    assert rejection is not None and rejection.field == field and text in rejection.reason
    assert grasp.phase is GraspPhase.IDLE
