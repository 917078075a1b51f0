"""StopSignals: a signal stops the spin thread cleanly; a dying executor is reported;
repeats are counted, never acted on; child_preexec ties a child to its parent."""

import signal
import subprocess
import sys
import threading
import time

import pytest
from harness import wait_until

from vel_gripper_common.process import StopSignals, child_preexec

#: Bound of every wait here.
WAIT_S = 10.0


class BlockingExecutor:
    """Spins until shutdown, like an rclpy executor with nothing to do."""

    def __init__(self, fail: BaseException | None = None) -> None:
        self._down = threading.Event()
        self.fail = fail
        self.spin_thread: threading.Thread | None = None
        self.spinning_at_stop: bool | None = None

    def spin(self) -> None:
        self.spin_thread = threading.current_thread()
        if self.fail:
            raise self.fail
        self._down.wait(WAIT_S)

    def shutdown(self, timeout_sec=None):
        self._down.set()
        return True


@pytest.fixture
def signals():
    catcher = StopSignals(armed=True)  # never the immediate exit: this is pytest
    yield catcher
    catcher.restore()


def _kill_main_later(sig: signal.Signals, delay_s: float = 0.2) -> None:
    # Directed at the main thread: a process-directed kill could be taken by any other
    # thread of the test process.
    main = threading.main_thread().ident
    threading.Timer(delay_s, signal.pthread_kill, (main, sig)).start()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_the_spin_after_on_stop_and_names_itself(signals, sig):
    executor = BlockingExecutor()

    def on_stop() -> None:
        executor.spinning_at_stop = not executor._down.is_set()

    _kill_main_later(sig)
    assert signals.spin(executor, on_stop) is None
    assert signals.received is sig
    assert executor.spinning_at_stop is True  # on_stop ran while the executor still spun
    assert executor._down.is_set()
    assert executor.spin_thread is not threading.main_thread()


def test_a_signal_before_the_spin_ends_it_at_once(signals):
    signal.pthread_kill(threading.main_thread().ident, signal.SIGTERM)
    t0 = time.monotonic()
    signals.spin(BlockingExecutor())
    assert signals.received is signal.SIGTERM and time.monotonic() - t0 < 1.0


def test_repeated_signals_are_counted_and_the_first_one_wins(signals):
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGINT):
        signal.pthread_kill(threading.main_thread().ident, sig)
    assert signals.wait(0.0)
    assert signals.received is signal.SIGINT and signals.count == 3


def test_an_executor_that_dies_is_returned(signals):
    failure = signals.spin(BlockingExecutor(fail=RuntimeError("callback blew up")))
    assert isinstance(failure, RuntimeError) and "blew up" in str(failure)
    assert not signals.stopped


def test_run_returns_the_outcome_or_stops_waiting_on_a_signal(signals):
    _thread, done = signals.run(lambda: 42, "quick")
    assert done.result(0) == 42 and not signals.stopped
    _kill_main_later(signal.SIGTERM)
    never = threading.Event()
    thread, pending = signals.run(lambda: never.wait(WAIT_S), "slow")
    assert signals.received is signal.SIGTERM and not pending.done()
    never.set()
    thread.join(WAIT_S)


#: A child as every project executable is: it catches the stop signals, exits 0 on one.
CAUGHT_STOP = (
    "from vel_gripper_common.process import catch_stop_signals\n"
    f"raise SystemExit(0 if catch_stop_signals().wait({WAIT_S * 6}) else 3)\n"
)


