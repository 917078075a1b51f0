"""The one set of test helpers: a fake clock, a bounded wait, a service call, a child
process, and the launched stack with its client (module fixtures for integration tests)."""

from __future__ import annotations

import os
import queue
import re
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

#: Default bound of every wait in the tests.
WAIT_S = 10.0
POLL_S = 0.01
#: A child process's start-up line, and its exit after a signal.
PROCESS_READY_S = 20.0
PROCESS_EXIT_S = 10.0
#: Driver arguments for its serial backend on the emulator *process*: that is Python on a
#: shared 2-core machine, and under load (a test run beside the CI runs and `make bench`)
#: its reply came later than the default 3 x 0.1 s, so the driver latched comm_loss
#: ("partial line"); a real device answers in milliseconds.
EMULATOR_REPLY_TIMEOUT = "serial.reply_timeout_s:=0.5"
EMULATOR_SERIAL_ARGS = ("-p", EMULATOR_REPLY_TIMEOUT)
#: Launcher override for tests whose controller streams setpoints: a watchdog of 2 s
#: instead of 0.5 s. Beside the CI runs and a benchmark the controller process was starved
#: past 0.5 s and the driver latched setpoint_watchdog between two goals (as a real driver
#: must); the watchdog itself is tested at 0.3 s in tests/node (a process of its own here).
LOADED_WATCHDOG = "driver.setpoint_timeout_s=2.0"
#: The sim's first joint_states after the launcher reported the stack ready.
JOINT_STATES_WAIT_S = 10.0


class FakeClock:
    """A clock for injected ``clock=`` arguments: it moves only when the test moves it."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, dt_s: float) -> float:
        self.t += dt_s
        return self.t


def wait_until(
    predicate: Callable[[], Any],
    timeout_s: float = WAIT_S,
    what: str = "condition",
    *,
    condition: threading.Condition | None = None,
) -> Any:
    """Wait until ``predicate()`` is truthy and return its value; AssertionError naming ``what``.

    With ``condition``, a notify wakes the wait early; the predicate runs without it held.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        if condition is None:
            time.sleep(min(remaining, POLL_S))
        else:
            with condition:
                condition.wait(min(remaining, 5 * POLL_S))


def call_client(client: Any, request: Any, timeout_s: float = WAIT_S) -> Any:
    """Call through an existing rclpy client (its node spun elsewhere); AssertionError if
    the service never appears or does not reply within ``timeout_s``."""
    name = client.srv_name
    assert client.wait_for_service(timeout_sec=timeout_s), f"service {name} not found"
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(timeout_s), f"no reply from {name} within {timeout_s} s"
    return future.result()


def call_service(
    node: Any, srv_type: Any, name: str, request: Any, timeout_s: float = WAIT_S
) -> Any:
    """Call ``name`` from ``node`` (spun elsewhere) with a client made for this one call."""
    client = node.create_client(srv_type, name)
    try:
        return call_client(client, request, timeout_s)
    finally:
        node.destroy_client(client)


def pressure_below(kpa: float) -> Callable[[Any], bool]:
    """Predicate on a GripperState: a reading exists and is below ``kpa`` (None is not 0)."""
    return lambda s: s.pressure_kpa is not None and s.pressure_kpa < kpa


def pressure_above(kpa: float) -> Callable[[Any], bool]:
    """Predicate on a GripperState: a reading exists and is above ``kpa``."""
    return lambda s: s.pressure_kpa is not None and s.pressure_kpa > kpa


class Proc:
    """A child process whose merged output is read on a thread."""

    def __init__(self, *args: str) -> None:
        self.popen = subprocess.Popen(
            [sys.executable, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        self.lines: list[str] = []
        self._queue: queue.Queue[str] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.popen.stdout is not None
        for line in self.popen.stdout:
            self._queue.put(line)

    def wait_line(self, text: str, timeout_s: float = PROCESS_READY_S) -> str:
        deadline = time.monotonic() + timeout_s
        while (remaining := deadline - time.monotonic()) > 0:
            try:
                line = self._queue.get(timeout=remaining)
            except queue.Empty:
                break
            self.lines.append(line)
            if text in line:
                return line
        raise AssertionError(f"no line with {text!r} within {timeout_s} s: {self.lines}")

    def finish(self, sig: int | None = None) -> int:
        """Send ``sig`` and wait PROCESS_EXIT_S for the exit; without one, wait for the
        process to end by itself, its start-up included (a refused driver runs its 3 s
        duplicate check first: 10 s was too short under load)."""
        if sig is not None:
            self.popen.send_signal(sig)
        try:
            code = self.popen.wait(PROCESS_EXIT_S if sig is not None else PROCESS_READY_S)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            raise
        self._reader.join(PROCESS_EXIT_S)  # EOF after exit: the tail of the output is in
        while not self._queue.empty():
            self.lines.append(self._queue.get())
        return code

    @property
    def output(self) -> str:
        return "".join(self.lines)


def launch_fixtures(namespace: str, overrides: list[str]) -> tuple[Any, Any]:
    """Module-scoped ``launch`` and ``client`` fixtures: the default config with
    ``overrides`` launched in ``namespace`` (the launcher), and a GripperClient on it once
    the sim publishes joint states. In a test module: ``launch, client =
    launch_fixtures(NAMESPACE, OVERRIDES)``."""
    # Imported here, not at the top: conftest imports this module before it isolates the
    # ROS domain, and rclpy (which the client loads) must come after that.
    from vel_gripper_bringup.client import GripperClient  # noqa: PLC0415
    from vel_gripper_bringup.launcher import DEFAULT_CONFIG, Launch, LaunchConfig  # noqa: PLC0415

    @pytest.fixture(scope="module")
    def launch() -> Iterator[Launch]:
        config = replace(LaunchConfig.load(DEFAULT_CONFIG, overrides), namespace=namespace)
        with Launch(config) as running:
            yield running

    @pytest.fixture(scope="module")
    def client(launch: Launch) -> Iterator[GripperClient]:
        with GripperClient(namespace) as c:
            c.wait_for(lambda s: s.joint_state_count > 0, JOINT_STATES_WAIT_S, "joint_states")
            yield c

    return launch, client


def readme_table(package: str) -> str:
    """The generated parameter table in ``src/<package>/README.md`` (between its
    ``parameters:begin``/``end`` markers)."""
    text = (Path(__file__).resolve().parents[1] / "src" / package / "README.md").read_text()
    found = re.search(r"<!-- parameters:begin -->\n(.*?)<!-- parameters:end -->", text, re.S)
    assert found is not None, f"{package}/README.md has no generated parameter table"
    return found.group(1)
