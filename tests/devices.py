"""VELG devices for the serial tests: the Python emulator and the firmware on the simulated
board (``firmware/``), behind one interface, so a test runs against both.

The firmware is built (``make -C firmware``, a no-op when current) the first time a test
asks for it; a missing toolchain fails the test with the reason (``make install`` installs
it), never a skip.
"""

from __future__ import annotations

import fcntl
import os
import select
import subprocess
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from vel_gripper_driver import protocol as p
from vel_gripper_driver.emulator import Emulator
from vel_gripper_driver.mock import MockConfig, MockFault
from vel_gripper_driver.simboard import SimBoard, firmware_dir

#: Building the firmware and the harness from clean: about 3 s measured; a loaded box.
BUILD_TIMEOUT_S = 120.0
DEVICES = ("emulator", "firmware")
#: A pty's writer sees room again while the kernel moves bytes on to the reader's line
#: discipline: the port is full once no room appears within this long.
FULL_SETTLE_S = 0.3
_built: list[Path] = []


def build_firmware() -> None:
    """``make -C firmware`` once per session; AssertionError with its output on failure."""
    if _built:
        return
    directory = firmware_dir()
    # Two pytest-xdist workers may both find the build stale: one make at a time (the
    # holder's make is bounded by BUILD_TIMEOUT_S, so this wait is too).
    with open(directory / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        result = subprocess.run(
            ["make", "-C", str(directory), "--no-print-directory", "-s"],
            capture_output=True,
            text=True,
            timeout=BUILD_TIMEOUT_S,
            check=False,
        )
    assert result.returncode == 0, (
        f"firmware build failed (make install installs the AVR toolchain):\n"
        f"{result.stdout}{result.stderr}"
    )
    _built.append(directory)


def fill_until_full(port: str) -> int:
    """Write into ``port`` until it takes no more bytes (its reader stopped reading): then
    the host's next write finds no room. Returns the bytes written."""
    fd = os.open(port, os.O_WRONLY | os.O_NONBLOCK | os.O_NOCTTY)
    written = 0
    try:
        while True:
            for chunk in (1024, 1):  # to the last byte
                try:
                    while True:
                        written += os.write(fd, b"x" * chunk)
                except BlockingIOError:
                    pass
            if not select.select([], [fd], [], FULL_SETTLE_S)[1]:
                return written
    finally:
        os.close(fd)


class EmulatorDevice:
    """The pty emulator (mock physics); its self-test infers faults as the firmware does."""

    kind = "emulator"
    #: Emulator readings round to the nearest count (0.12 kPa).
    pressure_band_kpa = 0.3

    def __init__(self, config: MockConfig, link: str) -> None:
        self.emulator = Emulator(config, link=link).start()
        self.port = self.emulator.port

    def inject(self, fault: MockFault) -> None:
        self.emulator.device.inject(fault)

    def set_faults(self, faults: Iterable[MockFault]) -> None:
        self.emulator.device.set_faults(faults)

    def clear(self) -> None:
        self.emulator.device.clear()

    def true_pressure_kpa(self) -> float:
        return self.emulator.device.true_pressure_kpa()

    def reboot(self) -> None:
        self.emulator.reboot()

    def reset_mid_reply(self, sent_bytes: int) -> None:
        self.emulator.reset_mid_reply(sent_bytes)

    def cap_counts(self) -> int:
        return self.emulator.logic.cap_counts

    def close(self) -> None:
        self.emulator.close()


class FirmwareDevice:
    """The firmware ELF in simavr with the plant on its pins. It infers faults from its
    sensors (firmware/README.md), and its GETP has the 10-bit ADC's resolution."""

    kind = "firmware"
    pressure_band_kpa = p.GETP_RESOLUTION_KPA + 0.3

    def __init__(self, config: MockConfig, link: str, reset_on_open_ms: float = 0.0) -> None:
        build_firmware()
        extra = ["--engage-time-s", repr(config.engage_time_s)]
        extra += ["--leak-rate-per-s", repr(config.leak_rate_per_s)]
        self.board = SimBoard(
            link, tau_s=config.tau_s, reset_on_open_ms=reset_on_open_ms, extra_args=extra
        )
        self.port = self.board.port

    def inject(self, fault: MockFault) -> None:
        self.board.inject(fault)

    def set_faults(self, faults: Iterable[MockFault]) -> None:
        self.board.set_faults(faults)

    def clear(self) -> None:
        self.board.clear()

    def true_pressure_kpa(self) -> float:
        return self.board.true_pressure_kpa()

    def reboot(self) -> None:
        self.board.reset(brownout=True)

    def reset_mid_reply(self, sent_bytes: int) -> None:
        self.board.command(f"reset-mid-reply {sent_bytes}", "sim ok reset-mid-reply")

    def cap_counts(self) -> int:
        return self.board.cap_counts()

    def close(self) -> None:
        self.board.close()


Device = EmulatorDevice | FirmwareDevice


@contextmanager
def open_device(kind: str, config: MockConfig, link: str) -> Iterator[Device]:
    """A fresh device of ``kind`` (one of :data:`DEVICES`) on ``link``."""
    device: Device = (
        EmulatorDevice(config, link) if kind == "emulator" else FirmwareDevice(config, link)
    )
    try:
        yield device
    finally:
        device.close()
