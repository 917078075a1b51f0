"""The lab's fidelity routing (issue 29 item 4, ``lab/fidelity.py``): a scene the rule
sends to the quasi-static fidelity is answered there, one it declines or cannot solve
falls back to the dynamic world (faked here: the routing is what is tested), every row
says which answered and why, and the quasi-static proximity measure is the world's."""

import pytest

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.lab import conformity as conformity_module
from vel_gripper_sim.lab import fidelity as fidelity_module
from vel_gripper_sim.lab import grasp as grasp_module
from vel_gripper_sim.lab import pull_out as po
from vel_gripper_sim.lab.cli import main
from vel_gripper_sim.lab.conformity import ConformityCase, conformity_samples, run_conformity_case
from vel_gripper_sim.lab.fidelity import (
    HANDED_OFF,
    check_fidelity,
    face_length_near_m,
    fidelity_count,
    pick,
    routed,
)
from vel_gripper_sim.objects import PRESETS
from vel_gripper_sim.quasi_static import FidelityChoice, QuasiStaticGrasp, UnsupportedSceneError
from vel_gripper_sim.quasi_static.choice import (
    DYNAMIC,
    EXPECTED_ERROR_PULL_OUT_PCT,
    QUASI_STATIC,
    pull_out_error_pct,
)
from vel_gripper_sim.scenes import (
    FIXED_OPENING_M,
    GRASP_PLANS,
    PullSetup,
    pull_cylinder,
    pull_out_config,
)
from vel_gripper_sim.world import GripperWorld

MODEL = FingerModel()
LAW = FoldLaw(MODEL)
FAKE_DYNAMIC_N = 12.5


@pytest.fixture
def fake_dynamic(monkeypatch):
    """The dynamic pull-out faked: the calls it got."""
    calls: list[tuple[float, int]] = []

    def fake(model, spec, pressure_pa, lock, setup, **kw):
        calls.append((pressure_pa, lock.locked_folds))
        return {"pull_out_force_n": FAKE_DYNAMIC_N, "touching": True}

    monkeypatch.setattr(po, "dynamic_pull_out", fake)
    return calls


@pytest.fixture
def fake_dynamic_conformity(monkeypatch):
    """The dynamic conformity press faked: one contact of 1.5 mm and 1 N a finger."""
    monkeypatch.setattr(
        conformity_module,
        "_dynamic_conformity",
        lambda case, config, lock: [((1e-3, 2e-3), [1.0, 1.0])] * len(case.pressures_pa),
    )


@pytest.fixture
def no_screen(monkeypatch):
    """The stability screen made to fail the test if it runs."""

    def screen(*args, **kwargs):
        raise AssertionError("the stability screen ran")

    monkeypatch.setattr(fidelity_module, "screened_choice", screen)


def test_a_pull_out_the_rule_sends_to_quasi_static_is_answered_there(fake_dynamic):
    """The 30 mm cylinder in tip mode at 100 kPa: the dynamic pull reads 33.20 N
    (docs/quasi-static.md), the quasi-static limit 32.41 N."""
    row = po.pull_out_force(MODEL, 0.03, 100e3, "tip", law=LAW, fidelity="auto")
    assert not fake_dynamic
    assert row["fidelity"] == row["fidelity_chosen"] == QUASI_STATIC
    assert "first mode" in row["fidelity_reason"]
    assert row["expected_force_error_pct"] == pull_out_error_pct(row["pull_out_force_n"], 7, 40.0)
    assert row["expected_force_error_pct"] > EXPECTED_ERROR_PULL_OUT_PCT
    assert row["pull_out_force_n"] == pytest.approx(33.20, rel=EXPECTED_ERROR_PULL_OUT_PCT / 100)
    assert row["touching"] and row["wall_s"] > 0.0


