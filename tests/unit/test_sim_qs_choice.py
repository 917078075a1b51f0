"""The per-scene choice of fidelity: quasi-static for a round object under slow inputs,
dynamic for what it does not model or for inputs faster than the chain follows."""

from __future__ import annotations

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw, finger_dims
from vel_gripper_sim.objects import PRESETS, ObjectSpec
from vel_gripper_sim.quasi_static.choice import DYNAMIC, QUASI_STATIC, choose_fidelity
from vel_gripper_sim.resolution import INPUT_TAU_S, QS_MODE_RATIO, first_mode_rad_s
from vel_gripper_sim.world_types import SceneConfig

CYLINDER = ObjectSpec("cylinder", 0.1, diameter_m=0.03)


def test_round_object_under_the_regulator_is_quasi_static(model: FingerModel, law: FoldLaw) -> None:
    full = choose_fidelity(model, SceneConfig(obj=CYLINDER), "full", law)
    tip = choose_fidelity(model, SceneConfig(obj=CYLINDER), "tip", law)
    assert full.fidelity == tip.fidelity == QUASI_STATIC
    assert full.expected_force_error_pct == 0.4
    assert tip.expected_force_error_pct == 2.5  # friction-held tip grasps: measured
    omega = first_mode_rad_s(law, finger_dims(model), 2, 1.0)
    assert omega * INPUT_TAU_S >= QS_MODE_RATIO
    assert f"{omega:.0f} rad/s" in full.reason


def test_fast_inputs_go_dynamic(model: FingerModel, law: FoldLaw) -> None:
    omega = first_mode_rad_s(law, finger_dims(model), 2, 1.0)
    tau = 0.9 * QS_MODE_RATIO / omega  # just too fast
    choice = choose_fidelity(model, SceneConfig(obj=CYLINDER), "full", law, input_tau_s=tau)
    assert choice.fidelity == DYNAMIC
    assert "too fast" in choice.reason
    assert choice.expected_force_error_pct is None


@pytest.mark.parametrize(
    ("config", "why"),
    [
        (SceneConfig(), "no object"),
        (SceneConfig(obj=CYLINDER, lock_law="tension_only"), "only the rigid lock"),
    ],
)
def test_what_it_does_not_model_goes_dynamic(
    model: FingerModel, law: FoldLaw, config: SceneConfig, why: str
) -> None:
    choice = choose_fidelity(model, config, "tip", law)
    assert choice.fidelity == DYNAMIC
    assert why in choice.reason


def test_box_holds_are_quasi_static_and_their_pull_outs_dynamic(
    model: FingerModel, law: FoldLaw
) -> None:
    config = SceneConfig(obj=PRESETS["block_202g"])
    hold = choose_fidelity(model, config, "full", law)
    assert hold.fidelity == QUASI_STATIC
    assert (hold.expected_force_error_pct, hold.expected_position_error_mm) == (1.3, 0.65)
    pull = choose_fidelity(model, config, "full", law, pull_out=True)
    assert pull.fidelity == DYNAMIC and "round objects only" in pull.reason
