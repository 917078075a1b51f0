"""The live view (vel_gripper_live): how old a joint state is when its frame reaches the
page, and what the live node costs at 100 Hz, against a bare rclpy subscriber.

This process publishes what the sim does at its rates (``joint_states`` at 100 Hz and
``markers`` at 10 Hz, the markers of the sim's own world), stamped with the wall clock. The
baseline is a bare subscriber process (``_live_bare.py``): a joint state's age on arrival
(wall clock minus stamp) and its CPU. The live node runs as a process, as
``vel-gripper live`` does; a client process speaks the Foxglove protocol as the page does
(``python -m vel_gripper_live.protocol``) and takes each frame's age on arrival from the
``joint_stamp_ns`` it carries: the latency from joint_states to the page, its JSON decode
included, the browser's drawing not. The node's CPU is read from /proc over the same
window, with 0, 1 and 10 clients.
"""

from __future__ import annotations

import json
import math
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from _common import parse_args, ros_isolation, write_results

ros_isolation()
args = parse_args(__doc__)

import matplotlib.pyplot as plt  # noqa: E402 - after the isolation
import rclpy  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from vel_gripper_common import names, qos  # noqa: E402
from vel_gripper_common.spin import SpinThread  # noqa: E402
from vel_gripper_common.stats import percentiles  # noqa: E402
from vel_gripper_model import FingerModel  # noqa: E402
from vel_gripper_sim.markers import world_markers  # noqa: E402
from vel_gripper_sim.world import GripperWorld, SceneConfig  # noqa: E402