@pytest.mark.parametrize(
    ("diameter_m", "pressure_pa", "locked", "dynamic_n"),
    [(0.03, 40e3, 0, 4.05), (0.05, 40e3, 6, 8.55), (0.02, 100e3, 0, 15.50)],
)
def test_a_quasi_static_pull_out_expects_the_error_it_has(
    diameter_m, pressure_pa, locked, dynamic_n
):
    """Low-force rows of the audit (docs/quasi-static.md, "Every quasi-static answer
    against its dynamic row"): the dynamic row's load (sim_paper_dynamic.json, 5 N/s) is
    within the error the quasi-static row reports; the old flat 4 % missed all three
    (-12.8, -39.7, -13.1 %)."""
    lock = Lock(MODEL.geometry.n_folds, locked)
    row = po.pull_out_force(MODEL, diameter_m, pressure_pa, lock, law=LAW, fidelity="quasi_static")
    assert row["fidelity"] == QUASI_STATIC
    error_pct = 100.0 * abs(row["pull_out_force_n"] / dynamic_n - 1.0)
    assert EXPECTED_ERROR_PULL_OUT_PCT < error_pct <= row["expected_force_error_pct"]


def test_the_pull_out_error_adds_its_class_force_to_the_answer():
    assert pull_out_error_pct(10.0, 0, 40.0) == pytest.approx(4.0 + 15.0)
    assert pull_out_error_pct(10.0, 7, 40.0) == pytest.approx(4.0 + 31.0)
    assert pull_out_error_pct(None, 0, 40.0) == pytest.approx(4.0 + 3.75)  # held: the cap
    assert pull_out_error_pct(0.0, 3, 40.0) == EXPECTED_ERROR_PULL_OUT_PCT  # no pull ran


def test_fingers_touching_each_other_fall_back_to_dynamic(fake_dynamic):
    """20 mm in full mode at 100 kPa, 35 mm deep: the fingertips curl under the cylinder
    and meet, which the quasi-static fidelity declines while solving: the lab's answer,
    tried before the screen, finds it (the screen finds it too)."""
    row = po.pull_out_force(MODEL, 0.02, 100e3, "full", law=LAW, depth_m=0.035, fidelity="auto")
    assert fake_dynamic == [(100e3, 0)]
    assert row["fidelity"] == DYNAMIC and row["fidelity_chosen"] == QUASI_STATIC
    assert row["fidelity_reason"].startswith(
        "fell back to dynamic: UnsupportedSceneError: the fingers touch each other"
    )
    config = pull_out_config(MODEL, pull_cylinder(0.02), PullSetup(0.035, law=LAW))
    screened = pick(
        MODEL,
        config,
        Lock(MODEL.geometry.n_folds, 0),
        "auto",
        LAW,
        pull_out=True,
        pressure_pa=100e3,
    )
    assert screened.reason.startswith(
        "fell back to dynamic (the stability screen): declined by the quasi-static fidelity: "
        "the fingers touch each other"
    )
    assert row["expected_force_error_pct"] is None
    assert row["pull_out_force_n"] == FAKE_DYNAMIC_N
    assert fidelity_count([row]) == {QUASI_STATIC: 0, DYNAMIC: 1, "fell_back": 1}
    # Forced quasi-static skips the screen and falls back on the same refusal.
    forced = po.pull_out_force(
        MODEL, 0.02, 100e3, "full", law=LAW, depth_m=0.035, fidelity="quasi_static"
    )
    assert forced["fidelity_reason"].startswith("fell back to dynamic: UnsupportedSceneError")


def test_the_lab_routes_through_the_stability_screen(fake_dynamic):
    """The 30 mm cylinder in full mode at 130 kPa: the rule says quasi-static, the screen
    finds no equilibrium in the release (above the pressures an ejection is followed
    at), and so does the lab's answer, tried first: the row is the dynamic world's and
    says so; at 100 kPa it is unflagged and answered quasi-statically. Without a
    pressure, ``pick`` is the rule alone."""
    config = pull_out_config(MODEL, pull_cylinder(0.03), PullSetup(law=LAW))
    full = Lock(MODEL.geometry.n_folds, 0)
    assert pick(MODEL, config, full, "auto", LAW, pull_out=True).fidelity == QUASI_STATIC
    choice = pick(MODEL, config, full, "auto", LAW, pull_out=True, pressure_pa=130e3)
    assert choice.fidelity == DYNAMIC and "no equilibrium: in the release" in choice.reason
    row = po.pull_out_force(MODEL, 0.03, 130e3, "full", law=LAW, fidelity="auto")
    assert fake_dynamic == [(130e3, 0)] and row["fidelity"] == DYNAMIC
    assert row["fidelity_reason"].startswith("fell back to dynamic: NoEquilibriumError")
    assert fidelity_count([row])["fell_back"] == 1
    held = po.pull_out_force(MODEL, 0.03, 100e3, "full", law=LAW, fidelity="auto")
    assert held["fidelity"] == QUASI_STATIC and held["release"] == "held"
    assert len(fake_dynamic) == 1


