"""``OffloadExecutor``: callbacks inline, as ``SingleThreadedExecutor``, except the ones a
subclass offloads to a small pool (the driver's hardware-waiting services, the
controller's action goals).

It implements the documented extension point of rclpy's ``Executor``: ``spin_once`` gets
its work from ``wait_for_ready_callbacks``, as the base class asks of a custom executor
(rclpy 7.1.6, ``executors.py:346-357``), then runs the handler inline or on the pool.

Why not a stock executor on Jazzy (measured here):

- ``MultiThreadedExecutor`` hands *every* callback to a pool thread, which about doubles
  the driver's SetParameters round trip (``benchmarks/driver.py``), and its loop spins
  while a callback of a mutually exclusive group runs: an idle controller under the
  sim's 100 Hz joint states used 73-93 % of a core with it, 13 % inline;
- ``async def`` callbacks on ``SingleThreadedExecutor``: a pending coroutine task is
  yielded on every loop ("Yield tasks in-progress before waiting for new work",
  ``executors.py:577-586``), so the executor busy-spins for a whole multi-second wait.

What it relies on (the internals ``SingleThreadedExecutor`` uses, so the risk is drift,
not an overridden private method): ``TimeoutObject``, ``wait_for_ready_callbacks``
passing ``(timeout_sec, nodes, condition)`` on, ``entity.callback_group``, and Task
semantics (``handler()`` then ``handler.result()``); :meth:`OffloadExecutor.wait_idle`
reads the task list ``_tasks`` under ``_tasks_lock``, as ``Executor`` itself does.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import rclpy.logging
from rclpy.executors import (
    ConditionReachedException,
    Executor,
    ExternalShutdownException,
    ShutdownException,
    TimeoutException,
    TimeoutObject,
)

from vel_gripper_common.callbacks import LOG_THROTTLE_S, internal_error
from vel_gripper_common.waits import wait_until

#: How often :meth:`OffloadExecutor.wait_idle` looks at the task list.
IDLE_POLL_S = 0.01


class OffloadExecutor(Executor):
    """Runs each ready callback inline, or on the pool when :meth:`offloaded` says so."""

    def __init__(self, threads: int, thread_name_prefix: str, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._pool = ThreadPoolExecutor(threads, thread_name_prefix=thread_name_prefix)
        self._offloaded: list[Any] = []
        self.callback_errors = 0  # exceptions of callbacks, logged (see _check)

    def offloaded(self, handler: Any, entity: Any) -> bool:
        """True: run ``handler`` (of ``entity``, None for a task) on the pool."""
        raise NotImplementedError

    def _run_next(
        self,
        timeout_sec: float | TimeoutObject | None = None,
        wait_condition: Callable[[], bool] = lambda: False,
    ) -> None:
        """Wait for one ready callback and run it (inline or on the pool)."""
        try:
            ready: tuple[Any, Any, Any] = self.wait_for_ready_callbacks(
                timeout_sec, None, wait_condition
            )
        except (ShutdownException, TimeoutException, ConditionReachedException):
            return
        handler, entity = ready[0], ready[1]
        if self.offloaded(handler, entity):
            # A task is yielded again until a pool thread has started it: submit it once.
            if not any(t is handler for t in self._offloaded):
                self._offloaded.append(handler)
                self._pool.submit(handler)
        else:
            handler()
            self._check(handler)
        for task in [t for t in self._offloaded if t.done()]:
            self._offloaded.remove(task)
            self._check(task)

    def _check(self, task: Any) -> None:
        """A finished task's exception is logged and counted, never raised: the base class
        would end the spin, and with it the node. The nodes' own
        callbacks are guarded (:mod:`vel_gripper_common.callbacks`); this catches what
        runs outside them (rclpy's internal callbacks, futures' done callbacks)."""
        try:
            task.result()
        except (ExternalShutdownException, ShutdownException):
            raise
        except Exception as exc:
            self.callback_errors += 1
            logger: Any = rclpy.logging.get_logger("executor")
            logger.error(
                f"a callback raised {internal_error(exc)}; the node keeps running",
                throttle_duration_sec=LOG_THROTTLE_S,
            )

    def idle(self) -> bool:
        """Every task (callbacks, offloaded ones, futures' done callbacks) has finished."""
        with self._tasks_lock:
            tasks = [t for t, _entity, _node in self._tasks]
        return all(t.done() for t in tasks + self._offloaded)

    def wait_idle(self, timeout_s: float) -> bool:
        """Wait, while another thread spins, until :meth:`idle`; False after ``timeout_s``
        (shutdown: the replies of the offloaded callbacks go out first)."""
        return wait_until(self.idle, timeout_s, IDLE_POLL_S)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        self._run_next(timeout_sec)

    def spin_once_until_future_complete(
        self, future: Any, timeout_sec: float | TimeoutObject | None = None
    ) -> None:
        future.add_done_callback(lambda _f: self.wake())
        self._run_next(timeout_sec, future.done)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        done = bool(super().shutdown(timeout_sec))
        self._pool.shutdown(wait=False, cancel_futures=True)
        return done
