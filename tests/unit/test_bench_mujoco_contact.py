"""benchmarks/mujoco_contact.py: the MuJoCo peer builds the world's scene and holds the bottle."""

import math
from pathlib import Path

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.objects import PRESETS
from vel_gripper_sim.resolution import chain_layout
from vel_gripper_sim.world import OBJECT_CLEARANCE_M

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.fixture(scope="module")
def mc():
    # benchmarks/ is a directory of scripts that import each other (sim, _common).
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
        sc = mc.contact_scene(model, scene)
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