def test_a_box_goes_to_dynamic_by_the_rule_and_dynamic_when_asked(fake_dynamic):
    block = PRESETS["block_202g"]
    row = po.pull_out_object(MODEL, block, 100e3, "full", PullSetup(law=LAW), fidelity="auto")
    assert row["fidelity"] == row["fidelity_chosen"] == DYNAMIC
    assert "round objects" in row["fidelity_reason"]
    # Forced quasi-static answers it: the quasi-static fidelity models box objects.
    forced = po.pull_out_object(
        MODEL, block, 100e3, "full", PullSetup(law=LAW), fidelity="quasi_static"
    )
    assert forced["fidelity"] == QUASI_STATIC
    asked = po.pull_out_force(MODEL, 0.03, 100e3, "tip", law=LAW, fidelity="dynamic")
    assert asked["fidelity"] == DYNAMIC and asked["fidelity_reason"].startswith("asked for")
    assert len(fake_dynamic) == 2


def test_routed_falls_back_only_on_the_quasi_static_refusals():
    config = pull_out_config(MODEL, pull_cylinder(0.03), PullSetup(law=LAW))
    choice = pick(MODEL, config, Lock.tip(10), "auto", LAW, pull_out=True)
    assert choice.fidelity == QUASI_STATIC

    def declines() -> str:
        raise UnsupportedSceneError("not modelled")

    answer, record = routed(choice, declines, lambda: "dynamic answer")
    assert answer == "dynamic answer" and record["fidelity"] == DYNAMIC
    assert record["fidelity_reason"] == "fell back to dynamic: UnsupportedSceneError: not modelled"

    def breaks() -> str:
        raise ZeroDivisionError

    with pytest.raises(ZeroDivisionError):  # a bug is not a fallback
        routed(choice, breaks, lambda: "dynamic answer")


def test_a_bad_fidelity_is_refused_naming_it(capsys):
    with pytest.raises(ValueError, match=r"fidelity 'fast' is not one of auto, quasi_static"):
        check_fidelity("fast")
    with pytest.raises(ValueError, match="fidelity 'fast'"):
        po.pull_out_force(MODEL, 0.03, 100e3, "tip", fidelity="fast")
    with pytest.raises(SystemExit):
        main(["paper", "--fidelity", "fast"])
    assert "invalid choice: 'fast'" in capsys.readouterr().err


@pytest.mark.parametrize("gap_m", [0.4e-3, 1e-3, 5e-3])
def test_the_quasi_static_face_length_is_the_worlds(gap_m):
    """On the straight start, 0.5 mm clear of the 30 mm cylinder: both fidelities
    sample the same faces the same way (none within 0.4 mm)."""
    config = pull_out_config(MODEL, pull_cylinder(0.03), PullSetup(law=LAW))
    world = GripperWorld(MODEL, config, LAW)
    grasp = QuasiStaticGrasp(MODEL, config, LAW)
    assert face_length_near_m(grasp, gap_m) == pytest.approx(
        world.face_length_near_object_m(gap_m), abs=1e-12
    )
    assert (face_length_near_m(grasp, gap_m)[0] > 0.0) == (gap_m > 0.5e-3)


def test_area_friction_adds_its_share_to_the_quasi_static_limit(fake_dynamic):
    """The fingers' limit plus shear x finger depth x face length within the skin depth
    at the last held equilibrium (the dynamic world's velocity-only joint, saturated)."""
    bare = po.pull_out_force(MODEL, 0.03, 100e3, "tip", law=LAW, fidelity="auto")
    skin = po.pull_out_force(MODEL, 0.03, 100e3, "tip", law=LAW, shear_pa=3e3, fidelity="auto")
    assert skin["fidelity"] == QUASI_STATIC and not fake_dynamic
    width_m = finger_dims(MODEL).width_m
    assert 0.0 < skin["area_friction_n"] < 3e3 * width_m * 2 * finger_dims(MODEL).length_m
    assert skin["pull_out_force_n"] == pytest.approx(
        bare["pull_out_force_n"] + skin["area_friction_n"]
    )


