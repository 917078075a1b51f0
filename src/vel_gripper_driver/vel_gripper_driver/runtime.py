"""The hardware worker: one thread owns the controller and all backend I/O.

ROS callbacks never touch the backend. They submit a command (a function of the
controller) and, if they need the outcome, wait on its :class:`Ticket` with a timeout.
Between commands the worker calls :meth:`Controller.step` every ``period_s``. Each command
and step publishes a fresh immutable :class:`~.state.Snapshot` for the node to read;
a ticket resolves only after the snapshot that shows its command's effect is published, and
:meth:`HardwareWorker.wait_for` waits on that snapshot stream (a Condition, no polling).

Success means applied. A parameter set is answered by the node from a
snapshot, before the worker runs it (rclpy's API cannot wait for the hardware), so a
``pressure_kpa`` set accepted a few ms before a ``set_tip_mode`` was queued behind the
motion and dropped by the worker ("busy switching") after it had replied successful. Now
the node validates and submits a parameter set inside :meth:`HardwareWorker.accepting`, and
the worker starts a motion only inside the same gate, after running every accepted
command: a set accepted before a motion is applied before it (the motion is then judged
against it, e.g. refused "pressurised"), and one validated after the motion started sees
it in the snapshot and is refused "busy".
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
import time
from collections.abc import Callable, Iterator

from vel_gripper_driver.controller import Controller
from vel_gripper_driver.state import Result, Snapshot

STOP_TIMEOUT_S = 5.0
SHUTTING_DOWN = "driver is shutting down"
_LOG = logging.getLogger(__name__)

# A command returns a Result, or None when it started a motion whose Result comes later.
Command = Callable[[Controller], Result | None]
_Item = tuple[Command, "Ticket", bool] | tuple[()] | None


class Ticket:
    """The outcome of one submitted command, set by the worker thread."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self._lock = threading.Lock()
        self.result: Result | None = None
        self.started = False  # the worker began running it

    def resolve(self, result: Result) -> None:
        """Set the outcome; the first one wins (stop() and the worker may race)."""
        with self._lock:
            if self._event.is_set():
                return
            self.result = result
            self._event.set()

    def start(self) -> bool:
        """The worker is about to run the command: False if it was withdrawn."""
        with self._lock:
            if self._event.is_set():
                return False
            self.started = True
            return True

    def wait(self, timeout_s: float) -> Result | None:
        """The result, or None if the worker did not answer within ``timeout_s``."""
        return self.result if self._event.wait(timeout_s) else None

    def give_up(self, timeout_s: float, keep: bool) -> Result:
        """What a caller that waited ``timeout_s`` in vain replies, exactly: the result if
        it came meanwhile; the command still running; queued and kept (``keep``: a vent is
        safe whenever it runs); or withdrawn, so that a refusal is never applied later."""
        with self._lock:
            if self._event.is_set() and self.result is not None:
                return self.result
            if self.started:
                return Result(
                    False,
                    f"no answer from the hardware worker within {timeout_s} s: the command "
                    "is still running (a device call or a motion); its outcome will show on "
                    "the status topic",
                )
            if keep:
                return Result(
                    False,
                    f"not run within {timeout_s} s: the hardware worker is blocked in a device "
                    "call (is the device answering?); the command is first in line and runs "
                    "when that call returns",
                )
            self.result = Result(
                False,
                f"not applied: the hardware worker was blocked in a device call for "
                f"{timeout_s} s (is the device answering?); the command was withdrawn",
            )
            self._event.set()
            return self.result


