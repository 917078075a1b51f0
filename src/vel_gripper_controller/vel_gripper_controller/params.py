"""The controller node's parameters: one table, generated from the config fields.

Each parameter is declared once, as a :func:`~vel_gripper_common.fields.param` field of
:class:`~.command.CommandParams` (the command core's), :class:`NodeConfig` (the node's
own) or :class:`~.grasp.GraspParams` (``grasp.*``). The node's declarations, its
validation and the README's table all come from those fields;
``python -m vel_gripper_controller.params`` prints the table.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from vel_gripper_common.fields import ParamField, markdown_table, param, param_fields
from vel_gripper_common.lock import fold_range
from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS

from .command import CommandParams
from .grasp import GraspParams

GRASP_PREFIX = "grasp."


@dataclass(frozen=True)
class NodeConfig:
    """The node's own parameters (the cores' are on their params classes)."""

    #: Its range, [1, n_folds - 1], comes from the model's fold count (:func:`table`).
    tip_free_folds: int = param(
        DEFAULT_TIP_FREE_FOLDS,
        "the tip preset: folds left free in tip mode (the launcher's gripper block gives "
        "the driver, the sim and the controller the same)",
        read_only=True,
    )
    control_rate_hz: float = param(
        50.0,
        "rate of the control tick: cores stepped, setpoint streamed, estimate published",
        "Hz",
        5.0,
        500.0,
        read_only=True,
    )
    feedback_rate_hz: float = param(
        10.0, "rate of action feedback (at most control_rate_hz)", "Hz", 0.5, 500.0, read_only=True
    )
    joint_state_timeout_s: float = param(
        0.5, "joint_states older than this count as absent (estimated mode)", "s", 0.01, 10.0
    )
    pressure_timeout_s: float = param(
        1.0, "no pressure reading this long aborts the active goal", "s", 0.05, 60.0
    )
    driver_reply_timeout_s: float = param(
        15.0,
        "bound on each driver service reply (set_effective_length moves the lock first)",
        "s",
        0.1,
        120.0,
        read_only=True,
    )


def rows(n_folds: int) -> list[tuple[str, ParamField, tuple[float, float] | None]]:
    """Every parameter in declaration order: (ROS name, field, a range that depends on
    ``n_folds``, or None)."""
    out: list[tuple[str, ParamField, tuple[float, float] | None]] = [
        (p.name, p, None) for p in param_fields(CommandParams)
    ]
    for p in param_fields(NodeConfig):
        span = fold_range(n_folds, "tip_free_folds") if p.name == "tip_free_folds" else None
        out.append((p.name, p, span))
    out += [(GRASP_PREFIX + p.name, p, None) for p in param_fields(GraspParams)]
    return out


#: The command core's parameters that may change at run time (the rest are read-only).
RUNTIME_COMMAND_PARAMS = frozenset(
    p.name for p in param_fields(CommandParams) if not p.meta.read_only
)


def markdown(n_folds: int) -> str:
    """The README's parameter table (``n`` stands for the fold count in a derived range)."""
    table_rows = [
        (name, p if span is None else replace(p, meta=replace(p.meta, low=span[0], high=span[1])))
        for name, p, span in rows(n_folds)
    ]
    return markdown_table(table_rows)


if __name__ == "__main__":
    from vel_gripper_model import FingerGeometry

    print(markdown(FingerGeometry().n_folds), end="")