HERE = Path(__file__).resolve().parent
NAMESPACE = "/bench_live"
JOINT_RATE_HZ = 100.0
MARKER_EVERY = 10  # markers at a tenth of the joint states' rate, as the sim
WINDOW_S = 1.0 if args.quick else 15.0
CLIENT_COUNTS = (1,) if args.quick else (1, 10)
#: Start-up of a process (rclpy import, discovery) on a loaded machine.
START_TIMEOUT_S = 60.0
#: The clients connect and subscribe before the CPU window opens.
CONNECT_S = 0.8 if args.quick else 1.5
QS = (50, 95)
CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_s(pid: int) -> float:
    """User + system CPU time (s) of process ``pid`` so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Publisher:
    """joint_states at 100 Hz (the folds swing, so every frame differs) and markers at
    10 Hz, from a thread of this process, stamped with the wall clock."""

    def __init__(self, spin: SpinThread) -> None:
        node = spin.node("live_bench_publisher", namespace=NAMESPACE)
        self._joints = node.create_publisher(
            JointState, names.JOINT_STATES_TOPIC, qos.SENSOR_STREAM
        )
        self._markers = node.create_publisher(MarkerArray, names.MARKERS_TOPIC, qos.DIAGNOSTICS)
        self._world = GripperWorld(FingerModel(), SceneConfig())
        self._names = names.joint_names(self._world.dims.n_folds)
        self._stop = threading.Event()
        self.sent = 0
        self._thread = threading.Thread(target=self._run, name="publisher", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        period = 1.0 / JOINT_RATE_HZ
        due = time.monotonic()
        while not self._stop.is_set():
            now_ns = time.time_ns()
            stamp = Time(sec=now_ns // 1_000_000_000, nanosec=now_ns % 1_000_000_000)
            angle = 0.05 * (1.0 + math.sin(2.0 * math.pi * 0.5 * self.sent * period))
            js = JointState(name=self._names, position=[angle] * len(self._names))
            js.header.stamp = stamp
            self._joints.publish(js)
            if self.sent % MARKER_EVERY == 0:
                self._markers.publish(world_markers(self._world, stamp, "palm"))
            self.sent += 1
            due += period
            self._stop.wait(max(0.0, due - time.monotonic()))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)


def start(cmd: list[str], ready: str, *, stdin: bool = False) -> subprocess.Popen[str]:
    """A child process, once ``ready`` is on its output (merged with stderr)."""
    proc = subprocess.Popen(
        cmd,
        stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    deadline = time.monotonic() + START_TIMEOUT_S
    assert proc.stdout is not None
    for line in proc.stdout:
        if ready in line:
            READY_LINES[proc.pid] = line
            return proc
        if time.monotonic() > deadline:
            break
    proc.kill()
    raise RuntimeError(f"{cmd[:4]}... printed no {ready!r} within {START_TIMEOUT_S} s")


READY_LINES: dict[int, str] = {}
#: The node's start-up line names the SDK's own server behind the guard.
LOG_SDK_PORT = re.compile(r"server behind it: ws://127\.0\.0\.1:(\d+)")


def _last_line(proc: subprocess.Popen[str]) -> str:
    return READY_LINES[proc.pid]


def bare() -> dict[str, Any]:
    proc = start([sys.executable, str(HERE / "_live_bare.py"), NAMESPACE], "ready", stdin=True)
    c0, t0 = cpu_s(proc.pid), time.monotonic()
    time.sleep(WINDOW_S)  # the measured window
    cpu = (cpu_s(proc.pid) - c0) / (time.monotonic() - t0)
    out, _ = proc.communicate("", timeout=START_TIMEOUT_S)
    ages = json.loads(out.strip().splitlines()[-1])
    return {"cpu_percent": 100.0 * cpu, "age_ms": ages}


def _clients(url: str, n: int, node_pid: int) -> dict[str, Any]:
    """``n`` Foxglove clients at once on ``url`` for the window, and the node's CPU then."""
    client = subprocess.Popen(
        [sys.executable, "-m", "vel_gripper_live.protocol", url, f"{NAMESPACE}/live/scene",
         "--clients", str(n), "--seconds", str(WINDOW_S + CONNECT_S),
         "--age-of", "joint_stamp_ns"],
        stdout=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    time.sleep(CONNECT_S)
    c0, t0 = cpu_s(node_pid), time.monotonic()
    time.sleep(WINDOW_S * 0.9)  # inside the clients' run
    cpu = (cpu_s(node_pid) - c0) / (time.monotonic() - t0)
    text, _ = client.communicate(timeout=START_TIMEOUT_S + WINDOW_S)
    result = json.loads(text.strip().splitlines()[-1])
    return {"cpu_percent": 100.0 * cpu, **result}


def live(clients_list: tuple[int, ...]) -> dict[str, Any]:
    """The node with 0 clients, then ``clients_list`` clients through its guard (what
    clients reach) and straight to the SDK's server behind it (the guard's cost)."""
    port, ws_port = free_port(), free_port()
    node = start(
        [sys.executable, "-m", "vel_gripper_live", "--ros-args", "-r", f"__ns:={NAMESPACE}",
         "-p", f"port:={port}", "-p", f"ws_port:={ws_port}"],
        "live view:",
    )  # fmt: skip
    found = LOG_SDK_PORT.search(_last_line(node))
    if found is None:
        raise RuntimeError(f"no SDK port in the node's line {_last_line(node)!r}")
    sdk_port = int(found.group(1))
    threading.Thread(target=lambda: node.stdout and node.stdout.read(), daemon=True).start()
    try:
        time.sleep(CONNECT_S)  # the node hears the publisher
        c0 = cpu_s(node.pid)
        time.sleep(WINDOW_S)  # no clients: the subscriptions and the frames alone
        out: dict[str, Any] = {"cpu_percent_0_clients": 100 * (cpu_s(node.pid) - c0) / WINDOW_S}
        for n in clients_list:
            out[f"{n}_clients"] = _clients(f"ws://127.0.0.1:{ws_port}/", n, node.pid)
            out[f"{n}_clients_direct"] = _clients(f"ws://127.0.0.1:{sdk_port}/", n, node.pid)
        return out
    finally:
        node.terminate()
        node.wait(START_TIMEOUT_S)


def summary(ages_ms: list[float]) -> dict[str, float]:
    pct = percentiles(ages_ms, QS)
    return {**{f"{k}_ms": v for k, v in pct.items()}, "n": len(ages_ms)}


def figure(report: dict[str, Any]) -> Any:
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    rows = [("bare subscriber\n(joint_states)", report["bare"]["latency"])]
    for n in CLIENT_COUNTS:
        rows.append((f"page, {n}\n(guard)", report["live"][f"{n}_clients"]["latency"]))
        rows.append((f"page, {n}\n(SDK direct)", report["live"][f"{n}_clients_direct"]["latency"]))
    for i, q in enumerate(QS):
        ax1.bar([j + 0.4 * i for j in range(len(rows))], [r[f"p{q}_ms"] for _, r in rows],
                0.4, label=f"p{q}")  # fmt: skip
    ax1.set_xticks([j + 0.2 for j in range(len(rows))], [label for label, _ in rows], fontsize=8)
    ax1.set_ylabel("age on arrival (ms)")
    ax1.set_title("joint_states to the page")
    ax1.legend()
    cpu = [("bare", report["bare"]["cpu_percent"]),
           ("live, 0", report["live"]["cpu_percent_0_clients"])]  # fmt: skip
    for n in CLIENT_COUNTS:
        cpu.append((f"live, {n}", report["live"][f"{n}_clients"]["cpu_percent"]))
        cpu.append((f"{n} direct", report["live"][f"{n}_clients_direct"]["cpu_percent"]))
    ax2.bar([c for c, _ in cpu], [v for _, v in cpu], color="tab:orange")
    ax2.set_ylabel("CPU (% of one core)")
    ax2.set_title("the node at 100 Hz joint states (clients)")
    ax2.tick_params(axis="x", labelsize=8)
    fig.suptitle(f"live view, measured ({report['machine_load']})", fontsize=9)
    fig.tight_layout()
    return fig


def main() -> int:
    rclpy.init()
    spin = SpinThread()
    publisher = Publisher(spin)
    try:
        load0 = os.getloadavg()[0]
        base = bare()
        node = live(CLIENT_COUNTS)
        sent = publisher.sent
    finally:
        publisher.close()
        spin.close()
        rclpy.try_shutdown()
    report: dict[str, Any] = {
        "window_s": WINDOW_S,
        "joint_rate_hz": JOINT_RATE_HZ,
        "joint_states_sent": sent,
        "machine_load": f"load average {load0:.1f} on {os.cpu_count()} cores at the start",
        "bare": {"cpu_percent": base["cpu_percent"], "latency": summary(base["age_ms"])},
        "live": {"cpu_percent_0_clients": node["cpu_percent_0_clients"]},
    }
    for n in CLIENT_COUNTS:
        for key in (f"{n}_clients", f"{n}_clients_direct"):
            run = node[key]
            report["live"][key] = {
                "cpu_percent": run["cpu_percent"],
                "frames_per_s_min": min(run["frames_per_s"]),
                "frames_per_s_mean": sum(run["frames_per_s"]) / n,
                "latency": summary(run["age_ms"]),
            }
    report["goals"] = {
        "frames_per_s_min >= 30 (each client, 10 at once)": min(
            report["live"][f"{n}_clients"]["frames_per_s_min"] for n in CLIENT_COUNTS
        )
        >= 30.0,
    }
    write_results("live", report, figure(report), args.out, quick=args.quick)
    print(json.dumps({k: v for k, v in report.items() if k != "machine"}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
