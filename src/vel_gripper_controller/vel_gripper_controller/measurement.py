"""What the cores are stepped with: the measured pressure, the lock, the fold angles."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from vel_gripper_common.names import FINGERS
from vel_gripper_model import FingerModel

from .statics import estimate_joint_positions, fold_angles_from_joint_state


@dataclass(frozen=True)
class Measurement:
    """One sample of the gripper's state.

    - ``pressure_kpa``: the measured pressure, or None before the first reading;
    - ``locked_folds``: the proximal folds the tendon holds straight now (0: full mode);
    - ``left_folds_rad``/``right_folds_rad``: each finger's fold angles, proximal first
      (rad), or None without joint states;
    - ``estimated``: the angles come from the model (free bending), not from a sensor or
      the sim, so they carry no contact information;
    - ``fault``: a latched driver fault or an ERROR diagnostic, or None;
    - ``stamp_s``: the time of the fold angles on the plant's own clock (the joint
      state's header stamp: sim time from the sim), or None if unstamped.
    """

    pressure_kpa: float | None
    locked_folds: int
    left_folds_rad: tuple[float, ...] | None = None
    right_folds_rad: tuple[float, ...] | None = None
    estimated: bool = False
    fault: str | None = None
    stamp_s: float | None = None

    @classmethod
    def from_joint_state(
        cls,
        pressure_kpa: float | None,
        locked_folds: int,
        names: Sequence[str],
        positions: Sequence[float],
        n_folds: int,
        fault: str | None = None,
        stamp_s: float | None = None,
    ) -> Measurement:
        """From a sensor_msgs/JointState's ``name``, ``position`` (``left_fold_1``...) and
        header stamp (s; 0 means unstamped)."""
        folds = fold_angles_from_joint_state(names, positions, n_folds)
        stamp = stamp_s if stamp_s else None
        return cls(pressure_kpa, locked_folds, folds["left"], folds["right"], False, fault, stamp)

    @classmethod
    def from_model(
        cls, model: FingerModel, pressure_kpa: float, locked_folds: int, fault: str | None = None
    ) -> Measurement:
        """Hardware without angle sensors: the model's free bending at the pressure."""
        est = estimate_joint_positions(model, pressure_kpa, locked_folds)
        n = model.geometry.n_folds
        values = list(est.values())
        left, right = tuple(values[:n]), tuple(values[n:])
        return cls(pressure_kpa, locked_folds, left, right, True, fault)

    def folds(self, finger: str) -> tuple[float, ...] | None:
        if finger not in FINGERS:
            raise ValueError(f"finger {finger!r} must be one of {FINGERS}")
        return self.left_folds_rad if finger == "left" else self.right_folds_rad

    def tip_angle_rad(self, finger: str) -> float | None:
        """The finger's tip angle, the sum of its fold angles (rad), or None."""
        folds = self.folds(finger)
        return math.fsum(folds) if folds else None

    def base_fold_angle_rad(self, finger: str) -> float | None:
        """Angle of the proximal *free* fold (the first not locked), rad, or None."""
        folds = self.folds(finger)
        if not folds or self.locked_folds >= len(folds):
            return None
        return folds[self.locked_folds]

    def tip_angles_rad(self) -> tuple[float, float] | None:
        """(left, right) tip angles, or None unless both fingers are measured."""
        left, right = self.tip_angle_rad("left"), self.tip_angle_rad("right")
        return None if left is None or right is None else (left, right)
