"""The hand-off (issue 29 item 3): where the quasi-static answer stops (a release past a
limit point), the dynamic world starts from a converged equilibrium instead of from
scratch, and runs only the rest of the protocol.

What is handed over (:class:`HandOff`): the pressure, the lock, every joint angle of both
fingers, the object's pose, whether it is still on its support and the pull on it, all at
zero velocity. Zero velocity is the quasi-static path's own: the loads change slowly
against the chain's first mode (the rule's omega_1 tau >= 10), so the dynamic world
reaches these states with only the residual motion its settle tolerates (folds under
1e-3 rad/s, ``world.SETTLED_RATE_RAD_S``). What the world needs for its first step to be
in equilibrium (:func:`handed_world`): the lock welded straight (the quasi-static locked
joints are zero, so no relock drive runs), the pressure (the springs' rest angle and their
secant at the handed angles, so each spring's moment is the fold law's moment the
equilibrium balanced), the object on its support at the same pose, and the contacts: the
quasi-static penalty leaves each one overlapping by F / 1e7 m (2 um at 20 N), inside
pymunk's 0.1 mm slop, so pymunk has every contact at its first step. The lab's scenes set
the pressure directly (no regulator lag), so the pressure is the regulator's state. The
chain's kinematics are the world's own (``FingerChain.chain_poses``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vel_gripper_common.lock import Lock
from vel_gripper_model import FingerModel
from vel_gripper_sim.fold_law import FoldLaw
from vel_gripper_sim.quasi_static.grasp import NoEquilibriumError, QuasiStaticGrasp
from vel_gripper_sim.world import GripperWorld
from vel_gripper_sim.world_types import SceneConfig

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class HandOff:
    """A converged quasi-static equilibrium as the dynamic world's start (module doc):
    ``joint_angles_rad`` (2, joints; model sign; the locked ones 0) at
    ``segments_per_fold``, the object's pose (x, y, angle), on its support or released,
    under the pull ``pull_n`` (N); ``stage`` says where on the protocol it is."""

    stage: str
    pressure_pa: float
    lock: Lock
    segments_per_fold: int
    joint_angles_rad: FloatArray
    object_pose: FloatArray
    released: bool
    pull_n: tuple[float, float]

    def describe(self) -> dict[str, object]:
        """What a row records of it: the stage and the loads reached."""
        return {
            "stage": self.stage,
            "pressure_kpa": self.pressure_pa / 1e3,
            "released": self.released,
            "pull_n": list(self.pull_n),
        }


def hand_off(grasp: QuasiStaticGrasp, lock: Lock, stage: str) -> HandOff:
    """``grasp``'s current equilibrium as a :class:`HandOff` (its lock ``lock``)."""
    prob = grasp.prob
    phi, pose = prob.split(grasp.q)
    return HandOff(
        stage=stage,
        pressure_pa=float(prob.pressure_pa),
        lock=lock,
        segments_per_fold=prob.k,
        joint_angles_rad=np.array(phi, dtype=float),
        object_pose=np.array(pose if prob.released else prob.support, dtype=float),
        released=bool(prob.released),
        pull_n=(float(prob.pull[0]), float(prob.pull[1])),
    )


def handed_world(
    model: FingerModel, config: SceneConfig, state: HandOff, law: FoldLaw | None = None
) -> GripperWorld:
    """The dynamic world of ``config`` started at ``state`` (module doc): ValueError if the
    world's segments per fold are not the equilibrium's."""
    world = GripperWorld(model, config, law)
    k = world.resolution.segments_per_fold
    if k != state.segments_per_fold:
        raise ValueError(
            f"the world has {k} segments per fold, the equilibrium {state.segments_per_fold}"
        )
    world.set_lock(state.lock)  # straight: welded with no relock drive
    world.set_pressure(state.pressure_pa)
    if state.released:
        world.release_object()
    world.place_at_rest(state.joint_angles_rad, state.object_pose)
    world.set_object_force(*state.pull_n)
    return world


class HandedOffError(NoEquilibriumError):
    """``error`` (a release past a limit point) with the state the dynamic world is to
    start from: a caller that cannot hand off falls back from scratch as before."""

    def __init__(self, error: NoEquilibriumError, state: HandOff) -> None:
        super().__init__(str(error))
        self.error, self.state = error, state
