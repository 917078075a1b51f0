"""vel_gripper_model: the energy-based bending model of a fold-based NinjaFlex finger.

Pure numpy/scipy, no ROS. SI units (Pa, m, rad). Quick start::

    from vel_gripper_model import NINJAFLEX, FingerGeometry, FingerModel
    model = FingerModel(FingerGeometry(), NINJAFLEX)
    model.angle(80e3)                  # full finger, rad
    model.angle(80e3, locked_folds=7)  # tip mode with 3 free folds
    choose_effective_length(model, width_m=0.03, opening_m=0.031, max_pressure_pa=130e3)
"""

from importlib.metadata import version as _version

from .bending import (
    PAPER_TESTED_MAX_PRESSURE_PA,
    UNIFORM_FOLDS,
    FingerModel,
    FoldWeights,
    ModelDomain,
)
from .effective_length import (
    BEST_DEPTH,
    CONTACT_LENGTH,
    HOLD,
    TABLE_TOP,
    Candidate,
    Choice,
    choose_effective_length,
    tables_for,
)
from .geometry import FingerGeometry
from .material import NINJAFLEX, LoadCase, MooneyRivlin, StabilityReport
from .solvers import SolverError

__version__ = _version("vel_gripper_model")

__all__ = [
    "BEST_DEPTH",
    "CONTACT_LENGTH",
    "HOLD",
    "NINJAFLEX",
    "PAPER_TESTED_MAX_PRESSURE_PA",
    "TABLE_TOP",
    "UNIFORM_FOLDS",
    "Candidate",
    "Choice",
    "FingerGeometry",
    "FingerModel",
    "FoldWeights",
    "LoadCase",
    "ModelDomain",
    "MooneyRivlin",
    "SolverError",
    "StabilityReport",
    "choose_effective_length",
    "tables_for",
]
