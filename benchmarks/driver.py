"""Driver latency benchmark: services and parameter sets against a bare rclpy baseline.

In one process and one run it measures the round trip of

* a bare rclpy SetBool echo service (the baseline);
* ``set_tip_mode`` answered without motion (already in the requested mode);
* ``set_tip_mode`` toggling tip/full with a fast simulated stepper (the motion is real, so this
  includes the control loop's 100 Hz polling of the lock);
* a ``pressure_kpa`` set through the node's ``SetParameters`` service;

each with two client styles: a client node spun on its own executor thread with a future
completed into a ``threading.Event`` (the fast path), and ``rclpy.spin_until_future_complete``.
It also times a sim pressure step 0 -> 80 kPa (default dynamics) until the ``pressure`` topic
reads 95 % of the step. Writes ``benchmarks/results/driver.json`` and ``driver.png``.

Run: ``.venv/bin/python benchmarks/driver.py [--samples N] [--quick] [--out DIR]``.
``--quick`` runs a few iterations of the same code path and writes to a temporary directory
(unless ``--out`` is given), so ``make test`` proves the benchmark still runs.
"""

from __future__ import annotations

import argparse
import faulthandler
import json
import math
import statistics
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import rclpy
from _common import latency_ms, machine_info, ros_isolation
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import FluidPressure
from std_srvs.srv import SetBool, Trigger

from vel_gripper_common.spin import SpinThread
from vel_gripper_driver.executor import DriverExecutor
from vel_gripper_driver.node import DriverNode

RESULTS = Path(__file__).parent / "results"
CALL_TIMEOUT_S = 10.0
STEP_TIMEOUT_S = 10.0
WARMUP = 20
STEP_KPA = 80.0
STEP_REPEATS = 5
QUICK_SAMPLES = 6  # --quick: enough to run every case, too few to mean anything
QUICK_WARMUP = 2
QUICK_STEP_REPEATS = 1
GOAL_RATIO = 2.0  # driver p50 at most 2x the bare baseline

# Fast stepper for the motion case: the lock still moves, engages and is polled.
FAST_LOCK = {
    "mock.speed_mm_per_s": 5000.0,
    "mock.homing_speed_mm_per_s": 5000.0,
    "mock.engage_time_s": 0.0,
}


