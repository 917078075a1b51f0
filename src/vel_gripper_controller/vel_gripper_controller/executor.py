"""The controller's executor: callbacks inline, the action execute callbacks on a pool."""

from __future__ import annotations

from typing import Any

from vel_gripper_common.executors import OffloadExecutor

#: Pool threads for the execute callbacks (one per goal waiting at once: a preempted one
#: returns within a tick) and their results' done callbacks.
EXECUTOR_THREADS = 6


class ControllerExecutor(OffloadExecutor):
    """Callbacks inline; tasks of no entity on a small pool
    (:mod:`vel_gripper_common.executors` says why not a stock executor).

    The tasks of no entity are the ones rclpy makes with ``create_task``: the action
    servers' execute callbacks (here each waits for its goal's result, so it must not run
    on the executor's thread) and the done callbacks of their result futures. Everything
    else (subscriptions, the tick, the action servers' goal/cancel/result handling, the
    service clients) runs on the spinning thread, one at a time.
    """

    def __init__(self, threads: int = EXECUTOR_THREADS, **kwargs: Any) -> None:
        super().__init__(threads, "controller_goal", **kwargs)

    def offloaded(self, handler: Any, entity: Any) -> bool:
        return entity is None
