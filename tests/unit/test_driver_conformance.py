"""One protocol: the same frames get byte-identical replies from the Python emulator and from
the firmware on the simulated board (issue 30). The corpus covers every error code, the
framing edge cases a C parser and Python's disagreed on, and each command in a state both
devices agree on (fresh from boot, at rest, no pressure)."""

from __future__ import annotations

import pytest
import serial
from devices import open_device
from harness import wait_until

from vel_gripper_driver import protocol as p
from vel_gripper_driver.mock import MockConfig, MockFault

#: Long enough for the simulated board's slowest reply on a loaded box (median 5-15 ms).
REPLY_TIMEOUT_S = 1.0
CONFIG = MockConfig(seed=1)


def frame(seq: str, *words: str) -> bytes:
    return p.encode(">", seq, list(words))


def with_crc(text: bytes, crc: bytes) -> bytes:
    return text + b"*" + crc + b"\n"


def _good(text: bytes) -> bytes:
    return with_crc(text, f"{p.crc16(text):04X}".encode())


def _lower_crc(text: bytes) -> bytes:
    return with_crc(text, f"{p.crc16(text):04x}".encode())


# In order: a device fresh from boot (cap 0), then after CAP. Every frame gets one reply.
CORPUS: list[tuple[str, bytes]] = [
    ("ping", frame("01", "PING")),
    ("stat at boot", frame("02", "STAT")),
    ("test at boot", frame("03", "TEST")),
    ("getp at rest", frame("04", "GETP")),
    ("setp before any cap: NOCAP", frame("05", "SETP", "5")),
    ("setp 0 before any cap", frame("06", "SETP", "0")),
    ("cap above the hardware cap", frame("07", "CAP", "1065")),
    ("cap, huge", frame("08", "CAP", "99999999999999999999")),
    ("cap 0", frame("09", "CAP", "0")),
    ("setp above a cap of 0", frame("0a", "SETP", "1")),
    ("cap", frame("0b", "CAP", "1064")),
    ("stat, capped", frame("0c", "STAT")),
    ("setp above the cap", frame("0d", "SETP", "1065")),
    ("setp, huge", frame("0e", "SETP", "4294967296")),
    ("setp, leading zeros", frame("0f", "SETP", "0000")),
    ("setp, negative", frame("10", "SETP", "-5")),
    ("setp, hex", frame("11", "SETP", "0x10")),
    ("setp, no argument", frame("12", "SETP")),
    ("setp, two arguments", frame("13", "SETP", "1", "2")),
    ("ping with an argument", frame("14", "PING", "1")),
    ("double space", _good(b">15 SETP  0")),
    ("trailing space", _good(b">16 PING ")),
    ("unknown command", frame("17", "FLY")),
    ("lowercase command", frame("18", "ping")),
    ("move before homing", frame("19", "MOVE", "100")),
    ("move, huge", frame("1a", "MOVE", "99999999999")),
    ("clamp 2", frame("1b", "CLAMP", "2")),
    ("clamp 0", frame("1c", "CLAMP", "0")),
    ("vent", frame("1d", "VENT")),
    ("bad crc", with_crc(b">1e GETP", b"0000")),
    ("lowercase crc", _lower_crc(b">1f STAT")),
    ("0x in the crc field", with_crc(b">20 GETP", b"0x12")),
    ("+ in the crc field", with_crc(b">21 GETP", b"+123")),
    ("_ in the crc field", with_crc(b">22 GETP", b"1_23")),
    ("short crc", with_crc(b">23 GETP", b"123")),
    ("no checksum", b">24 GETP\n"),
    ("non-printable byte", _good(b">25 GE\x01TP")),
    ("carriage return", _good(b">26 GETP\r")),
    ("a reply frame", p.encode("<", "27", ["PING"])),
    ("no sequence", p.encode(">", "--", ["PING"])),
    ("uppercase sequence", p.encode(">", "2A", ["PING"])),
    ("bad sequence", p.encode(">", "g0", ["PING"])),
    ("no space after the header", _good(b">29PING")),
    ("empty body", _good(b">2a ")),
    ("empty first word", _good(b">2b  PING")),
    ("a * in the body: the last one counts", _good(b">31 GE*TP")),
    ("two checksums", _good(b">32 PING*1234")),
    ("garbage bytes", b"\x00\xff\xfegarbage\n"),
    ("empty line", b"\n"),
    ("64 bytes: the longest line", _good(b">2c " + b"X" * 54)),
    ("65 bytes: too long", _good(b">2d " + b"X" * 55)),
    ("80 bytes of garbage", b">2e " + b"Z" * 80 + b"\n"),
    ("after a long line", frame("2f", "PING")),
    ("stat at the end", frame("30", "STAT")),
]
ERROR_CODES = {"CRC", "FRAME", "LONG", "CMD", "ARG", "RANGE", "STATE", "NOCAP"}


def replies(port: str, frames: list[bytes]) -> list[bytes]:
    with serial.Serial(port, 115200, timeout=REPLY_TIMEOUT_S) as link:
        out = []
        for body in frames:
            link.reset_input_buffer()
            link.write(body)
            out.append(link.read_until(b"\n", 2 * p.MAX_LINE_BYTES))
        return out


@pytest.fixture(scope="module")
def corpus_replies(tmp_path_factory):
    result = {}
    for kind in ("emulator", "firmware"):
        link = str(tmp_path_factory.mktemp(kind) / "velg")
        with open_device(kind, CONFIG, link) as device:
            result[kind] = replies(device.port, [body for _name, body in CORPUS])
    return result


def test_the_corpus_covers_every_error_code(corpus_replies):
    seen = {p.decode(r).words[1] for r in corpus_replies["emulator"] if b" ERR " in r}
    assert seen == ERROR_CODES  # SENSOR needs a fault: the next test


@pytest.mark.parametrize(("name", "index"), [(name, i) for i, (name, _b) in enumerate(CORPUS)])
def test_emulator_and_firmware_reply_identically(corpus_replies, name, index):
    emulator, firmware = corpus_replies["emulator"][index], corpus_replies["firmware"][index]
    assert emulator.endswith(b"\n"), (name, emulator)
    p.decode(emulator)  # a valid frame
    assert firmware == emulator, (name, CORPUS[index][1])


@pytest.mark.parametrize(
    ("fault", "reply"),
    [(MockFault.SENSOR_DROPOUT, ("ERR", "SENSOR")), (MockFault.SENSOR_NAN, ("OK", "NAN"))],
)
def test_sensor_faults_reply_identically(tmp_path, fault, reply):
    for kind in ("emulator", "firmware"):
        with open_device(kind, CONFIG, str(tmp_path / kind)) as device:
            device.inject(fault)
            # The firmware's ADC filter takes a few samples (4 ms) to see the fault.
            wait_until(
                lambda d=device: p.decode(replies(d.port, [frame("40", "GETP")])[0]).words == reply,
                what=f"{kind}: GETP gives {reply}",
            )
            # Self-test is inferred alike: the sensor bit, nothing else.
            test = p.decode(replies(device.port, [frame("41", "TEST")])[0]).words
            assert test == ("OK", str(p.REG_SENSOR), "0"), (kind, test)
