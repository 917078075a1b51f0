"""Serial backend: the VELG line protocol over pyserial, with retries and reconnect.

:class:`SerialLink` is the transport and the protocol client: one request at a time, each
waiting at most ``reply_timeout_s`` for a valid reply with its sequence number, repeated up
to ``retries`` more times. Every command is idempotent (absolute setpoints and positions),
so a retry after a lost reply is safe. Lines that fail framing, checksum, length or
sequence checks are counted and dropped, never acted on. A vanished port is closed and
reopened (at most every ``reconnect_interval_s``); after a reconnect the pressure cap is
sent again before anything else, because the device may have rebooted. A device that
resets without re-enumerating (a brown-out) clears STAT's ``FLAG_CAPPED``: the lock poll
sees it, re-sends CAP and raises :class:`~.hal.DeviceResetError` (a CommError), so the core
restores its lock and setpoint (:mod:`.reset`) or latches ``comm_loss``.

A device that stops answering is not waited out on every request: after one
request has used up its attempts, the link is *unanswered* and each later request fails at
once, except one probe (a single attempt) every ``probe_interval_s`` and ``VENT``, which is
still written (without waiting for a reply: the safe command reaches a device that still
executes but cannot answer). The first valid reply ends it. Before, each worker step with a
hung device cost about 1.2 s of serial timeouts, and a ``vent`` waited behind them.

Writes have a deadline too (``reply_timeout_s``): a device that stops reading its line
fills the port's buffer, and pyserial's ``write`` (no write timeout) then either waits
forever in ``select`` or, when the buffer is exactly full, retries ``EAGAIN`` in a loop at
100 % of a core, with the link's lock held. :func:`write_all` waits in
``select`` for room and gives up with a CommError at the deadline.

Opening the port resets an Uno-type board (DTR), and its bootloader waits about 1 s before
the firmware runs: the first ``PING`` is repeated for up to ``boot_wait_s``. A device that
reset in place (a brown-out) refuses ``SETP`` with ``ERR NOCAP`` (no cap since boot): the
setpoint was not taken, so CAP is re-sent and the call fails with DeviceResetError saying so.
A ``MOVE`` refused (``ERR STATE``: not homed) is checked against ``STAT`` too: a reset
that lost the homing is a DeviceResetError, not a refusal of the move.
"""

from __future__ import annotations

import contextlib
import math
import os
import select
import threading
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass

import serial

from vel_gripper_common.text import excerpt
from vel_gripper_driver import protocol as p
from vel_gripper_driver.hal import (
    Backend,
    CommError,
    DeviceResetError,
    HalError,
    LimitError,
    LockStatus,
    PressureRegulator,
    SelfTest,
    SensorError,
    TendonLock,
    check_target_kpa,
)

MAX_RETRIES = 10  # bounded: a call never blocks longer than (1 + 10) reply timeouts
#: While the device does not answer: at most one probe (one attempt) this often.
PROBE_INTERVAL_S = 0.25
#: Written even while the device does not answer (without waiting for the reply).
UNCONFIRMED_COMMANDS = frozenset({"VENT"})
#: Words of STAT's reply that may be negative (step counter and encoder before homing).
SIGNED_REPLY_WORDS = {"STAT": 2}
#: How long the host tries PING after opening the port: an Uno resets on open (DTR) and
#: Optiboot waits about 1 s for an upload before the firmware starts.
BOOT_WAIT_S = 2.0


class DeviceError(HalError):
    """The device answered ``ERR <code>``."""

    def __init__(self, command: str, code: str) -> None:
        super().__init__(f"device answered ERR {code} to {command}")
        self.code = code