class Bench:
    def __init__(self, executor_for_driver: bool = True) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.driver = DriverNode(
            context=self.context,
            parameter_overrides=[Parameter(k, value=v) for k, v in FAST_LOCK.items()],
        )
        self.echo = rclpy.create_node("bench_echo", context=self.context)
        self.echo.create_service(SetBool, "bench_echo", self._echo)
        self.echo.declare_parameter("x_kpa", 0.0)  # a bare node's SetParameters, for context
        self.client = rclpy.create_node("bench_client", context=self.context)
        self.sync_client = rclpy.create_node("bench_sync_client", context=self.context)
        self.executors = [
            DriverExecutor(self.driver.service_group, context=self.context),  # as in main()
            SingleThreadedExecutor(context=self.context),
            SingleThreadedExecutor(context=self.context),
        ]
        for executor, node in zip(
            self.executors, (self.driver, self.echo, self.client), strict=True
        ):
            executor.add_node(node)
        self.spins = [SpinThread(executor=e) for e in self.executors]
        self.sync_executor = SingleThreadedExecutor(context=self.context)
        self.trace: list[tuple[float, float]] = []
        self.trace_event = threading.Event()
        self.trace_until: Callable[[float], bool] = lambda _kpa: False
        self.client.create_subscription(
            FluidPressure, "/vel_gripper/pressure", self._on_pressure, qos_profile_sensor_data
        )

    @staticmethod
    def _echo(req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        resp.success = req.data
        resp.message = "echo"
        return resp

    def _on_pressure(self, msg: FluidPressure) -> None:
        kpa = msg.fluid_pressure / 1000.0
        self.trace.append((time.perf_counter(), kpa))
        if self.trace_until(kpa):
            self.trace_event.set()

    def wait_pressure(self, until: Callable[[float], bool], what: str) -> None:
        """Wait on the pressure topic until ``until(kpa)``; the trace restarts here."""
        self.trace_event.clear()
        self.trace.clear()
        self.trace_until = until
        if not self.trace_event.wait(STEP_TIMEOUT_S):
            # Say whether any reading came, and where every thread stood: how the worker's
            # vent-before-set ordering bug (fixed, stop 19) would have shown at once.
            last = f"last {self.trace[-1][1]:.2f} kPa" if self.trace else "none"
            faulthandler.dump_traceback(all_threads=True)
            raise TimeoutError(
                f"pressure did not {what} within {STEP_TIMEOUT_S} s "
                f"({len(self.trace)} readings in the wait, {last})"
            )

    def clients(self, srv_type: Any, name: str) -> tuple[Any, Any]:
        fast = self.client.create_client(srv_type, name)
        sync = self.sync_client.create_client(srv_type, name)
        for c in (fast, sync):
            if not c.wait_for_service(timeout_sec=CALL_TIMEOUT_S):
                raise RuntimeError(f"service {name} not available within {CALL_TIMEOUT_S} s")
        return fast, sync

    @staticmethod
    def call_event(client: Any, request: Any) -> Any:
        """The fast path: the client's node spins on its own thread; wait on an Event."""
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(CALL_TIMEOUT_S):
            raise TimeoutError(f"no reply within {CALL_TIMEOUT_S} s")
        return future.result()

    def call_spin(self, client: Any, request: Any) -> Any:
        """The common path: rclpy.spin_until_future_complete on the caller's node."""
        future = client.call_async(request)
        rclpy.spin_until_future_complete(
            self.sync_client, future, executor=self.sync_executor, timeout_sec=CALL_TIMEOUT_S
        )
        if not future.done():
            raise TimeoutError(f"no reply within {CALL_TIMEOUT_S} s")
        return future.result()

    def close(self) -> None:
        for spin in self.spins:
            spin.stop()  # then the nodes go, once no thread spins them
        self.sync_executor.shutdown()  # spun by the caller's thread only
        for node in (self.driver, self.echo, self.client, self.sync_client):
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)


Case = tuple[Any, Callable[[int], Any], Callable[[Any], bool]]  # client, request, check


def measure(
    call: Callable[[Any, Any], Any], cases: dict[str, Case], samples: int, warmup: int = WARMUP
) -> dict[str, dict[str, float]]:
    """Round trips of each case, interleaved call by call so that all cases see the same
    machine load (this box's latency drifts between runs by 3x)."""
    times: dict[str, list[float]] = {name: [] for name in cases}
    for i in range(warmup + samples):
        for name, (client, make_request, check) in cases.items():
            request = make_request(i)
            t0 = time.perf_counter()
            reply = call(client, request)
            elapsed = time.perf_counter() - t0
            if not check(reply):
                raise RuntimeError(f"{name}: unexpected reply {reply}")
            if i >= warmup:
                times[name].append(elapsed)
    return {name: latency_ms(t) for name, t in times.items()}


def ok(reply: Any) -> bool:
    return bool(reply.success)


def results_ok(reply: Any) -> bool:
    return bool(reply.results[0].successful)


def bare_request(i: int) -> SetParameters.Request:
    return SetParameters.Request(
        parameters=[Parameter("x_kpa", value=10.0 + (i % 2) * 10.0).to_parameter_msg()]
    )


def param_request(i: int) -> SetParameters.Request:
    value = 10.0 + (i % 2) * 10.0
    return SetParameters.Request(
        parameters=[Parameter("pressure_kpa", value=value).to_parameter_msg()]
    )


