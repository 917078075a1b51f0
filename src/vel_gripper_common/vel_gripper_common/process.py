"""Process hygiene: the one rule for every executable of the project (the driver, the sim,
the controller, the launcher, the CLI, the test peers).

- **Catch the stop signals first.** ``catch_stop_signals()`` runs at the top of each entry
  module, before the heavy imports (rclpy, numpy): a SIGTERM during the imports then
  exits 0 instead of killing the process (-15). A launcher starts its children with the
  signals blocked (:func:`child_preexec`), so even the interpreter's own start-up is
  covered: the signal waits, pending, until the child catches it.
- **Nothing started yet: exit at once.** Until the process has something to undo (a
  DDS participant, hardware: :meth:`StopSignals.arm`), a stop signal ends it with 0 right
  away: the imports of rclpy, numpy and the model take seconds on a loaded machine.
- **Then the handler only records.** It runs on the main thread between two bytecodes,
  wherever that thread is (inside rclpy, inside a ``with lock:``), so it raises nothing
  (a KeyboardInterrupt there left half-built executors and "Exception ignored"
  tracebacks) and takes no lock (``Event.set`` there can deadlock on the lock the
  interrupted code holds). The main thread learns of the signal from a wakeup pipe.
- **Stop while the executor still spins.** :func:`run_node` spins on a thread of its own;
  on a stop signal it runs the node's ``on_stop`` hook (the driver vents, the controller
  aborts its goals) while callbacks can still send their replies, waits for the
  offloaded callbacks to reply, then shuts the executor down: a pending motion is
  answered "shutting down", and the exit takes well under 2 s.
- **A repeated signal changes nothing.** It is counted, never acted on; and once the
  node is gone the stop signals are ignored, because the interpreter's finalisation puts
  the default handlers back and a late signal then killed a driver that had vented (-2).
- **Children die with their launcher** (:func:`child_preexec`: ``PR_SET_PDEATHSIG``).
- **A bad ``--ros-args`` argument is one FATAL line** naming it, exit 1: rcl
  refuses e.g. an unquoted YAML mapping in ``-p "object:={shape: ...}"`` inside
  ``rclpy.init``, which raised an ``RCLError`` traceback after rcl's own error line.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import select
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from typing import Any, Protocol, TypeVar

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: How long offloaded callbacks get to send their replies after ``on_stop``.
DRAIN_TIMEOUT_S = 1.0
#: How long the executor (and its thread) may take to stop after that.
EXECUTOR_STOP_TIMEOUT_S = 0.5
#: The node is destroyed and rcl shut down within this, or the process exits without
#: them: a sim once sat 20 s in ``rclpy.try_shutdown`` after SIGINT (1 of 24 stops under
#: CI load, inside Fast DDS's teardown), past the process rule's 2 s. By then the node
#: has stopped, and the driver vented, so nothing is left to undo.
TEARDOWN_TIMEOUT_S = 1.0
#: The signal a child gets when its launcher dies.
PARENT_DEATH_SIGNAL = signal.SIGTERM
_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
#: rcl's "<what>: '<the argument>'. Error: <why>, at <file:line>..." in its init error.
_RCL_ARGUMENT_ERROR = re.compile(
    r"(?P<what>Couldn't parse [^:]*): '(?P<arg>.*)'\. Error: (?P<why>.*)", re.DOTALL
)
_RCL_LOCATION = re.compile(r", at [^,]*:\d+")
#: The longest excerpt of a bad argument quoted in the FATAL line.
ARGUMENT_EXCERPT_CHARS = 200
T = TypeVar("T")


class _Executor(Protocol):
    def spin(self) -> None: ...
    def shutdown(self, timeout_sec: float | None = None) -> Any: ...


class StopSignals:
    """The process's SIGINT/SIGTERM catcher; get it with :func:`catch_stop_signals`
    (main thread only: Python runs signal handlers there). Use with ``rclpy.init(...,
    signal_handler_options=SignalHandlerOptions.NO)`` so rclpy installs none of its own."""

    def __init__(self, *, armed: bool = False) -> None:
        self.armed = armed  # False: a stop signal exits 0 at once (see arm())
        self.received: signal.Signals | None = None  # the first stop signal
        self.count = 0  # every stop signal, repeats included
        self.executor_thread: threading.Thread | None = None  # the one spin() started
        self._read_fd, self._write_fd = os.pipe()
        for fd in (self._read_fd, self._write_fd):
            os.set_blocking(fd, False)
        self._previous_wakeup_fd = signal.set_wakeup_fd(self._write_fd, warn_on_full_buffer=False)
        self._previous = {sig: signal.signal(sig, self._on_signal) for sig in STOP_SIGNALS}
        # A launcher blocks them in its children until a handler exists (child_preexec).
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)

    def _on_signal(self, signum: int, _frame: object) -> None:
        if not self.armed:
            os._exit(0)  # nothing to undo yet, nothing to flush that matters
        self.count += 1
        self._record(signum)

    def arm(self) -> None:
        """The process is about to hold something to undo (a DDS participant, hardware):
        from now on a stop signal is recorded for an orderly stop, not an immediate exit."""
        self.armed = True

    def _record(self, signum: int) -> None:
        if self.received is None:
            self.received = signal.Signals(signum)

    @property
    def stopped(self) -> bool:
        return self.received is not None

    def wake(self) -> None:
        """Wake :meth:`wait` from any thread (e.g. the executor died)."""
        with contextlib.suppress(BlockingIOError):  # full: a wake-up is pending anyway
            os.write(self._write_fd, b"\0")

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until a stop signal or :meth:`wake`, at most ``timeout_s``; True once stopped."""
        if not self.stopped:
            select.select([self._read_fd], [], [], timeout_s)
            with contextlib.suppress(BlockingIOError):
                # The wakeup pipe carries each signal's number: read it from there, since
                # the Python handler may not have run yet when select returns.
                for byte in os.read(self._read_fd, 512):
                    if byte in STOP_SIGNALS:
                        self._record(byte)
        return self.stopped

    def ignore_from_now(self) -> None:
        """Ignore the stop signals until the process ends (call last, once stopped)."""
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)

    def restore(self) -> None:
        """Put back what was there before (tests that run inside another program)."""
        global _CATCHER  # noqa: PLW0603 - the one catcher of the process
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        signal.set_wakeup_fd(self._previous_wakeup_fd)
        os.close(self._read_fd)
        os.close(self._write_fd)
        if _CATCHER is self:
            _CATCHER = None

    def run(self, target: Callable[[], T], name: str) -> tuple[threading.Thread, Future[T]]:
        """Run ``target`` on a (daemon) thread; return once it ended or a stop signal came.

        Its outcome (value or exception) is in the future, never printed by the thread."""
        future: Future[T] = Future()

        def work() -> None:
            try:
                future.set_result(target())
            except BaseException as exc:
                future.set_exception(exc)
            finally:
                self.wake()

        thread = threading.Thread(target=work, name=name, daemon=True)
        thread.start()
        while not self.wait() and not future.done():
            pass
        return thread, future

    def spin(
        self, executor: _Executor, on_stop: Callable[[], None] | None = None
    ) -> BaseException | None:
        """Spin ``executor`` on a thread until a stop signal or its end; ``on_stop()``
        while it still spins; then shut it down. Returns what ended the spin early."""
        thread, future = self.run(executor.spin, "executor")
        self.executor_thread = thread
        try:
            if on_stop is not None:
                on_stop()
        finally:
            executor.shutdown(timeout_sec=EXECUTOR_STOP_TIMEOUT_S)
            thread.join(EXECUTOR_STOP_TIMEOUT_S)
        return future.exception(0) if future.done() else None


