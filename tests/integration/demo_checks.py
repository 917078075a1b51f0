"""What a demo run must show, for the one test that runs it: the quick start's ``make demo``
in a fresh clone where the venv of ``make install`` exists, else the closed-loop test's own
``python -m vel_gripper_bringup.demo`` (the Docker image: no such venv). Both run the same
command on the same code; one run of about 25 s is enough."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from vel_gripper_bringup.demo import MAX_SAG_M

#: The venv's install stamps (the Makefile's STAMP and IFACE_STAMP).
STAMPS = (".installed", ".interfaces")
#: The demo's steps, as the README's sample table names them.
DEMO_STEPS = ("power grasp, full mode", "pinch, tip mode", "closed-loop grasp, full mode")


def venv_installed() -> bool:
    """The tests run in the venv that ``make install`` built (the quick start needs it)."""
    return all((Path(sys.prefix) / s).exists() for s in STAMPS)


def check_demo(out_dir: Path, stdout: str) -> None:
    """The demo's three steps printed and recorded in ``out_dir``: the power grasp and the
    closed loop held in full mode, the tip pinch in the hand, one sampler, the pictures."""
    printed = [line for line in stdout.splitlines() if line.endswith(("HELD", "DROPPED"))]
    results = json.loads((out_dir / "demo_results.json").read_text())
    rows = {r["step"]: r for r in results["rows"]}
    assert len(printed) == len(rows) == 3, stdout
    power, pinch, closed_loop = (rows[t] for t in DEMO_STEPS)
    nodes_log = (out_dir / "demo_nodes.log").read_text()[-3000:]
    assert power["held"] and closed_loop["held"], "\n".join([*printed, nodes_log])
    assert power["mode"] == closed_loop["mode"] == "full" and pinch["mode"] == "tip"
    # The tip pinch of the 4 mm plate chatters at the fingertips (a sim limit, see the sim
    # README), so its creep can cross the held threshold; it must still be in the hand,
    # pinched by bent tips.
    assert pinch["drop_mm"] is not None and pinch["drop_mm"] < MAX_SAG_M * 1e3, pinch
    assert min(pinch["left_deg"], pinch["right_deg"]) > 10.0, pinch
    assert power["pressure_kpa"] > closed_loop["pressure_kpa"] > 5.0
    # One sampler thread: at most one sample per period over the run.
    assert 0 < results["samples"] <= results["duration_s"] / results["sample_period_s"] + 1
    for name in ("demo_timeline.png", "demo_pose_1.png", "demo_pose_3.png"):
        assert (out_dir / name).stat().st_size > 10_000