def step_response(bench: Bench, set_client: Any, repeats: int = STEP_REPEATS) -> dict[str, Any]:
    """Time from a pressure_kpa set (0 -> STEP_KPA) until the topic reads 95 % of the step."""
    tau = bench.driver.get_parameter("mock.tau_s").value
    results = []
    trace: list[tuple[float, float]] = []
    threshold = 0.95 * STEP_KPA
    for _ in range(repeats):
        bench.call_event(set_client, _pressure_request(0.0))
        bench.wait_pressure(lambda kpa: kpa < 0.5, "vent")
        t0 = time.perf_counter()
        bench.trace_event.clear()
        bench.trace.clear()
        bench.trace_until = lambda kpa: kpa >= threshold
        bench.call_event(set_client, _pressure_request(STEP_KPA))
        if not bench.trace_event.wait(STEP_TIMEOUT_S):
            raise TimeoutError(f"pressure never reached 95 % of {STEP_KPA} kPa")
        hit = next(t for t, kpa in bench.trace if kpa >= threshold)
        results.append(hit - t0)
        trace = [(t - t0, kpa) for t, kpa in bench.trace]
    return {
        "step_kpa": STEP_KPA,
        "tau_s": tau,
        "ideal_first_order_s": -tau * math.log(0.05),
        "t95_s": [round(r, 4) for r in results],
        "t95_median_s": statistics.median(results),
        "trace": [(round(t, 4), round(p, 2)) for t, p in trace],
    }


