"""The VELG line protocol, pure: framing, checksums, scaling and the command table."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vel_gripper_driver import protocol as p


def test_crc_check_value_and_round_trip():
    assert p.crc16(b"123456789") == 0x29B1
    line = p.encode(p.REQUEST, "1f", ["SETP", "1064"])
    assert line == b">1f SETP 1064*" + f"{p.crc16(b'>1f SETP 1064'):04X}".encode() + b"\n"
    assert p.decode(line) == p.Frame(">", "1f", ("SETP", "1064"))


@pytest.mark.parametrize(
    ("line", "code"),
    [
        (b">01 GETP*0000\n", "CRC"),
        (p.encode(">", "01", ["GETP"])[:-1], "FRAME"),  # partial: no newline
        (b">01 " + b"A" * 70 + b"\n", "LONG"),
        (b">01 G\xe9TP*1234\n", "FRAME"),
        (b"GETP\n", "FRAME"),
    ],
)
def test_decode_rejects_bad_lines(line, code):
    with pytest.raises(p.FrameError) as info:
        p.decode(line)
    assert info.value.code == code


def test_encode_refuses_oversized_frames():
    with pytest.raises(p.FrameError, match="exceeds 64"):
        p.encode(">", "01", ["X" * 80])


@given(st.binary(max_size=100))
def test_decode_of_arbitrary_bytes_only_raises_frame_error(data):
    try:
        frame = p.decode(data)
    except p.FrameError:
        return
    assert p.encode(frame.start, frame.seq, frame.words) == data


def test_counts_never_exceed_the_converted_cap():
    for kpa in (0.0, 0.06, 64.99, 130.0, 499.9, 500.0):
        assert p.counts_to_kpa(p.kpa_to_counts(kpa)) <= kpa


def test_problem_texts_follow_the_bits_in_table_order():
    assert p.problems(p.REG_LEAK | p.REG_SENSOR, p.REG_PROBLEMS) == (
        "pressure decay test failed: leak",
        "pressure sensor gives no valid reading",
    )
    assert p.problems(0, p.LOCK_PROBLEMS) == ()
