"""Integration: the driver node (a real process, through the launcher) on the VELG firmware
on the simulated board, over its serial backend: a pressure, a mode switch (home, move,
engage on the firmware's stepper), a fault injected on the plant reaching the status topic,
and recover once it is gone."""

from __future__ import annotations

from dataclasses import replace

import pytest
from devices import build_firmware
from harness import wait_until

from vel_gripper_bringup.client import GripperClient
from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig
from vel_gripper_driver.mock import MockFault
from vel_gripper_driver.simboard import SimBoard

pytestmark = [pytest.mark.integration, pytest.mark.timeout(120)]

#: The board's regulator lag is physical (tau 0.15 s) and its stepper moves at 60 mm/s.
SETTLE_S = 10.0
SWITCH_S = 15.0
FAULT_S = 10.0
#: The firmware reads 0.61 kPa a step; the controller's tracking band is at least 5 kPa.
BAND_KPA = 2.0


@pytest.fixture(scope="module")
def on_board(tmp_path_factory):
    build_firmware()
    link = str(tmp_path_factory.mktemp("board") / "velg")
    with SimBoard(link) as board:
        overrides = ["driver.backend=serial", f"driver.serial_port={board.port}"]
        config = LaunchConfig.load(DEFAULT_CONFIG, overrides)
        nodes = tuple(replace(n, enabled=n.name == "driver") for n in config.nodes)
        config = replace(config, nodes=nodes, namespace="/board_gripper")
        with Launch(config) as launch, GripperClient(config.namespace) as client:
            yield board, launch, client


def test_the_driver_on_the_firmware_holds_a_pressure_and_switches_modes(on_board):
    board, launch, client = on_board
    assert client.set_pressure_kpa(60.0).success
    client.wait_for(
        lambda s: s.pressure_kpa is not None and abs(s.pressure_kpa - 60.0) < BAND_KPA,
        SETTLE_S,
        "60 kPa measured by the firmware",
    )
    assert abs(board.true_pressure_kpa() - 60.0) < BAND_KPA
    assert client.set_pressure_kpa(0.0).success  # a mode switch needs the chamber empty
    client.wait_for(lambda s: (s.pressure_kpa or 99.0) < 2.0, SETTLE_S, "vented")
    reply = client.set_tip_mode(True, timeout_s=SWITCH_S)
    assert reply.success, reply.message
    status = client.wait_for(
        lambda s: s.status is not None and s.status.mode == "tip", SWITCH_S, "tip mode"
    ).status
    assert status.tendon_homed and status.tendon_engaged, status
    assert board.state()["clamp_out"] == 1  # the firmware closed the clamp
    assert client.set_tip_mode(False, timeout_s=SWITCH_S).success
    assert launch.dead() == []


def test_a_fault_on_the_plant_is_latched_and_recovered(on_board):
    board, launch, client = on_board
    board.inject(MockFault.SENSOR_DROPOUT)
    client.wait_for(
        lambda s: s.status is not None and "pressure_sensor" in s.status.faults,
        FAULT_S,
        "pressure_sensor latched",
    )
    refused = client.trigger("recover")
    assert not refused.success and "pressure sensor" in refused.message, refused.message
    board.clear()
    # recover checks the sensor's readings, and the first valid one after the clear takes
    # an ADC cycle and a poll (under load, more than the first call's wait): ask until one
    # has come, within FAULT_S.
    replies = []
    wait_until(
        lambda: replies.append(client.trigger("recover")) or replies[-1].success,
        FAULT_S,
        "recover to succeed once the sensor reads again",
    )
    client.wait_for(lambda s: s.status is not None and not s.status.faults, FAULT_S, "no fault")
    assert launch.dead() == []
