"""vel_gripper_model: the energy-based bending model of a fold-based NinjaFlex finger.

Pure numpy/scipy, no ROS. SI units (Pa, m, rad). Quick start::

    from vel_gripper_model import NINJAFLEX, FingerGeometry, FingerModel
    model = FingerModel(FingerGeometry(), NINJAFLEX)
    model.angle(80e3)                  # full finger, rad
    model.angle(80e3, locked_folds=7)  # tip mode with 3 free folds
"""

from importlib.metadata import version as _version

from .bending import PAPER_TESTED_MAX_PRESSURE_PA, FingerModel, ModelDomain
from .geometry import FingerGeometry
from .material import NINJAFLEX, LoadCase, MooneyRivlin, StabilityReport
from .solvers import SolverError

__version__ = _version("vel_gripper_model")

__all__ = [
    "NINJAFLEX",
    "PAPER_TESTED_MAX_PRESSURE_PA",
    "FingerGeometry",
    "FingerModel",
    "LoadCase",
    "ModelDomain",
    "MooneyRivlin",
    "SolverError",
    "StabilityReport",
]
