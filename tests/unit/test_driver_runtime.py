"""The hardware worker with a stub controller: tickets, timeouts, one motion, and stop."""

from __future__ import annotations

import math
import threading
import time

import pytest
from harness import WAIT_S, wait_until

from vel_gripper_driver.runtime import HardwareWorker, StreamCoalescer
from vel_gripper_driver.state import Result

PERIOD_S = 0.005
#: A wait that must not be reached: far shorter than any timeout the worker could wait out.
PROMPT_S = 1.0


class StubController:
    """Just what the worker calls; a motion ends when the test sets ``motion_result``."""

    def __init__(self) -> None:
        self.steps = 0
        self.motion_result: Result | None = None
        self.ran: list[str] = []

    def snapshot(self) -> int:
        return self.steps

    def step(self) -> None:
        self.steps += 1

    def take_motion_result(self) -> Result | None:
        result, self.motion_result = self.motion_result, None
        return result


def start_motion(c: StubController) -> None:
    c.ran.append("motion")  # returns None: the result comes later


@pytest.fixture
def worker():
    stub = StubController()
    w = HardwareWorker(stub, PERIOD_S)  # type: ignore[arg-type]
    w.start()
    yield w, stub
    w.stop()


def test_a_command_result_comes_back_on_its_ticket(worker):
    w, _ = worker
    assert w.call(lambda c: Result(True, "done"), WAIT_S) == Result(True, "done")
    wait_until(lambda: w.snapshot > 0, what="the worker steps the controller")


def test_a_motion_resolves_when_the_controller_reports_its_end(worker):
    w, stub = worker
    ticket = w.submit(start_motion)
    wait_until(lambda: stub.ran == ["motion"], what="motion started")
    assert ticket.wait(0.0) is None
    stub.motion_result = Result(True, "now in tip mode")
    assert ticket.wait(WAIT_S) == Result(True, "now in tip mode")


def test_a_silent_worker_becomes_a_refusal_naming_the_timeout(worker):
    w, _ = worker
    release = threading.Event()
    w.submit(lambda c: Result(release.wait(WAIT_S), "blocked"))
    try:
        result = w.call(lambda c: Result(True, "never"), 0.05)
    finally:
        release.set()
    assert not result.ok
    assert result.message.startswith("not applied: the hardware worker was blocked in a device")
    assert "for 0.05 s (is the device answering?); the command was withdrawn" in result.message


def test_a_withdrawn_command_is_never_run_later(worker):
    # D12: a set_pressure that timed out behind a dead device replied failure, then ran.
    w, stub = worker
    release = threading.Event()
    w.submit(lambda c: Result(release.wait(WAIT_S), "blocked"))
    refused = w.call(lambda c: c.ran.append("late") or Result(True, "applied"), 0.05)
    vent = w.call(lambda c: c.ran.append("vent") or Result(True, "vented"), 0.05, urgent=True)
    release.set()
    assert w.call(lambda c: Result(True, "after"), WAIT_S).ok
    assert not refused.ok and "withdrawn" in refused.message
    assert not vent.ok and "the command is first in line and runs when" in vent.message
    assert stub.ran == ["vent"]  # the vent was kept and ran; the withdrawn one never did


def test_a_command_still_running_at_the_timeout_says_so(worker):
    w, _ = worker
    release = threading.Event()
    result = w.call(lambda c: Result(release.wait(WAIT_S), "slow"), 0.05)
    release.set()
    assert not result.ok and "the command is still running" in result.message


def test_an_urgent_command_runs_before_the_queue(worker):
    """D12: a vent queued behind a dead device's commands (each ~1.2 s of serial timeouts)
    waited out its reply timeout; an urgent one runs as soon as the current call returns."""
    w, stub = worker
    release = threading.Event()
    w.submit(lambda c: Result(release.wait(WAIT_S), "blocked in a device call"))
    queued = [
        w.submit(lambda c, i=i: c.ran.append(f"queued {i}") or Result(True, "q")) for i in range(3)
    ]
    vent = w.submit_ahead(lambda c: c.ran.append("vent") or Result(True, "vented"))
    release.set()
    assert vent.wait(WAIT_S) == Result(True, "vented")
    for ticket in queued:
        assert ticket.wait(WAIT_S) == Result(True, "q")
    assert stub.ran.index("vent") < stub.ran.index("queued 0")


@pytest.mark.parametrize("first", ["parameter", "vent"])
def test_commands_ahead_of_the_queue_run_in_the_order_they_came(first):
    """A pressure set answered, then a vent: both waited ahead of the queue while the worker
    was busy. In two queues the vent ran first and the set after it, so the gripper stayed
    pressurised after a successful vent (benchmarks/driver.py, once under load)."""
    stub = StubController()
    w = HardwareWorker(stub, 3600.0)  # type: ignore[arg-type]  # no step to reorder them
    w.start()
    try:
        busy, release = threading.Event(), threading.Event()
        w.submit(lambda c: Result(busy.set() or release.wait(WAIT_S), "a device call"))
        assert busy.wait(WAIT_S)
        order = [first, "vent" if first == "parameter" else "parameter"]
        tickets = [w.submit_ahead(lambda c, n=n: c.ran.append(n) or Result(True, n)) for n in order]
        release.set()
        for ticket, name in zip(tickets, order, strict=True):
            assert ticket.wait(WAIT_S) == Result(True, name)
        assert stub.ran == order
    finally:
        w.stop()


def test_a_second_motion_is_refused_while_one_is_waiting(worker):
    w, stub = worker
    first = w.submit(start_motion)
    second = w.call(start_motion, WAIT_S)
    assert second == Result(False, "another motion is already waiting")
    stub.motion_result = Result(True, "first done")
    assert first.wait(WAIT_S) == Result(True, "first done")


