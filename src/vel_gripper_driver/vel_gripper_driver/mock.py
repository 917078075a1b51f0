"""Mock backend (fake hardware): regulator and tendon-lock dynamics with run-time fault injection.

The regulator is a first-order lag (time constant ``tau_s``) towards its valve target,
limited by the supply pressure and by a slew rate, with optional seeded Gaussian sensor
noise. A leak adds an outflow proportional to pressure, so the target cannot be reached.

"Mock" as in ros2_control's mock hardware: "sim" names only the pymunk simulation.

The stepper moves at ``speed_mm_per_s`` (``steps_per_mm`` quantises positions), homes at
``homing_speed_mm_per_s`` to a switch at 0 mm, and the clamp takes ``engage_time_s`` to close
or open. Mode switches therefore take real (simulated) time.

State advances lazily to ``clock()`` on every call, in steps of at most ``MAX_STEP_S``;
tests pass a fake clock to make runs exact and instant. The device also has its own
communication watchdog: with no command for ``device_watchdog_s`` it vents itself, as
regulator firmware does.
"""

from __future__ import annotations

import enum
import math
import random
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from vel_gripper_common.text import excerpt
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_driver import protocol as p
from vel_gripper_driver.hal import (
    Backend,
    CommError,
    LimitError,
    LockStatus,
    PressureRegulator,
    SelfTest,
    SensorError,
    TendonLock,
    check_target_kpa,
)

MAX_STEP_S = 0.002
#: MockConfig fields renamed in 0.2 (one ``_per_s`` grammar; the tendon travel per fold):
#: old name -> new name, still accepted with a warning for one release.
RENAMED_FIELDS = {
    "speed_mm_s": "speed_mm_per_s",
    "homing_speed_mm_s": "homing_speed_mm_per_s",
    "fold_pitch_mm": "travel_per_fold_mm",
}
Clock = Callable[[], float]


class MockFault(enum.Enum):
    """Faults the mock can inject; the value is the name used in parameters and commands."""

    LEAK = "leak"
    STUCK_VALVE = "stuck_valve"
    SENSOR_DROPOUT = "sensor_dropout"
    SENSOR_NAN = "sensor_nan"
    STEPPER_STALL = "stepper_stall"
    MISSED_STEPS = "missed_steps"
    LOCK_FAILURE = "lock_failure"
    COMM_LOSS = "comm_loss"


def parse_faults(text: str) -> frozenset[MockFault]:
    """Parse ``"none"``, ``""`` or a comma-separated list of fault names; raise ValueError."""
    names = [n.strip() for n in text.split(",") if n.strip() and n.strip() != "none"]
    valid = {f.value: f for f in MockFault}
    bad = [n for n in names if n not in valid]
    if bad:
        raise ValueError(
            f"unknown fault {excerpt(', '.join(bad))}; valid: none, {', '.join(valid)}"
        )
    return frozenset(valid[n] for n in names)


# The self-test bit (protocol.REG_* / LOCK_*) each fault sets; protocol.*_PROBLEMS has the text.
REGULATOR_TEST_BITS = {
    MockFault.LEAK: p.REG_LEAK,
    MockFault.STUCK_VALVE: p.REG_VALVE,
    MockFault.SENSOR_DROPOUT: p.REG_SENSOR,
    MockFault.SENSOR_NAN: p.REG_SENSOR,
}
LOCK_TEST_BITS = {
    MockFault.STEPPER_STALL: p.LOCK_STALL,
    MockFault.MISSED_STEPS: p.LOCK_STEPS,
    MockFault.LOCK_FAILURE: p.LOCK_CLAMP,
}


def test_bits(faults: Iterable[MockFault], table: dict[MockFault, int]) -> int:
    """The self-test bits ``faults`` set according to ``table``."""
    bits = 0
    for fault in faults:
        bits |= table.get(fault, 0)
    return bits


