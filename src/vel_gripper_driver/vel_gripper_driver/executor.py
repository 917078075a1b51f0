"""``DriverExecutor``: inline callbacks, except the services that wait for the hardware
(the reasons for a custom executor: :mod:`vel_gripper_common.executors`)."""

from __future__ import annotations

from typing import Any

from rclpy.callback_groups import CallbackGroup

from vel_gripper_common.executors import OffloadExecutor

#: Pool threads for offloaded callbacks: one per service that may wait at once.
EXECUTOR_THREADS = 4


class DriverExecutor(OffloadExecutor):
    """Callbacks in the ``offload`` group (the services that wait for the hardware worker)
    go to a small thread pool, so a mode switch never stalls the pressure topic or
    parameter sets; everything else runs inline."""

    def __init__(
        self, offload: CallbackGroup, threads: int = EXECUTOR_THREADS, **kwargs: Any
    ) -> None:
        super().__init__(threads, "driver_service", **kwargs)
        self._offload = offload

    def offloaded(self, handler: Any, entity: Any) -> bool:
        return getattr(entity, "callback_group", None) is self._offload
