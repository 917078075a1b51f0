"""The driver's parameter table as data, and the deprecated names it still accepts.

Declare :data:`LIMITS` first: the ranges of the other rows derive from their values
(``pressure_kpa`` from ``max_pressure_kpa``, ``tip_free_folds`` from ``n_folds``).
The backend options are the fields of each backend's config (``lock.*``, ``mock.*``,
``serial.*``), read-only, with the config dataclass's defaults; the limits, the tip preset
and the timeouts are :class:`~vel_gripper_driver.state.ControllerConfig`'s fields. The
README's table is :func:`markdown` (``python -m vel_gripper_driver.params``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from rclpy.parameter import Parameter

from vel_gripper_common.fields import param_fields
from vel_gripper_common.lock import fold_range
from vel_gripper_common.modes import DEFAULT_N_FOLDS
from vel_gripper_common.parameters import ParamSpec, markdown_of, spec_of
from vel_gripper_driver.backends import (
    BACKENDS,
    MOCK,
    SERIAL,
    mechanism_fields,
    option_fields,
)
from vel_gripper_driver.mock import RENAMED_FIELDS, MockFault
from vel_gripper_driver.state import RATED_PRESSURE_KPA, ControllerConfig

DEFAULT_MAX_PRESSURE_KPA = RATED_PRESSURE_KPA
FAULT_NAMES = ", ".join(f.value for f in MockFault)

#: Discovery on this loaded 2-core machine took up to 2.5 s (a node seen by a new one).
DUPLICATE_CHECK_S = 3.0


def config_spec(name: str, n_folds: int | None = None) -> ParamSpec:
    """The row of :class:`ControllerConfig`'s field ``name`` (its range from ``n_folds``
    for ``tip_free_folds``)."""
    field = next(f for f in param_fields(ControllerConfig) if f.name == name)
    span = fold_range(n_folds, "tip_free_folds") if n_folds and name == "tip_free_folds" else None
    return spec_of(field, span=span)


#: Declared first: the other rows' limits derive from these.
LIMITS = (config_spec("max_pressure_kpa"), config_spec("n_folds"))


def table(max_pressure_kpa: float, n_folds: int) -> list[ParamSpec]:
    """Every parameter after :data:`LIMITS`, for a node with those limits."""
    rows = [*_node_rows(max_pressure_kpa, n_folds), *_timing_rows()]
    rows += [
        ParamSpec(f"lock.{f.name}", f.default, f"tendon lock: {f.name}", read_only=True)
        for f in mechanism_fields()
    ]
    for kind in BACKENDS:
        rows += [
            ParamSpec(f"{kind}.{f.name}", f.default, f"{kind} backend: {f.name}", read_only=True)
            for f in option_fields(kind)
        ]
    rows += [
        ParamSpec(old, "none", f"deprecated: use {new}") for old, new in RUNTIME_ALIASES.items()
    ]
    return rows


def _node_rows(max_pressure_kpa: float, n_folds: int) -> list[ParamSpec]:
    """The setpoint, the lock preset, the backend and the topics' rates."""
    return [
        config_spec("tip_free_folds", n_folds),
        ParamSpec(
            "pressure_kpa",
            0.0,
            "pressure setpoint in kPa; the driver always starts vented",
            float_range=(0.0, max_pressure_kpa),
        ),
        ParamSpec(
            "autostart",
            True,
            "start-up: configure and activate the managed node at once (false: stay "
            "unconfigured until a lifecycle change_state)",
            read_only=True,
        ),
        ParamSpec("backend", MOCK, f"hardware backend: {' | '.join(BACKENDS)}", read_only=True),
        ParamSpec(
            "serial_port", "/dev/ttyACM0", "serial device of the VELG controller", read_only=True
        ),
        ParamSpec(
            "publish_rate_hz", 50.0, "rate of the pressure topic in Hz", float_range=(1.0, 500.0)
        ),
        ParamSpec(
            "status_rate_hz",
            10.0,
            "steady rate of the status topic in Hz (it is also published on every change)",
            float_range=(0.1, 100.0),
        ),
    ]


