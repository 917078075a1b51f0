"""``DriverExecutor``: inline callbacks, except the services that wait for the hardware.

It implements the documented extension point of rclpy's ``Executor``: ``spin_once`` gets
its work from ``wait_for_ready_callbacks``, as the base class asks of a custom executor
(rclpy 7.1.6, ``executors.py:346-357``), then runs the handler inline, or on a small pool
for callbacks of the ``offload`` group.

Why not a stock executor on Jazzy:

- ``MultiThreadedExecutor`` hands *every* callback to a pool thread; measured here, that
  about doubles the SetParameters round trip (``benchmarks/driver.py``);
- ``async def`` service callbacks on ``SingleThreadedExecutor``: a pending coroutine task
  is yielded on every loop ("Yield tasks in-progress before waiting for new work",
  ``executors.py:577-586``), so the executor busy-spins for a whole multi-second mode
  switch.

What it relies on (the same internals ``SingleThreadedExecutor`` uses, so the risk is drift,
not an overridden private method): ``TimeoutObject``, ``wait_for_ready_callbacks`` passing
``(timeout_sec, nodes, condition)`` on, ``entity.callback_group``, and Task semantics
(``handler()`` then ``handler.result()``).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from rclpy.callback_groups import CallbackGroup
from rclpy.executors import (
    ConditionReachedException,
    Executor,
    ShutdownException,
    TimeoutException,
    TimeoutObject,
)

#: Pool threads for offloaded callbacks: one per service that may wait at once.
EXECUTOR_THREADS = 4


class DriverExecutor(Executor):
    """Runs callbacks inline, like SingleThreadedExecutor, except those of ``offload``.

    Callbacks in the ``offload`` group (the services that wait for the hardware worker) go to
    a small thread pool, so a mode switch never stalls the pressure topic or parameter sets.
    """

    def __init__(
        self, offload: CallbackGroup, threads: int = EXECUTOR_THREADS, **kwargs: Any
    ) -> None:
        super().__init__(**kwargs)
        self._offload = offload
        self._pool = ThreadPoolExecutor(threads, thread_name_prefix="driver_service")
        self._offloaded: list[Any] = []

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
        if getattr(entity, "callback_group", None) is self._offload:
            self._pool.submit(handler)
            self._offloaded.append(handler)
        else:
            handler()
            handler.result()  # raise any exception from the callback
        for task in [t for t in self._offloaded if t.done()]:
            self._offloaded.remove(task)
            task.result()

    def spin_once(self, timeout_sec: float | None = None) -> None:
        self._run_next(timeout_sec)

    def spin_once_until_future_complete(
        self, future: Any, timeout_sec: float | TimeoutObject | None = None
    ) -> None:
        future.add_done_callback(lambda _f: self.wake())
        self._run_next(timeout_sec, future.done)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        done = super().shutdown(timeout_sec)
        self._pool.shutdown(wait=False, cancel_futures=True)
        return done
