"""The VELG line protocol: framing, checksums and value scaling (pure, no I/O).

A frame is one ASCII line::

    <start><seq> <body>*<crc>\\n

* ``start`` is ``>`` for a host request and ``<`` for a device reply;
* ``seq`` is two hex digits (``00``-``ff``) chosen by the host and echoed by the device, or
  ``--`` in a device reply to a frame it could not read;
* ``body`` is a command or reply: uppercase words and decimal integers separated by single
  spaces;
* ``crc`` is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) of every byte before the ``*``,
  as exactly four uppercase hex digits (``[0-9A-F]{4}``: no ``0x``, sign, ``_`` or lowercase,
  which Python's ``int(x, 16)`` would accept and a C parser does not);
* a line is at most ``MAX_LINE_BYTES`` bytes including the newline, and only printable
  ASCII (0x20-0x7E) is allowed before the newline.

Anything else (bad CRC, wrong start, non-ASCII, missing newline, too long) is rejected as a
whole and never executed. See the package README for the command set.
"""

from __future__ import annotations

import binascii
import re
from dataclasses import dataclass
from typing import NamedTuple

MAX_LINE_BYTES = 64
ADC_COUNTS = 4095  # 12-bit setpoint and monitor, as on an SMC ITV-type regulator
FULL_SCALE_KPA = 500.0  # regulator span that 4095 counts maps to
NAN_TOKEN = "NAN"  # the device's GETP value when its ADC conversion is invalid
REQUEST = ">"
REPLY = "<"
NO_SEQ = "--"
FIRMWARE_ID = ("VELG", "1")  # PING reply: device family, protocol version
CRC_FIELD = re.compile(rb"[0-9A-F]{4}")
#: A decimal integer word; STAT's positions may be negative (a step counter before homing).
UNSIGNED_WORD = re.compile(r"[0-9]+")
SIGNED_WORD = re.compile(r"-?[0-9]+")
# The device's own constants (the firmware's, from firmware/gen_protocol_h.py; the mock's
# defaults): its hardware cap, steps per mm, travel and its host-silence watchdog.
DEVICE_MAX_PRESSURE_KPA = 130.0
DEVICE_STEPS_PER_MM = 80.0
DEVICE_TRAVEL_MM = 90.0
DEVICE_WATCHDOG_S = 1.0
#: GETP's resolution on the reference board: a 10-bit ADC on the regulator's 1-5 V monitor
#: reads 500 kPa over 819 LSB (0.61 kPa, 5 counts); tests' bands must be wider than this.
GETP_RESOLUTION_KPA = 0.62


class CommandSpec(NamedTuple):
    """How many integer arguments a command takes and how many words its OK reply carries."""

    args: int
    replies: int


# The command set: both the device (the emulator) and the host check against this table.
COMMANDS: dict[str, CommandSpec] = {
    "PING": CommandSpec(0, len(FIRMWARE_ID)),
    "CAP": CommandSpec(1, 1),
    "SETP": CommandSpec(1, 1),
    "GETP": CommandSpec(0, 1),
    "VENT": CommandSpec(0, 0),
    "HOME": CommandSpec(0, 0),
    "MOVE": CommandSpec(1, 1),
    "CLAMP": CommandSpec(1, 1),
    "STAT": CommandSpec(0, 4),
    "TEST": CommandSpec(0, 2),
}

# STAT flag bits. FLAG_CAPPED: a CAP was set since the device booted; a device that
# resets without re-enumerating (a brown-out) clears it, so the host can re-send CAP.
FLAG_HOMED, FLAG_MOVING, FLAG_ENGAGED, FLAG_STALLED, FLAG_CAPPED = 1, 2, 4, 8, 16
# TEST problem bits: regulator, then lock.
REG_LEAK, REG_VALVE, REG_SENSOR = 1, 2, 4
LOCK_STALL, LOCK_STEPS, LOCK_CLAMP = 1, 2, 4

# What each TEST bit means: the one table of self-test texts (mock, serial, emulator).
REG_PROBLEMS = {
    REG_LEAK: "pressure decay test failed: leak",
    REG_VALVE: "valve does not follow its command: stuck valve",
    REG_SENSOR: "pressure sensor gives no valid reading",
}
LOCK_PROBLEMS = {
    LOCK_STALL: "stepper stalls (stall detection)",
    LOCK_STEPS: "stepper loses steps (encoder mismatch)",
    LOCK_CLAMP: "clamp does not close (engage sensor)",
}


def problems(bits: int, table: dict[int, str]) -> tuple[str, ...]:
    """The texts of the TEST bits set in ``bits``, in table order."""
    return tuple(text for bit, text in table.items() if bits & bit)


class FrameError(ValueError):
    """A line that is not a valid frame; ``code`` is the protocol error name."""

    def __init__(self, code: str, detail: str) -> None:
        super().__init__(f"{code}: {detail}")
        self.code = code


@dataclass(frozen=True)
class Frame:
    start: str
    seq: str
    words: tuple[str, ...]


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: ``crc16(b"123456789") == 0x29B1``."""
    return binascii.crc_hqx(data, 0xFFFF)


def encode(start: str, seq: str, words: list[str] | tuple[str, ...]) -> bytes:
    """Build one frame; raises FrameError if it would exceed MAX_LINE_BYTES."""
    head = f"{start}{seq} {' '.join(words)}".encode("ascii")
    line = head + f"*{crc16(head):04X}\n".encode("ascii")
    if len(line) > MAX_LINE_BYTES:
        raise FrameError("LONG", f"frame of {len(line)} bytes exceeds {MAX_LINE_BYTES}")
    return line


def decode(line: bytes) -> Frame:
    """Parse and check one line (with its newline); raise FrameError on any defect."""
    if len(line) > MAX_LINE_BYTES:
        raise FrameError("LONG", f"line of {len(line)} bytes exceeds {MAX_LINE_BYTES}")
    if not line.endswith(b"\n"):
        raise FrameError("FRAME", "partial line (no newline)")
    body = line[:-1]
    if any(b < 0x20 or b > 0x7E for b in body):
        raise FrameError("FRAME", "non-printable byte in line")
    head, star, crc_text = body.rpartition(b"*")
    if not star or len(crc_text) != 4:
        raise FrameError("FRAME", "no '*XXXX' checksum")
    if not CRC_FIELD.fullmatch(crc_text):
        raise FrameError("FRAME", f"checksum {crc_text!r} is not 4 uppercase hex digits")
    crc = int(crc_text, 16)
    if crc != crc16(head):
        raise FrameError("CRC", f"checksum {crc:04X} != {crc16(head):04X}")
    text = head.decode("ascii")
    if len(text) < 4 or text[0] not in (REQUEST, REPLY) or text[3] != " ":
        raise FrameError("FRAME", f"bad header in {text!r}")
    seq = text[1:3]
    if seq != NO_SEQ and not all(c in "0123456789abcdef" for c in seq):
        raise FrameError("FRAME", f"bad sequence {seq!r}")
    words = tuple(text[4:].split(" "))
    if not words[0]:
        raise FrameError("FRAME", "empty body")
    return Frame(text[0], seq, words)


def kpa_to_counts(pressure_kpa: float) -> int:
    """Setpoint counts, rounded down so a converted cap is never exceeded."""
    return max(0, min(ADC_COUNTS, int(pressure_kpa / FULL_SCALE_KPA * ADC_COUNTS)))


def counts_to_kpa(counts: int) -> float:
    return counts * FULL_SCALE_KPA / ADC_COUNTS
