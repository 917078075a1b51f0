"""The two-mode demo (``make demo``): driver, sim and controller as processes, over ROS.

1. power grasp of a cylinder (the 435 g spray bottle) in full mode, by a
   ``pressure_kpa`` parameter set;
2. pinch of the 22 g plate in tip mode;
3. the closed-loop grasp of the 202 g wooden block through the controller's ``grasp``
   action: ramp until the fingers stall on it, then hold.

Objects, openings and pressures are the sim's documented grasp plans
(``scenes.GRASP_PLANS``). Each grasp is then tested as the sim's grasp
experiment does: the object's support is taken away, gravity acts for
``HOLD_S``, and the object is held if its mean speed over the second half is
below ``HELD_SPEED_M_S`` and it sank less than :data:`MAX_SAG_M` (still in the
hand). Contact lengths come from the sim's 1 Hz diagnostics, so they are shown,
not used to judge. The demo prints a results table and writes charts under
``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from contextlib import AbstractContextManager, nullcontext
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from vel_gripper_bringup.client import GripperClient, GripperState
from vel_gripper_bringup.grasp import GraspSettings, grasp
from vel_gripper_bringup.launcher import (
    BOARD_HELP,
    BOARDS,
    DEFAULT_CONFIG,
    Launch,
    LaunchConfig,
    board_overrides,
)
from vel_gripper_bringup.plots import caption_of, chart_pose, chart_timeline
from vel_gripper_bringup.recorder import SAMPLE_PERIOD_S, Recorder
from vel_gripper_common import names
from vel_gripper_common.modes import GripperMode
from vel_gripper_common.units import PA_PER_KPA
from vel_gripper_model import FingerModel
from vel_gripper_sim.scenes import GRASP_PLANS, HELD_SPEED_M_S, HOLD_S, plan_scene

#: An object that sank more than this has slipped out of the grasp.
MAX_SAG_M = 0.03
#: Longest wait for the fingers to settle after a pressure step.
SETTLE_TIMEOUT_S = 10.0
#: Settled: pressure within this of its target, and every fold slower than STILL_RAD_S.
SETTLED_KPA = 2.0
STILL_RAD_S = 0.05
MODE_TIMEOUT_S = 10.0
#: Below this the driver may move the tendon lock (its own limit is 3 kPa).
VENTED_KPA = 2.0
VENT_TIMEOUT_S = 10.0
#: Wall-clock bound on HOLD_S of sim time (the sim may run behind real time).
HOLD_WALL_TIMEOUT_S = 10.0 * HOLD_S + 10.0
#: Faster simulated hardware than the defaults, so the demo takes seconds, not minutes.
DEMO_OVERRIDES = [
    "driver.mock.speed_mm_per_s=200.0",
    "driver.mock.homing_speed_mm_per_s=200.0",
]


@dataclass(frozen=True)
class Step:
    title: str
    object_spec: str
    opening_m: float  # gap between the finger faces
    mode: GripperMode
    pressure_kpa: float | None  # None: the closed-loop grasp chooses it


def _step(title: str, obj: str, closed_loop: bool = False) -> Step:
    plan = next(p for p in GRASP_PLANS if p.obj == obj)
    _, opening = plan_scene(FingerModel(), plan)
    pressure = None if closed_loop else plan.pressure_pa / PA_PER_KPA
    return Step(title, obj, opening, plan.mode, pressure)


STEPS = (
    _step("power grasp, full mode", "spray_bottle_435g"),
    _step("pinch, tip mode", "plate_22g"),
    _step("closed-loop grasp, full mode", "block_202g", closed_loop=True),
)


@dataclass
class Row:
    step: str
    obj: str
    mode: str
    pressure_kpa: float
    left_deg: float
    right_deg: float
    contact_mm: float | None
    drop_mm: float | None
    speed_mm_s: float | None
    held: bool
    note: str = ""


def vented(state: GripperState) -> bool:
    """A reading exists and is below VENTED_KPA: no reading yet is not 'vented'."""
    return state.pressure_kpa is not None and state.pressure_kpa < VENTED_KPA


def _settle(client: GripperClient, target_kpa: float) -> GripperState:
    """Wait until the pressure is on target and every fold has stopped moving."""

    def settled(s: GripperState) -> bool:
        on_target = s.pressure_kpa is not None and abs(s.pressure_kpa - target_kpa) < SETTLED_KPA
        still = bool(s.joint_velocities_rad_s) and max(map(abs, s.joint_velocities_rad_s)) < (
            STILL_RAD_S
        )
        return on_target and still

    return client.wait_for(settled, SETTLE_TIMEOUT_S, f"settling at {target_kpa:.0f} kPa")


def _hold(
    rec: Recorder, released_s: float
) -> tuple[tuple[float, float] | None, tuple[float, float] | None]:
    """Object positions at half and the end of HOLD_S of sim time after ``released_s``."""
    mid = rec.pose_at(released_s + HOLD_S / 2.0, HOLD_WALL_TIMEOUT_S)
    return mid, rec.pose_at(released_s + HOLD_S, HOLD_WALL_TIMEOUT_S)


def _contact(state: GripperState, finger: str) -> float | None:
    """A finger's contact length in m, from the sim's diagnostics."""
    value = state.diagnostic_value(f"{finger}_contact_length_m")
    return None if value is None else float(value)


def _contact_mm(state: GripperState) -> float | None:
    lengths = [_contact(state, f) for f in ("left", "right")]
    return None if None in lengths else 1e3 * sum(x for x in lengths if x is not None)


def run_step(client: GripperClient, rec: Recorder, step: Step) -> Row:
    c = client
    rec.mark(step.title)
    c.trigger(names.VENT_SERVICE)
    c.wait_for(
        vented,
        VENT_TIMEOUT_S,
        f"pressure below {VENTED_KPA:g} kPa",
    )
    reply = c.set_parameters("sim", {"object": step.object_spec, "opening_m": step.opening_m})
    if not reply.success:
        raise RuntimeError(f"sim refused object {step.object_spec!r}: {reply.message}")
    c.trigger(names.RESET_SERVICE)
    note = ""
    if step.pressure_kpa is None:
        result = grasp(c, GraspSettings(mode=step.mode))
        note = result.reason
        if not result.success:
            return _row(step, c.snapshot(), None, None, False, f"grasp failed: {result.reason}")
        assert result.hold_pressure_kpa is not None  # set by every successful grasp
        _settle(c, result.hold_pressure_kpa)
    else:
        reply = c.set_tip_mode(step.mode == GripperMode.TIP, timeout_s=MODE_TIMEOUT_S)
        if not reply.success:
            raise RuntimeError(f"mode {step.mode} refused: {reply.message}")
        c.wait_for(lambda s: s.mode == step.mode, MODE_TIMEOUT_S, f"mode {step.mode}")
        reply = c.set_pressure_kpa(step.pressure_kpa)
        if not reply.success:
            raise RuntimeError(f"pressure refused: {reply.message}")
        _settle(c, step.pressure_kpa)
    before, released_s = rec.pose, rec.pose_stamp_s
    rec.mark("support removed")
    c.trigger(names.RELEASE_OBJECT_SERVICE)
    mid, after = (None, None) if released_s is None else _hold(rec, released_s)
    state = c.snapshot()
    if before is None or mid is None or after is None:
        return _row(step, state, None, None, False, f"no object_pose over {HOLD_S:g} s sim time")
    drop = math.dist(before, after)
    speed = math.dist(mid, after) / (HOLD_S / 2.0)
    return _row(step, state, drop, speed, speed < HELD_SPEED_M_S and drop < MAX_SAG_M, note)


def _row(
    step: Step,
    state: GripperState,
    drop: float | None,
    speed: float | None,
    held: bool,
    note: str,
) -> Row:
    return Row(
        step.title,
        step.object_spec,
        step.mode,
        math.nan if state.pressure_kpa is None else state.pressure_kpa,
        math.degrees(_or_nan(state.finger_angle_rad("left"))),
        math.degrees(_or_nan(state.finger_angle_rad("right"))),
        _contact_mm(state),
        None if drop is None else drop * 1e3,
        None if speed is None else speed * 1e3,
        held,
        note,
    )


def _or_nan(value: float | None) -> float:
    """A missing reading shows as nan, never as a plausible 0."""
    return math.nan if value is None else value


def table(rows: list[Row]) -> str:
    head = (
        f"{'step':<30} {'object':<18} {'mode':<5} {'P [kPa]':>7} {'tip L/R [deg]':>14} "
        f"{'contact [mm]':>12} {'sag [mm]':>8} {'creep [mm/s]':>12}  result"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        contact = "-" if r.contact_mm is None else f"{r.contact_mm:.1f}"
        drop = "-" if r.drop_mm is None else f"{r.drop_mm:.1f}"
        creep = "-" if r.speed_mm_s is None else f"{r.speed_mm_s:.2f}"
        lines.append(
            f"{r.step:<30} {r.obj:<18} {r.mode:<5} {r.pressure_kpa:7.1f} "
            f"{r.left_deg:6.1f}/{r.right_deg:<7.1f} {contact:>12} {drop:>8} {creep:>12}  "
            f"{'HELD' if r.held else 'DROPPED'}"
        )
    return "\n".join(lines)


def write_results(rows: list[Row], rec: Recorder, path: Path) -> None:
    """The table and the sampler's figures as JSON, for tests and scripts."""
    duration_s = time.monotonic() - rec.t0
    doc = {
        "rows": [asdict(r) for r in rows],
        "samples": len(rec.samples),
        "duration_s": duration_s,
        "sample_period_s": SAMPLE_PERIOD_S,
    }
    path.write_text(json.dumps(doc, indent=2, allow_nan=True))