def test_a_child_gets_sigterm_when_its_parent_dies():
    """D7: the launcher's children outlived a SIGKILL of it."""
    code = (
        "import subprocess, sys\n"
        "from vel_gripper_common.process import child_preexec\n"
        f"c = subprocess.Popen([sys.executable, '-c', {CAUGHT_STOP!r}],"
        " preexec_fn=child_preexec())\n"
        "print(c.pid, flush=True)\n"
        "import time; time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert parent.stdout is not None
    child = int(parent.stdout.readline())
    parent.kill()
    parent.wait(WAIT_S)
    wait_until(lambda: not _running(child), WAIT_S, f"child {child} to die with its parent")


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_a_signal_before_anything_started_exits_0_at_once():
    """D17: a SIGTERM during the imports (seconds of them) ended the process with -15."""
    code = (
        "import signal, time\n"
        "from vel_gripper_common.process import catch_stop_signals\n"
        "catch_stop_signals()\n"
        "signal.raise_signal(signal.SIGTERM)\n"
        "time.sleep(60)\n"
    )
    t0 = time.monotonic()
    done = subprocess.run([sys.executable, "-c", code], timeout=WAIT_S, check=False)
    assert done.returncode == 0 and time.monotonic() - t0 < WAIT_S


def test_child_preexec_holds_the_stop_signals_until_the_child_catches_them():
    code = (
        "import signal, sys\n"
        "blocked = signal.pthread_sigmask(signal.SIG_BLOCK, [])\n"
        "print(signal.SIGTERM in blocked and signal.SIGINT in blocked)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        preexec_fn=child_preexec(),
        capture_output=True,
        text=True,
        timeout=WAIT_S,
        check=True,
    )
    assert out.stdout.strip() == "True"
    assert signal.SIGTERM not in signal.pthread_sigmask(signal.SIG_BLOCK, [])


def test_an_rcl_argument_error_becomes_one_line_naming_the_argument():
    from vel_gripper_common.process import ARGUMENT_EXCERPT_CHARS, argument_error  # noqa: PLC0415

    rcl = (
        "failed to initialize rcl: Couldn't parse remap rule: '-r bad'. Error: Expected "
        "lexeme type (19) not found, search ended at index 3, at /project/src/rcl/lexer.c:9"
    )
    line = argument_error(rcl)
    assert line == (
        "invalid command-line argument '-r bad': couldn't parse remap rule (Expected lexeme "
        "type (19) not found, search ended at index 3)"
    )
    huge = "-p object:={" + "x" * 5000 + "\n}"
    line = argument_error(f"Couldn't parse parameter override rule: '{huge}'. Error: Unknown")
    assert "\n" not in line and len(line) < ARGUMENT_EXCERPT_CHARS + 300
    assert argument_error("something else").startswith("invalid command-line arguments: ")


def test_a_teardown_that_hangs_ends_the_process_with_its_code_and_says_why():
    """A sim once sat 20 s in rclpy.try_shutdown after SIGINT: the teardown is bounded."""
    code = (
        "import time\n"
        "from vel_gripper_common.process import _exit_if_stuck\n"
        "with _exit_if_stuck(0.2, 0, 'node teardown'):\n"
        "    time.sleep(30)\n"
    )
    t0 = time.monotonic()
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=10, check=False
    )
    assert out.returncode == 0
    assert "node teardown did not return within 0.2 s; exiting" in out.stderr
    assert time.monotonic() - t0 < 5.0  # not the 30 s of the hang


def test_run_node_returns_only_once_the_executor_thread_has_left_rclpy():
    """A daemon executor thread still inside rclpy's wait when the interpreter finalizes
    aborts the process (rclpy#1484; a sim exited -6 once in 6 under CI load). An executor
    whose spin outlives the stop's join (0.5 s) is joined after rcl's shutdown."""
    code = (
        "import signal, threading, time\n"
        "from vel_gripper_common.process import EXECUTOR_STOP_TIMEOUT_S, run_node\n"
        "class Late:\n"
        "    def __init__(self):\n"
        "        self.down, self.thread = threading.Event(), None\n"
        "    def spin(self):\n"
        "        self.thread = threading.current_thread()\n"
        "        self.down.wait(30)\n"
        "        time.sleep(EXECUTOR_STOP_TIMEOUT_S + 0.3)  # its wait ends late\n"
        "    def shutdown(self, timeout_sec=None):\n"
        "        self.down.set()\n"
        "        return False\n"
        "class Node:\n"
        "    def destroy_node(self):\n"
        "        pass\n"
        "executor = Late()\n"
        "code = run_node(lambda: (Node(), executor),"
        " on_ready=lambda: signal.raise_signal(signal.SIGTERM))\n"
        "print(code, executor.thread.is_alive(), flush=True)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=WAIT_S, check=False
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["0", "False"], out.stdout + out.stderr[-2000:]