def _timing_rows() -> list[ParamSpec]:
    """The hardware loop, the watchdogs and timeouts, fault injection, the frame."""
    return [
        ParamSpec(
            "control_rate_hz",
            100.0,
            "rate of the hardware loop in Hz",
            float_range=(1.0, 1000.0),
            read_only=True,
        ),
        config_spec("setpoint_timeout_s"),
        config_spec("tracking_timeout_s"),
        config_spec("motion_timeout_s"),
        config_spec("restore_after_device_reset"),
        ParamSpec(
            "duplicate_check_s",
            DUPLICATE_CHECK_S,
            "start-up: how long to look on the graph for a running driver of the same name "
            "(one is refused) in s, overlapping the hardware start-up (0 disables)",
            float_range=(0.0, 30.0),
            read_only=True,
        ),
        ParamSpec(
            "mock_faults",
            "none",
            f"mock fault injection: none or a comma list of {FAULT_NAMES}",
        ),
        ParamSpec(
            "frame_prefix",
            "",
            "prefix of the pressure topic's frame_id (<prefix>vel_gripper_regulator), as the "
            "sim's and the URDF's, e.g. left_hand_ beside other grippers",
            read_only=True,
        ),
    ]


def markdown() -> str:
    """The README's parameter table: every row, at the default limits."""
    return markdown_of([*LIMITS, *table(DEFAULT_MAX_PRESSURE_KPA, DEFAULT_N_FOLDS)])


def backend_options(kind: str, value: Callable[[str], Any]) -> dict[str, Any]:
    """The options for ``make_backend(kind, ...)`` from the parameters (``value(name)``)."""
    options = {f.name: value(f"lock.{f.name}") for f in mechanism_fields()}
    options.update({f.name: value(f"{kind}.{f.name}") for f in option_fields(kind)})
    if kind == SERIAL:
        options["port"] = value("serial_port")
    return options


# -- deprecated names (accepted for one release, with a warning) -------------------------
#: Old names that may still be *set at run time*: declared, and forwarded to the new one.
RUNTIME_ALIASES = {"sim_faults": "mock_faults"}
#: Old values of read-only parameters.
OLD_VALUES = {("backend", "sim"): MOCK}


def new_name(old: str) -> str | None:
    """The current name of a deprecated parameter name, or None if ``old`` is current."""
    if old in RUNTIME_ALIASES:
        return RUNTIME_ALIASES[old]
    section, _, name = old.rpartition(".")
    if section not in ("sim", MOCK, "lock"):
        return None
    new = f"{MOCK if section == 'sim' else section}.{RENAMED_FIELDS.get(name, name)}"
    return new if new != old else None


@dataclass(frozen=True)
class Migrated:
    """Start-up overrides with the deprecated names mapped, and what to warn about."""

    overrides: dict[str, Parameter]
    warnings: list[str]


def migrate_overrides(overrides: Mapping[str, Parameter]) -> Migrated:
    """Map deprecated names and values in ``overrides`` onto the current ones.

    Pure: the node logs the warnings. An old name given together with its new one wins:
    the shipped params files use the new names, so the old one is the user's own setting
    (``-p sim.speed_mm_s:=600`` over ``driver.yaml``) and must not be silently dropped.
    """
    out = dict(overrides)
    warnings = []
    for old, param in overrides.items():
        new = new_name(old)
        if new is None:
            continue
        del out[old]
        out[new] = Parameter(new, value=param.value)
        also = f" (overrides {new} {overrides[new].value!r})" if new in overrides else ""
        warnings.append(f"parameter {old!r} is deprecated: use {new!r}{also}")
    for (name, old_value), new_value in OLD_VALUES.items():
        current = out.get(name)
        if current is not None and current.value == old_value:
            out[name] = Parameter(name, value=new_value)
            warnings.append(f"{name} {old_value!r} is deprecated: use {name} {new_value!r}")
    return Migrated(out, warnings)


if __name__ == "__main__":
    print(markdown(), end="")