def _bag(client: GripperClient, path: Path | None) -> AbstractContextManager[Any]:
    """A bag recorder on the client's node, or nothing."""
    if path is None:
        return nullcontext()
    from vel_gripper_bringup.bag import BagRecorder  # noqa: PLC0415 - rosbags only for --bag

    return BagRecorder(client.node, client.namespace, path, paused=client.paused)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out"))
    parser.add_argument("--config", type=Path, default=DEFAULT_CONFIG)
    parser.add_argument(
        "--bag", type=Path, default=None, help="also record the streams to this bag folder (new)"
    )
    parser.add_argument("--board", choices=BOARDS, default="", help=BOARD_HELP)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    with board_overrides(args.board) as on_board:  # --board sim: the driver on the firmware
        return _run(args, LaunchConfig.load(args.config, DEMO_OVERRIDES + on_board))


def _run(args: argparse.Namespace, config: LaunchConfig) -> int:
    print(f"[1/{len(STEPS) + 2}] launching driver, sim and controller ...", flush=True)
    t0 = time.monotonic()
    log_path = args.out / "demo_nodes.log"
    with (
        log_path.open("w") as log,
        Launch(config, out=log) as launch,
        GripperClient(config.namespace) as client,
        _bag(client, args.bag) as bag,
    ):
        print(f"      ready in {time.monotonic() - t0:.1f} s (node output: {log_path})", flush=True)
        rec = Recorder(client)
        rows = []
        for i, step in enumerate(STEPS, start=2):
            print(f"[{i}/{len(STEPS) + 2}] {step.title}: {step.object_spec} ...", flush=True)
            rows.append(run_step(client, rec, step))
            chart_pose(
                rec.markers,
                f"{step.title}: {step.object_spec}",
                caption_of(client.snapshot()),
                args.out / f"demo_pose_{i - 1}.png",
            )
            r = rows[-1]
            print(
                f"      {'held' if r.held else 'DROPPED'} at {r.pressure_kpa:.1f} kPa"
                + (f" ({r.note})" if r.note else ""),
                flush=True,
            )
        client.trigger(names.VENT_SERVICE)
        rec.stop()
        died = launch.dead()
    if bag is not None:
        print(f"      {bag.summary()}", flush=True)
    write_results(rows, rec, args.out / "demo_results.json")
    print(f"[{len(STEPS) + 2}/{len(STEPS) + 2}] results\n")
    print(table(rows))
    chart_timeline(
        rec.samples,
        rec.events,
        "vel_gripper demo (sim backend, measured)",
        args.out / "demo_timeline.png",
    )
    print(f"\ncharts: {args.out}/demo_timeline.png, {args.out}/demo_pose_*.png")
    if died:
        print(f"nodes died during the demo: {died}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