_CATCHER: StopSignals | None = None


def stop_requested() -> bool:
    """A stop signal has come (False in a process without a catcher, e.g. the tests):
    for start-up waits that should end early."""
    return _CATCHER is not None and _CATCHER.stopped


def catch_stop_signals() -> StopSignals:
    """The process's :class:`StopSignals`, installed on the first call (idempotent)."""
    global _CATCHER  # noqa: PLW0603 - the one catcher of the process
    if _CATCHER is None:
        _CATCHER = StopSignals()
    return _CATCHER


def child_preexec() -> Callable[[], None]:
    """A ``preexec_fn`` for ``subprocess.Popen``: the child gets SIGTERM when this thread
    (the launcher's main thread) dies, even by SIGKILL, and starts with the stop signals
    blocked, so one sent before the child's :func:`catch_stop_signals` waits for it."""
    parent = os.getpid()
    libc = ctypes.CDLL(None, use_errno=True)

    def preexec() -> None:
        signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        libc.prctl(_PR_SET_PDEATHSIG, int(PARENT_DEATH_SIGNAL), 0, 0, 0)
        if os.getppid() != parent:  # the parent died before the prctl: nobody will tell us
            os._exit(1)

    return preexec


def run_node(
    build: Callable[[], tuple[Any, _Executor]],
    *,
    args: list[str] | None = None,
    startup_errors: tuple[type[Exception], ...] = (),
    logger_name: str = "",
    on_ready: Callable[[], None] | None = None,
    on_stop: Callable[[Any], None] | None = None,
) -> int:
    """The one ``main()`` of a node process: init without rclpy's handlers, ``build()``
    the node and its executor, spin until SIGINT/SIGTERM, then ``on_stop(node)`` while
    the executor still spins (the driver vents, the controller aborts its goals), let the
    offloaded callbacks reply, stop the executor, destroy the node and shut down.

    Returns 0 after a stop signal (one during the build stops it once built), 1 when
    ``build`` raised one of ``startup_errors`` or an override names an undeclared
    parameter (either logged as fatal under ``logger_name``); any other exception
    propagates.
    """
    signals = catch_stop_signals()
    import rclpy  # noqa: PLC0415 - keep this module importable without a ROS context
    from rclpy.executors import ExternalShutdownException  # noqa: PLC0415
    from rclpy.impl.implementation_singleton import rclpy_implementation  # noqa: PLC0415
    from rclpy.node import Node as RclpyNode  # noqa: PLC0415
    from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415

    from vel_gripper_common.executors import OffloadExecutor  # noqa: PLC0415 - rclpy
    from vel_gripper_common.parameters import (  # noqa: PLC0415 - rclpy
        UnknownParameterError,
        refuse_unknown_overrides,
    )

    signals.arm()
    try:
        with _stderr_held(rclpy_implementation.RCLError):
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except rclpy_implementation.RCLError as exc:  # a bad --ros-args argument
        fatal: Any = rclpy.logging.get_logger(logger_name)  # rclpy is untyped
        fatal.fatal(argument_error(str(exc)))
        signals.ignore_from_now()
        return 1
    node: Any = None
    code = 0
    try:
        node, executor = build()
        if isinstance(node, RclpyNode):  # a test's stand-in has no parameters
            refuse_unknown_overrides(node)
        if on_ready is not None:
            on_ready()

        def stop() -> None:
            if on_stop is not None:
                on_stop(node)
            if isinstance(executor, OffloadExecutor):
                executor.wait_idle(DRAIN_TIMEOUT_S)  # e.g. the "shutting down" replies

        failure = signals.spin(executor, stop)
        if failure is not None and not signals.stopped:
            raise failure
    except (UnknownParameterError, *startup_errors) as exc:  # type: ignore[misc]  # a tuple
        logger: Any = rclpy.logging.get_logger(logger_name)  # rclpy is untyped
        logger.fatal(str(exc))
        code = 1
    except ExternalShutdownException:
        pass
    finally:
        with _exit_if_stuck(TEARDOWN_TIMEOUT_S, code, "node teardown (destroy_node, rcl shutdown)"):
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
            # The shutdown ends the executor's wait: no thread may still be inside rclpy
            # when the interpreter finalizes, or the process aborts ("terminate called
            # without an active exception", rclpy#1484: 1 of 6 sims under CI load).
            if signals.executor_thread is not None:
                signals.executor_thread.join()  # bounded by the watch
        signals.ignore_from_now()
    return code


