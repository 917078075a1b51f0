"""The simulated controller board: the VELG firmware (``firmware/``) in simavr, its UART on
a pty, the plant on its pins (``firmware/build/velg-sim``), run as a child process.

:class:`SimBoard` starts it, waits for its ready line and offers what tests need from a
device: the port, fault injection with the mock's fault names, an in-place reset or
brown-out, the plant's true state and the firmware's RAM (its ``cap_counts``). Build the
firmware first (``make install`` does; ``make -C firmware`` by hand).

Run it::

    python -m vel_gripper_driver.simboard --link /tmp/vel_gripper_tty
"""

from __future__ import annotations

import argparse
import contextlib
import os
import queue
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterable
from pathlib import Path

from vel_gripper_driver.mock import MockFault, parse_faults

#: The board prints its ready line once the ELF is loaded and the pty exists.
READY_TIMEOUT_S = 10.0
#: A stdin command's reply (the harness answers within a simulated millisecond).
COMMAND_TIMEOUT_S = 5.0
EXIT_TIMEOUT_S = 5.0
#: How often ``main`` checks that the board process still runs.
EXIT_POLL_S = 0.5
FIRMWARE_ENV = "VELG_FIRMWARE_DIR"


class SimBoardError(RuntimeError):
    """The simulated board could not start or did not answer."""


def firmware_dir() -> Path:
    """``$VELG_FIRMWARE_DIR``, else the repository's ``firmware/`` (an editable install)."""
    env = os.environ.get(FIRMWARE_ENV)
    return Path(env) if env else Path(__file__).resolve().parents[3] / "firmware"


def build_paths(directory: Path | None = None) -> tuple[Path, Path]:
    """The harness binary and the firmware ELF; SimBoardError naming what is missing."""
    build = (directory or firmware_dir()) / "build"
    sim, elf = build / "velg-sim", build / "velg.elf"
    missing = [str(x) for x in (sim, elf) if not x.is_file()]
    if missing:
        raise SimBoardError(
            f"the firmware is not built ({', '.join(missing)} missing): run `make install` "
            f"(or `make -C {build.parent}`)"
        )
    return sim, elf


