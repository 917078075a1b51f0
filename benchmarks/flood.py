"""Setpoint flood: the driver's own pressure timer under a ~5 kHz ``pressure_setpoint`` flood.

Review D19: under a 5 kHz flood the driver's 50 Hz pressure topic showed header-stamp gaps
of up to 361 ms (rate down to 35 msg/s). This starts the driver as a real process (mock
backend), subscribes to its ``pressure`` topic, and alternates quiet phases with flood
phases; the flood comes from a separate process (this script with ``--flood``), half
valid setpoints and half invalid ones (NaN, negative, over the cap), as fast as one rclpy
publisher goes (about 5 kHz here). Per phase: the flood rate achieved, the pressure
messages received, the largest and 99th-percentile gap between consecutive header stamps
(the driver's own clock, so the receiver's delays do not count), and the driver's CPU.

Writes ``benchmarks/results/flood.json``; ``--quick`` runs one short phase of each kind
into ``out/bench-quick/``.
"""

# The ROS domain must be reserved before rclpy is imported, so imports follow a call:
# ruff: noqa: E402

from __future__ import annotations

import itertools
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from typing import Any

from _common import argument_parser, parse_args, ros_isolation, write_results

DOMAIN_ID = ros_isolation()

import rclpy
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure
from std_msgs.msg import Float64

from vel_gripper_common.spin import SpinThread

READY_TIMEOUT_S = 60.0
EXIT_TIMEOUT_S = 10.0
NOMINAL_HZ = 50.0  # the driver's publish_rate_hz default
#: Sizes of a run unless given: phases per kind and seconds per phase.
FULL = {"phases": 5, "phase_s": 5.0}
QUICK = {"phases": 1, "phase_s": 2.0}
INVALID = (math.nan, -5.0, 1e9, math.inf)
#: The review's flood rate; sent in bursts of FLOOD_BURST (a sleep is coarser than 0.2 ms).
FLOOD_HZ = 5000.0
FLOOD_BURST = 10
FIRST_MESSAGE_TIMEOUT_S = 20.0
#: The issue's goal for the status stream under a flood (the review's "trusted driver").
JITTER_GOAL_MS = 10.0


