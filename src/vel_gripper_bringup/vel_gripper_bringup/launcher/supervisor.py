"""The launched processes: start, readiness wait, supervision and the ordered teardown."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from contextlib import suppress
from typing import TextIO

from vel_gripper_bringup.launcher.config import UNCONFIGURED, LaunchConfig, LaunchError, NodeSpec
from vel_gripper_bringup.launcher.readiness import (
    CHILD,
    POLL_S,
    Expectation,
    expectations,
    open_probe,
)
from vel_gripper_common.modes import GripperMode
from vel_gripper_common.names import service_path
from vel_gripper_common.process import StopSignals, catch_stop_signals, child_preexec

#: After SIGINT a node gets this long to vent and exit, then SIGTERM, then SIGKILL
#: (the process rule: every node exits within 2 s).
STOP_TIMEOUT_S = 3.0


class NodeProcess:
    """One running node and the thread that relays its output."""

    def __init__(
        self,
        spec: NodeSpec,
        namespace: str,
        env: dict[str, str],
        out: TextIO,
        label: str = "",
    ) -> None:
        self.spec = spec
        self.namespace = namespace
        self.label = label or spec.name  # "driver", or "left_hand/driver" of several
        self.stopping = False
        self.popen = subprocess.Popen(
            spec.command(namespace),
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
            start_new_session=True,  # we forward signals ourselves
            # Dies with us; stop signals held until it catches them. Safe with our relay
            # threads: it only masks signals and calls prctl (no lock, no import).
            preexec_fn=child_preexec(),  # noqa: PLW1509
        )
        self._relay = threading.Thread(target=self._pump, args=(out,), daemon=True)
        self._relay.start()

    def _pump(self, out: TextIO) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            out.write(f"[{self.label}] {line}")
            out.flush()

    @property
    def pid(self) -> int:
        return self.popen.pid

    def exit_code(self) -> int | None:
        return self.popen.poll()

    def signal(self, sig: signal.Signals) -> None:
        """Send ``sig`` unless it has exited (then it is a stop already under way)."""
        self.stopping = True
        if self.popen.poll() is None:
            self.popen.send_signal(sig)

    def finish(self) -> int:
        """Wait for the exit (it was sent SIGKILL, or has exited); the exit code."""
        code = self.popen.wait()
        self._relay.join(timeout=1.0)
        return code


class Launch:
    """Start, check and stop the nodes of a :class:`LaunchConfig`: one gripper's, or each
    gripper's of ``config.grippers`` (keys ``"<gripper>/<node>"``), under one readiness
    wait and one teardown."""

    def __init__(self, config: LaunchConfig, out: TextIO = sys.stdout) -> None:
        self.config = config
        self.out = out
        self.grippers = config.gripper_configs()
        self.processes: dict[str, NodeProcess] = {}
        self.env = dict(os.environ, PYTHONUNBUFFERED="1")
        if config.ros_domain_id is not None:
            self.env["ROS_DOMAIN_ID"] = str(config.ros_domain_id)

    @property
    def domain_id(self) -> int:
        return int(self.env.get("ROS_DOMAIN_ID", "0"))

    @staticmethod
    def key(gripper: str, node: str) -> str:
        """The process key of ``node`` of ``gripper`` ("" for a one-gripper launch)."""
        return f"{gripper}/{node}" if gripper else node

    def namespaces(self) -> dict[str, str]:
        """Gripper name ("" for one) -> its namespace."""
        return {name: config.namespace for name, config in self.grippers}

    def start(self, name: str | None = None) -> None:
        """Start every enabled node, or just the one of key ``name`` (e.g. to restart it)."""
        for gripper, config in self.grippers:
            for spec in config.nodes:
                key = self.key(gripper, spec.name)
                if (name is None and spec.enabled) or name == key:
                    self.processes[key] = NodeProcess(
                        spec, config.namespace, self.env, self.out, key
                    )
        if name is not None and name not in self.processes:
            raise LaunchError(f"no node {name!r} in the launch config")

    def dead(self) -> list[tuple[str, int, int]]:
        """(key, pid, exit code) of every node that exited without being told to."""
        return [
            (name, p.pid, code)
            for name, p in self.processes.items()
            if not p.stopping and (code := p.exit_code()) is not None
        ]

    def wait_ready(
        self,
        names: Sequence[str] | None = None,
        timeout_s: float | None = None,
        signals: StopSignals | None = None,
    ) -> None:
        """Block until the nodes (keys, default all started) are ready; LaunchError naming
        what is missing, or who died. Each gripper's nodes are checked in its namespace, a
        ``heard_from`` against its own nodes.

        Returns early, not ready, once ``signals`` has a stop signal."""
        timeout = self.config.ready_timeout_s if timeout_s is None else timeout_s
        keys = list(names or self.processes)
        procs = {k: self.processes[k] for k in keys}
        with open_probe(self.domain_id) as probe:
            pending = {}
            for key, proc in procs.items():
                peers = [p.spec for p in self.processes.values() if p.namespace == proc.namespace]
                running = {spec.name for spec in peers}
                silent = frozenset(s.name for s in peers if s.ready.lifecycle == UNCONFIGURED)
                pending[key] = [
                    Expectation(CHILD, service_path(proc.namespace, proc.spec.name)),
                    *expectations(proc.spec, proc.namespace, running, silent),
                ]
            pids = {k: p.pid for k, p in procs.items()}
            deadline = time.monotonic() + timeout
            while signals is None or not signals.stopped:
                # Who died comes first: another process may offer a dead child's services.
                died = [d for d in self.dead() if d[0] in pending]
                if died:
                    raise LaunchError(
                        "; ".join(
                            f"node {n!r} (pid {pid}) exited with code {c}" for n, pid, c in died
                        )
                        + " before it was ready"
                    )
                for name in list(pending):
                    pending[name] = probe.missing(pending[name], pids[name])
                    if not pending[name]:
                        del pending[name]
                if not pending:
                    return
                if time.monotonic() > deadline:
                    missing = "; ".join(
                        f"{n}: {', '.join(map(str, m))}" for n, m in pending.items()
                    )
                    raise LaunchError(f"not ready after {timeout:g} s, missing {missing}")
                probe.wait(POLL_S)

    def stop(
        self, names: Sequence[str] | None = None, timeout_s: float = STOP_TIMEOUT_S
    ) -> dict[str, int]:
        """Stop nodes (all by default): SIGINT to each (last started first), then SIGTERM,
        then SIGKILL to those still running after ``timeout_s`` each; their exit codes."""
        procs = [self.processes[n] for n in reversed(list(names or self.processes))]
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            running = [p for p in procs if p.exit_code() is None]
            for proc in running:
                proc.signal(sig)
            deadline = time.monotonic() + timeout_s
            for proc in running:
                with suppress(subprocess.TimeoutExpired):
                    proc.popen.wait(timeout=max(0.0, deadline - time.monotonic()))
        return {p.label: p.finish() for p in procs}

    def __enter__(self) -> Launch:
        self.start()
        try:
            self.wait_ready()
        except BaseException:
            self.stop()
            raise
        return self

    def __exit__(self, *_exc: object) -> None:
        self.stop()


def _set_mode(namespace: str, mode: str) -> str | None:
    """Ask the driver for ``mode``; None if done, else why not."""
    from vel_gripper_bringup.client import GripperClient, GripperUnavailableError  # noqa: PLC0415

    try:
        with GripperClient(namespace) as client:
            reply = client.set_tip_mode(mode == GripperMode.TIP)
    except GripperUnavailableError as exc:
        return str(exc)
    return None if reply.success else reply.message


def run(config: LaunchConfig, out: TextIO = sys.stdout, mode: str | None = None) -> int:
    """Launch, wait until ready, supervise until a signal or a death; the exit code
    (0 after SIGINT/SIGTERM with every node stopped cleanly, at any moment)."""
    signals = catch_stop_signals()
    signals.arm()  # children from here on: a stop signal stops them in order
    launch = Launch(config, out)
    try:
        launch.start()
        try:
            launch.wait_ready(signals=signals)
        except LaunchError as exc:
            if not signals.stopped:
                print(f"launch: {exc}", file=sys.stderr)
                launch.stop()
                return 1
        if not signals.stopped:
            for namespace in launch.namespaces().values():
                names = ", ".join(
                    f"{p.spec.name} (pid {p.pid})"
                    for p in launch.processes.values()
                    if p.namespace == namespace
                )
                print(f"launch: ready in {namespace} on ROS domain {launch.domain_id}: {names}")
            for namespace in launch.namespaces().values():
                if mode is not None and (why := _set_mode(namespace, mode)):
                    print(f"launch: mode {mode} not set in {namespace}: {why}", file=sys.stderr)
                    launch.stop()
                    return 1
        while not signals.wait(POLL_S):
            died = launch.dead()
            if died:
                for name, pid, code in died:
                    print(
                        f"launch: node {name!r} (pid {pid}) exited unexpectedly with code {code}",
                        file=sys.stderr,
                    )
                launch.stop()
                return 1
        codes = launch.stop()
        why = signals.received.name if signals.received else "stop"
        bad = {n: c for n, c in codes.items() if c != 0}
        if bad:
            print(f"launch: on {why}, nodes exited non-zero: {bad}", file=sys.stderr)
            return 1
        print(f"launch: on {why}, all nodes stopped cleanly")
        return 0
    finally:
        launch.stop()  # whatever ended the run: no child outlives it (no-op once stopped)
        signals.ignore_from_now()
