"""The signal storm (issue 12 item 2): SIGTERM/SIGINT, single and doubled, at random
moments (start-up included) against real driver, sim and controller processes that have a
subscriber and a service client connected.

Each run starts one node the way the launcher does (:func:`~vel_gripper_common.process.
child_preexec`), connects a peer (a subscription to the node's stream and a
``get_parameters`` client calling in a loop), sends the signal(s) and records the exit
code, the time from the first signal to the exit, tracebacks in the output and, for the
driver, whether it vented ("shutting down: shutdown: venting" once its hardware ran).

``tests/chaos/test_signal_storm.py`` runs a small storm in ``make test``; the issue's
100 per node is this script::

    .venv/bin/python tests/chaos/storm.py --per-node 100 --out benchmarks/results/storm.json
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import random
import signal
import subprocess
import sys
import threading
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

#: The process rule's bound on the time from a stop signal to the exit.
EXIT_BOUND_S = 2.0
#: A node that is still running this long after the signal is killed (and fails).
KILL_AFTER_S = 10.0
#: How long a node may take to print its ready line.
READY_TIMEOUT_S = 40.0
#: Share of runs whose signal lands during start-up (imports, build) instead of after ready.
STARTUP_SHARE = 0.3
#: Share of runs that get a second signal 0-60 ms after the first (a double Ctrl-C, D16).
DOUBLE_SHARE = 0.5
DOUBLE_GAP_S = (0.0, 0.06)
#: After ready the signal comes within this window (the peer is connected by then).
AFTER_READY_S = (0.0, 0.5)
#: Start-up moments: uniform over this window after the spawn (the imports and the build).
STARTUP_S = (0.0, 1.5)
#: The peer's get_parameters calls: one at a time, each waited for at most this long.
PEER_CALL_TIMEOUT_S = 1.0
VENT_LINE = "shutting down: shutdown: venting"
READY_LINE = "ready:"

FAST_MOCK = ["-p", "mock.speed_mm_per_s:=800.0", "-p", "mock.homing_speed_mm_per_s:=800.0"]
#: node -> (module, extra ros args, the topic the peer subscribes to, its type)
NODES: dict[str, tuple[str, list[str], str, str]] = {
    "driver": ("vel_gripper_driver", FAST_MOCK, "pressure", "sensor_msgs/msg/FluidPressure"),
    "sim": ("vel_gripper_sim", [], "joint_states", "sensor_msgs/msg/JointState"),
    "controller": (
        "vel_gripper_controller",
        [],
        "estimated_joint_states",
        "sensor_msgs/msg/JointState",
    ),
}


@dataclass
class Run:
    node: str
    index: int
    signals: list[str]
    gap_s: float  # between the two signals (0 for one)
    moment: str  # "start-up" or "after ready"
    delay_s: float  # after the spawn (start-up) or after the ready line
    ready: bool  # the node printed its ready line before the signal
    exit_code: int | None
    exit_s: float | None  # from the first signal to the exit
    traceback: bool
    vented: bool | None  # driver only: the vent line (required once its hardware ran)
    failure: str  # "" when the run held

    @property
    def failed(self) -> bool:
        return bool(self.failure)


class Peer:
    """One rclpy node in this process that connects to each storm target."""

    def __init__(self) -> None:
        import rclpy  # noqa: PLC0415

        from vel_gripper_common.spin import SpinThread  # noqa: PLC0415

        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self._spin = SpinThread(self.context, name="storm_peer")
        self.node = self._spin.node(f"storm_peer_{os.getpid()}")
        self._rclpy = rclpy

    def connect(self, topic: str, type_name: str, node_fqn: str) -> tuple[Any, threading.Event]:
        """Subscribe to ``topic`` and call ``node_fqn``'s get_parameters in a loop until
        the returned event is set; returns (the handles to close, the event)."""
        import importlib  # noqa: PLC0415

        from rcl_interfaces.srv import GetParameters  # noqa: PLC0415
        from rclpy.qos import qos_profile_sensor_data  # noqa: PLC0415

        package, _, name = type_name.split("/")
        msg_type = getattr(importlib.import_module(f"{package}.msg"), name)
        sub = self.node.create_subscription(
            msg_type, topic, lambda _m: None, qos_profile_sensor_data
        )
        client = self.node.create_client(GetParameters, f"{node_fqn}/get_parameters")
        done = threading.Event()

        def calls() -> None:
            while not done.is_set():
                if not client.wait_for_service(timeout_sec=0.1):
                    continue
                replied = threading.Event()
                future = client.call_async(GetParameters.Request(names=["use_sim_time"]))
                future.add_done_callback(lambda _f, r=replied: r.set())
                replied.wait(PEER_CALL_TIMEOUT_S)

        caller = threading.Thread(target=calls, daemon=True)
        caller.start()
        return (sub, client, caller), done

    def disconnect(self, handles: Any, done: threading.Event) -> None:
        sub, client, caller = handles
        done.set()
        caller.join(PEER_CALL_TIMEOUT_S + 1.0)
        with self._spin.paused():  # the subscription's event handlers are waitables
            self.node.destroy_subscription(sub)
            self.node.destroy_client(client)

    def close(self) -> None:
        self._spin.close()
        self._rclpy.try_shutdown(context=self.context)


class Output:
    """A child's merged output, read on a thread; ``wait_for`` a line."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        self._thread = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._thread.start()

    def _read(self, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            self._queue.put(line)
        self._queue.put(None)

    def wait_for(self, words: str, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while not any(words in x for x in self.lines):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            try:
                line = self._queue.get(timeout=remaining)
            except queue.Empty:
                return False
            if line is None:
                return False
            self.lines.append(line)
        return True

    def rest(self) -> str:
        self._thread.join(KILL_AFTER_S)
        while not self._queue.empty():
            line = self._queue.get()
            if line is not None:
                self.lines.append(line)
        return "".join(self.lines)


def spawn(
    node: str, namespace: str, *ros_args: str, as_launched: bool = True
) -> subprocess.Popen[str]:
    """The node as the launcher starts it (its preexec: signals held, parent death), or
    as from a shell (``as_launched=False``)."""
    from vel_gripper_common.process import child_preexec  # noqa: PLC0415

    module, extra, _topic, _type = NODES[node]
    cmd = [sys.executable, "-m", module, "--ros-args", "-r", f"__ns:={namespace}"]
    return subprocess.Popen(
        [*cmd, *extra, *ros_args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
        start_new_session=True,
        # As the launcher: no lock, no import in it.
        preexec_fn=child_preexec() if as_launched else None,  # noqa: PLW1509
    )


def storm_run(peer: Peer, node: str, index: int, rng: random.Random) -> Run:
    """One node, one or two signals at a random moment; what happened."""
    first = rng.choice((signal.SIGTERM, signal.SIGINT))
    sigs = [first]
    gap_s = 0.0
    if rng.random() < DOUBLE_SHARE:
        sigs.append(rng.choice((signal.SIGTERM, signal.SIGINT)))
        gap_s = rng.uniform(*DOUBLE_GAP_S)
    during_startup = rng.random() < STARTUP_SHARE
    delay_s = rng.uniform(*(STARTUP_S if during_startup else AFTER_READY_S))
    namespace = f"/storm_{os.getpid()}_{node}_{index}"
    _module, _extra, topic, type_name = NODES[node]
    proc = spawn(node, namespace)
    out = Output(proc)
    handles, done = peer.connect(f"{namespace}/{topic}", type_name, f"{namespace}/{node}")
    try:
        if during_startup:
            time.sleep(delay_s)  # the random moment itself, not a wait for a state
            ready = any(READY_LINE in x for x in out.lines)
        else:
            ready = out.wait_for(READY_LINE, READY_TIMEOUT_S)
            time.sleep(delay_s)
        t0 = time.monotonic()
        proc.send_signal(sigs[0])
        if len(sigs) == 2:
            time.sleep(gap_s)
            proc.send_signal(sigs[1])
        try:
            code: int | None = proc.wait(KILL_AFTER_S)
            exit_s: float | None = time.monotonic() - t0
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            code, exit_s = None, None
    finally:
        peer.disconnect(handles, done)
    text = out.rest()
    started = any(READY_LINE in x for x in out.lines)
    vented = (VENT_LINE in text) if node == "driver" else None
    failure = _judge(
        node, code, exit_s, "Traceback" in text, started, vented, during_startup, ready
    )
    if failure:
        failure += f"; output tail: {text[-600:]!r}"
    return Run(
        node,
        index,
        [s.name for s in sigs],
        round(gap_s, 4),
        "start-up" if during_startup else "after ready",
        round(delay_s, 4),
        ready,
        code,
        None if exit_s is None else round(exit_s, 3),
        "Traceback" in text,
        vented,
        failure,
    )


def _judge(
    node: str,
    code: int | None,
    exit_s: float | None,
    traceback: bool,
    started: bool,
    vented: bool | None,
    during_startup: bool,
    ready: bool,
) -> str:
    if code is None:
        return f"still running {KILL_AFTER_S} s after the signal (killed)"
    if code != 0:
        return f"exit code {code}"
    if traceback:
        return "traceback in the output"
    if not during_startup and not ready:
        return f"no ready line within {READY_TIMEOUT_S} s"
    if node == "driver" and started and not vented:
        return "the driver ran its hardware but did not log the vent"
    return ""  # the exit time is a figure: summary() counts the slow exits


def storm(per_node: int, seed: int, nodes: tuple[str, ...] = tuple(NODES)) -> list[Run]:
    """``per_node`` runs of each node, interleaved, with ``random.Random(seed)``."""
    rng = random.Random(seed)
    peer = Peer()
    runs = []
    try:
        for index in range(per_node):
            for node in nodes:
                runs.append(storm_run(peer, node, index, rng))
    finally:
        peer.close()
    return runs


def summary(runs: list[Run], seed: int) -> dict[str, Any]:
    """k of n per node and per moment, exit times (median, max), the failures."""
    per_node: dict[str, Any] = {}
    for node in sorted({r.node for r in runs}):
        mine = [r for r in runs if r.node == node]
        times = sorted(r.exit_s for r in mine if r.exit_s is not None)
        per_node[node] = {
            "runs": len(mine),
            "failures": sum(r.failed for r in mine),
            "start_up_runs": sum(r.moment == "start-up" for r in mine),
            "doubled_runs": sum(len(r.signals) == 2 for r in mine),
            "non_zero_exits": sum(r.exit_code != 0 for r in mine),
            "tracebacks": sum(r.traceback for r in mine),
            "exit_median_s": times[len(times) // 2] if times else None,
            "slow_exits": sum(t > EXIT_BOUND_S for t in times),
            "exit_max_s": times[-1] if times else None,
            "vented": sum(bool(r.vented) for r in mine) if node == "driver" else None,
        }
    return {
        "seed": seed,
        "exit_bound_s": EXIT_BOUND_S,
        "nodes": per_node,
        "failures": [asdict(r) for r in runs if r.failed],
    }


def report(result: dict[str, Any]) -> str:
    lines = [f"signal storm, seed {result['seed']}:"]
    for node, s in result["nodes"].items():
        lines.append(
            f"  {node}: {s['failures']} of {s['runs']} failed ({s['start_up_runs']} during "
            f"start-up, {s['doubled_runs']} doubled; {s['non_zero_exits']} non-zero exits, "
            f"{s['tracebacks']} tracebacks); exit median {s['exit_median_s']} s, "
            f"max {s['exit_max_s']} s, {s['slow_exits']} over {result['exit_bound_s']} s"
            + (f"; vented {s['vented']}" if s["vented"] else "")
        )
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--per-node", type=int, default=100)
    parser.add_argument("--seed", type=int, default=None, help="default: from the clock")
    parser.add_argument("--out", type=Path, default=Path("out/storm.json"))
    args = parser.parse_args()
    from vel_gripper_common.domains import isolate_ros_domain  # noqa: PLC0415

    isolate_ros_domain()
    seed = args.seed if args.seed is not None else int(time.time())
    t0 = time.monotonic()
    result = summary(storm(args.per_node, seed), seed)
    result["wall_s"] = round(time.monotonic() - t0, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(report(result))
    print(f"wrote {args.out} ({result['wall_s']} s)")
    slow = sum(s["slow_exits"] for s in result["nodes"].values())
    return 1 if result["failures"] or slow else 0


if __name__ == "__main__":
    raise SystemExit(main())
