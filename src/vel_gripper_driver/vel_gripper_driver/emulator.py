"""A VELG device emulator on a pseudo-terminal: bring up and test without hardware.

The emulator speaks the line protocol of :mod:`vel_gripper_driver.protocol` on the slave
side of a pty and runs the same physics as the sim backend (:class:`~.sim.MockDevice`), so
fault injection works over serial too. Tests also use its transport misbehaviours:
``silent``, ``garbage``, ``partial`` and ``oversized`` replies, ``hung`` (a firmware that
stopped: nothing is executed or answered, and the device's own watchdog vents it after
``device_watchdog_s``), ``malformed`` (valid frames whose words are not numbers: a
firmware bug), ``stopped`` (the device no longer reads its line: the port's buffer fills
and the host's writes find no room), ``reply_delay_s``, :attr:`DeviceLogic.claimed_kpa` (a
pressure sensor that lies: GETP reports it whatever the chamber holds), and
:meth:`Emulator.disconnect` / :meth:`Emulator.reconnect` (a new pty behind the same link).

Run it::

    python -m vel_gripper_driver.emulator --link /tmp/vel_gripper_tty
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import select
import signal
import sys
import threading
import time
import tty
from collections.abc import Callable
from dataclasses import fields

from vel_gripper_driver import protocol as p
from vel_gripper_driver.hal import CommError, LimitError, LockStatus, SensorError
from vel_gripper_driver.mock import (
    RENAMED_FIELDS,
    MockConfig,
    MockDevice,
    MockFault,
    parse_faults,
)

POLL_S = 0.02
#: Added to GETP before rounding down to counts, so the reply rounds to the nearest count.
HALF_COUNT_KPA = 0.5 * p.FULL_SCALE_KPA / p.ADC_COUNTS
TRANSPORT_MODES = (
    "normal",
    "silent",
    "garbage",
    "partial",
    "oversized",
    "hung",
    "malformed",
    "stopped",
)


# The firmware's self-test rules (firmware/src/hw.c), so that TEST answers as it does.
TRACK_SETTLE_S = 1.0  # after a change of the regulator's command, before tracking is judged
TRACK_FAULT_S = 0.5  # an error held this long sets the leak or valve bit
TRACK_BAND_COUNTS = 41  # 5 kPa, or a tenth of the setpoint if larger
STEPS_MISMATCH_MM = 0.5  # encoder against step counter, once homed
CLAMP_TIMEOUT_S = 0.3  # the engage sensor must agree with the clamp command within this


class SelfTestInference:
    """TEST from what a firmware senses, never from the injected fault list: the pressure
    monitor against the regulator's command, the stall (DIAG) line, the encoder against the
    step counter, the engage sensor against the clamp command. Each bit is live."""

    def __init__(self, device: MockDevice) -> None:
        self.device = device
        now = time.monotonic()
        self._target_kpa: float | None = None
        self._target_t = now
        self._leak_since: float | None = None
        self._valve_since: float | None = None
        self._clamp_closed = False
        self._clamp_t = now

    def clamp(self, closed: bool) -> None:
        if closed != self._clamp_closed:
            self._clamp_closed, self._clamp_t = closed, time.monotonic()

    def _sensor_invalid(self) -> bool:
        return bool({MockFault.SENSOR_DROPOUT, MockFault.SENSOR_NAN} & self.device.faults)

    def observe(self) -> None:
        """Track the reading against the command (the serving loop calls it every poll)."""
        now = time.monotonic()
        target = self.device.target_kpa
        if target != self._target_kpa:
            self._target_kpa, self._target_t = target, now
        if self._sensor_invalid() or now - self._target_t < TRACK_SETTLE_S:
            self._leak_since = self._valve_since = None
            return
        setpoint = round(target * p.ADC_COUNTS / p.FULL_SCALE_KPA)
        reading = round(self.device.true_pressure_kpa() * p.ADC_COUNTS / p.FULL_SCALE_KPA)
        band = max(TRACK_BAND_COUNTS, setpoint // 10)
        error = reading - setpoint
        self._leak_since = (self._leak_since or now) if error < -band else None
        self._valve_since = (self._valve_since or now) if error > band else None

    def bits(self, status: LockStatus) -> tuple[int, int]:
        """The (regulator, lock) TEST bits now."""
        self.observe()
        now = time.monotonic()

        def held(since: float | None) -> bool:
            return since is not None and now - since >= TRACK_FAULT_S

        reg = (p.REG_LEAK if held(self._leak_since) else 0) | (
            p.REG_VALVE if held(self._valve_since) else 0
        )
        reg |= p.REG_SENSOR if self._sensor_invalid() else 0
        stall = status.stalled or MockFault.STEPPER_STALL in self.device.faults  # DIAG
        steps = status.homed and abs(status.encoder_mm - status.position_mm) > STEPS_MISMATCH_MM
        clamp = self._clamp_closed != status.engaged and now - self._clamp_t > CLAMP_TIMEOUT_S
        lock = (p.LOCK_STALL if stall else 0) | (p.LOCK_STEPS if steps else 0)
        return reg, lock | (p.LOCK_CLAMP if clamp else 0)


class RefusalError(Exception):
    """A request the device answers with ``ERR <code>``."""

    def __init__(self, code: str) -> None:
        super().__init__(code)
        self.code = code


class DeviceLogic:
    """Executes decoded requests against a MockDevice; returns the reply words.

    It answers as the firmware does (``firmware/``): ``SETP`` before any ``CAP`` since boot
    is ``ERR NOCAP``; a lower ``CAP`` lowers the setpoint; until the first homing since
    boot, ``STAT``'s positions count from where the carriage was at boot (negative while
    homing), as a step counter does. Its ``TEST`` infers faults as the firmware does
    (:class:`SelfTestInference`), not from the injected fault list."""

    def __init__(self, device: MockDevice) -> None:
        self.device = device
        self.cap_counts = 0  # nothing above 0 until the host sends CAP
        self.capped = False  # a CAP was set since boot (STAT's FLAG_CAPPED)
        self.setpoint_counts = 0
        #: Until the first homing since boot: where the carriage was at boot [mm].
        self.origin_mm: float | None = device.config.initial_position_mm
        self.inference = SelfTestInference(device)
        self.claimed_kpa: float | None = None  # a lying sensor: GETP reports this (tests)
        self._handlers: dict[str, Callable[..., list[str]]] = {
            "PING": self._cmd_ping,
            "CAP": self._cmd_cap,
            "SETP": self._cmd_setp,
            "GETP": self._cmd_getp,
            "VENT": self._cmd_vent,
            "HOME": self._cmd_home,
            "MOVE": self._cmd_move,
            "CLAMP": self._cmd_clamp,
            "STAT": self._cmd_stat,
            "TEST": self._cmd_test,
        }
        assert self._handlers.keys() == p.COMMANDS.keys(), "a protocol command has no handler"

    def handle(self, words: tuple[str, ...]) -> list[str]:
        name, args = words[0], words[1:]
        handler = self._handlers.get(name)
        if handler is None:
            return ["ERR", "CMD"]
        if len(args) != p.COMMANDS[name].args or not all(a.isdigit() for a in args):
            return ["ERR", "ARG"]
        values = [int(a) for a in args]
        try:
            return ["OK", *handler(*values)]
        except RefusalError as exc:
            return ["ERR", exc.code]
        except SensorError:
            return ["ERR", "SENSOR"]
        except LimitError:
            return ["ERR", "STATE"]

    def _steps_per_mm(self) -> float:
        return self.device.config.steps_per_mm

    def _cmd_ping(self) -> list[str]:
        self.device.lock_status()  # counts as contact for the device watchdog
        return list(p.FIRMWARE_ID)

    def _cmd_cap(self, counts: int) -> list[str]:
        hardware = p.kpa_to_counts(self.device.config.max_pressure_kpa)
        if counts > hardware:
            raise RefusalError("RANGE")
        self.cap_counts = counts
        self.capped = True
        if self.setpoint_counts > counts:  # the cap holds for a setpoint already set
            self._set_counts(counts)
        return [str(counts)]

    def _cmd_setp(self, counts: int) -> list[str]:
        if not self.capped and counts > 0:
            raise RefusalError("NOCAP")  # reset since the host's CAP: it must re-send it
        if counts > self.cap_counts:
            raise RefusalError("RANGE")
        self._set_counts(counts)
        return [str(counts)]

    def _set_counts(self, counts: int) -> None:
        self.device.set_target_kpa(p.counts_to_kpa(counts))
        self.setpoint_counts = counts

    def _cmd_getp(self) -> list[str]:
        value = self.device.read_pressure_kpa()
        if self.claimed_kpa is not None:
            value = self.claimed_kpa
        if not math.isfinite(value):
            return [p.NAN_TOKEN]
        return [str(p.kpa_to_counts(value + HALF_COUNT_KPA))]

    def _cmd_vent(self) -> list[str]:
        self._set_counts(0)
        return []

    def _cmd_home(self) -> list[str]:
        self.device.home()
        self.inference.clamp(False)
        return []

    def _cmd_move(self, steps: int) -> list[str]:
        self.device.move_to_mm(steps / self._steps_per_mm())
        return [str(steps)]

    def _cmd_clamp(self, closed: int) -> list[str]:
        if closed not in (0, 1):
            raise RefusalError("ARG")
        self.device.set_clamp(bool(closed))
        self.inference.clamp(bool(closed))
        return [str(closed)]

    def _cmd_stat(self) -> list[str]:
        s = self.device.lock_status()
        flags = (
            (p.FLAG_HOMED if s.homed else 0)
            | (p.FLAG_MOVING if s.moving else 0)
            | (p.FLAG_ENGAGED if s.engaged else 0)
            | (p.FLAG_STALLED if s.stalled else 0)
            | (p.FLAG_CAPPED if self.capped else 0)
        )
        spm = self._steps_per_mm()
        position_mm, encoder_mm, target_mm = s.position_mm, s.encoder_mm, s.target_mm
        if s.homed:
            self.origin_mm = None
        elif self.origin_mm is not None:  # no homing since boot: a relative step counter
            position_mm = encoder_mm = s.encoder_mm - self.origin_mm
            target_mm = 0.0
        return [str(round(v * spm)) for v in (position_mm, encoder_mm, target_mm)] + [str(flags)]

    def _cmd_test(self) -> list[str]:
        reg, lock = self.inference.bits(self.device.lock_status())
        return [str(reg), str(lock)]


class Emulator:
    """Serve a DeviceLogic on a pty from a background thread."""

    def __init__(self, config: MockConfig | None = None, link: str | None = None) -> None:
        self.device = MockDevice(config or MockConfig())
        self.logic = DeviceLogic(self.device)
        self.link = link
        self._mode = "normal"
        self.reply_delay_s = 0.0
        self.frames_rejected = 0
        self.frames_executed = 0
        self.frames_ignored = 0  # received while hung
        self.reading = False  # the serving thread reads its pty (not stopped, not unplugged)
        self._cut_reply_at: int | None = None  # reset_mid_reply: bytes of the next reply
        self._fds: tuple[int, int] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._io_lock = threading.Lock()
        self._open_pty()

    @property
    def mode(self) -> str:
        """How replies misbehave: one of :data:`TRANSPORT_MODES`."""
        return self._mode

    @mode.setter
    def mode(self, mode: str) -> None:
        if mode not in TRANSPORT_MODES:
            raise ValueError(f"emulator mode {mode!r} is not one of {', '.join(TRANSPORT_MODES)}")
        self._mode = mode

    @property
    def port(self) -> str:
        """The path a client opens (the link if one was given)."""
        if self.link:
            return self.link
        assert self._fds is not None, "emulator is disconnected"
        return os.ttyname(self._fds[1])

    def _open_pty(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        with self._io_lock:
            self._fds = (master, slave)
        if self.link:
            tmp = f"{self.link}.tmp"
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            os.symlink(os.ttyname(slave), tmp)
            os.replace(tmp, self.link)

    def disconnect(self) -> None:
        """Close the pty, as if the USB cable were pulled."""
        with self._io_lock:
            fds, self._fds = self._fds, None
        if fds:
            for fd in fds:
                os.close(fd)

    def reconnect(self) -> None:
        """A fresh pty behind the same link, as if the cable were plugged back in."""
        self.disconnect()
        self.reboot()  # a re-enumerated device has rebooted
        self._open_pty()

    def reboot(self) -> None:
        """Reset the device without re-enumerating (a brown-out): the cap is lost, the
        regulator vents, the clamp opens and the lock is no longer homed; the link stays."""
        self.logic = DeviceLogic(self.device)
        self.logic.origin_mm = self.device.reboot()

    def reset_mid_reply(self, sent_bytes: int) -> None:
        """Brown out once the next reply's first ``sent_bytes`` bytes are out (the simulated
        board's ``reset-mid-reply``): the host reads a cut line, then a rebooted device."""
        self._cut_reply_at = sent_bytes

    def start(self) -> Emulator:
        self._thread = threading.Thread(target=self._serve, name="velg_emulator", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread:
            self._thread.join(2.0)
        self.disconnect()
        if self.link:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.link)

    def __enter__(self) -> Emulator:
        return self.start()

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def _serve(self) -> None:
        buffer = b""
        discarding = False  # an over-long line: dropped up to its newline
        while not self._stop.is_set():
            fds = self._fds
            self.reading = fds is not None and self.mode != "stopped"
            if fds is None or not self.reading:
                # Unplugged (nothing to read until reconnect()), or stopped: not reading.
                time.sleep(POLL_S)
                buffer = b"" if fds is None else buffer
                continue
            try:
                ready, _, _ = select.select([fds[0]], [], [], POLL_S)
                chunk = os.read(fds[0], 4096) if ready else b""
            except OSError:
                buffer = b""
                continue  # the pty was closed under us (disconnect)
            self.logic.inference.observe()  # keeps the physics and the watchdog running too
            if not chunk:
                continue
            buffer += chunk
            while True:
                line, newline, rest = buffer.partition(b"\n")
                if not newline:
                    # As the firmware: ERR LONG once, when the line cannot fit any more.
                    if discarding or len(buffer) >= p.MAX_LINE_BYTES:
                        if not discarding:
                            self._reject("LONG")
                        discarding, buffer = True, b""
                    break
                buffer = rest
                if discarding:
                    discarding = False
                    continue
                self._handle_line(line + b"\n")

    def _reject(self, code: str) -> None:
        self.frames_rejected += 1
        self._reply(p.NO_SEQ, ["ERR", code])

    def _handle_line(self, line: bytes) -> None:
        if self.mode == "hung":
            self.frames_ignored += 1
            return  # the firmware stopped: no contact, so the device watchdog vents it
        try:
            frame = p.decode(line)
        except p.FrameError as exc:
            self._reject(exc.code)
            return
        if frame.start != p.REQUEST or frame.seq == p.NO_SEQ:
            self._reject("FRAME")
            return
        self.frames_executed += 1
        try:
            words = self.logic.handle(frame.words)
        except CommError:
            return  # comm_loss injected: the device says nothing
        self._reply(frame.seq, words)

    def _reply(self, seq: str, words: list[str]) -> None:
        if self.mode in ("silent", "hung"):
            return
        if self.reply_delay_s:
            time.sleep(self.reply_delay_s)  # a slow device, on the emulator's own thread
        if self.mode == "malformed" and words[:1] == ["OK"]:
            words = ["OK", *("x" + w for w in words[1:])] if len(words) > 1 else ["OK", "?"]
        line = p.encode(p.REPLY, seq, words)
        if self.mode == "garbage":
            line = b"\x00\xffnoise~~\n" + line[:-5] + b"0000\n"  # junk, then a bad CRC
        elif self.mode == "partial":
            line = line[: len(line) // 2]
        elif self.mode == "oversized":
            line = line[:-1] + b"X" * p.MAX_LINE_BYTES + b"\n"
        if self._cut_reply_at is not None:
            line, self._cut_reply_at = line[: self._cut_reply_at], None
            self.reboot()
        with self._io_lock:
            if self._fds:
                with contextlib.suppress(OSError):
                    os.write(self._fds[0], line)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m vel_gripper_driver.emulator",
        description="VELG regulator and tendon-lock emulator on a pseudo-terminal.",
    )
    parser.add_argument("--link", help="create this symlink to the pty (stable port path)")
    parser.add_argument("--faults", default="none", help="comma-separated faults to inject")
    old_names = {new: old for old, new in RENAMED_FIELDS.items()}
    for f in fields(MockConfig):
        options = [f"--{f.name.replace('_', '-')}"]
        if f.name in old_names:  # deprecated spelling, accepted for one release
            options.append(f"--{old_names[f.name].replace('_', '-')}")
        parser.add_argument(*options, dest=f.name, type=type(f.default), default=None)
    args = parser.parse_args(argv)
    for old in RENAMED_FIELDS:
        if any(a.split("=")[0] == f"--{old.replace('_', '-')}" for a in argv or sys.argv[1:]):
            print(f"emulator: --{old.replace('_', '-')} is deprecated", file=sys.stderr)
    overrides = {
        f.name: getattr(args, f.name)
        for f in fields(MockConfig)
        if getattr(args, f.name) is not None
    }
    try:
        faults = parse_faults(args.faults)
        emulator = Emulator(MockConfig(**overrides), link=args.link)
    except (ValueError, OSError) as exc:
        print(f"emulator: {exc}", file=sys.stderr)
        return 2
    emulator.device.set_faults(faults)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    with emulator:
        print(f"vel_gripper emulator listening on {emulator.port}", flush=True)
        stop.wait()
    print("vel_gripper emulator stopped", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
