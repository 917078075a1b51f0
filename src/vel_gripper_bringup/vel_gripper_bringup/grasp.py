"""The closed-loop grasp, as a thin client of the controller's ``grasp`` action.

The grasp itself (vent, mode, ramp until both fingers fall short of free bending, hold
at contact + margin, or fail with a reason) runs in the controller
(``vel_gripper_controller.grasp.GraspCore``, stepped by its node): see that package's
README. Here one ``vel_gripper_interfaces/action/Grasp`` goal is sent and its result
turned into a :class:`GraspResult`; a failure (a leak, a fault on the driver, no contact,
no joint states, a refused goal) is a result with the controller's reason, never an
exception.

The ramp rate, the contact rule and the grasp's own timeout are the controller's
parameters now (``grasp.ramp_kpa_per_s``, ``grasp.timeout_s``, ...), not the client's.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from vel_gripper_bringup.client import GripperClient, GripperUnavailableError
from vel_gripper_common import names
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_interfaces.action import Grasp
from vel_gripper_model import PAPER_TESTED_MAX_PRESSURE_PA, FingerModel

#: The grasp modes the action takes (auto: the controller picks from object_width_m).
GRASP_MODES = ("full", "tip", "auto")
#: Extra wait on top of ``timeout_s`` for the controller's own timeout to report first.
RESULT_MARGIN_S = 5.0


@dataclass(frozen=True)
class GraspSettings:
    """What the client asks for: the goal's fields, and how long it waits for the result."""

    mode: str = "full"  # full, tip or auto
    max_pressure_kpa: float = PAPER_TESTED_MAX_PRESSURE_PA / PA_PER_KPA
    squeeze_kpa: float = 15.0  # added to the contact pressure for the hold
    object_width_m: float = 0.0  # 0: unknown (auto then picks full mode)
    timeout_s: float = 30.0  # the client's wait for the result (plus RESULT_MARGIN_S)

    def __post_init__(self) -> None:
        mode = str(getattr(self.mode, "value", self.mode))
        if mode not in GRASP_MODES:
            raise ValueError(f"mode {self.mode!r} must be one of {GRASP_MODES}")
        object.__setattr__(self, "mode", mode)


@dataclass(frozen=True)
class GraspResult:
    success: bool
    reason: str
    contact_pressure_kpa: float | None
    hold_pressure_kpa: float | None
    left_angle_rad: float | None
    right_angle_rad: float | None
    elapsed_s: float


def grasp(
    client: GripperClient, settings: GraspSettings | None = None, model: FingerModel | None = None
) -> GraspResult:
    """Run one grasp through the ``grasp`` action; a failed grasp is a result with its reason.

    ``model`` is unused (the controller has the model); it stays for callers that pass it.
    """
    del model
    s = settings or GraspSettings()
    start = time.monotonic()
    goal = Grasp.Goal(
        mode=s.mode,
        object_width_m=float(s.object_width_m),
        max_pressure_kpa=float(s.max_pressure_kpa),
        hold_margin_kpa=float(s.squeeze_kpa),
    )
    try:
        outcome = client.send_goal(
            Grasp, names.GRASP_ACTION, goal, result_timeout_s=s.timeout_s + RESULT_MARGIN_S
        )
    except GripperUnavailableError as exc:
        return _result(client, False, str(exc), None, start)
    if not outcome.accepted:
        return _result(client, False, "grasp goal rejected by the controller", None, start)
    r = outcome.result
    reason = r.message or f"grasp {outcome.status}"
    return _result(client, bool(r.held) and outcome.status == "succeeded", reason, r, start)


def _result(
    client: GripperClient, ok: bool, reason: str, r: Grasp.Result | None, start: float
) -> GraspResult:
    snap = client.snapshot()
    contact = r.contact_pressure_kpa if r is not None and r.contact_pressure_kpa > 0 else None
    hold = r.hold_pressure_kpa if r is not None and r.hold_pressure_kpa > 0 else None
    return GraspResult(
        ok,
        reason,
        contact,
        hold,
        snap.finger_angle_rad("left"),
        snap.finger_angle_rad("right"),
        time.monotonic() - start,
    )