class HardwareWorker:
    """Runs ``controller`` on its own thread at ``period_s``."""

    def __init__(self, controller: Controller, period_s: float) -> None:
        self._controller = controller
        self.period_s = period_s
        # (command, ticket, motion); () wakes the worker; None stops it.
        self._queue: queue.Queue[_Item] = queue.Queue()
        # Run before anything queued, in the order they came (submit_ahead): a vent, since
        # behind a dead device each queued command and step costs its serial timeouts
        # (about 1.2 s); and the parameter sets the node already answered.
        # One FIFO, so a vent sent after a set wins over it: with two queues the worker ran
        # every vent first and then a set answered before it, and the gripper stayed
        # pressurised after a successful vent (seen once in benchmarks/driver.py under load).
        self._ahead: queue.Queue[tuple[Command, Ticket]] = queue.Queue()
        self._gate = threading.RLock()  # orders the sets ahead before any motion
        self._thread = threading.Thread(target=self._run, name="vel_gripper_hw", daemon=True)
        self._motion_ticket: Ticket | None = None
        self._snapshot = controller.snapshot()
        self._changed = threading.Condition()  # notified on every new snapshot and on stop
        self._running = False
        self.errors = 0  # unexpected exceptions caught in commands or steps

    @property
    def snapshot(self) -> Snapshot:
        return self._snapshot

    def queued(self) -> int:
        """Commands waiting for the worker (queued and ahead; wake-ups count)."""
        return self._queue.qsize() + self._ahead.qsize()

    def start(self) -> None:
        self._running = True
        self._thread.start()

    def submit(self, command: Command, motion: bool = False) -> Ticket:
        """Queue ``command``; ``motion``: it may start a lock motion (run inside the gate
        of :meth:`accepting`, after the accepted parameter commands)."""
        ticket = Ticket()
        if not self._running:
            ticket.resolve(Result(False, SHUTTING_DOWN))
            return ticket
        self._queue.put((command, ticket, motion))
        return ticket

    def submit_ahead(self, command: Command) -> Ticket:
        """As :meth:`submit`, but run before every queued command, in the order of the
        other commands ahead: a vent, or a parameter set the node has already answered
        successful (submitted inside :meth:`accepting`, so it runs before any motion that
        was not yet started when it was validated)."""
        ticket = Ticket()
        if not self._running:
            ticket.resolve(Result(False, SHUTTING_DOWN))
            return ticket
        self._ahead.put((command, ticket))
        self._queue.put(())  # wake the worker if it waits
        return ticket

    @contextlib.contextmanager
    def accepting(self) -> Iterator[None]:
        """Hold while validating a parameter set against :attr:`snapshot` and submitting
        its commands (:meth:`submit_ahead`): no motion starts meanwhile.

        Reentrant; held by the node for microseconds, and by the worker for each control
        step and the start of a motion (their device commands: a few serial round trips,
        one probe on a dead link)."""
        with self._gate:
            yield

    def call(
        self, command: Command, timeout_s: float, urgent: bool = False, motion: bool = False
    ) -> Result:
        """Submit (``urgent``: ahead of the queue) and wait; a timeout becomes a refusal
        saying exactly what happened (:meth:`Ticket.give_up`: an urgent command is kept,
        any other one not yet started is withdrawn)."""
        ticket = self.submit_ahead(command) if urgent else self.submit(command, motion)
        result = ticket.wait(timeout_s)
        return result if result is not None else ticket.give_up(timeout_s, keep=urgent)

    def wait_for(
        self, predicate: Callable[[Snapshot], object], timeout_s: float
    ) -> tuple[bool, Snapshot]:
        """Wait until ``predicate(snapshot)`` is truthy, for at most ``timeout_s``.

        Woken by every snapshot the worker publishes (about ``period_s``), never by polling.
        Returns ``(True, that snapshot)``, or ``(False, the latest snapshot)`` at the timeout
        or once the worker stops. The predicate runs with the worker's publish blocked, so
        keep it cheap.
        """
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while True:
                snap = self._snapshot
                if predicate(snap):
                    return True, snap
                remaining = deadline - time.monotonic()
                if remaining <= 0 or not self._running:
                    return False, snap
                self._changed.wait(remaining)

    def stop(self, final: Command | None = None) -> Result | None:
        """Refuse what is pending, run ``final`` (e.g. vent) as the last command, stop the thread.

        The waiting motion and every queued command are answered "driver is shutting down"
        at once, so no caller waits out its timeout (a mode switch waits up to 18 s).
        """
        self._running = False
        with self._changed:
            self._changed.notify_all()  # wake wait_for() callers: no more snapshots come
        self._refuse_pending()
        ticket = Ticket()
        if final is not None:
            self._queue.put((final, ticket, False))
        self._queue.put(None)
        self._thread.join(STOP_TIMEOUT_S)
        self._refuse_pending()  # a motion the worker started while we drained
        return ticket.wait(0.0) if final is not None else None

    def _refuse_pending(self) -> None:
        motion, self._motion_ticket = self._motion_ticket, None
        if motion is not None:
            motion.resolve(Result(False, SHUTTING_DOWN))
        while True:
            try:
                self._ahead.get_nowait()[1].resolve(Result(False, SHUTTING_DOWN))
            except queue.Empty:
                break
        while True:
            try:
                item = self._queue.get_nowait()
            except queue.Empty:
                return
            if item:  # not the stop marker (None) nor a wake-up (())
                item[1].resolve(Result(False, SHUTTING_DOWN))

    def _run(self) -> None:
        next_step = time.monotonic()
        while True:
            try:
                item = self._queue.get(timeout=max(0.0, next_step - time.monotonic()))
            except queue.Empty:
                item = ()  # type: ignore[assignment]
            if item is None:
                return
            self._run_ahead()
            if item:
                command, ticket, motion = item
                if motion:
                    with self._gate:  # no parameter is being validated meanwhile
                        self._run_ahead()  # accepted while this waited for the gate
                        self._execute(command, ticket)
                        self._publish_snapshot()  # the next validation sees the motion
                else:
                    self._execute(command, ticket)
            now = time.monotonic()
            if now >= next_step:
                # In the gate: what the node validated against the last snapshot runs
                # before a step can latch a fault over it, and the next validation waits
                # for the step's snapshot (D8's residue: a set answered successful, then
                # refused by a fault latched in between).
                with self._gate:
                    self._run_ahead()
                    self._guarded(self._controller.step)
                    self._publish_snapshot()
                next_step = max(next_step + self.period_s, now)
            self._publish()

    def _run_ahead(self) -> None:
        while True:
            try:
                command, ticket = self._ahead.get_nowait()
            except queue.Empty:
                return
            self._execute(command, ticket)

    def _execute(self, command: Command, ticket: Ticket) -> None:
        if not ticket.start():
            return  # withdrawn by a caller that gave up waiting (or refused at stop)
        result = self._guarded(lambda: command(self._controller))
        if isinstance(result, Result):
            self._publish_snapshot()  # the caller reads the state its command left
            ticket.resolve(result)
        elif self._motion_ticket is not None:
            ticket.resolve(Result(False, "another motion is already waiting"))
        else:
            self._motion_ticket = ticket  # resolved when the controller reports the end

    def _guarded(self, fn: Callable[[], object]) -> object:
        try:
            return fn()
        except Exception as exc:  # a bug must not kill the only thread that can vent
            self.errors += 1
            _LOG.exception("hardware worker: unexpected error")
            return Result(False, f"internal error: {type(exc).__name__}: {exc}")

    def _publish(self) -> None:
        done = self._controller.take_motion_result()
        self._publish_snapshot()  # before resolving: the caller reads the state the motion left
        ticket = self._motion_ticket  # stop() may clear it from another thread
        if done is not None and ticket is not None:
            ticket.resolve(done)
            self._motion_ticket = None

    def _publish_snapshot(self) -> None:
        snap = self._controller.snapshot()
        with self._changed:
            self._snapshot = snap  # one reference swap: plain readers never lock
            self._changed.notify_all()


