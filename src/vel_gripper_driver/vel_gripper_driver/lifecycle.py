"""The driver node's lifecycle glue: the transitions (configure opens and homes, activate
accepts commands, deactivate vents and refuses them, cleanup and shutdown close), one at a
time, each reporting why it failed. A mixin of :class:`~vel_gripper_driver.node.DriverNode`."""

from __future__ import annotations

from typing import Any

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn

from vel_gripper_common.callbacks import internal_error
from vel_gripper_driver.node_base import (
    COMMAND_TIMEOUT_S,
    ERROR,
    FAILURE,
    FINALIZED_REASON,
    INACTIVE_REASON,
    SUCCESS,
    UNCONFIGURED_REASON,
    VENT_TIMEOUT_S,
    DriverParts,
    DriverStartupError,
)


class DriverLifecycle(DriverParts):
    """Lifecycle callbacks and the guarded ``change_state`` service."""

    @property
    def lifecycle_state(self) -> str:
        """The lifecycle state's label: ``unconfigured``, ``inactive``, ``active``,
        ``finalized``, or a transition state such as ``configuring``."""
        return str(self._state_machine.current_state[1])

    def _guard_change_state(self, change_state: Any) -> Any:
        """The ``change_state`` service, one transition at a time; an unknown or
        unavailable transition replies failure (rclpy's raises RCLError) and is logged."""

        def guarded(request: Any, response: Any) -> Any:
            transition = request.transition.label or f"id {request.transition.id}"
            if not self._transition_lock.acquire(blocking=False):
                self.get_logger().warning(
                    f"change_state {transition} refused: another transition is in progress"
                )
                response.success = False
                return response
            try:
                return change_state(request, response)
            except _rclpy.RCLError:
                self.get_logger().warning(
                    f"change_state {transition} refused: not a transition from "
                    f"{self.lifecycle_state}"
                )
                response.success = False
                return response
            finally:
                self._transition_lock.release()

        return guarded

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the backend, self-test, vent and home the lock; inactive on success."""
        return self._transition("configure", self._configure, failure=FAILURE)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition("activate", self._activate)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition("deactivate", self._deactivate)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition("cleanup", lambda: self._release(UNCONFIGURED_REASON))

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._transition("shutdown", lambda: self._release(FINALIZED_REASON))

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """After a failed transition: vented and closed, back to unconfigured."""
        self._release(UNCONFIGURED_REASON)
        return SUCCESS

    def _transition(
        self,
        what: str,
        action: Any,
        failure: TransitionCallbackReturn | None = None,
    ) -> TransitionCallbackReturn:
        """Run ``action``; on an exception vent, close, log and report the reason.

        ``failure`` is the code for a DriverStartupError: FAILURE for configure (back to
        unconfigured); otherwise ERROR, as for any other exception, so that on_error
        leaves the node unconfigured, which matches its closed backend. rclpy swallows a
        callback's exception without a word, hence the catch here.
        """
        try:
            action()
        except Exception as exc:
            reason = str(exc) if isinstance(exc, DriverStartupError) else internal_error(exc)
            self._last_error = f"{what}: {reason}"
            self._release(UNCONFIGURED_REASON)
            self.get_logger().error(
                f"lifecycle {what} failed: {reason}; the backend is vented and closed"
            )
            self._publish_lifecycle()
            if isinstance(exc, DriverStartupError) and failure is not None:
                return failure
            return ERROR
        self._last_error = ""
        worker = self._worker
        if worker is not None:
            self._publish(worker.snapshot)
        else:
            self._publish_lifecycle()
        return SUCCESS

    def _configure(self) -> None:
        self._start_hardware()
        backend = self._backend
        self.get_logger().info(
            f"configured: backend {backend.hardware_id() if backend else '?'}, "
            f"cap {self._param('max_pressure_kpa')} kPa"
        )

    def _activate(self) -> None:
        worker = self._worker
        if worker is None:
            raise DriverStartupError(self._refusal)
        result = worker.call(lambda c: c.enable(), COMMAND_TIMEOUT_S)
        if not result.ok:
            raise DriverStartupError(f"the hardware worker did not enable: {result.message}")
        self.get_logger().info(
            f"ready: backend {self._backend.hardware_id() if self._backend else '?'}, "
            f"{worker.snapshot.mode.value} mode, cap {self._param('max_pressure_kpa')} kPa"
        )

    def _deactivate(self) -> None:
        worker = self._worker
        if worker is None:
            raise DriverStartupError(self._refusal)
        # Ahead of the queue, as a vent: whatever is queued behind it is then refused.
        result = worker.call(lambda c: c.disable(INACTIVE_REASON), VENT_TIMEOUT_S, urgent=True)
        if not result.ok:
            self.get_logger().warning(f"deactivate: {result.message}")
        self.get_logger().info(f"inactive: {result.message}")