@dataclass(frozen=True)
class MockConfig:
    """Parameters of the mock devices (pressures in kPa, times in s, lengths in mm)."""

    max_pressure_kpa: float = 130.0
    tau_s: float = 0.15
    slew_kpa_per_s: float = 600.0
    supply_kpa: float = 200.0
    noise_kpa: float = 0.0
    seed: int = 0
    leak_rate_per_s: float = 8.0
    device_watchdog_s: float = 1.0
    steps_per_mm: float = 80.0
    speed_mm_per_s: float = 60.0
    homing_speed_mm_per_s: float = 30.0
    engage_time_s: float = 0.15
    travel_per_fold_mm: float = 6.0
    travel_mm: float = 90.0
    initial_position_mm: float = 4.0
    missed_step_fraction: float = 0.25

    def __post_init__(self) -> None:
        positive = {
            "tau_s": self.tau_s,
            "slew_kpa_per_s": self.slew_kpa_per_s,
            "steps_per_mm": self.steps_per_mm,
            "speed_mm_per_s": self.speed_mm_per_s,
            "homing_speed_mm_per_s": self.homing_speed_mm_per_s,
            "travel_per_fold_mm": self.travel_per_fold_mm,
            "travel_mm": self.travel_mm,
            "max_pressure_kpa": self.max_pressure_kpa,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"mock {name} must be finite and > 0, got {value!r}")
        for name, value in {
            "supply_kpa": self.supply_kpa,
            "noise_kpa": self.noise_kpa,
            "leak_rate_per_s": self.leak_rate_per_s,
            "device_watchdog_s": self.device_watchdog_s,
            "engage_time_s": self.engage_time_s,
        }.items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"mock {name} must be finite and >= 0, got {value!r}")
        if not 0.0 <= self.missed_step_fraction < 1.0:
            raise ValueError(
                f"mock missed_step_fraction must be in [0, 1), got {self.missed_step_fraction!r}"
            )