def test_a_round_conformity_sample_is_pressed_quasi_statically(monkeypatch):
    def no_world(*args, **kwargs):
        raise AssertionError("the dynamic world was built")

    monkeypatch.setattr(conformity_module, "GripperWorld", no_world)
    sample = conformity_samples(MODEL)["cylinder_50mm"]
    rows = run_conformity_case(
        ConformityCase(MODEL, "cylinder_50mm", sample, 0, 0.075, (50e3, 100e3))
    )
    assert [r["fidelity"] for r in rows] == [QUASI_STATIC] * 2
    assert 0.0 < rows[0]["contact_length_mm"] <= rows[1]["contact_length_mm"]
    assert min(rows[1]["normal_force_n"]) > 0.0


def test_a_conformity_case_the_screen_flags_is_pressed_dynamically(fake_dynamic_conformity):
    """The 30 mm sample in full mode 75 mm deep: its hold force closing in the scenes'
    steps and in steps 4 times finer differs by 3.35 % (measured), above the full mode's
    expected 0.4 %: path-dependent, so the (faked) dynamic world answers it."""
    sample = conformity_samples(MODEL)["cylinder_30mm"]
    rows = run_conformity_case(
        ConformityCase(MODEL, "cylinder_30mm", sample, 0, 0.075, (50e3, 100e3))
    )
    assert [r["fidelity"] for r in rows] == [DYNAMIC] * 2
    assert "path-dependent: closing-path spread" in rows[0]["fidelity_reason"]
    assert fidelity_count(rows)["fell_back"] == 2


def test_every_hold_is_dynamic_and_says_what_the_rule_chose():
    rows = {plan.obj: grasp_module._fidelity(MODEL, plan) for plan in GRASP_PLANS}
    assert {r["fidelity"] for r in rows.values()} == {DYNAMIC}
    assert rows["block_202g"]["fidelity_chosen"] == QUASI_STATIC  # boxes are modelled
    assert rows["spray_bottle_435g"]["fidelity_chosen"] == QUASI_STATIC
    assert all(r["fidelity_reason"].startswith("holds are dynamic") for r in rows.values())
    assert fidelity_count(list(rows.values()))["fell_back"] == 0


def test_a_polygon_sample_falls_back_for_its_face_length(fake_dynamic_conformity):
    """The rule models polygon holds, but the lab's conformity measures the face length
    near a circle only: the case says so and the dynamic world answers (faked here)."""
    sample = conformity_samples(MODEL)["block_40mm"]
    (row,) = run_conformity_case(ConformityCase(MODEL, "block_40mm", sample, 0, 0.06, (50e3,)))
    assert row["fidelity"] == DYNAMIC and row["fidelity_chosen"] == QUASI_STATIC
    assert "round objects only" in row["fidelity_reason"]
    assert row["contact_length_mm"] == pytest.approx(1.5)


def test_an_ejection_with_area_friction_is_refused_before_the_screen(no_screen, fake_dynamic):
    """20 mm in full mode at 100 kPa, the trend's fixed opening: the release ejects the
    cylinder, an ejection the screen follows, but not with area friction. The lab's
    answer refuses it at its release, so the screen (its descent) never runs; the
    dynamic world starts from the closed grasp (handed off)."""
    row = po.pull_out_force(
        MODEL,
        0.02,
        100e3,
        "full",
        law=LAW,
        opening_m=FIXED_OPENING_M,
        shear_pa=3e3,
        fidelity="auto",
    )
    assert fake_dynamic == [(100e3, 0)] and row["pull_out_force_n"] == FAKE_DYNAMIC_N
    assert row["fidelity"] == DYNAMIC and row["fidelity_chosen"] == QUASI_STATIC
    assert row["fidelity_reason"].startswith("fell back to dynamic: NoEquilibriumError")
    assert row["fidelity_reason"].endswith(f"; an ejection with area friction; {HANDED_OFF}")


