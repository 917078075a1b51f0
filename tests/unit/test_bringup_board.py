"""``--board sim``: the launcher's and the demo's simulated controller board (the whole
stack runs on it in ``vel-gripper launch --board sim`` and ``demo --board sim``)."""

import argparse
from pathlib import Path

import pytest
from devices import build_firmware

from vel_gripper_bringup.launcher import LaunchError, board_for, board_overrides
from vel_gripper_driver.serial_backend import SerialBackend, SerialConfig


def test_no_board_adds_nothing_and_starts_nothing():
    with board_overrides("") as extra:
        assert extra == []


def test_the_board_runs_for_the_block_and_the_driver_goes_on_its_port():
    build_firmware()
    with board_overrides("sim") as extra:
        assert extra[0] == "driver.backend=serial"
        port = extra[1].removeprefix("driver.serial_port=")
        backend = SerialBackend(SerialConfig(port=port))
        try:
            assert backend.link.request("PING") == ["VELG", "1"]
        finally:
            backend.close()
    assert not Path(port).exists()  # the board and its link are gone


def test_one_board_is_one_gripper():
    args = argparse.Namespace(board="sim", gripper=["left_hand", "right_hand"], set=[])
    with pytest.raises(LaunchError, match="--board sim runs one gripper"), board_for(args):
        pass
    assert args.set == []
