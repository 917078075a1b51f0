"""Load: concurrent clients, parameter sets and a 500 Hz setpoint stream against driver + sim.

Starts the driver and the sim as real processes (the launcher), then for a
bounded time runs, all at once:

- ``--clients`` clients, each in its own context, alternating ``pressure_kpa``
  parameter sets and ``recover`` calls at ``--call-rate`` Hz each (0: as fast
  as replies come);
- one publisher streaming ``pressure_setpoint`` at 500 Hz;
- two counters of ``joint_states`` messages: one in a process of its own
  (``_rate_counter.py``, a consumer like a controller: the goal's figure) and one in this
  process, beside the clients (``in_load_process``: what a subscriber sharing one GIL with
  all the load sees).

Reports lost or failed replies (goal: none), service latency under load
(p50/p90/p99, ``_common.percentiles``), and the joint_states rate held against its
nominal rate (goal: >= 95 %), to ``benchmarks/results/load.json`` and ``load.png``. The
same calls are timed on the idle system first, as the baseline. The whole run is made
twice, with the sim's ``publish_rate_hz`` at its default (100 Hz) and at 500 Hz
(:data:`JOINT_RATES_HZ`), each on a fresh launch; the JSON's top level is the default
rate's run, and ``by_joint_rate`` holds both.

The run reserves its own ROS domain (``_common.ros_isolation``; the nodes inherit it), so
it never talks to a test or another benchmark. ``--quick`` runs every part for 2 s with 2
clients and 10 baseline calls, writing to ``out/bench-quick/``.
"""

# The ROS domain must be reserved before rclpy is imported, so imports follow a call:
# ruff: noqa: E402

from __future__ import annotations

import json
import select
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from _common import argument_parser, latency_ms, parse_args, ros_isolation, write_results

DOMAIN_ID = ros_isolation()

import matplotlib.pyplot as plt
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from vel_gripper_bringup.client import GripperClient, GripperUnavailableError
from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig
from vel_gripper_common import names, qos

STREAM_RATE_HZ = 500.0
NOMINAL_JOINT_RATE_HZ = 100.0  # the sim's publish_rate_hz default
#: The sim's publish_rate_hz of each run: the default, and the rate issue 14 asks to hold.
JOINT_RATES_HZ = (NOMINAL_JOINT_RATE_HZ, 500.0)
CALL_TIMEOUT_S = 2.0
#: The rate counter's first message, and its report once told to stop (s).
COUNTER_READY_TIMEOUT_S = 15.0
COUNTER_REPORT_TIMEOUT_S = 10.0
COUNTER = Path(__file__).with_name("_rate_counter.py")
#: The sizes of a run, unless given on the command line; --quick runs every part briefly.
FULL = {"duration": 20.0, "clients": 4, "baseline_calls": 100}
QUICK = {"duration": 2.0, "clients": 2, "baseline_calls": 10}


class Worker(threading.Thread):
    """One client hammering the driver until ``stop`` is set."""

    def __init__(self, index: int, namespace: str, stop: threading.Event, rate_hz: float) -> None:
        super().__init__(daemon=True)
        self.index, self.namespace, self.stop = index, namespace, stop
        self.period_s = 1.0 / rate_hz if rate_hz > 0 else 0.0
        self.latencies: dict[str, list[float]] = {"pressure_kpa": [], "recover": []}
        self.sent = self.replied = self.failed = self.refused = 0
        self.errors: list[str] = []

    def run(self) -> None:
        # Service callers follow only the pressure: the load is the calls, not our own reading.
        name = f"load_client_{self.index}"
        with GripperClient(self.namespace, name, follow=frozenset({"pressure"})) as c:
            c.wait_for(lambda s: s.pressure_kpa is not None, 10.0, "pressure")
            i = 0
            next_t = time.monotonic()
            while not self.stop.wait(max(next_t - time.monotonic(), 0.0)):
                next_t += self.period_s
                i += 1
                kind = "recover" if i % 4 == 0 else "pressure_kpa"
                t0 = time.perf_counter()
                self.sent += 1
                try:
                    if kind == "recover":
                        reply = c.trigger("recover", timeout_s=CALL_TIMEOUT_S)
                    else:
                        reply = c.set_pressure_kpa(10.0 + 5.0 * (i % 7), timeout_s=CALL_TIMEOUT_S)
                except GripperUnavailableError as exc:
                    self.failed += 1
                    self.errors.append(str(exc))
                    continue
                self.latencies[kind].append(time.perf_counter() - t0)
                self.replied += 1
                self.refused += not reply.success