class StreamCoalescer:
    """A setpoint stream handed to the worker as at most one queued command.

    Every ``pressure_setpoint`` message used to become a worker command: a 5 kHz flood
    queued 5,000 commands a second (each publishing a snapshot), and the pressure timer on
    the executor thread stalled for up to 361 ms. Now :meth:`offer` only stores the value
    and queues one run if none is queued; the run applies what is newest when it runs:
    the latest value the node found invalid first (the controller records the rejection),
    then the latest valid one (so a trailing NaN never replaces a valid setpoint, and
    rejected values still never feed the watchdog). ``apply`` is the controller call.
    """

    def __init__(self, worker: HardwareWorker, apply: Callable[[Controller, object], Result]):
        self._worker = worker
        self._apply = apply
        self._lock = threading.Lock()
        self._valid: object = None
        self._invalid: object = None
        self._queued = False
        self.offered = 0  # values handed in
        self.submitted = 0  # worker commands queued for them

    @property
    def queued(self) -> bool:
        """A run is queued and has not started yet."""
        return self._queued

    @property
    def latest_valid(self) -> object:
        """The newest valid value not yet handed to the controller (None if none)."""
        return self._valid

    def offer(self, value: object, valid: bool) -> None:
        with self._lock:
            self.offered += 1
            if valid:
                self._valid = value
            else:
                self._invalid = value
            if self._queued:
                return
            self._queued = True
            self.submitted += 1
        self._worker.submit(self._run)

    def _run(self, controller: Controller) -> Result:
        with self._lock:
            valid, invalid = self._valid, self._invalid
            self._valid = self._invalid = None
            self._queued = False
        result = Result(True, "no new stream value")
        for value in (invalid, valid):
            if value is not None:
                result = self._apply(controller, value)
        return result