def _pressure_request(value: float) -> SetParameters.Request:
    return SetParameters.Request(
        parameters=[Parameter("pressure_kpa", value=value).to_parameter_msg()]
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=300)
    parser.add_argument("--quick", action="store_true", help="a few iterations, temp output")
    parser.add_argument("--out", type=Path, default=None, help=f"output dir (default {RESULTS})")
    args = parser.parse_args()
    warmup, repeats = WARMUP, STEP_REPEATS
    if args.quick:
        args.samples, warmup, repeats = QUICK_SAMPLES, QUICK_WARMUP, QUICK_STEP_REPEATS
    out = args.out or (Path(tempfile.mkdtemp(prefix="bench_driver_")) if args.quick else RESULTS)
    out.mkdir(parents=True, exist_ok=True)
    ros_isolation()  # before rclpy.init: a reserved domain ID, localhost only
    bench = Bench()
    try:
        echo = bench.clients(SetBool, "/bench_echo")
        mode = bench.clients(SetBool, "/vel_gripper/set_tip_mode")
        params = bench.clients(SetParameters, "/vel_gripper/driver/set_parameters")
        bare = bench.clients(SetParameters, "/bench_echo/set_parameters")
        cases: dict[str, dict[str, Any]] = {}
        styles = {"event_thread": (bench.call_event, 0), "spin_until_future_complete": (None, 1)}
        vent = bench.clients(Trigger, "/vel_gripper/vent")[0]
        for style, (fn, idx) in styles.items():
            call = fn or bench.call_spin
            bench.call_event(vent, Trigger.Request())  # mode switches need a vented gripper
            bench.wait_pressure(lambda kpa: kpa < 2.0, "vent")
            fast = {
                "baseline_echo": (echo[idx], lambda i: SetBool.Request(data=True), ok),
                "baseline_set_parameters_bare_node": (bare[idx], bare_request, results_ok),
                "set_tip_mode_no_motion": (
                    mode[idx],
                    lambda i: SetBool.Request(data=False),
                    lambda r: r.success and "already" in r.message,
                ),
                "pressure_kpa_set_parameters": (params[idx], param_request, results_ok),
            }
            for name, value in measure(call, fast, args.samples, warmup).items():
                cases[f"{name}/{style}"] = value
            bench.call_event(vent, Trigger.Request())
            bench.wait_pressure(lambda kpa: kpa < 2.0, "vent")
            toggle = {
                "set_tip_mode_toggle_fast_stepper": (
                    mode[idx],
                    lambda i: SetBool.Request(data=i % 2 == 0),
                    lambda r: r.success and "now in" in r.message,
                )
            }
            for name, value in measure(call, toggle, max(1, args.samples // 3), warmup).items():
                cases[f"{name}/{style}"] = value
            bench.call_event(mode[0], SetBool.Request(data=False))
        step = step_response(bench, params[0], repeats)
    finally:
        bench.close()

    ratios = {
        name: round(c["p50_ms"] / cases[f"baseline_echo/{name.split('/')[1]}"]["p50_ms"], 2)
        for name, c in cases.items()
        if not name.startswith("baseline_echo")
    }
    result = {
        "benchmark": "vel_gripper_driver service and parameter latency",
        "machine": machine_info(),
        "what": {
            "baseline_echo": "bare rclpy SetBool echo on a SingleThreadedExecutor",
            "baseline_set_parameters_bare_node": "SetParameters on that bare node (1 double "
            "parameter, no callbacks), for context",
            "set_tip_mode_no_motion": "request for the current mode: answered on a service "
            "pool thread from the worker's snapshot, no lock motion",
            "set_tip_mode_toggle_fast_stepper": "real tip/full switches with a 5000 mm/s stepper "
            "and 0 s engage time; dominated by the 100 Hz control loop polling the lock",
            "pressure_kpa_set_parameters": "rcl_interfaces/SetParameters on the driver "
            "(what `ros2 param set` does): descriptor check, on-set validation, post-set apply",
            "client styles": "event_thread = client node spun on its own thread, future done "
            "callback sets a threading.Event; spin_until_future_complete = rclpy default",
        },
        "samples": args.samples,
        "cases": {k: {kk: round(vv, 3) for kk, vv in v.items()} for k, v in cases.items()},
        "p50_ratio_to_baseline_echo_same_client_style": ratios,
        "method": "cases of one client style interleaved call by call (same load); "
        f"{warmup} warm-up calls dropped",
        "goal": f"p50 <= {GOAL_RATIO}x baseline_echo (event_thread client) for set_tip_mode "
        "(no motion) and pressure_kpa",
        "goal_met": all(
            ratios[k] <= GOAL_RATIO
            for k in (
                "set_tip_mode_no_motion/event_thread",
                "pressure_kpa_set_parameters/event_thread",
            )
        ),
        "pressure_step": {k: v for k, v in step.items() if k != "trace"},
    }
    (out / "driver.json").write_text(json.dumps(result, indent=2) + "\n")
    plot(cases, step, out / "driver.png")
    print(f"wrote {out / 'driver.json'} and driver.png")
    print(
        json.dumps(
            {k: result[k] for k in ("p50_ratio_to_baseline_echo_same_client_style", "goal_met")}
        )
    )
    for name, c in cases.items():
        print(f"{name:55s} p50 {c['p50_ms']:7.3f} ms  p99 {c['p99_ms']:7.3f} ms")
    print(
        f"pressure step t95 median {step['t95_median_s']:.3f} s "
        f"(ideal first order {step['ideal_first_order_s']:.3f} s)"
    )
    return 0


def plot(cases: dict[str, dict[str, Any]], step: dict[str, Any], path: Path) -> None:
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 5))
    names = list(cases)
    y = range(len(names))
    ax.barh([i - 0.2 for i in y], [cases[n]["p50_ms"] for n in names], 0.4, label="p50")
    ax.barh([i + 0.2 for i in y], [cases[n]["p99_ms"] for n in names], 0.4, label="p99")
    ax.set_yticks(list(y), [n.replace("/", "\n") for n in names], fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel("round trip [ms] (log)")
    ax.set_title("driver vs bare rclpy echo")
    ax.legend()
    t, p = zip(*step["trace"], strict=True) if step["trace"] else ((), ())
    ax2.plot(t, p, ".-", label="pressure topic")
    ax2.axhline(0.95 * step["step_kpa"], color="k", ls="--", lw=0.8, label="95 %")
    ax2.axvline(step["t95_median_s"], color="r", lw=0.8, label=f"t95 {step['t95_median_s']:.3f} s")
    ax2.set_xlabel("time since the pressure_kpa set [s]")
    ax2.set_ylabel("pressure [kPa]")
    ax2.set_title(f"sim step 0 -> {step['step_kpa']} kPa (tau {step['tau_s']} s)")
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    raise SystemExit(main())