def symbol_address(elf: Path, name: str) -> int:
    """The SRAM address (data space) of the firmware variable ``name`` (avr-nm)."""
    nm = shutil.which("avr-nm")
    if nm is None:
        raise SimBoardError("avr-nm not found: install gcc-avr (make install does)")
    out = subprocess.run([nm, str(elf)], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        fields = line.split()
        if len(fields) == 3 and fields[2] == name:
            return int(fields[0], 16) & 0xFFFF  # avr-nm puts SRAM at 0x800000
    raise SimBoardError(f"symbol {name!r} is not in {elf}")


class SimBoard:
    """The firmware on a simulated board; ``link`` is a stable path to its pty."""

    def __init__(
        self,
        link: str,
        tau_s: float = 0.15,
        reset_on_open_ms: float = 0.0,
        extra_args: Iterable[str] = (),
        directory: Path | None = None,
        elf: Path | None = None,
    ) -> None:
        self.sim_path, self.elf_path = build_paths(directory)
        self.elf_path = elf or self.elf_path  # another build of the firmware (tests)
        self.link = link
        args = [str(self.sim_path), "--elf", str(self.elf_path), "--link", link]
        args += ["--tau-s", repr(tau_s), "--reset-on-open-ms", repr(reset_on_open_ms)]
        self._proc = subprocess.Popen(
            [*args, *extra_args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
            # Its own session: a Ctrl-C to a launcher must not stop the board before the
            # driver has vented through it (the owner closes it last; stdin EOF ends it).
            start_new_session=True,
        )
        self._lines: queue.Queue[str] = queue.Queue()
        self.output: list[str] = []  # everything the harness printed
        self._reader = threading.Thread(target=self._read, name="velg_sim_out", daemon=True)
        self._reader.start()
        self._lock = threading.Lock()
        self.faults: set[MockFault] = set()
        try:
            self.expect("sim ready", READY_TIMEOUT_S)
        except SimBoardError:
            self.close()
            raise

    @property
    def port(self) -> str:
        return self.link

    def _read(self) -> None:
        assert self._proc.stdout is not None
        for line in self._proc.stdout:
            self.output.append(line.rstrip("\n"))
            if line.startswith("sim "):
                self._lines.put(line.rstrip("\n"))

    def expect(self, prefix: str, timeout_s: float) -> str:
        """The next line from the harness that starts with ``prefix`` (others are
        skipped); SimBoardError after ``timeout_s`` or on a ``sim error`` line."""
        deadline = time.monotonic() + timeout_s
        while (remaining := deadline - time.monotonic()) > 0:
            try:
                line = self._lines.get(timeout=remaining)
            except queue.Empty:
                break
            if line.startswith("sim error"):
                raise SimBoardError(line)
            if line.startswith(prefix):
                return line
        tail = "\n".join(self.output[-10:])
        raise SimBoardError(f"simulated board: no '{prefix}' within {timeout_s} s:\n{tail}")

    def command(self, text: str, reply: str) -> str:
        """Send one stdin command and wait for the reply line starting with ``reply``."""
        with self._lock:
            if self._proc.poll() is not None or self._proc.stdin is None:
                raise SimBoardError(f"simulated board exited ({self._proc.returncode})")
            self._proc.stdin.write(text + "\n")
            self._proc.stdin.flush()
            return self.expect(reply, COMMAND_TIMEOUT_S)

    # -- what tests need from a device -------------------------------------------------
    def inject(self, fault: MockFault) -> None:
        self.command(f"fault {fault.value} 1", f"sim ok fault {fault.value}")
        self.faults.add(fault)

    def clear(self, fault: MockFault | None = None) -> None:
        for f in [fault] if fault else list(self.faults):
            self.command(f"fault {f.value} 0", f"sim ok fault {f.value}")
            self.faults.discard(f)

    def set_faults(self, faults: Iterable[MockFault]) -> None:
        self.clear()
        for fault in faults:
            self.inject(fault)

    def reset(self, brownout: bool = False) -> None:
        """An MCU reset in place (the pty stays): RAM is lost, the cap is back to 0."""
        self.command("brownout" if brownout else "reset", "sim reset")

    def state(self) -> dict[str, float]:
        """The plant's true state (pressure, target, carriage, clamp, lag)."""
        words = self.command("state", "sim state").split()[2:]
        return {k: float(v) for k, v in (w.split("=", 1) for w in words)}

    def true_pressure_kpa(self) -> float:
        return self.state()["pressure_kpa"]

    def peek(self, address: int, size: int) -> bytes:
        """``size`` bytes of the firmware's SRAM at data-space ``address``."""
        line = self.command(f"peek {address} {size}", "sim peek")
        return bytes.fromhex(line.split()[-1])

    def cap_counts(self) -> int:
        """The firmware's own cap (its ``cap_counts`` variable), read from its RAM."""
        return int.from_bytes(self.peek(symbol_address(self.elf_path, "cap_counts"), 2), "little")

    @property
    def pid(self) -> int:
        return self._proc.pid

    def alive(self) -> bool:
        return self._proc.poll() is None

    def close(self) -> None:
        if self._proc.poll() is None:
            with contextlib.suppress(OSError, ValueError):
                assert self._proc.stdin is not None
                self._proc.stdin.write("quit\n")
                self._proc.stdin.flush()
            try:
                self._proc.wait(EXIT_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait(EXIT_TIMEOUT_S)
        self._reader.join(EXIT_TIMEOUT_S)
        with contextlib.suppress(OSError, ValueError):
            if self._proc.stdin:
                self._proc.stdin.close()

    def __enter__(self) -> SimBoard:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m vel_gripper_driver.simboard",
        description="The VELG firmware on a simulated ATmega328P board (simavr), on a pty.",
    )
    parser.add_argument("--link", required=True, help="symlink to the board's pty")
    parser.add_argument("--faults", default="none", help="comma-separated faults to inject")
    parser.add_argument("--tau-s", type=float, default=0.15, help="regulator lag [s]")
    parser.add_argument(
        "--reset-on-open-ms", type=float, default=0.0, help="reset on port open (DTR), then wait"
    )
    args = parser.parse_args(argv)
    try:
        faults = parse_faults(args.faults)
        board = SimBoard(args.link, tau_s=args.tau_s, reset_on_open_ms=args.reset_on_open_ms)
    except (ValueError, OSError, SimBoardError) as exc:
        print(f"simboard: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    with board:
        board.set_faults(faults)
        print(f"vel_gripper simulated board listening on {board.port}", flush=True)
        while not stop.wait(EXIT_POLL_S):
            if not board.alive():
                print("simboard: the simulated board exited", file=sys.stderr)
                return 1
    print("vel_gripper simulated board stopped", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