class RateCounter:
    """``_rate_counter.py`` on ``topic`` as a child process: started and ready on entry,
    its arrival times (``time.monotonic()``, s) in :attr:`arrivals` after exit."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self.arrivals: list[float] = []

    def __enter__(self) -> RateCounter:
        self._proc = subprocess.Popen(
            [sys.executable, str(COUNTER), self.topic],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        assert self._proc.stdout is not None
        ready, _, _ = select.select([self._proc.stdout], [], [], COUNTER_READY_TIMEOUT_S)
        if not ready or self._proc.stdout.readline().strip() != "ready":
            self._proc.kill()
            raise RuntimeError(
                f"the rate counter heard no {self.topic} within {COUNTER_READY_TIMEOUT_S:g} s"
            )
        return self

    def __exit__(self, *_exc: object) -> None:
        try:
            out, _ = self._proc.communicate(input="", timeout=COUNTER_REPORT_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            raise RuntimeError(
                f"the rate counter did not report within {COUNTER_REPORT_TIMEOUT_S:g} s"
            ) from None
        self.arrivals = json.loads(out)


def rate_figures(
    arrivals: list[float], t_start: float, t_end: float, nominal_hz: float
) -> dict[str, Any]:
    """Messages per second in [t_start, t_end] against ``nominal_hz``, the arrival gaps
    and the count per 1 s bin (for the chart)."""
    window = [t for t in arrivals if t_start <= t <= t_end]
    rate = len(window) / (t_end - t_start)
    gaps = np.diff(window)
    bins = [0] * max(int(t_end - t_start), 1)
    for t in window:
        bins[min(int(t - t_start), len(bins) - 1)] += 1
    return {
        "nominal_hz": nominal_hz,
        "measured_hz": rate,
        "fraction_of_nominal": rate / nominal_hz,
        # Arrival gaps: a late sim tick makes up for the periods it missed, so the
        # count holds while single gaps grow (the sim README, "Rates").
        "max_gap_ms": 1e3 * float(max(gaps, default=0.0)),
        "p99_gap_ms": 1e3 * float(np.percentile(gaps, 99)) if len(gaps) > 1 else 0.0,
        "per_second": bins,
    }


def baseline(namespace: str, calls: int) -> dict[str, dict[str, float]]:
    """The same calls on the idle system, one client, no stream."""
    out: dict[str, list[float]] = {"pressure_kpa": [], "recover": []}
    with GripperClient(namespace, "load_baseline", follow=frozenset({"pressure"})) as c:
        c.wait_for(lambda s: s.pressure_kpa is not None, 10.0, "pressure")
        for i in range(calls):
            t0 = time.perf_counter()
            c.set_pressure_kpa(10.0 + 5.0 * (i % 7), timeout_s=CALL_TIMEOUT_S)
            out["pressure_kpa"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            c.trigger("recover", timeout_s=CALL_TIMEOUT_S)
            out["recover"].append(time.perf_counter() - t0)
        c.trigger("vent")
    return {k: latency_ms(v) for k, v in out.items()}


def run(
    duration_s: float,
    clients: int,
    call_rate_hz: float,
    baseline_calls: int,
    log_path: Path,
    joint_rate_hz: float = NOMINAL_JOINT_RATE_HZ,
) -> dict[str, Any]:
    overrides = ["driver.setpoint_timeout_s=0.5", f"sim.publish_rate_hz={joint_rate_hz}"]
    config = LaunchConfig.load(DEFAULT_CONFIG, overrides)
    log = log_path.open("w")
    with Launch(config, out=log):
        base = baseline(config.namespace, baseline_calls)
        stop = threading.Event()
        workers = [Worker(i, config.namespace, stop, call_rate_hz) for i in range(clients)]
        topic = f"{config.namespace}/joint_states"
        with (
            RateCounter(topic) as counter,
            GripperClient(config.namespace, "load_stream", follow=frozenset()) as streamer,
        ):
            joint_times: list[float] = []
            joints_seen = threading.Event()
            # (monotonic s, sim time s, published, dropped), as the sim read them together
            sim_ticks: list[tuple[float, float, int, int]] = []

            def on_joints(_msg: JointState) -> None:
                joint_times.append(time.monotonic())
                joints_seen.set()

            def on_diagnostics(msg: DiagnosticArray) -> None:
                for status in msg.status:
                    if status.name.endswith(f"/{names.SIM_NODE}: physics"):
                        v = {kv.key: kv.value for kv in status.values}
                        sample = (float(v["sim_time_s"]), int(v["published_ticks"]))
                        sim_ticks.append((time.monotonic(), *sample, int(v["dropped_ticks"])))

            streamer.node.create_subscription(JointState, topic, on_joints, qos_profile_sensor_data)
            streamer.node.create_subscription(
                DiagnosticArray, names.DIAGNOSTICS_TOPIC, on_diagnostics, qos.DIAGNOSTICS
            )
            pub = streamer.node.create_publisher(
                Float64, f"{config.namespace}/pressure_setpoint", 10
            )
            if not joints_seen.wait(10.0):
                raise RuntimeError("no joint_states within 10 s")
            for w in workers:
                w.start()
            published = 0
            t_start = time.monotonic()
            next_t = t_start
            while time.monotonic() - t_start < duration_s:
                pub.publish(Float64(data=20.0 + 10.0 * ((published // 250) % 2)))
                published += 1
                next_t += 1.0 / STREAM_RATE_HZ
                time.sleep(max(next_t - time.monotonic(), 0.0))  # pacing the stream
            t_end = time.monotonic()
            stop.set()
            for w in workers:
                w.join(timeout=CALL_TIMEOUT_S * 3)
            streamer.trigger("vent")
    log.close()
    joints = rate_figures(counter.arrivals, t_start, t_end, joint_rate_hz)
    # What the sim itself published and dropped between its first and last report in the
    # window (1 Hz), per second of its sim time (real time here; read with the counts, so
    # no arrival delay enters): losses beyond its drops are the transport's or the
    # subscriber's.
    inside = [s for s in sim_ticks if t_start <= s[0] <= t_end]
    if len(inside) >= 2:
        (_, sim0, pub0, drop0), (_, sim1, pub1, drop1) = inside[0], inside[-1]
        joints["sim_published_hz"] = (pub1 - pub0) / (sim1 - sim0)
        joints["sim_dropped_ticks"] = drop1 - drop0
    all_lat = {k: [x for w in workers for x in w.latencies[k]] for k in ("pressure_kpa", "recover")}
    sent = sum(w.sent for w in workers)
    replied = sum(w.replied for w in workers)
    failed = sum(w.failed for w in workers)
    return {
        "ros_domain_id": DOMAIN_ID,
        "duration_s": t_end - t_start,
        "clients": clients,
        "call_rate_hz_per_client": call_rate_hz,
        "stream": {
            "rate_hz_requested": STREAM_RATE_HZ,
            "rate_hz_achieved": published / (t_end - t_start),
            "published": published,
        },
        "calls": {
            "sent": sent,
            "replied": replied,
            "failed_or_lost": failed,
            "refused_with_reason": sum(w.refused for w in workers),
            "error_samples": [e for w in workers for e in w.errors][:5],
        },
        "latency_under_load": {k: latency_ms(v) for k, v in all_lat.items()},
        "latency_idle_baseline": base,
        "joint_states": {
            **joints,
            "in_load_process": rate_figures(joint_times, t_start, t_end, joint_rate_hz),
        },
        "goals": {
            "no_lost_or_failed_replies": failed == 0 and replied == sent,
            "joint_states_rate_ge_95pct": joints["fraction_of_nominal"] >= 0.95,
        },
    }


def chart(result: dict[str, Any]) -> plt.Figure:
    """Left: latency idle and under load (p50, p99), at the default joint rate. Right: the
    joint_states rate per second of each run, as a fraction of its nominal rate."""
    fig, (ax_lat, ax_rate) = plt.subplots(1, 2, figsize=(11, 4))
    names = ["pressure_kpa", "recover"]
    x = range(len(names))
    for offset, (key, label) in enumerate(
        (("latency_idle_baseline", "idle"), ("latency_under_load", "under load"))
    ):
        for q, hatch in (("p50_ms", ""), ("p99_ms", "//")):
            ax_lat.bar(
                [i + 0.2 * (2 * offset + (q == "p99_ms")) - 0.3 for i in x],
                [result[key][n][q] for n in names],
                width=0.2,
                hatch=hatch,
                color=f"C{offset}",
                label=f"{label} {q[:3]}",
            )
    ax_lat.set_xticks(list(x), names)
    ax_lat.set(ylabel="round trip [ms]", title=f"service latency, {result['clients']} clients")
    ax_lat.legend(fontsize=8)
    for run_result in result["by_joint_rate"]:
        js = run_result["joint_states"]
        fraction = [n / js["nominal_hz"] for n in js["per_second"]]
        ax_rate.plot(fraction, marker=".", label=f"{js['nominal_hz']:.0f} Hz nominal")
    ax_rate.axhline(1.0, color="k", lw=0.8)
    ax_rate.axhline(0.95, color="r", lw=0.8, ls="--", label="goal: 95 %")
    ax_rate.set(
        xlabel="time [s]", ylabel="joint_states / nominal rate", title="rate held under load"
    )
    ax_rate.legend(fontsize=8)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> int:
    parser = argument_parser(__doc__)
    parser.add_argument("--duration", type=float, help=f"seconds under load ({FULL['duration']})")
    parser.add_argument("--clients", type=int, help=f"concurrent clients ({FULL['clients']})")
    parser.add_argument("--call-rate", type=float, default=50.0, help="Hz per client, 0: max")
    parser.add_argument("--baseline-calls", type=int, help=f"idle calls ({FULL['baseline_calls']})")
    args = parse_args(parser, argv)
    for key, value in (QUICK if args.quick else FULL).items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    args.out.mkdir(parents=True, exist_ok=True)
    runs = [
        run(
            args.duration,
            args.clients,
            args.call_rate,
            args.baseline_calls,
            args.out / f"load_nodes_{rate:.0f}hz.log",
            rate,
        )
        for rate in JOINT_RATES_HZ
    ]
    result = {**runs[0], "by_joint_rate": runs}
    result["goals"] = {
        "no_lost_or_failed_replies": all(r["goals"]["no_lost_or_failed_replies"] for r in runs),
        **{
            f"joint_states_{r['joint_states']['nominal_hz']:.0f}hz_ge_95pct": r["goals"][
                "joint_states_rate_ge_95pct"
            ]
            for r in runs
        },
    }
    write_results("load", result, chart(result), args.out, quick=args.quick, dpi=120)
    summary = {
        f"{r['joint_states']['nominal_hz']:.0f} Hz": {k: r[k] for k in ("calls", "joint_states")}
        for r in runs
    }
    print(json.dumps({**summary, "goals": result["goals"]}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