@dataclass(frozen=True)
class SerialConfig:
    """Port settings and the host's knowledge of the mechanism."""

    port: str = "/dev/ttyACM0"
    baudrate: int = 115200
    reply_timeout_s: float = 0.1
    retries: int = 2
    reconnect_interval_s: float = 0.5
    probe_interval_s: float = PROBE_INTERVAL_S
    boot_wait_s: float = BOOT_WAIT_S
    max_pressure_kpa: float = 130.0
    steps_per_mm: float = 80.0
    travel_per_fold_mm: float = 6.0

    def __post_init__(self) -> None:
        for name in ("reply_timeout_s", "steps_per_mm", "travel_per_fold_mm", "max_pressure_kpa"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"serial {name} must be finite and > 0, got {value!r}")
        for name in ("reconnect_interval_s", "probe_interval_s", "boot_wait_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"serial {name} must be >= 0, got {value!r}")
        if self.baudrate <= 0 or not 0 <= self.retries <= MAX_RETRIES:
            raise ValueError(
                f"serial baudrate {self.baudrate!r} must be > 0 and retries {self.retries!r} "
                f"in [0, {MAX_RETRIES}]"
            )


def write_all(link: serial.Serial, data: bytes, timeout_s: float) -> None:
    """Write ``data`` to ``link`` (its fd is non-blocking) within ``timeout_s``; CommError
    if the device does not take it (its input is full). Waits in select, never spins."""
    deadline = time.monotonic() + timeout_s
    fd = link.fileno()
    while data:
        try:
            data = data[os.write(fd, data) :]
            continue
        except BlockingIOError:
            pass
        remaining = deadline - time.monotonic()
        if remaining <= 0 or not select.select([], [fd], [], remaining)[1]:
            raise CommError(
                f"serial port {link.port}: the device does not take bytes (its input is "
                f"full) for {timeout_s} s; {len(data)} bytes not written"
            )


def lock_holder(port: str) -> str | None:
    """Who holds the ``flock`` on ``port`` ("pid N (its command line)"), from /proc/locks;
    None if nobody (or it cannot be told)."""
    try:
        st = os.stat(port)
        with open("/proc/locks", encoding="ascii") as locks:
            lines = locks.read().splitlines()
    except OSError:
        return None
    inode = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    for line in lines:
        # "1: FLOCK  ADVISORY  WRITE 1234 00:18:3 0 EOF"; a waiter has "->" after the id.
        fields = line.split()
        if len(fields) >= 6 and fields[1] == "FLOCK" and fields[5] == inode:
            pid = fields[4]
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as f:
                    command = f.read().replace(b"\0", b" ").decode(errors="replace").strip()
            except OSError:
                command = "?"
            return f"pid {pid} ({excerpt(command)})"
    return None


class SerialLink:
    """Request/reply client for one VELG device (thread-safe)."""

    def __init__(self, config: SerialConfig) -> None:
        self.config = config
        self.cap_counts = p.kpa_to_counts(config.max_pressure_kpa)
        self.stats: Counter[str] = Counter()  # rejected lines, retries, reconnects
        self._serial: serial.Serial | None = None
        self._seq = 0
        self._last_open_attempt = -math.inf
        self._unanswered_since: float | None = None  # monotonic; None while it answers
        self._last_probe = -math.inf
        self._lock = threading.Lock()

    def open(self) -> None:
        """Open the port and handshake (PING, CAP); raise CommError with the reason."""
        with self._lock:
            self._connect()

    def close(self) -> None:
        with self._lock:
            self._drop()

    def handshake(self) -> None:
        """Send CAP again (after a device reset); CommError with the reason."""
        with self._lock:
            self._transact(["CAP", str(self.cap_counts)])

    @property
    def unanswered_s(self) -> float | None:
        """For how long the device has not answered (None while it answers)."""
        since = self._unanswered_since
        return None if since is None else time.monotonic() - since

    def request(self, *words: str) -> list[str]:
        """Send one command; return the words after ``OK``. While the device does not
        answer, fail at once unless a probe is due (see the module docstring)."""
        with self._lock:
            if self._serial is None:
                self._reconnect()
            if self._unanswered_since is None:
                return self._answered(list(words), 1 + self.config.retries)
            now = time.monotonic()
            if now - self._last_probe >= self.config.probe_interval_s:
                self._last_probe = now
                self.stats["probes"] += 1
                return self._answered(list(words), 1)
            return self._fail_fast(list(words), now)

    def _answered(self, words: list[str], attempts: int) -> list[str]:
        try:
            reply = self._transact(words, attempts)
        except DeviceError:
            self._unanswered_since = None  # it answered, with a refusal
            raise
        except CommError:
            if self._unanswered_since is None:  # this request was the first probe
                self._unanswered_since = self._last_probe = time.monotonic()
            raise
        self._unanswered_since = None
        return reply

    def _fail_fast(self, words: list[str], now: float) -> list[str]:
        since = self._unanswered_since or now
        wait = self._last_probe + self.config.probe_interval_s - now
        self.stats["failed_fast"] += 1
        written = ""
        if words[0] in UNCONFIRMED_COMMANDS and self._serial is not None:
            self._seq = (self._seq + 1) % 256
            request = p.encode(p.REQUEST, f"{self._seq:02x}", words)
            with contextlib.suppress(HalError, serial.SerialException, OSError):
                write_all(self._serial, request, self.config.reply_timeout_s)
                written = f"; {words[0]} written without waiting for its reply"
        raise CommError(
            f"the device on {self.config.port} has not answered for {now - since:.2f} s "
            f"(next probe in {max(0.0, wait):.2f} s){written}"
        )

    # -- internals (called with the lock held) ---------------------------------------
    def _reconnect(self) -> None:
        wait = self._last_open_attempt + self.config.reconnect_interval_s - time.monotonic()
        if wait > 0:
            raise CommError(
                f"serial port {self.config.port} is disconnected; next reconnect in {wait:.2f} s"
            )
        self._connect()
        self.stats["reconnects"] += 1

    def _connect(self) -> None:
        self._last_open_attempt = time.monotonic()
        try:
            # exclusive: flock(LOCK_EX | LOCK_NB) before a byte is written: a second driver
            # on the port vented and re-homed the device under the first.
            self._serial = serial.Serial(
                self.config.port,
                self.config.baudrate,
                timeout=self.config.reply_timeout_s,
                exclusive=True,
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            self._serial = None
            holder = lock_holder(self.config.port)
            if holder is not None:
                raise CommError(
                    f"serial port {self.config.port} is in use by {holder}: one driver per "
                    "device; stop that one first"
                ) from None
            raise CommError(f"cannot open serial port {self.config.port}: {exc}") from None
        reply = self._ping_until_booted()
        if tuple(reply[:1]) != p.FIRMWARE_ID[:1]:
            self._drop()
            raise CommError(f"{self.config.port}: not a VELG device (PING answered {reply})")
        self._transact(["CAP", str(self.cap_counts)])

    def _ping_until_booted(self) -> list[str]:
        """PING until the firmware answers: at least ``1 + retries`` attempts, and for up
        to ``boot_wait_s`` (a board that resets on open sits in its bootloader meanwhile)."""
        deadline = time.monotonic() + self.config.boot_wait_s
        attempts = 0
        while True:
            try:
                return self._transact(["PING"], 1)
            except CommError as exc:
                attempts += 1
                if self._serial is None:
                    raise  # the port itself went away
                if attempts > self.config.retries and time.monotonic() >= deadline:
                    raise CommError(
                        f"no VELG device answered PING on {self.config.port} within "
                        f"{self.config.boot_wait_s} s ({attempts} attempts): {exc}"
                    ) from None

    def _drop(self) -> None:
        if self._serial is not None:
            # Closing a vanished port is best effort: it is already gone.
            with contextlib.suppress(serial.SerialException, OSError):
                self._serial.close()
            self._serial = None

    def _transact(self, words: list[str], attempts: int | None = None) -> list[str]:
        command = " ".join(words)
        attempts = 1 + self.config.retries if attempts is None else attempts
        last = "no reply"
        for attempt in range(attempts):
            if attempt:
                self.stats["retries"] += 1
            self._seq = (self._seq + 1) % 256
            seq = f"{self._seq:02x}"
            reply, last = self._attempt(p.encode(p.REQUEST, seq, words), seq)
            if reply is not None:
                if reply[0] == "ERR":
                    code = reply[1] if len(reply) > 1 else "?"
                    if code in ("CRC", "FRAME", "LONG"):
                        last = f"device rejected the request frame ({code})"
                        continue
                    raise DeviceError(command, code)
                return reply[1:]
        raise CommError(
            f"no valid reply to {command!r} on {self.config.port} after {attempts} attempts "
            f"of {self.config.reply_timeout_s} s ({last})"
        )

    def _attempt(self, request: bytes, seq: str) -> tuple[list[str] | None, str]:
        """Write one request and read until a reply with ``seq`` or the timeout."""
        link = self._serial
        if link is None:
            raise CommError(f"serial port {self.config.port} is disconnected")
        deadline = time.monotonic() + self.config.reply_timeout_s
        last = "no reply"
        try:
            link.reset_input_buffer()
            write_all(link, request, self.config.reply_timeout_s)
            while (remaining := deadline - time.monotonic()) > 0:
                link.timeout = remaining
                line = link.read_until(b"\n", p.MAX_LINE_BYTES + 1)
                if not line:
                    break
                try:
                    frame = p.decode(line)
                except p.FrameError as exc:
                    self.stats[f"rejected_{exc.code.lower()}"] += 1
                    last = f"rejected reply: {exc}"
                    if exc.code == "LONG":
                        link.reset_input_buffer()
                    continue
                if frame.start != p.REPLY:
                    self.stats["rejected_frame"] += 1
                    continue
                if frame.seq == seq:
                    return list(frame.words), ""
                if frame.seq == p.NO_SEQ and frame.words[:1] == ("ERR",):
                    return list(frame.words), ""
                self.stats["rejected_stale"] += 1  # a late reply to an earlier attempt
        except (serial.SerialException, OSError) as exc:
            self._drop()
            raise CommError(f"serial port {self.config.port} lost: {exc}") from None
        return None, last


class SerialRegulator(PressureRegulator):
    def __init__(self, link: SerialLink) -> None:
        self._link = link
        self.max_pressure_kpa = link.config.max_pressure_kpa

    def set_target_kpa(self, target_kpa: float) -> None:
        value = check_target_kpa(target_kpa, self.max_pressure_kpa)
        counts = min(p.kpa_to_counts(value), self._link.cap_counts)
        try:
            _call(self._link, "SETP", str(counts))
        except DeviceError as exc:
            if exc.code != "NOCAP":
                raise
            _device_reset(self._link, "SETP refused with ERR NOCAP: no cap since boot")

    def read_pressure_kpa(self) -> float:
        try:
            (value,) = _call(self._link, "GETP")[:1]
        except DeviceError as exc:
            if exc.code == "SENSOR":
                raise SensorError(f"pressure sensor: {exc}") from None
            raise
        if value == p.NAN_TOKEN:
            return math.nan
        return p.counts_to_kpa(int(value))

    def vent(self) -> None:
        _call(self._link, "VENT")

    def self_test(self) -> SelfTest:
        return SelfTest(p.problems(_self_test_bits(self._link)[0], p.REG_PROBLEMS))


class SerialTendonLock(TendonLock):
    def __init__(self, link: SerialLink) -> None:
        self._link = link
        self.travel_per_fold_mm = link.config.travel_per_fold_mm
        self._spm = link.config.steps_per_mm

    def lock(self, locked_folds: int) -> None:
        steps = round(locked_folds * self.travel_per_fold_mm * self._spm)
        try:
            _call(self._link, "MOVE", str(steps))
        except LimitError:
            self.status()  # ERR STATE after a reset (not homed): DeviceResetError, not a refusal
            raise

    def engage(self) -> None:
        _call(self._link, "CLAMP", "1")

    def release(self) -> None:
        _call(self._link, "CLAMP", "0")

    def home(self) -> None:
        _call(self._link, "HOME")

    def status(self) -> LockStatus:
        pos, enc, target, flags = (int(w) for w in _call(self._link, "STAT")[:4])
        if not flags & p.FLAG_CAPPED:
            _device_reset(self._link, "STAT shows no CAP since boot")
        return LockStatus(
            homed=bool(flags & p.FLAG_HOMED),
            moving=bool(flags & p.FLAG_MOVING),
            engaged=bool(flags & p.FLAG_ENGAGED),
            stalled=bool(flags & p.FLAG_STALLED),
            position_mm=pos / self._spm,
            encoder_mm=enc / self._spm,
            target_mm=target / self._spm,
        )

    def self_test(self) -> SelfTest:
        return SelfTest(p.problems(_self_test_bits(self._link)[1], p.LOCK_PROBLEMS))


def _device_reset(link: SerialLink, evidence: str) -> None:
    """The device reset in place: re-send the cap, then fail the call with DeviceResetError:
    its setpoint, clamp and homing went with the reset, and the call was not applied."""
    link.handshake()
    link.stats["device_resets"] += 1
    raise DeviceResetError(
        f"{link.config.port}: the device reset ({evidence}): cap re-sent; its setpoint, "
        "clamp and homing were lost (nothing was applied)",
        evidence,
    )


def _self_test_bits(link: SerialLink) -> tuple[int, int]:
    """One TEST round trip: the (regulator, lock) problem bits."""
    reg, lock = _call(link, "TEST")[:2]
    return int(reg), int(lock)


def _call(link: SerialLink, *words: str) -> list[str]:
    """One request; device refusals become LimitError, malformed OK replies CommError."""
    try:
        reply = link.request(*words)
    except DeviceError as exc:
        if exc.code in ("RANGE", "STATE", "ARG"):
            raise LimitError(str(exc)) from None
        raise
    expected = p.COMMANDS[words[0]].replies
    signed = SIGNED_REPLY_WORDS.get(words[0], 0)
    if len(reply) < expected or not all(
        (p.SIGNED_WORD if i < signed else p.UNSIGNED_WORD).fullmatch(w) or w == p.NAN_TOKEN
        for i, w in enumerate(reply)
    ):
        raise CommError(f"malformed reply to {words[0]}: {reply}")
    return reply


class SerialBackend(Backend):
    """A VELG device on a serial port; opening fails with CommError if it does not answer."""

    name = "serial"

    def __init__(self, config: SerialConfig) -> None:
        self.link = SerialLink(config)
        self.link.open()
        self.regulator = SerialRegulator(self.link)
        self.tendon_lock = SerialTendonLock(self.link)

    def close(self) -> None:
        self.link.close()

    def hardware_id(self) -> str:
        return f"serial {self.link.config.port}"

    def self_test(self) -> SelfTest:
        """Both devices from one TEST round trip (the regulator and lock share the device)."""
        reg, lock = _self_test_bits(self.link)
        return SelfTest(p.problems(reg, p.REG_PROBLEMS) + p.problems(lock, p.LOCK_PROBLEMS))

    def link_stats(self) -> Mapping[str, int]:
        return dict(self.link.stats)
