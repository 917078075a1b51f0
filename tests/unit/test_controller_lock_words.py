"""The grasp core states a lock as free and locked folds, and says "tip mode" only for the
configured tip lock (issue 31, item 8: a 6-free-fold lock had been called tip mode)."""

from __future__ import annotations

import pytest

from vel_gripper_common.lock import Lock
from vel_gripper_controller import GraspCore, GraspGoal, GraspParams, Measurement
from vel_gripper_controller.grasp import lock_words
from vel_gripper_model import FingerModel

MODEL = FingerModel()


@pytest.mark.parametrize(
    ("free", "locked", "words"),
    [
        (10, 0, "10 free, 0 locked folds (full mode)"),
        (3, 7, "3 free, 7 locked folds (tip mode)"),
        (6, 4, "6 free, 4 locked folds"),
        (9, 1, "9 free, 1 locked folds"),
    ],
)
def test_a_lock_is_named_a_mode_only_when_it_is_one(free, locked, words):
    assert lock_words(Lock(free + locked, locked), tip_free_folds=3) == words


def test_a_refused_lock_is_stated_as_free_and_locked_folds(fake_clock):
    core = GraspCore(MODEL, GraspParams(tip_free_folds=3), clock=fake_clock)
    assert core.accept(GraspGoal("tip", goal_id="G")) is None
    core.refused("busy homing")
    result = core.step(Measurement(0.0, 0)).result
    assert result is not None and not result.held
    assert result.message.startswith(
        "the lock at 3 free, 7 locked folds (tip mode) refused: busy homing"
    ), result.message
