"""The backend factory: ``make_backend`` picks the backend from one name.

Kept out of :mod:`.hal` (which the backends import) so that the interfaces stay free of
the concrete modules without lazy imports. Each backend's options are the fields of its
config dataclass: the node exposes them as read-only parameters ``<backend>.<field>``,
and the mechanism fields shared by both as ``lock.<field>``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import Field, fields
from typing import Any

from vel_gripper_common.text import excerpt
from vel_gripper_driver.hal import Backend
from vel_gripper_driver.mock import MockBackend, MockConfig
from vel_gripper_driver.serial_backend import SerialBackend, SerialConfig

MOCK = "mock"
SERIAL = "serial"
CONFIGS: dict[str, type[MockConfig] | type[SerialConfig]] = {MOCK: MockConfig, SERIAL: SerialConfig}
BACKENDS = tuple(CONFIGS)

#: The mechanism both backends need to know (``lock.<field>``).
MECHANISM_OPTIONS = ("steps_per_mm", "travel_per_fold_mm")
#: Serial settings exposed as ``serial.<field>`` (``port`` is the ``serial_port`` parameter).
SERIAL_OPTIONS = ("baudrate", "reply_timeout_s", "retries", "reconnect_interval_s")
#: Set from ``max_pressure_kpa`` / ``serial_port``, never as a backend option.
NOT_OPTIONS = ("max_pressure_kpa", "port")


def option_fields(kind: str) -> list[Field[Any]]:
    """The fields of ``kind``'s config exposed as ``<kind>.<field>`` parameters."""
    config_fields = fields(CONFIGS[kind])
    if kind == SERIAL:
        return [f for f in config_fields if f.name in SERIAL_OPTIONS]
    return [f for f in config_fields if f.name not in MECHANISM_OPTIONS + NOT_OPTIONS]


def mechanism_fields() -> list[Field[Any]]:
    """The ``lock.<field>`` fields (defaults from the mock, which the serial shares)."""
    return [f for f in fields(MockConfig) if f.name in MECHANISM_OPTIONS]


def check_option(kind: str, name: str, value: object) -> str | None:
    """Why ``value`` for config field ``name`` of ``kind`` is refused, or None."""
    try:
        CONFIGS[kind](**{name: value})  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        return f"{kind}.{name} {excerpt(value)}: {excerpt(str(exc), 200)}"
    return None


def make_backend(
    kind: str,
    max_pressure_kpa: float,
    clock: Callable[[], float] | None = None,
    **options: Any,
) -> Backend:
    """Build the backend named by ``kind`` (``mock`` or ``serial``); ValueError otherwise.

    ``options`` are fields of its config (:class:`~.mock.MockConfig` or
    :class:`~.serial_backend.SerialConfig`, e.g. ``port``); ``clock`` is for the mock only.
    """
    if kind == MOCK:
        return MockBackend(MockConfig(max_pressure_kpa=max_pressure_kpa, **options), clock=clock)
    if kind == SERIAL:
        return SerialBackend(SerialConfig(max_pressure_kpa=max_pressure_kpa, **options))
    raise ValueError(f"backend {excerpt(kind)} is not one of {', '.join(BACKENDS)}")
