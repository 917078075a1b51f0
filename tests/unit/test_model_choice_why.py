"""The automatic choice's ``why`` never contradicts the choice (issue 31, item 8): the
plate, auto at 4 mm, chose 1 locked and had said "0-9 locked do not reach it"."""

from __future__ import annotations

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_model.effective_length import choose_effective_length
from vel_gripper_model.effective_length._decide import _spans

#: The controller's defaults for grasp mode auto (grasp.opening_m, grasp.placement_error_m).
OPENING_M = 0.06
PLACEMENT_ERROR_M = 0.001


@pytest.mark.parametrize(
    ("counts", "text"),
    [([3], "3"), ([8, 9], "8-9"), ([0, 2, 3, 4, 9], "0, 2-4, 9"), ([0, 1, 2], "0-2")],
)
def test_spans_never_cover_a_gap(counts, text):
    assert _spans(counts) == text


def test_the_plate_s_choice_does_not_say_its_own_count_misses():
    choice = choose_effective_length(
        FingerModel(),
        opening_m=OPENING_M,
        max_pressure_pa=130e3,
        width_m=0.004,
        placement_error_m=PLACEMENT_ERROR_M,
    )
    assert choice.locked_folds == 1
    assert choice.why.startswith("1 locked (9 free): hold (pull-out) ")
    assert "; 0, 2-9 locked do not reach it within the cap 130 kPa" in choice.why