def test_an_answer_found_first_is_the_rows_only_if_the_screen_passes(monkeypatch, fake_dynamic):
    """A held area-friction row (faked answer) the screen flags is the dynamic world's,
    with the screen's reason; one it passes keeps the answer found before it."""
    flagged = FidelityChoice(DYNAMIC, "quasi-static answer flagged (faked)")
    monkeypatch.setattr(fidelity_module, "screened_choice", lambda *a, **k: (flagged, None))
    monkeypatch.setattr(po, "quasi_static_pull_out", lambda *a, **k: {"pull_out_force_n": 1.0})
    row = po.pull_out_force(MODEL, 0.03, 100e3, "tip", law=LAW, shear_pa=3e3, fidelity="auto")
    assert row["fidelity"] == DYNAMIC and row["pull_out_force_n"] == FAKE_DYNAMIC_N
    assert row["fidelity_reason"].endswith("(the stability screen): " + flagged.reason)
    rule = pick(
        MODEL,
        pull_out_config(MODEL, pull_cylinder(0.03), PullSetup(law=LAW)),
        Lock.tip(10),
        "auto",
        LAW,
        pull_out=True,
    )
    monkeypatch.setattr(fidelity_module, "screened_choice", lambda *a, **k: (rule, None))
    row = po.pull_out_force(MODEL, 0.03, 100e3, "tip", law=LAW, shear_pa=3e3, fidelity="auto")
    assert row["fidelity"] == QUASI_STATIC and row["pull_out_force_n"] == 1.0
    assert len(fake_dynamic) == 1


def test_a_conformity_case_the_answer_declines_costs_no_screen(no_screen, fake_dynamic_conformity):
    """The 30 mm sample in full mode 30 mm deep: the fingers touch each other at 30 kPa
    (the 10:11 run's screen declined it there); the answer, tried first, declines it
    and the (faked) dynamic world answers, the screen never run."""
    sample = conformity_samples(MODEL)["cylinder_30mm"]
    rows = run_conformity_case(
        ConformityCase(MODEL, "cylinder_30mm", sample, 0, 0.03, (50e3, 130e3))
    )
    assert [r["fidelity"] for r in rows] == [DYNAMIC] * 2
    assert rows[0]["fidelity_reason"].startswith(
        "fell back to dynamic: UnsupportedSceneError: the fingers touch each other at 30000 Pa"
    )


def test_the_note_is_added_to_the_rows_that_fall_back_only(monkeypatch):
    """``answered_then_screened``'s note (the pull ramp's, in the lab) is added to a row
    answered by its fallback (a refusal, or the screen flagging the answer), not to one
    the rule sends to dynamic or the quasi-static answer keeps, nor where it is ''."""
    qs = FidelityChoice(QUASI_STATIC, "rule: quasi-static")
    choices: dict[int, FidelityChoice] = {}
    monkeypatch.setattr(fidelity_module, "pick", lambda *a, **k: choices[k.get("pressure_pa", 0)])

    def refuse():
        raise fidelity_module.NoEquilibriumError("faked")

    def run(answer, screened=qs, rule=qs, note="the note"):
        choices.update({0: rule, 1: screened})
        _, row = fidelity_module.answered_then_screened(
            MODEL,
            None,
            Lock.full(10),
            LAW,
            answer,
            lambda: "dyn",
            pressure_pa=1,
            fallback=lambda: "fallback",
            note=lambda a: note if a else "",
        )
        return row["fidelity_reason"]

    assert run(refuse) == "fell back to dynamic: NoEquilibriumError: faked; the note"
    assert run(refuse, note="") == "fell back to dynamic: NoEquilibriumError: faked"
    flagged = FidelityChoice(DYNAMIC, "flagged")
    assert run(lambda: "qs", screened=flagged) == "flagged; the note"
    assert run(lambda: "qs") == "rule: quasi-static"
    assert run(refuse, rule=FidelityChoice(DYNAMIC, "rule: dynamic")) == "rule: dynamic"
