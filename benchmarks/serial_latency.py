"""Serial round trips: the Python emulator, the firmware on the simulated board, and the
wire-time floor at 115200 baud, for PING, GETP, STAT and SETP.

Both devices run as processes of their own (``python -m vel_gripper_driver.emulator`` and
``firmware/build/velg-sim``), on a pty each, and are driven through the project's
``SerialLink.request`` call by call in turn, so both see the same load. The floor is the
bytes of the request and of the reply at 10 bits a byte (8N1): what a real board at 115200
baud cannot beat; a pty has no baud rate, so the emulator can. Also recorded: the
simulated board's worst lag behind the wall clock, and the CPU both devices used.

Writes ``benchmarks/results/serial_latency.json`` and ``serial_latency.png``.
Run: ``.venv/bin/python benchmarks/serial_latency.py [--samples N] [--quick] [--out DIR]``.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from _common import argument_parser, latency_ms, parse_args, write_results

from vel_gripper_driver import protocol as p
from vel_gripper_driver.serial_backend import SerialConfig, SerialLink
from vel_gripper_driver.simboard import SimBoard

SAMPLES = 300
QUICK_SAMPLES = 5
BAUD = 115200
BITS_PER_BYTE = 10  # 8N1: start, 8 data, stop
#: The emulator process prints its port once it listens.
EMULATOR_READY_TIMEOUT_S = 20.0
#: Generous: the board answers in milliseconds; a loaded box must not turn into a failure.
REPLY_TIMEOUT_S = 0.5
COMMANDS = (("PING",), ("GETP",), ("STAT",), ("SETP", "490"))


def start_emulator(link: str) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "vel_gripper_driver.emulator", "--link", link],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    deadline = time.monotonic() + EMULATOR_READY_TIMEOUT_S
    assert proc.stdout is not None
    while (remaining := deadline - time.monotonic()) > 0:
        if not select.select([proc.stdout], [], [], remaining)[0]:
            break
        line = proc.stdout.readline()  # a whole line follows: it prints with flush
        if "listening on" in line:
            return proc
        if not line:
            break
    proc.kill()
    raise RuntimeError(f"the emulator did not start within {EMULATOR_READY_TIMEOUT_S} s")


def cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def wire_floor_ms(words: tuple[str, ...], reply: list[str]) -> float:
    """Request plus reply at BAUD, 8N1 (the seq and CRC fields are fixed width)."""
    request = p.encode(p.REQUEST, "01", list(words))
    answer = p.encode(p.REPLY, "01", ["OK", *reply])
    return (len(request) + len(answer)) * BITS_PER_BYTE / BAUD * 1e3


def measure(links: dict[str, SerialLink], samples: int) -> dict[str, Any]:
    """Each command ``samples`` times on each device, interleaved call by call."""
    times: dict[str, dict[str, list[float]]] = {d: {} for d in links}
    floors: dict[str, float] = {}
    for words in COMMANDS:
        name = words[0]
        for _ in range(samples):
            for device, link in links.items():
                t0 = time.perf_counter()
                reply = link.request(*words)
                times[device].setdefault(name, []).append(time.perf_counter() - t0)
                floors[name] = wire_floor_ms(words, reply)
    return {
        "devices": {d: {n: latency_ms(s) for n, s in cmds.items()} for d, cmds in times.items()},
        "wire_floor_ms": floors,
    }


def plot(report: dict[str, Any]) -> Any:
    import matplotlib.pyplot as plt  # noqa: PLC0415

    names = [w[0] for w in COMMANDS]
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    width = 0.27
    series = [
        ("emulator (Python, pty)", report["devices"]["emulator"], "tab:blue"),
        ("firmware on the simulated board", report["devices"]["firmware"], "tab:orange"),
    ]
    for i, (label, cases, color) in enumerate(series):
        x = [k + (i - 0.5) * width for k in range(len(names))]
        p50 = [cases[n]["p50_ms"] for n in names]
        p99 = [cases[n]["p99_ms"] for n in names]
        ax.bar(x, p50, width, label=f"{label}, p50", color=color)
        ax.errorbar(x, p50, yerr=[[0] * len(p50), [b - a for a, b in zip(p50, p99, strict=True)]],
                    fmt="none", ecolor="black", capsize=3, lw=0.8)  # fmt: skip
    floor = [report["wire_floor_ms"][n] for n in names]
    ax.bar([k + 1.5 * width for k in range(len(names))], floor, width, color="tab:gray",
           label="wire time at 115200 baud (floor)")  # fmt: skip
    ax.set_xticks(range(len(names)), names)
    ax.set_ylabel("round trip [ms] (whisker: p99)")
    ax.set_title("VELG round trips through SerialLink.request (measured)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _link(port: str) -> SerialLink:
    return SerialLink(SerialConfig(port=port, reply_timeout_s=REPLY_TIMEOUT_S))


def main() -> int:
    parser = argument_parser(__doc__)
    parser.add_argument("--samples", type=int, default=SAMPLES, help="requests per command")
    args = parse_args(parser)
    samples = QUICK_SAMPLES if args.quick else args.samples
    with tempfile.TemporaryDirectory(prefix="velg_bench_") as tmp:
        emulator = start_emulator(str(Path(tmp) / "emu"))
        board = SimBoard(str(Path(tmp) / "board"))
        links = {"emulator": _link(str(Path(tmp) / "emu")), "firmware": _link(board.port)}
        try:
            for link in links.values():
                link.open()
            pids = {"emulator": emulator.pid, "firmware": board.pid}
            c0, t0 = {d: cpu_s(pid) for d, pid in pids.items()}, time.monotonic()
            report = measure(links, samples)
            wall_s = time.monotonic() - t0
            report["device_cpu_share"] = {
                d: (cpu_s(pid) - c0[d]) / wall_s for d, pid in pids.items()
            }
            report["board_max_lag_ms"] = board.state()["max_lag_ms"]
            report["link_stats"] = {d: dict(link.stats) for d, link in links.items()}
        finally:
            for link in links.values():
                link.close()
            board.close()
            emulator.terminate()
            emulator.wait(10)
    report.update(samples=samples, load_average=os.getloadavg(), baud=BAUD)
    path = write_results("serial_latency", report, plot(report), args.out, quick=args.quick)
    for device, cases in report["devices"].items():
        text = ", ".join(f"{n} {c['p50_ms']:.2f}/{c['p99_ms']:.2f}" for n, c in cases.items())
        print(f"{device}: p50/p99 ms {text}")
    floor = ", ".join(f"{n} {v:.2f}" for n, v in report["wire_floor_ms"].items())
    print(f"wire floor ms: {floor}; board lag max {report['board_max_lag_ms']} ms")
    print(f"wrote {path} and serial_latency.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