class MockDevice:
    """The physical state of both simulated devices, advanced lazily to ``clock()``.

    Thread-safe: the emulator serves it from a thread while tests inject faults.
    """

    def __init__(self, config: MockConfig, clock: Clock | None = None) -> None:
        self.config = config
        self._clock: Clock = clock or time.monotonic
        self._rng = random.Random(config.seed)
        self._lock = threading.RLock()
        self._faults: set[MockFault] = set()
        self._t = self._clock()
        self._last_contact = self._t
        # Regulator.
        self._pressure_kpa = 0.0
        self._target_kpa = 0.0
        self._valve_kpa = 0.0  # what the valve actually drives towards (frozen when stuck)
        # Stepper and clamp.
        self._counter_mm = 0.0
        self._actual_mm = config.initial_position_mm
        self._target_mm = 0.0
        self._homed = False
        self._homing = False
        self._stall_flag = False  # latched by a stall, cleared by the next motion command
        self._clamp_cmd = False
        self._engaged = False
        self._clamp_done_t = self._t

    # -- fault injection -------------------------------------------------------------
    @property
    def faults(self) -> frozenset[MockFault]:
        with self._lock:
            return frozenset(self._faults)

    def set_faults(self, faults: Iterable[MockFault]) -> None:
        with self._lock:
            self._advance()
            self._faults = set(faults)

    def inject(self, fault: MockFault) -> None:
        with self._lock:
            self._advance()
            self._faults.add(fault)

    def clear(self, fault: MockFault | None = None) -> None:
        """Clear one fault, or all of them."""
        with self._lock:
            self._advance()
            if fault is None:
                self._faults.clear()
            else:
                self._faults.discard(fault)

    # -- physics ---------------------------------------------------------------------
    def true_pressure_kpa(self) -> float:
        """The simulated output pressure (no noise, no sensor faults), for tests."""
        with self._lock:
            self._advance()
            return self._pressure_kpa

    @property
    def target_kpa(self) -> float:
        """The regulator's command (0 once the device watchdog vented); not a contact."""
        with self._lock:
            self._advance()
            return self._target_kpa

    def _advance(self) -> None:
        now = self._clock()
        cfg = self.config
        while self._t < now:
            dt = min(MAX_STEP_S, now - self._t)
            self._t += dt
            if cfg.device_watchdog_s > 0 and self._t - self._last_contact > cfg.device_watchdog_s:
                self._target_kpa = 0.0
                if MockFault.STUCK_VALVE not in self._faults:
                    self._valve_kpa = 0.0
            self._step_regulator(dt)
            self._step_stepper(dt)

    def _step_regulator(self, dt: float) -> None:
        cfg = self.config
        drive = min(self._valve_kpa, cfg.supply_kpa)
        k = cfg.leak_rate_per_s if MockFault.LEAK in self._faults else 0.0
        # dp/dt = (drive - p)/tau - k p: a lag towards drive/(1 + k tau), time const tau/(1+k tau)
        gain = 1.0 + k * cfg.tau_s
        goal = drive / gain
        delta = (goal - self._pressure_kpa) * (1.0 - math.exp(-dt * gain / cfg.tau_s))
        limit = cfg.slew_kpa_per_s * dt
        pressure = self._pressure_kpa + max(-limit, min(limit, delta))
        self._pressure_kpa = pressure if pressure > 1e-9 else 0.0  # no denormal tails

    def _step_stepper(self, dt: float) -> None:
        cfg = self.config
        stalled = MockFault.STEPPER_STALL in self._faults
        if self._t >= self._clamp_done_t:
            self._engaged = self._clamp_cmd and MockFault.LOCK_FAILURE not in self._faults
        if stalled:
            if self._homing or self._target_mm != self._counter_mm:
                # Stall detection stops the driver and aborts the move, as TMC drivers do.
                self._homing = False
                self._target_mm = self._counter_mm
                self._stall_flag = True
            return
        if self._homing:
            self._actual_mm = max(0.0, self._actual_mm - cfg.homing_speed_mm_per_s * dt)
            self._counter_mm = self._actual_mm
            if self._actual_mm <= 0.0:
                self._homing = False
                self._homed = True
                self._counter_mm = self._actual_mm = self._target_mm = 0.0
            return
        error = self._target_mm - self._counter_mm
        if error == 0.0:
            return
        move = math.copysign(min(abs(error), cfg.speed_mm_per_s * dt), error)
        self._counter_mm += move
        lost = cfg.missed_step_fraction if MockFault.MISSED_STEPS in self._faults else 0.0
        self._actual_mm += move * (1.0 - lost)

    def _contact(self) -> None:
        """Advance, then count this call as a command received (or fail on comm loss)."""
        self._advance()
        if MockFault.COMM_LOSS in self._faults:
            raise CommError("mock device: no reply (comm_loss injected)")
        self._last_contact = self._t

    # -- regulator commands ----------------------------------------------------------
    def set_target_kpa(self, target_kpa: float) -> None:
        value = check_target_kpa(target_kpa, self.config.max_pressure_kpa)
        with self._lock:
            self._contact()
            self._target_kpa = value
            if MockFault.STUCK_VALVE not in self._faults:
                self._valve_kpa = value

    def read_pressure_kpa(self) -> float:
        with self._lock:
            self._contact()
            if MockFault.SENSOR_DROPOUT in self._faults:
                raise SensorError("mock pressure sensor: no reading (sensor_dropout injected)")
            if MockFault.SENSOR_NAN in self._faults:
                return math.nan
            noise = self._rng.gauss(0.0, self.config.noise_kpa) if self.config.noise_kpa else 0.0
            return self._pressure_kpa + noise

    def self_test_bits(self) -> tuple[int, int]:
        """The built-in test's (regulator, lock) problem bits, as the TEST command reports."""
        with self._lock:
            self._contact()
            return (
                test_bits(self._faults, REGULATOR_TEST_BITS),
                test_bits(self._faults, LOCK_TEST_BITS),
            )

    def regulator_self_test(self) -> SelfTest:
        return SelfTest(p.problems(self.self_test_bits()[0], p.REG_PROBLEMS))

    # -- stepper commands ------------------------------------------------------------
    def _quantise_mm(self, position_mm: float) -> float:
        return round(position_mm * self.config.steps_per_mm) / self.config.steps_per_mm

    def move_to_mm(self, position_mm: float) -> None:
        with self._lock:
            self._contact()
            if not self._homed or self._homing:
                raise LimitError("tendon lock is not homed; home it first")
            if self._clamp_cmd or self._engaged:
                raise LimitError("tendon clamp is closed; release it before moving")
            if not 0.0 <= position_mm <= self.config.travel_mm:
                raise LimitError(
                    f"lock position {position_mm!r} mm is outside [0, {self.config.travel_mm}] mm"
                )
            self._target_mm = self._quantise_mm(position_mm)
            self._stall_flag = False

    def set_clamp(self, closed: bool) -> None:
        with self._lock:
            self._contact()
            if self._clamp_cmd != closed:
                self._clamp_cmd = closed
                self._clamp_done_t = self._t + self.config.engage_time_s

    def home(self) -> None:
        with self._lock:
            self._contact()
            self._clamp_cmd = False
            self._engaged = False
            self._homing = True
            self._homed = False
            self._stall_flag = False

    def reboot(self) -> float:
        """A reset of the device's controller (power-on, brown-out): vented, clamp open,
        not homed, the stall flag gone; the carriage stays where it is (returned, mm)."""
        with self._lock:
            self._advance()
            self._target_kpa = 0.0
            if MockFault.STUCK_VALVE not in self._faults:
                self._valve_kpa = 0.0
            self._homed = self._homing = self._stall_flag = False
            self._clamp_cmd = False
            self._clamp_done_t = self._t
            self._counter_mm = self._target_mm = self._actual_mm
            return self._actual_mm

    def lock_status(self) -> LockStatus:
        with self._lock:
            self._contact()
            motion_pending = self._homing or self._target_mm != self._counter_mm
            clamp_busy = self._t < self._clamp_done_t
            return LockStatus(
                homed=self._homed,
                moving=motion_pending or clamp_busy,
                engaged=self._engaged,
                stalled=self._stall_flag,
                position_mm=self._counter_mm,
                encoder_mm=self._actual_mm,
                target_mm=self._target_mm,
            )

    def lock_self_test(self) -> SelfTest:
        return SelfTest(p.problems(self.self_test_bits()[1], p.LOCK_PROBLEMS))


