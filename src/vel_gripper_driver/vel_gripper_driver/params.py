"""The driver's parameter table as data, and the deprecated names it still accepts.

Declare :data:`LIMITS` first: the ranges of the other rows derive from their values
(``pressure_kpa`` from ``max_pressure_kpa``, ``tip_free_folds`` from ``n_folds``).
The backend options are the fields of each backend's config (``lock.*``, ``mock.*``,
``serial.*``), read-only, with the config dataclass's defaults.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from rclpy.parameter import Parameter

from vel_gripper_common.lock import fold_range
from vel_gripper_common.modes import (
    DEFAULT_N_FOLDS,
    DEFAULT_TIP_FREE_FOLDS,
    MAX_N_FOLDS,
    MIN_N_FOLDS,
)
from vel_gripper_common.parameters import ParamSpec
from vel_gripper_driver.backends import (
    BACKENDS,
    MOCK,
    SERIAL,
    mechanism_fields,
    option_fields,
)
from vel_gripper_driver.mock import RENAMED_FIELDS, MockFault

#: The finger's rated pressure: the paper's operating range, 0-130 kPa. The cap may be
#: lowered below it, never raised above it (the regulator itself spans 500 kPa).
RATED_PRESSURE_KPA = 130.0
DEFAULT_MAX_PRESSURE_KPA = RATED_PRESSURE_KPA
FAULT_NAMES = ", ".join(f.value for f in MockFault)

#: Declared first: the other rows' limits derive from these.
#: Discovery on this loaded 2-core machine took up to 2.5 s (a node seen by a new one).
DUPLICATE_CHECK_S = 3.0

LIMITS = (
    ParamSpec(
        "max_pressure_kpa",
        DEFAULT_MAX_PRESSURE_KPA,
        "hard pressure cap in kPa, enforced in the node, the controller, the HAL and the "
        "device; at most the finger's rated 130 kPa (lower it, never raise it)",
        float_range=(1.0, RATED_PRESSURE_KPA),
        read_only=True,
    ),
    ParamSpec(
        "n_folds",
        DEFAULT_N_FOLDS,
        "folds per finger (the model's default geometry)",
        int_range=(MIN_N_FOLDS, MAX_N_FOLDS),
        read_only=True,
    ),
)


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
        ParamSpec(
            "tip_free_folds",
            DEFAULT_TIP_FREE_FOLDS,
            "the tip preset: folds left free by set_tip_mode(true) (the paper locks at the "
            "third-last); set_effective_length does not change it",
            int_range=fold_range(n_folds, "tip_free_folds"),
        ),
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
        ParamSpec(
            "setpoint_timeout_s",
            0.5,
            "pressure_setpoint stream watchdog in s (0 disables)",
            float_range=(0.0, 60.0),
        ),
        ParamSpec(
            "tracking_timeout_s",
            1.5,
            "how long pressure may miss its setpoint before a tracking fault, s",
            float_range=(0.05, 60.0),
            read_only=True,
        ),
        ParamSpec(
            "motion_timeout_s",
            5.0,
            "time limit for each lock motion phase in s",
            float_range=(0.1, 120.0),
            read_only=True,
        ),
        ParamSpec(
            "restore_after_device_reset",
            True,
            "after a device reset in place (a brown-out): re-send the cap, then restore the "
            "lock (homing first) and the setpoint the device had taken, and latch the warning "
            "device_reset; false: re-send the cap only and latch comm_loss until recover",
            read_only=True,
        ),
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
