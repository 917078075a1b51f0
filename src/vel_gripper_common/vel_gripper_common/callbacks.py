"""No exception escapes a ROS callback.

rclpy's executors re-raise a callback's exception from ``spin`` (``SingleThreadedExecutor``,
and :class:`~vel_gripper_common.executors.OffloadExecutor` as the base class asks), so one
unexpected exception in any callback ended the node (a remote request once killed the
driver and the sim). Each callback validates its inputs and answers with a
reason; :class:`GuardedNode` is the net under that: every service, subscription, timer
and parameter callback created through it is wrapped so that an exception becomes

- for a service: a reply (``success`` false and ``message`` "internal error: ..." where
  the type has them, else the response as far as it was filled) instead of no reply;
- for a parameter validation: a refusal with that reason;
- for a subscription, a timer or a post-set callback: nothing is done for that call;

and is logged (throttled) with the callback's name, and counted in
:attr:`GuardedNode.callback_errors`. The node keeps running: the driver's hardware worker,
its watchdog and its device are not affected by a callback's failure.

Every wrapped callback runs under :attr:`GuardedNode.callback_lock` (a no-op unless a node
sets one): a node with a thread of its own (the sim's tick loop) serialises it with the
executor's callbacks there, in one place.
"""

from __future__ import annotations

import contextlib
import traceback
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from vel_gripper_common.text import excerpt

LOG_THROTTLE_S = 1.0


def internal_error(exc: BaseException) -> str:
    """The reason a caller gets for an unexpected exception (bounded in length)."""
    return f"internal error: {type(exc).__name__}: {excerpt(str(exc))}"


class GuardedNode(Node):
    """A Node whose callbacks cannot end the spin (see the module docstring)."""

    callback_errors = 0
    #: Held around every wrapped callback (re-entrant where a callback sets parameters).
    callback_lock: contextlib.AbstractContextManager[Any] = contextlib.nullcontext()

    def _callback_failed(self, what: str, exc: Exception) -> None:
        self.callback_errors += 1
        frame = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
        where = f" at {frame.filename}:{frame.lineno}" if frame else ""
        logger: Any = self.get_logger()  # type: ignore[no-untyped-call]  # rclpy is untyped
        logger.error(
            f"{what}: {internal_error(exc)}{where}; the node keeps running",
            throttle_duration_sec=LOG_THROTTLE_S,
        )

    def create_service(self, srv_type: Any, srv_name: str, callback: Any, **kwargs: Any) -> Any:
        def guarded(request: Any, response: Any) -> Any:
            try:
                with self.callback_lock:
                    return callback(request, response)
            except Exception as exc:  # the net: the caller gets a reply saying so
                self._callback_failed(f"service {srv_name}", exc)
                if hasattr(response, "success"):
                    response.success = False
                if hasattr(response, "message"):
                    response.message = internal_error(exc)
                return response

        return super().create_service(srv_type, srv_name, guarded, **kwargs)

    def create_subscription(
        self, msg_type: Any, topic: str, callback: Any, *args: Any, **kwargs: Any
    ) -> Any:
        def guarded(msg: Any) -> None:
            try:
                with self.callback_lock:
                    callback(msg)
            except Exception as exc:  # the net: this message is dropped
                self._callback_failed(f"subscription {topic}", exc)

        return super().create_subscription(msg_type, topic, guarded, *args, **kwargs)

    def create_timer(
        self, timer_period_sec: float, callback: Any, *args: Any, **kwargs: Any
    ) -> Any:
        name = getattr(callback, "__name__", "timer")

        def guarded() -> None:
            try:
                with self.callback_lock:
                    callback()
            except Exception as exc:  # the net: this tick is skipped
                self._callback_failed(f"timer {name}", exc)

        return super().create_timer(timer_period_sec, guarded, *args, **kwargs)

    def add_on_set_parameters_callback(
        self, callback: Callable[[list[Any]], SetParametersResult]
    ) -> None:
        def guarded(parameters: list[Any]) -> SetParametersResult:
            try:
                with self.callback_lock:
                    return callback(parameters)
            except Exception as exc:  # the net: a refusal with the reason
                self._callback_failed("parameter validation", exc)
                return SetParametersResult(successful=False, reason=internal_error(exc))

        super().add_on_set_parameters_callback(guarded)

    def add_post_set_parameters_callback(self, callback: Callable[[list[Any]], None]) -> None:
        def guarded(parameters: list[Any]) -> None:
            try:
                with self.callback_lock:
                    callback(parameters)
            except Exception as exc:  # the net: logged
                self._callback_failed("parameter update", exc)

        super().add_post_set_parameters_callback(guarded)


def guarded_callback(node: GuardedNode, what: str, callback: Any, default: Any) -> Any:
    """``callback`` (any arguments) wrapped as :class:`GuardedNode` wraps its own, under
    its ``callback_lock``: for callbacks registered elsewhere (an action server's goal and
    cancel callbacks, the sim's tick loop); ``default`` is returned when it raises."""

    def guarded(*args: Any) -> Any:
        try:
            with node.callback_lock:
                return callback(*args)
        except Exception as exc:  # the net
            node._callback_failed(what, exc)
            return default

    return guarded
