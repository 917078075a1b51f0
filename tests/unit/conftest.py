"""Fixtures shared by the unit tests: the default finger model and its sim fold law."""

from __future__ import annotations

import pytest

from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw


@pytest.fixture(scope="module")
def model() -> FingerModel:
    return FingerModel()


@pytest.fixture(scope="module")
def law(model: FingerModel) -> FoldLaw:
    return FoldLaw(model)
