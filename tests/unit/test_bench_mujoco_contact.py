"""benchmarks/mujoco_contact.py: the MuJoCo peer builds the world's scene and holds the
bottle; both engines run sim.py's one scene definition; the peer's verdicts."""

import math
from pathlib import Path

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.held_object import OBJECT_CLEARANCE_M
from vel_gripper_sim.objects import PRESETS
from vel_gripper_sim.resolution import chain_layout
from vel_gripper_sim.scenes import GRASP_PLANS, plan_scene

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.fixture(scope="module")
def mc():
    # benchmarks/ is a directory of scripts that import each other (_scenes, _common).
    with pytest.MonkeyPatch.context() as patch:
        patch.syspath_prepend(str(BENCHMARKS))
        import mujoco_contact  # noqa: PLC0415

        yield mujoco_contact


@pytest.fixture(scope="module")
def law():
    return FoldLaw(FingerModel())


def test_the_model_mirrors_the_pymunk_world(mc, law):
    import mujoco  # noqa: PLC0415

    model = law.model
    dims = finger_dims(model)
    for scene, free_folds, k in ((mc.HOLD_BOTTLE, dims.n_folds, 1), (mc.PULL_RAMP, 3, 2)):
        sc = mc.contact_scene(model, law, scene)
        assert sc.config.resolution.segments_per_fold == k  # the world's rule for the object
        mj = mujoco.MjModel.from_xml_string(mc.contact_scene_xml(model, law, sc, 1e-3, 10))
        # Fold joints of both fingers (the locked ones welded), then the object's three.
        assert mj.njnt == 2 * free_folds * k + 3
        obj = mj.body("object")
        assert obj.mass[0] == pytest.approx(sc.config.obj.mass_kg)
        assert mj.geom("object").friction[0] == pytest.approx(sc.config.obj.friction)
        assert mj.geom("palm").condim[0] == 1  # pymunk's palm has no friction
        assert mj.opt.gravity[1] == pytest.approx(-sc.config.gravity_m_s2)
        segments = [mj.geom(f"seg_left_{i}").bodyid[0] for i in range(dims.n_folds * k)]
        chain_m = dims.length_m - chain_layout(dims, k).joint_s_m[0]  # the mount is the palm's
        finger_mass = sum(float(mj.body_mass[b]) for b in segments)
        assert finger_mass == pytest.approx(dims.mass_per_length_kg_m * chain_m)


def test_a_short_bottle_hold_holds(mc, law):
    r = mc.mujoco_contact_run(law.model, law, mc.HOLD_BOTTLE, 5e-4, 10, cone="elliptic")
    assert r["stable"], r
    assert all(math.isfinite(v) for v in (*r["object_xy_m"], r["normal_force_n"]))
    assert min(r["finger_normal_force_n"]) > 0.5  # both fingers press (about 2-4 N each)
    assert r["held"]
    # Let go at the plan's depth, the bottle slides down until the wrapped fingers catch
    # it (pymunk's does too, ~15 mm); it must not fall out of the hand.
    bottle = PRESETS["spray_bottle_435g"]
    dims = finger_dims(law.model)
    release_y_m = -(dims.base_length_m + bottle.diameter_m / 2.0 + OBJECT_CLEARANCE_M)
    assert 0.0 < release_y_m - r["object_xy_m"][1] < 0.025
    assert abs(r["object_xy_m"][0]) < 2e-3
    assert r["max_penetration_mm"] < 0.5


def test_both_engines_run_one_scene_definition(mc):
    model = FingerModel()
    bottle = mc.sim_contact_scene(model, mc.HOLD_BOTTLE, None)  # sim.py's, both engines'
    spec, opening = plan_scene(model, next(p for p in GRASP_PLANS if p.obj == "spray_bottle_435g"))
    assert (bottle.config.obj, bottle.config.opening_m) == (spec, opening)
    assert bottle.object_force_n is None and bottle.chunks == 100  # 1 s of 10 ms chunks
    ramp = mc.sim_contact_scene(model, mc.PULL_RAMP, None, adaptive=True)
    assert ramp.config.adaptive and ramp.config.gravity_m_s2 == 0.0
    assert ramp.chunks == 100
    assert ramp.object_force_n(0) == pytest.approx((0.0, -0.1))  # 10 N/s over 10 ms
    assert ramp.object_force_n(ramp.chunks - 1) == pytest.approx((0.0, -10.0))
    with pytest.raises(ValueError, match="neither"):
        mc.sim_contact_scene(model, "drop bottle", None)


def test_the_fastest_within_the_bound_and_the_ratio(mc):
    ref = {"normal_force_n": 4.0, "object_xy_m": [0.0, -0.1]}
    inside = mc.errors({"normal_force_n": 4.03, "object_xy_m": [0.0, -0.1004]}, ref)
    assert inside["meets_bound"]
    assert inside["normal_force_error_pct"] == pytest.approx(0.75)
    assert inside["object_position_error_mm"] == pytest.approx(0.4)
    assert not mc.errors({"normal_force_n": 4.05, "object_xy_m": [0.0, -0.1]}, ref)["meets_bound"]
    assert not mc.errors({"normal_force_n": 4.0, "object_xy_m": [6e-4, -0.1]}, ref)["meets_bound"]
    rows = [
        {"meets_bound": True, "wall_per_sim_s": 0.3, "normal_force_error_pct": 0.9,
         "object_position_error_mm": 0.1},
        {"meets_bound": False, "wall_per_sim_s": 0.1, "normal_force_error_pct": 3.0,
         "object_position_error_mm": 0.1},
        {"meets_bound": True, "wall_per_sim_s": 0.2, "normal_force_error_pct": 0.5,
         "object_position_error_mm": 0.45},
        {"stable": False},
    ]  # fmt: skip
    assert mc._fastest(rows) is rows[2]  # the faster of the two within the bound
    assert mc._fastest(rows[1:2]) is None
    assert mc._closest(rows[1:]) is rows[2]  # 0.9 of the position bound beats 3x the force's
    assert mc._ratio(rows[0], rows[2]) == pytest.approx(1.5)
    assert mc._ratio(None, rows[2]) is None


def test_pymunk_candidates_include_both_automatic_rules(mc):
    rules = [s.rule for s in mc.PEER_FULL.pymunk]
    assert rules[:2] == ["fixed", "adaptive"] and set(rules[2:]) == {"swept"}
    quick_rules = [s.rule for s in mc.PEER_QUICK.pymunk]
    assert quick_rules == ["fixed", "adaptive"]
    fixed = mc.Resolution(2, 4e-4, 20)
    assert mc.PYMUNK_ADAPTIVE.resolution(fixed) is None  # the rule chooses its own
    assert mc.PymunkSetting("swept", 2.0, 10).resolution(fixed) == mc.Resolution(2, 2e-4, 10)