def flood(namespace: str, duration_s: float) -> int:
    """The flooder process: publish setpoints as fast as possible for ``duration_s``."""
    rclpy.init()
    node = rclpy.create_node(f"flood_{os.getpid()}")
    pub = node.create_publisher(Float64, f"{namespace}/pressure_setpoint", 10)
    deadline = time.monotonic() + READY_TIMEOUT_S
    while pub.get_subscription_count() == 0:  # discovery: the driver's subscription matched
        if time.monotonic() > deadline:
            raise RuntimeError("the driver's pressure_setpoint subscription never matched")
        time.sleep(0.01)
    print("flooding", flush=True)
    sent, t0 = 0, time.monotonic()
    while (now := time.monotonic()) - t0 < duration_s:
        ahead = t0 + sent / FLOOD_HZ - now
        if ahead > 0:
            time.sleep(ahead)  # pacing the flood
        for _ in range(FLOOD_BURST):
            value = INVALID[sent % 8 // 2] if sent % 2 else 20.0 + (sent % 200) * 0.1
            pub.publish(Float64(data=value))
            sent += 1
    elapsed = time.monotonic() - t0
    print(json.dumps({"sent": sent, "rate_hz": sent / elapsed}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _gaps_ms(stamps: list[float]) -> dict[str, float]:
    gaps = sorted(1e3 * (b - a) for a, b in itertools.pairwise(stamps))
    if not gaps:
        return {"max": math.nan, "p99": math.nan, "over_50ms": 0, "over_250ms": 0}
    return {
        "max": gaps[-1],
        "p99": gaps[min(len(gaps) - 1, int(0.99 * len(gaps)))],
        "over_50ms": sum(g > 50.0 for g in gaps),
        "over_250ms": sum(g > 250.0 for g in gaps),
    }


def run(phases: int, phase_s: float) -> dict[str, Any]:  # noqa: PLR0915
    namespace = f"/flood_{os.getpid()}"
    driver = subprocess.Popen(
        [sys.executable, "-m", "vel_gripper_driver", "--ros-args", "-r", f"__ns:={namespace}",
         "-p", "duplicate_check_s:=0.5", "-p", "setpoint_timeout_s:=0.0"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    assert driver.stdout is not None
    lines: list[str] = []
    ready = threading.Event()

    def read() -> None:
        assert driver.stdout is not None
        for line in driver.stdout:
            lines.append(line)
            if "ready:" in line:
                ready.set()

    threading.Thread(target=read, daemon=True).start()
    rclpy.init()
    node = rclpy.create_node("flood_bench")
    stamps: list[float] = []
    lock = threading.Lock()

    def on_pressure(msg: FluidPressure) -> None:
        with lock:
            stamps.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)

    node.create_subscription(
        FluidPressure, f"{namespace}/pressure", on_pressure, qos_profile_sensor_data
    )
    spin = SpinThread()
    spin.add(node)
    results: list[dict[str, Any]] = []
    try:
        if not ready.wait(READY_TIMEOUT_S):
            raise RuntimeError(f"driver not ready: {''.join(lines)[-2000:]}")
        deadline = time.monotonic() + FIRST_MESSAGE_TIMEOUT_S
        while not stamps:  # this subscriber matched and hears the driver
            if time.monotonic() > deadline:
                raise RuntimeError("no pressure message from the driver")
            time.sleep(0.01)
        for index in range(2 * phases):
            kind = "flood" if index % 2 else "quiet"
            flooder = None
            if kind == "flood":
                flooder = subprocess.Popen(
                    [sys.executable, __file__, "--flood", namespace, str(phase_s + 0.5)],
                    stdout=subprocess.PIPE, text=True,
                )  # fmt: skip
                assert flooder.stdout is not None
                if flooder.stdout.readline().strip() != "flooding":
                    raise RuntimeError("the flooder did not start")
            with lock:
                stamps.clear()
            cpu0, t0 = _cpu_s(driver.pid), time.monotonic()
            time.sleep(phase_s)  # the phase itself
            cpu1, t1 = _cpu_s(driver.pid), time.monotonic()
            with lock:
                window = list(stamps)
            phase: dict[str, Any] = {
                "kind": kind,
                "duration_s": t1 - t0,
                "pressure_msgs": len(window),
                "pressure_hz": len(window) / (t1 - t0),
                "stamp_gap_ms": _gaps_ms(window),
                "driver_cpu_share": (cpu1 - cpu0) / (t1 - t0),
            }
            if flooder is not None:
                out = flooder.communicate(timeout=phase_s + 30.0)[0]
                phase["flood"] = json.loads(out.strip().splitlines()[-1])
            results.append(phase)
            print(json.dumps(phase), flush=True)
    finally:
        spin.close()
        rclpy.try_shutdown()
        driver.send_signal(signal.SIGTERM)
        code = driver.wait(EXIT_TIMEOUT_S)
    floods = [p for p in results if p["kind"] == "flood"]
    worst = max(p["stamp_gap_ms"]["max"] for p in floods)
    return {
        "ros_domain_id": DOMAIN_ID,
        "phases": results,
        "driver_exit_code": code,
        "summary": {
            "flood_rate_hz": [round(p["flood"]["rate_hz"]) for p in floods],
            "driver_cpu_share_under_flood_max": max(p["driver_cpu_share"] for p in floods),
            "pressure_hz_under_flood_min": min(p["pressure_hz"] for p in floods),
            "stamp_gap_ms_under_flood_max": worst,
            "stamp_gap_ms_quiet_max": max(
                p["stamp_gap_ms"]["max"] for p in results if p["kind"] == "quiet"
            ),
            "phases_with_a_gap_over_250ms": sum(
                p["stamp_gap_ms"]["over_250ms"] > 0 for p in floods
            ),
            "nominal_hz": NOMINAL_HZ,
        },
        "goals": {
            "rate_ge_90pct_under_flood": all(p["pressure_hz"] >= 0.9 * NOMINAL_HZ for p in floods),
            "jitter_under_10ms": worst - 1e3 / NOMINAL_HZ <= JITTER_GOAL_MS,
        },
    }


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--flood"]:
        return flood(argv[1], float(argv[2]))
    parser = argument_parser(__doc__)
    parser.add_argument("--phases", type=int, help=f"flood phases ({FULL['phases']})")
    parser.add_argument("--phase-s", type=float, help=f"seconds per phase ({FULL['phase_s']})")
    args = parse_args(parser, argv)
    for key, value in (QUICK if args.quick else FULL).items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    result = run(args.phases, args.phase_s)
    write_results("flood", result, None, args.out, quick=args.quick)
    print(json.dumps({k: result[k] for k in ("summary", "goals")}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
