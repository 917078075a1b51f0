"""Hardware abstraction layer: the interfaces every backend implements (factory: backends.py).

Two devices make up the gripper's actuation:

* a ``PressureRegulator`` (an electro-pneumatic regulator feeding both fingers);
* a ``TendonLock`` (a stepper that carries a clamp along the tendon and engages it, so that
  the proximal folds are constrained).

Backends raise :class:`CommError` when the device cannot be reached (:class:`DeviceResetError`
when it reset in place), :class:`SensorError`
when the pressure reading is missing, and :class:`LimitError` for a command outside the
device's limits. The pressure cap is checked here too (``check_target_kpa``), so a bug above
the HAL can never command more than ``max_pressure_kpa``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field


class HalError(Exception):
    """Base class for every backend error."""


class CommError(HalError):
    """The device did not answer (unplugged, silent, or replies kept failing their checks)."""


class DeviceResetError(CommError):
    """The device reset in place (a brown-out, its watchdog) and the backend re-sent its
    cap: the device is vented, its clamp open, its homing and setpoint lost, and the call
    that saw it was not applied. A CommError, so code that does not know it stays safe."""

    def __init__(self, message: str, evidence: str) -> None:
        super().__init__(message)
        self.evidence = evidence  # how the reset was seen


class SensorError(HalError):
    """The pressure sensor gave no reading."""


class LimitError(HalError, ValueError):
    """A command outside the device limits; nothing was sent."""


def check_target_kpa(target_kpa: float, max_pressure_kpa: float) -> float:
    """Return ``target_kpa`` as float if it is finite and in [0, max_pressure_kpa], else raise."""
    value = float(target_kpa)
    if not math.isfinite(value) or value < 0.0 or value > max_pressure_kpa:
        raise LimitError(
            f"pressure target {value!r} kPa is outside [0, {max_pressure_kpa}] kPa (HAL cap)"
        )
    return value


@dataclass(frozen=True)
class LockStatus:
    """What the stepper/clamp reports.

    ``position_mm`` is the commanded (step counter) position; ``encoder_mm`` is the measured
    one. They differ after missed steps until the next homing.
    """

    homed: bool
    moving: bool
    engaged: bool
    stalled: bool
    position_mm: float
    encoder_mm: float
    target_mm: float


@dataclass(frozen=True)
class SelfTest:
    """Result of a device built-in test: an empty ``problems`` tuple means healthy."""

    problems: tuple[str, ...] = field(default_factory=tuple)

    @property
    def ok(self) -> bool:
        return not self.problems


class PressureRegulator(ABC):
    """An electro-pneumatic regulator. Pressures are gauge, in kPa."""

    max_pressure_kpa: float

    @abstractmethod
    def set_target_kpa(self, target_kpa: float) -> None:
        """Command a new output pressure; raises LimitError above the cap."""

    @abstractmethod
    def read_pressure_kpa(self) -> float:
        """Measured output pressure in kPa (may be NaN if the sensor is faulty)."""

    @abstractmethod
    def vent(self) -> None:
        """Open to atmosphere: target 0 kPa."""

    @abstractmethod
    def self_test(self) -> SelfTest:
        """Run the device's built-in test."""


class TendonLock(ABC):
    """A stepper-driven clamp on the tendon. Motion calls start a move and return at once."""

    travel_per_fold_mm: float  # tendon travel that constrains one more fold

    @abstractmethod
    def lock(self, locked_folds: int) -> None:
        """Start moving the clamp so that ``locked_folds`` proximal folds are held
        (:attr:`vel_gripper_common.lock.Lock.locked_folds`)."""

    @abstractmethod
    def engage(self) -> None:
        """Close the clamp on the tendon at the current position."""

    @abstractmethod
    def release(self) -> None:
        """Open the clamp: the tendon runs free (full mode)."""

    @abstractmethod
    def home(self) -> None:
        """Start homing: open the clamp, run to the home switch, zero the position."""

    @abstractmethod
    def status(self) -> LockStatus:
        """Current stepper and clamp state."""

    @abstractmethod
    def self_test(self) -> SelfTest:
        """Run the device's built-in test."""


class Backend(ABC):
    """A connected pair of devices. ``close`` releases the transport.

    The node sees only this interface: what differs between backends (fault injection,
    sensor noise, link counters) is a method here with a neutral default, never an
    ``isinstance`` test.
    """

    name: str
    regulator: PressureRegulator
    tendon_lock: TendonLock

    @abstractmethod
    def close(self) -> None:
        """Release the transport (idempotent)."""

    def hardware_id(self) -> str:
        """A string naming the device, for diagnostics."""
        return self.name

    def self_test(self) -> SelfTest:
        """Both devices' built-in tests (a backend may run them as one device call)."""
        return SelfTest(self.regulator.self_test().problems + self.tendon_lock.self_test().problems)

    def pressure_variance_pa2(self) -> float:
        """Variance of a pressure reading in Pa² (0 = unknown, as FluidPressure defines)."""
        return 0.0

    def link_stats(self) -> Mapping[str, int]:
        """Transport counters (rejected lines, retries, reconnects) for diagnostics."""
        return {}

    def check_faults(self, faults: str) -> str | None:
        """Why fault injection ``faults`` (``none`` or a comma list) is refused, or None."""
        if faults.strip() in ("", "none"):
            return None
        return f"mock_faults {faults!r} needs backend mock (backend is {self.name})"

    def set_faults(self, faults: str) -> None:
        """Inject ``faults``; LimitError (with the reason) where the backend cannot."""
        reason = self.check_faults(faults)
        if reason:
            raise LimitError(reason)
