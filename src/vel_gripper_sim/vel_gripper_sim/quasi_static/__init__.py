"""The quasi-static fidelity: holds and pull-outs as sequences of equilibria (package
README, "Quasi-static fidelity"). Runtime code: numpy and a numba kernel, no pymunk
stepping, no lab."""

from vel_gripper_sim.quasi_static.choice import FidelityChoice, choose_fidelity
from vel_gripper_sim.quasi_static.grasp import (
    NoEquilibriumError,
    QuasiStaticGrasp,
    QuasiStaticState,
    UnsupportedSceneError,
)

__all__ = [
    "FidelityChoice",
    "NoEquilibriumError",
    "QuasiStaticGrasp",
    "QuasiStaticState",
    "UnsupportedSceneError",
    "choose_fidelity",
]
