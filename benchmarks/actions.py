"""GripperCommand latency: the controller's ``gripper_cmd`` against a bare rclpy echo server.

In one run, with one client node (spun on its own thread, futures completed into a
``threading.Event``: the fast path of ``benchmarks/driver.py``), it times

* **goal-to-accepted**: ``send_goal_async`` until the goal response (the send_goal service
  round trip, with the server's goal callback: the controller checks the goal against the
  model and the lock);
* **goal-to-result**: ``send_goal_async`` until the result;

for three servers/cases, each a separate process:

* ``echo``: a bare rclpy GripperCommand action server on a SingleThreadedExecutor that
  succeeds at once (the baseline);
* ``controller_hold``: ``gripper_cmd`` goals at the angle the fingers already have: the
  controller's own overhead (accept, one control tick, the result), no motion;
* ``controller_move``: goals alternating between two angles: the motion (regulator and
  fingers, the sim) dominates.

The driver, the sim and the controller run as in ``vel-gripper launch`` (free space). The
goal: controller goal-to-accepted p50 at most 2x the echo's. Writes ``actions.json`` and
``actions.png``; ``--quick`` runs a few goals of each and writes to ``out/bench-quick/``.

Run: ``.venv/bin/python benchmarks/actions.py [--goals N] [--quick] [--out DIR]``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from _common import argument_parser, latency_ms, parse_args, ros_isolation, write_results

NAMESPACE = "/bench_actions"
ECHO_NAMESPACE = "/bench_actions_echo"
GOAL_RATIO = 2.0  # controller goal-to-accepted p50 at most 2x the echo's
ACCEPT_TIMEOUT_S = 10.0
RESULT_TIMEOUT_S = 20.0
SERVER_TIMEOUT_S = 20.0
ECHO_READY_TIMEOUT_S = 30.0
HOLD_RAD = 0.5
MOVE_RAD = (0.4, 0.7)
FULL = {"goals": 300, "moves": 20, "warmup": 20}
QUICK = {"goals": 5, "moves": 2, "warmup": 2}
FREE_SPACE = ["sim.object=none", "sim.gravity_m_s2=0.0", "sim.opening_m=0.25"]


def echo_server() -> int:
    """``actions.py --echo-server``: the baseline, in a process of its own."""
    import rclpy  # noqa: PLC0415
    from control_msgs.action import GripperCommand  # noqa: PLC0415
    from rclpy.action import ActionServer  # noqa: PLC0415
    from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415

    def execute(handle: Any) -> Any:
        handle.succeed()
        command = handle.request.command
        return GripperCommand.Result(position=command.position, reached_goal=True)

    from vel_gripper_common.process import run_node  # noqa: PLC0415

    # The project's process rule: with rclpy's own handler this server once ignored the
    # benchmark's SIGTERM for 10 s under load.
    def build() -> tuple[Any, Any]:
        node = rclpy.create_node("bench_echo", namespace=ECHO_NAMESPACE)
        ActionServer(node, GripperCommand, "gripper_cmd", execute)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        return node, executor

    return run_node(build, on_ready=lambda: print("READY", flush=True))


class Client:
    """One client node spun on its own thread; ``goal`` times one GripperCommand goal."""

    def __init__(self) -> None:
        import rclpy  # noqa: PLC0415

        from vel_gripper_common.spin import SpinThread  # noqa: PLC0415

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.spin = SpinThread(self.context, name="bench_actions_client")
        self.node = self.spin.node("bench_actions_client")

    def action_client(self, name: str) -> Any:
        from control_msgs.action import GripperCommand  # noqa: PLC0415

        from vel_gripper_common.action_client import LockedActionClient  # noqa: PLC0415
        from vel_gripper_common.spin import action_ready  # noqa: PLC0415

        client = LockedActionClient(self.node, GripperCommand, name)
        if not client.wait_for_server(timeout_sec=SERVER_TIMEOUT_S):
            raise RuntimeError(f"action {name} not available within {SERVER_TIMEOUT_S} s")
        if not action_ready(self.node, GripperCommand, name, SERVER_TIMEOUT_S):
            raise RuntimeError(f"action {name} not answering within {SERVER_TIMEOUT_S} s")
        return client

    @staticmethod
    def goal(client: Any, position: float) -> tuple[float, float, Any]:
        """(goal-to-accepted s, goal-to-result s, result) of one goal."""
        from control_msgs.action import GripperCommand  # noqa: PLC0415

        goal = GripperCommand.Goal()
        goal.command.position = position
        accepted, finished = threading.Event(), threading.Event()
        t0 = time.perf_counter()
        sent = client.send_goal_async(goal)
        sent.add_done_callback(lambda _f: accepted.set())
        if not accepted.wait(ACCEPT_TIMEOUT_S):
            raise TimeoutError(f"no goal response within {ACCEPT_TIMEOUT_S} s")
        t1 = time.perf_counter()
        handle = sent.result()
        if not handle.accepted:
            raise RuntimeError(f"goal {position} rad rejected")
        result = handle.get_result_async()
        result.add_done_callback(lambda _f: finished.set())
        if not finished.wait(RESULT_TIMEOUT_S):
            raise TimeoutError(f"no result within {RESULT_TIMEOUT_S} s")
        t2 = time.perf_counter()
        return t1 - t0, t2 - t0, result.result()

    def close(self) -> None:
        self.spin.close()
        self.rclpy.try_shutdown(context=self.context)


def measure(client: Any, positions: list[float], warmup: int) -> dict[str, Any]:
    """Time each goal; a goal that times out is counted as lost (a figure, reported), not
    fatal: under load Fast DDS once lost one goal request of 300 in a make bench run."""
    accept, result, statuses = [], [], {}
    for i, position in enumerate(positions):
        try:
            a, r, response = Client.goal(client, position)
        except TimeoutError:
            statuses[LOST] = statuses.get(LOST, 0) + 1
            continue
        statuses[response.status] = statuses.get(response.status, 0) + 1
        if i >= warmup:
            accept.append(a)
            result.append(r)
    return {
        "goal_to_accepted": latency_ms(accept),
        "goal_to_result": latency_ms(result),
        "statuses": {str(k): v for k, v in statuses.items()},  # 4 succeeded; lost: no reply
        "samples_ms": {
            "goal_to_accepted": [1e3 * x for x in accept],
            "goal_to_result": [1e3 * x for x in result],
        },
    }


#: The statuses key of goals that got no goal response or result within their timeout.
LOST = "lost"


def start_echo() -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [sys.executable, __file__, "--echo-server"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    found = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            if line.startswith("READY"):
                found.set()

    threading.Thread(target=read, daemon=True).start()
    if not found.wait(ECHO_READY_TIMEOUT_S):
        proc.kill()
        raise RuntimeError(f"echo server not ready within {ECHO_READY_TIMEOUT_S} s")
    return proc


def run(sizes: dict[str, int], log_path: Path) -> dict[str, Any]:
    from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig  # noqa: PLC0415

    config = replace(LaunchConfig.load(DEFAULT_CONFIG, FREE_SPACE), namespace=NAMESPACE)
    goals, moves, warmup = sizes["goals"], sizes["moves"], sizes["warmup"]
    echo = start_echo()
    client = Client()
    cases: dict[str, Any] = {}
    try:
        with log_path.open("w") as log, Launch(config, out=log):
            echo_client = client.action_client(f"{ECHO_NAMESPACE}/gripper_cmd")
            controller = client.action_client(f"{NAMESPACE}/gripper_cmd")
            Client.goal(controller, HOLD_RAD)  # the fingers at the hold angle first
            # Interleave the echo and the hold goals in blocks, so that load changes on
            # the machine (a CI loop beside us) hit both alike.
            block = max(1, (goals + warmup) // 5)
            echo_runs, hold_runs = [], []
            done = 0
            while done < goals + warmup:
                n = min(block, goals + warmup - done)
                w = max(0, min(n, warmup - done))
                echo_runs.append(measure(echo_client, [HOLD_RAD] * n, w))
                hold_runs.append(measure(controller, [HOLD_RAD] * n, w))
                done += n
            cases["echo"] = merge(echo_runs)
            cases["controller_hold"] = merge(hold_runs)
            positions = [MOVE_RAD[i % 2] for i in range(moves + 1)]
            cases["controller_move"] = measure(controller, positions, 1)
    finally:
        client.close()
        echo.terminate()
        echo.wait(timeout=10.0)
    echo_p50 = cases["echo"]["goal_to_accepted"]["p50_ms"]
    ctrl_p50 = cases["controller_hold"]["goal_to_accepted"]["p50_ms"]
    return {
        "benchmark": "GripperCommand goal-to-accepted and goal-to-result: controller vs echo",
        "what": {
            "echo": "bare rclpy GripperCommand server (SingleThreadedExecutor), succeeds at once",
            "controller_hold": f"gripper_cmd goals at the current angle ({HOLD_RAD} rad): "
            "accept, one control tick (50 Hz), the result; no motion",
            "controller_move": f"gripper_cmd goals alternating {MOVE_RAD} rad: "
            "regulator and sim fingers (free space) dominate goal-to-result",
            "client": "one node spun on its own thread, futures into threading.Event",
            "processes": "echo, driver, sim and controller each a process; client here",
        },
        "sizes": sizes,
        "cases": {
            k: {kk: vv for kk, vv in v.items() if kk != "samples_ms"} for k, v in cases.items()
        },
        "samples_ms": {k: v["samples_ms"] for k, v in cases.items()},
        "goal": {
            "rule": f"controller goal-to-accepted p50 <= {GOAL_RATIO:g} x echo",
            "echo_p50_ms": echo_p50,
            "controller_p50_ms": ctrl_p50,
            "ratio": ctrl_p50 / echo_p50,
            "met": ctrl_p50 <= GOAL_RATIO * echo_p50,
        },
    }


def merge(runs: list[dict[str, Any]]) -> dict[str, Any]:
    accept = [x for r in runs for x in r["samples_ms"]["goal_to_accepted"]]
    result = [x for r in runs for x in r["samples_ms"]["goal_to_result"]]
    statuses: dict[str, int] = {}
    for r in runs:
        for k, v in r["statuses"].items():
            statuses[k] = statuses.get(k, 0) + v
    return {
        "goal_to_accepted": latency_ms([x / 1e3 for x in accept]),
        "goal_to_result": latency_ms([x / 1e3 for x in result]),
        "statuses": statuses,
        "samples_ms": {"goal_to_accepted": accept, "goal_to_result": result},
    }


def chart(report: dict[str, Any]) -> Any:
    import matplotlib.pyplot as plt  # noqa: PLC0415

    samples = report["samples_ms"]
    fig, (ax_a, ax_r) = plt.subplots(1, 2, figsize=(11, 4.2))
    names = list(samples)
    ax_a.boxplot([samples[n]["goal_to_accepted"] for n in names], showfliers=False)
    ax_a.set_xticks(range(1, len(names) + 1), names)
    ax_a.set(ylabel="goal-to-accepted [ms]", title="send_goal round trip (p50 line)")
    ax_r.boxplot([samples[n]["goal_to_result"] for n in names], showfliers=False)
    ax_r.set_xticks(range(1, len(names) + 1), names)
    ax_r.set(ylabel="goal-to-result [ms]", title="goal to result", yscale="log")
    g = report["goal"]
    fig.suptitle(
        f"GripperCommand: controller accepted p50 {g['controller_p50_ms']:.2f} ms vs echo "
        f"{g['echo_p50_ms']:.2f} ms (x{g['ratio']:.2f}, goal <= x{GOAL_RATIO:g}: "
        f"{'met' if g['met'] else 'NOT met'})",
        fontsize=10,
    )
    for ax in (ax_a, ax_r):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> int:
    if argv is None and sys.argv[1:] == ["--echo-server"]:
        return echo_server()
    ros_isolation()
    parser = argument_parser(__doc__)
    parser.add_argument("--goals", type=int, default=None, help="timed hold/echo goals each")
    parser.add_argument("--moves", type=int, default=None, help="timed motion goals")
    args = parse_args(parser, argv)
    sizes = dict(QUICK if args.quick else FULL)
    for key in ("goals", "moves"):
        if getattr(args, key) is not None:
            sizes[key] = getattr(args, key)
    args.out.mkdir(parents=True, exist_ok=True)
    report = run(sizes, args.out / "actions_nodes.log")
    path = write_results("actions", report, chart(report), args.out, quick=args.quick)
    g = report["goal"]
    for name, case in report["cases"].items():
        a, r = case["goal_to_accepted"], case["goal_to_result"]
        print(
            f"{name:16s} accepted p50 {a['p50_ms']:7.2f} ms p90 {a['p90_ms']:7.2f} ms | "
            f"result p50 {r['p50_ms']:8.2f} ms p90 {r['p90_ms']:8.2f} ms"
        )
    print(f"goal: x{g['ratio']:.2f} of the echo ({'met' if g['met'] else 'NOT met'}); {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