def test_stop_answers_the_waiting_motion_and_the_queue_at_once():
    stub = StubController()
    w = HardwareWorker(stub, PERIOD_S)  # type: ignore[arg-type]
    w.start()
    motion = w.submit(start_motion)
    wait_until(lambda: stub.ran == ["motion"], what="motion started")
    release = threading.Event()
    w.submit(lambda c: Result(release.wait(WAIT_S), "blocked"))
    queued = w.submit(lambda c: c.ran.append("queued") or Result(True, "queued ran"))
    final: list[Result | None] = []
    stopper = threading.Thread(
        target=lambda: final.append(w.stop(final=lambda c: Result(True, "vented")))
    )
    t0 = time.monotonic()
    stopper.start()
    try:
        assert motion.wait(PROMPT_S) == Result(False, "driver is shutting down")
        assert queued.wait(PROMPT_S) == Result(False, "driver is shutting down")
        assert time.monotonic() - t0 < PROMPT_S
    finally:
        release.set()
        stopper.join(WAIT_S)
    assert final == [Result(True, "vented")]  # the final command still runs
    assert "queued" not in stub.ran
    assert w.submit(lambda c: Result(True, "late")).wait(0.0) == Result(
        False, "driver is shutting down"
    )


def test_wait_for_returns_the_first_snapshot_that_satisfies_the_predicate(worker):
    w, stub = worker
    target = stub.steps + 20
    done, snap = w.wait_for(lambda s: s >= target, WAIT_S)
    assert done and snap >= target


def test_wait_for_gives_up_at_its_timeout_with_the_latest_snapshot(worker):
    w, _stub = worker
    t0 = time.monotonic()
    done, snap = w.wait_for(lambda s: s < 0, 0.1)
    assert not done and snap > 0
    assert 0.1 <= time.monotonic() - t0 < PROMPT_S


def test_stop_wakes_a_wait_for_at_once():
    stub = StubController()
    w = HardwareWorker(stub, PERIOD_S)  # type: ignore[arg-type]
    w.start()
    out: list[tuple[bool, object]] = []
    waiter = threading.Thread(target=lambda: out.append(w.wait_for(lambda s: False, 60.0)))
    waiter.start()
    wait_until(lambda: stub.steps > 2, WAIT_S, "the worker to step")
    t0 = time.monotonic()
    w.stop()
    waiter.join(WAIT_S)
    assert out and out[0][0] is False and time.monotonic() - t0 < PROMPT_S


def test_a_ticket_resolves_after_the_snapshot_shows_its_command(worker):
    w, _stub = worker

    def bump(c):
        c.steps += 1000
        return Result(True, "bumped")

    before = w.snapshot
    result = w.call(bump, WAIT_S)
    assert result.ok and w.snapshot >= before + 1000


def test_a_parameter_accepted_before_a_motion_starts_runs_before_it(worker):
    # Review D8: the node answered a parameter set from a snapshot and queued it behind a
    # motion that started meanwhile; the worker then dropped it ("busy switching").
    w, stub = worker
    with w.accepting():  # the node validating a set: no motion may start now
        motion = w.submit(start_motion, motion=True)
        time.sleep(10 * PERIOD_S)  # give the worker every chance to start the motion
        assert stub.ran == []
        w.submit_ahead(lambda c: c.ran.append("parameter") or Result(True, "applied"))
    wait_until(lambda: stub.ran == ["parameter", "motion"], what="parameter, then motion")
    stub.motion_result = Result(True, "moved")
    assert motion.wait(WAIT_S) == Result(True, "moved")


def test_a_validation_waits_for_the_step_in_progress_and_sees_its_snapshot(worker):
    # D8's residue: the node validated a set against the snapshot from before a step that
    # then latched a fault; the reply said success and the worker refused the set.
    w, stub = worker
    in_step, release = threading.Event(), threading.Event()
    plain_step = stub.step

    def slow_step() -> None:  # one step that is still running when the node validates
        if not in_step.is_set():
            in_step.set()
            release.wait(WAIT_S)
        plain_step()

    stub.step = slow_step
    assert in_step.wait(WAIT_S)
    before = stub.steps
    seen = []

    def validate() -> None:
        with w.accepting():
            seen.append(w.snapshot)
            w.submit_ahead(lambda c: c.ran.append("parameter") or Result(True, "applied"))

    node = threading.Thread(target=validate)
    node.start()
    node.join(10 * PERIOD_S)  # the validation must wait for the step in progress
    assert seen == []
    release.set()
    node.join(WAIT_S)
    assert seen and seen[0] >= before + 1  # the step's snapshot, not the one before it
    wait_until(lambda: stub.ran == ["parameter"], what="the accepted set")


def test_a_stream_is_coalesced_into_one_queued_command_applying_the_newest(worker):
    # D19: every pressure_setpoint message became a worker command (5,000 a second).
    w, _ = worker
    applied: list[object] = []
    stream = StreamCoalescer(w, lambda _c, v: applied.append(v) or Result(True, f"{v}"))
    release = threading.Event()
    w.submit(lambda c: Result(release.wait(WAIT_S), "held"))
    for i in range(1000):
        stream.offer(float(i), valid=True)
        stream.offer(math.nan, valid=False)
    assert (stream.offered, stream.submitted) == (2000, 1) and stream.queued
    release.set()
    wait_until(lambda: applied, what="the coalesced run")
    assert w.call(lambda _c: Result(True, "after"), WAIT_S).ok
    # The invalid one first (the controller records the rejection), then the newest valid.
    assert applied[0] != applied[0] and applied[1:] == [999.0]  # NaN, then 999
    stream.offer(5.0, valid=True)
    wait_until(lambda: applied[-1] == 5.0, what="a later value gets its own run")
    assert stream.submitted == 2
