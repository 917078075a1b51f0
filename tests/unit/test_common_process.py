"""StopSignals: a signal stops the spin thread cleanly; a dying executor is reported."""

import os
import signal
import threading

import pytest

from vel_gripper_common.process import StopSignals


class BlockingExecutor:
    """Spins until shutdown, like an rclpy executor with nothing to do."""

    def __init__(self, fail: BaseException | None = None) -> None:
        self._down = threading.Event()
        self.fail = fail
        self.spin_thread: threading.Thread | None = None

    def spin(self) -> None:
        self.spin_thread = threading.current_thread()
        if self.fail:
            raise self.fail
        self._down.wait(10.0)

    def shutdown(self, timeout_sec=None):
        self._down.set()
        return True


@pytest.fixture
def signals():
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield StopSignals()
    for s, handler in previous.items():
        signal.signal(s, handler)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_the_spin_and_names_itself(signals, sig):
    executor = BlockingExecutor()
    threading.Timer(0.2, os.kill, (os.getpid(), sig)).start()
    signals.spin(executor)
    assert signals.received is sig
    assert executor._down.is_set()
    assert executor.spin_thread is not threading.main_thread()


def test_a_signal_during_start_up_acts_on_release(signals):
    with signals.held():
        # Directed at this (main) thread: a process-directed kill could be taken by any
        # other thread of the test process that does not block it.
        signal.pthread_kill(threading.main_thread().ident, signal.SIGTERM)
        assert not signals.stop.is_set()  # held: nothing ran yet
    assert signals.received is signal.SIGTERM
    signals.spin(BlockingExecutor())  # returns at once


def test_an_executor_that_dies_is_re_raised(signals):
    with pytest.raises(RuntimeError, match="callback blew up"):
        signals.spin(BlockingExecutor(fail=RuntimeError("callback blew up")))
