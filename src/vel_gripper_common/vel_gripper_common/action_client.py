"""An action client whose requests cannot lose their responses.

rclpy 7.1 (Jazzy) sends a goal, cancel or result request and only then records its
sequence number. A response that the executor thread takes in between is dropped with
"Ignoring unexpected goal response. There may be more than one action server ..." and
its future never completes (rclpy#1123; upstream's fix takes the same lock, rclpy#1308).
Any client that sends from a thread other than its executor's is exposed: here, a test
peer's goal got no reply within 10 s in a fresh-clone run beside another and
``make bench``, with exactly one server up.
"""

from __future__ import annotations

import threading
from typing import Any

from rclpy.action import ActionClient


class LockedActionClient(ActionClient):  # type: ignore[misc]  # rclpy is untyped
    """``rclpy.action.ActionClient`` with each request recorded before its response is
    looked up: sending holds a lock until rclpy has recorded the request, and the
    executor's ``execute`` takes the same lock before it reads the records."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._request_lock = threading.RLock()

    def send_goal_async(self, *args: Any, **kwargs: Any) -> Any:
        with self._request_lock:
            return super().send_goal_async(*args, **kwargs)

    def _cancel_goal_async(self, goal_handle: Any) -> Any:
        with self._request_lock:
            return super()._cancel_goal_async(goal_handle)

    def _get_result_async(self, goal_handle: Any) -> Any:
        with self._request_lock:
            return super()._get_result_async(goal_handle)

    async def execute(self, taken_data: Any) -> None:
        # The response was taken after its request was sent, so a request still being
        # recorded holds the lock now; once it is free, every record is in place.
        with self._request_lock:
            pass
        await super().execute(taken_data)
