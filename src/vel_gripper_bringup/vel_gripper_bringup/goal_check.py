"""Why the controller rejected a GripperCommand goal, in the reply the user sees.

An rclpy action server can only ACCEPT or REJECT a goal, without a reason, and the
GripperCommand result has no text field. The controller REJECTS a bad goal, as MoveIt and
ros2_controllers users expect (MoveIt reports the goal as rejected and moves nothing;
accept-then-abort would make a bad goal look like a failed motion, still without a
reason), and logs the reason. So the client asks the controller's own pure check again
(``GripperCommandCore.check``: the model's reachable range for the lock under the cap),
with the controller's cap (its ``max_pressure_kpa`` parameter) and the driver's lock (its
``status``): the same code on the same inputs gives the same reason, value and limit.
The controller runs the model's default finger (``FingerModel()``), as this does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vel_gripper_common import names

if TYPE_CHECKING:
    from vel_gripper_model import FingerModel

    from .client import GripperClient


def command_check(
    position_rad: float,
    max_effort_nm: float,
    locked_folds: int,
    cap_kpa: float,
    model: FingerModel | None = None,
) -> str | None:
    """The controller's reason to reject this goal (None: it accepts it), from its core."""
    # The model and the controller (numpy, scipy) only when a goal was rejected.
    from vel_gripper_controller import CommandParams, GripperCommandCore, PositionGoal  # noqa: PLC0415
    from vel_gripper_model import FingerModel  # noqa: PLC0415

    core = GripperCommandCore(
        model or FingerModel(), CommandParams(max_pressure_kpa=cap_kpa), locked_folds=locked_folds
    )
    rejection = core.check(PositionGoal(position_rad, max_effort_nm))
    return None if rejection is None else rejection.reason


def command_rejection(
    client: GripperClient, position_rad: float, max_effort_nm: float, timeout_s: float
) -> str:
    """The reason the controller gives for rejecting the goal, asked as the module says;
    if it cannot be asked, or passes now, where the reason is instead."""
    from .client import GripperUnavailableError  # noqa: PLC0415

    log = "the controller's log (its WARN line 'gripper_cmd goal rejected') names it"
    try:
        cap = client.get_parameter(names.CONTROLLER_NODE, "max_pressure_kpa", timeout_s)
        locked = client.status(timeout_s).locked_folds
    except GripperUnavailableError as exc:
        return f"the controller's limits could not be read ({exc}); {log}"
    if not isinstance(cap, float):
        return f"the controller reports max_pressure_kpa {cap!r}; {log}"
    reason = command_check(position_rad, max_effort_nm, locked, cap)
    if reason is None:
        return (
            f"the controller's check passes now ({locked} locked folds, cap {cap:g} kPa): "
            f"the lock or the goal's state changed since; {log}"
        )
    return reason
