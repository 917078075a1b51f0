"""``--board sim``: the whole stack on the simulated controller board.

The VELG firmware (``firmware/``) runs on a simulated ATmega328P (simavr) for the whole
launch, its UART on a pty, and the driver uses its serial backend on that pty: the same
bytes, timing and refusals as a real board, faults on the plant
(:mod:`vel_gripper_driver.simboard`). One board, one port: one gripper.
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from vel_gripper_bringup.launcher.config import LaunchError

BOARDS = ("sim",)
BOARD_HELP = (
    "sim: run the VELG firmware on a simulated ATmega328P board (simavr, firmware/) and "
    "the driver's serial backend on its pty"
)


def add_board_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--board", choices=BOARDS, default="", help=BOARD_HELP)


@contextmanager
def board_overrides(board: str) -> Iterator[list[str]]:
    """The parameter overrides that put the driver on ``board`` ("": none, nothing runs),
    with the board running until the block ends; LaunchError if it cannot start."""
    if not board:
        yield []
        return
    # Imported only here: the driver's simboard needs nothing else of the launcher.
    from vel_gripper_driver.simboard import SimBoard, SimBoardError  # noqa: PLC0415

    with tempfile.TemporaryDirectory(prefix="vel_gripper_board_") as tmp:
        try:
            sim = SimBoard(str(Path(tmp) / "velg"))
        except SimBoardError as exc:
            raise LaunchError(f"board {board}: {exc}") from None
        with sim:
            print(f"[board] VELG firmware on a simulated board, serial port {sim.port}", flush=True)
            yield ["driver.backend=serial", f"driver.serial_port={sim.port}"]


@contextmanager
def board_for(args: argparse.Namespace) -> Iterator[None]:
    """For ``vel-gripper launch``: start ``args.board`` and add its overrides to ``args.set``."""
    board = getattr(args, "board", "")
    if board and args.gripper:
        raise LaunchError("--board sim runs one gripper (one board, one port): drop --gripper")
    with board_overrides(board) as extra:
        args.set = [*args.set, *extra]
        yield
