"""Process hygiene for the project's executables: stop on SIGINT/SIGTERM, cleanly.

Raising KeyboardInterrupt from a signal handler lands anywhere in rclpy's Python code:
half-built Executors, Tasks and Futures then print "Exception ignored" tracebacks, and a
main thread blocked in ``rcl_wait`` (no timers) never runs the handler at all. So the
executor spins on a thread of its own, the handler only sets an event, and the main
thread, which waits on that event, shuts the executor down and returns.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from typing import Any, Protocol

STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})
#: How often the main thread wakes while it waits (signals interrupt the wait anyway).
WAIT_POLL_S = 0.5
#: How long the executor thread may take to return after shutdown.
JOIN_TIMEOUT_S = 5.0


class _Executor(Protocol):
    def spin(self) -> None: ...
    def shutdown(self, timeout_sec: float | None = None) -> Any: ...


class StopSignals:
    """SIGINT/SIGTERM handlers that set :attr:`stop`; use with ``rclpy.init(...,
    signal_handler_options=SignalHandlerOptions.NO)`` so rclpy installs none of its own."""

    def __init__(self) -> None:
        self.stop = threading.Event()
        self.received: signal.Signals | None = None
        for sig in STOP_SIGNALS:
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum: int, _frame: object) -> None:
        self.received = signal.Signals(signum)
        self.stop.set()

    @contextlib.contextmanager
    def held(self) -> Iterator[None]:
        """Hold the stop signals (start-up): one that arrives meanwhile acts on release."""
        signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)

    def spin(self, executor: _Executor) -> None:
        """Spin ``executor`` on a thread until a stop signal; re-raise what ended it early."""
        failure: list[BaseException] = []

        def run() -> None:
            try:
                executor.spin()
            except BaseException as exc:
                failure.append(exc)
            finally:
                self.stop.set()

        with self.held():  # the executor thread inherits the mask: signals go to main
            thread = threading.Thread(target=run, name="executor", daemon=True)
            thread.start()
        while not self.stop.wait(WAIT_POLL_S):
            pass
        executor.shutdown(timeout_sec=JOIN_TIMEOUT_S)
        thread.join(JOIN_TIMEOUT_S)
        if failure and self.received is None:
            raise failure[0]


def run_node(
    build: Callable[[], tuple[Any, _Executor]],
    *,
    args: list[str] | None = None,
    startup_errors: tuple[type[Exception], ...] = (),
    logger_name: str = "",
    on_ready: Callable[[], None] | None = None,
    on_exit: Callable[[Any], None] | None = None,
) -> int:
    """The one ``main()`` of a node process: init without rclpy's handlers, ``build()``
    the node and its executor with the stop signals held, spin until SIGINT/SIGTERM,
    then ``on_exit(node)`` (the driver vents there), destroy and shut down.

    Returns 0, or 1 when ``build`` raised one of ``startup_errors`` (logged as fatal
    under ``logger_name``); any other exception propagates.
    """
    import rclpy  # noqa: PLC0415 - keep this module importable without a ROS context
    from rclpy.executors import ExternalShutdownException  # noqa: PLC0415
    from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signals = StopSignals()
    node: Any = None
    code = 0
    try:
        with signals.held():  # a signal during start-up acts once the node exists
            node, executor = build()
        if on_ready is not None:
            on_ready()
        signals.spin(executor)
    except startup_errors as exc:
        rclpy.logging.get_logger(logger_name).fatal(str(exc))
        code = 1
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            if on_exit is not None:
                on_exit(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return code