@contextlib.contextmanager
def _exit_if_stuck(timeout_s: float, code: int, what: str) -> Iterator[None]:
    """Run the block; if it has not returned after ``timeout_s``, say so on stderr and
    end the process with ``code`` (``os._exit``: no further teardown can hang it)."""
    done = threading.Event()

    def watch() -> None:
        if not done.wait(timeout_s):
            os.write(2, f"{what} did not return within {timeout_s:g} s; exiting\n".encode())
            os._exit(code)

    threading.Thread(target=watch, name="teardown_watch", daemon=True).start()
    try:
        yield
    finally:
        done.set()


def argument_error(rcl_message: str) -> str:
    """One line from rcl's init error: which argument, and why (without rcl's source
    locations); the hint for the YAML case (a mapping or list given as a string)."""
    text = _RCL_LOCATION.sub("", rcl_message.removeprefix("failed to initialize rcl: "))
    match = _RCL_ARGUMENT_ERROR.search(text)
    if match is None:
        return f"invalid command-line arguments: {_one_line(text)}"
    arg = match["arg"]
    if len(arg) > ARGUMENT_EXCERPT_CHARS:
        arg = arg[:ARGUMENT_EXCERPT_CHARS] + "..."
    why = _one_line(match["why"])
    line = f"invalid command-line argument {arg!r}: {match['what'].lower()} ({why})"
    if arg.startswith("-p ") and ":=" in arg:
        name = arg[3:].split(":=", 1)[0]
        line += (
            f"; rcl reads a -p value as a YAML scalar or a list of one type: pass "
            f"anything else (e.g. a mapping) as a quoted string, -p '{name}:=\"...\"'"
        )
    return line


def _one_line(text: str) -> str:
    text = text.replace("\n", "\\n")
    return text if len(text) <= ARGUMENT_EXCERPT_CHARS else text[:ARGUMENT_EXCERPT_CHARS] + "..."


@contextlib.contextmanager
def _stderr_held(drop_on: type[BaseException]) -> Iterator[None]:
    """Hold what is written to fd 2 meanwhile; write it out, unless a ``drop_on``
    exception ends the block (rcl prints its own "Failed to parse global arguments"
    before raising: the caller's one FATAL line says it, and which argument)."""
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        drop = False
        try:
            yield
        except drop_on:
            drop = True
            raise
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            if not drop:
                held.seek(0)
                os.write(2, held.read())