class MockRegulator(PressureRegulator):
    def __init__(self, device: MockDevice) -> None:
        self._device = device
        self.max_pressure_kpa = device.config.max_pressure_kpa

    def set_target_kpa(self, target_kpa: float) -> None:
        self._device.set_target_kpa(target_kpa)

    def read_pressure_kpa(self) -> float:
        return self._device.read_pressure_kpa()

    def vent(self) -> None:
        self._device.set_target_kpa(0.0)

    def self_test(self) -> SelfTest:
        return self._device.regulator_self_test()


class MockTendonLock(TendonLock):
    def __init__(self, device: MockDevice) -> None:
        self._device = device
        self.travel_per_fold_mm = device.config.travel_per_fold_mm

    def lock(self, locked_folds: int) -> None:
        self._device.move_to_mm(locked_folds * self.travel_per_fold_mm)

    def engage(self) -> None:
        self._device.set_clamp(True)

    def release(self) -> None:
        self._device.set_clamp(False)

    def home(self) -> None:
        self._device.home()

    def status(self) -> LockStatus:
        return self._device.lock_status()

    def self_test(self) -> SelfTest:
        return self._device.lock_self_test()


class MockBackend(Backend):
    """Both simulated devices; ``device`` exposes fault injection and the true state."""

    name = "mock"

    def __init__(self, config: MockConfig, clock: Clock | None = None) -> None:
        self.device = MockDevice(config, clock)
        self.regulator = MockRegulator(self.device)
        self.tendon_lock = MockTendonLock(self.device)

    def close(self) -> None:
        """Nothing to release."""

    def hardware_id(self) -> str:
        return f"mock (seed {self.device.config.seed})"

    def pressure_variance_pa2(self) -> float:
        return (self.device.config.noise_kpa * PA_PER_KPA) ** 2

    def check_faults(self, faults: str) -> str | None:
        try:
            parse_faults(faults)
        except ValueError as exc:
            return f"mock_faults {excerpt(faults)}: {exc}"
        return None

    def set_faults(self, faults: str) -> None:
        reason = self.check_faults(faults)
        if reason:
            raise LimitError(reason)
        self.device.set_faults(parse_faults(faults))
