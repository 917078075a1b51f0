"""SIGKILL and restart (issue 12 item 8; D7): each node killed with the others running
(they survive, the restarted one comes back ready), the launcher killed (no orphans), and
readiness that another process's node cannot satisfy. Prints the times."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import replace

import pytest
from harness import wait_until
from storm import KILL_AFTER_S, READY_LINE, READY_TIMEOUT_S, Output, spawn

from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig, LaunchError

pytestmark = [pytest.mark.chaos, pytest.mark.timeout(300)]

NS = f"/kill_restart_{os.getpid()}"
SCENE = ["sim.object=none", "sim.opening_m=0.25"]
KILL_TIMEOUT_S = 5.0


class Lines:
    """The launcher's output, kept (it writes line by line)."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def write(self, text: str) -> None:
        self.lines.append(text)

    def flush(self) -> None:
        pass

    def has(self, words: str) -> bool:
        return any(words in x for x in self.lines)


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] == "Z"
    except FileNotFoundError:
        return True


def test_each_node_killed_comes_back_ready_and_the_others_survive():
    config = LaunchConfig.load(DEFAULT_CONFIG, SCENE)
    figures = []
    with Launch(replace(config, namespace=f"{NS}_each")) as launch:
        for name in ("driver", "sim", "controller"):
            old = launch.processes[name]
            old.popen.send_signal(signal.SIGKILL)
            assert old.popen.wait(KILL_TIMEOUT_S) == -signal.SIGKILL
            others = [n for n in launch.processes if n != name]
            assert [d[0] for d in launch.dead()] == [name]  # the others still run
            t0 = time.monotonic()
            launch.start(name)
            # The killed node's graph entry lingers (its DDS lease): it must not count.
            launch.wait_ready([name])
            figures.append((name, round(time.monotonic() - t0, 2)))
            assert launch.dead() == [], launch.dead()
            assert all(launch.processes[n].exit_code() is None for n in others)
    print(f"SIGKILL and restart, (node, restart-to-ready s): {figures}")


def test_readiness_is_not_satisfied_by_another_processs_node():
    """A test passed readiness on another (live) driver's services while its own child was
    still starting. Now the node on the graph must be the child's: here the child refuses
    to run beside that driver (D4), and the launch says so instead of "ready"."""
    ns = f"{NS}_other"
    other = spawn("driver", ns)
    out = Output(other)
    try:
        assert out.wait_for(READY_LINE, READY_TIMEOUT_S), out.rest()
        lines = Lines()
        # The twin must be discovered within the duplicate check: 3 s (the default) was
        # too short beside a CI run and `make bench` (load average 8 on 2 cores).
        config = LaunchConfig.load(DEFAULT_CONFIG, [*SCENE, "driver.duplicate_check_s=10.0"])
        nodes = tuple(replace(n, enabled=n.name == "driver") for n in config.nodes)
        t0 = time.monotonic()
        with (
            pytest.raises(LaunchError, match=r"node 'driver' \(pid \d+\) exited with code 1"),
            Launch(replace(config, namespace=ns, nodes=nodes), out=lines),
        ):
            pass
        print(
            f"beside a running driver: refused, launch failed after {time.monotonic() - t0:.2f} s"
        )
        assert lines.has(f"another {ns}/driver is already running (pid {other.pid})")
        assert other.poll() is None  # the first one is untouched
    finally:
        other.send_signal(signal.SIGTERM)
        assert other.wait(KILL_TIMEOUT_S) == 0, out.rest()


def test_sigkill_of_the_launcher_leaves_no_orphans():
    """D7: the driver and the sim kept running after ``kill -9`` of the launcher."""
    cmd = [sys.executable, "-m", "vel_gripper_bringup", "launch", "--namespace", f"{NS}_orphans"]
    cmd += [f"--set={s}" for s in SCENE]
    launcher = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    out = Output(launcher)
    assert out.wait_for("launch: ready", READY_TIMEOUT_S * 2), out.rest()
    ready = next(x for x in out.lines if "launch: ready" in x)
    pids = [int(p) for p in re.findall(r"\(pid (\d+)\)", ready)]
    assert len(pids) == 3, ready
    t0 = time.monotonic()
    launcher.kill()
    launcher.wait(KILL_TIMEOUT_S)
    try:
        # Not hung: the exit time (1.1 s measured quiet) is printed, a speed figure.
        wait_until(lambda: all(_gone(p) for p in pids), KILL_AFTER_S, "children to exit")
        gone_s = time.monotonic() - t0
    finally:
        for pid in pids:
            if not _gone(pid):
                os.kill(pid, signal.SIGKILL)
    out.rest()
    # (Their output went to the dead launcher's pipe: the vent line cannot be seen here.)
    print(f"D7: {len(pids)} children gone {gone_s:.2f} s after SIGKILL of the launcher")
