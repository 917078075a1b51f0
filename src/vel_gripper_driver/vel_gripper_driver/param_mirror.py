"""The driver node's parameters: validated in the on-set callback (no side effects), applied
in the post-set callback, and mirrored back from the controller (the setpoint and the lock
that a service, the stream or a fault changed), marked as a mirror so that they are neither
validated nor applied again. A mixin of :class:`~vel_gripper_driver.node.DriverNode`."""

from __future__ import annotations

import contextlib
from contextlib import AbstractContextManager
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter

from vel_gripper_common.lock import Lock
from vel_gripper_common.text import excerpt
from vel_gripper_driver import params
from vel_gripper_driver.backends import BACKENDS, check_option
from vel_gripper_driver.node_base import (
    RUNTIME_CONFIG,
    DriverParts,
    reconfigure_command,
    setpoint_command,
)
from vel_gripper_driver.state import SetpointSource, check_config, check_setpoint


class DriverParameters(DriverParts):
    """Parameter validation, application and the mirror of the controller's state."""

    def _accept_deprecated_names(self) -> None:
        """Map deprecated parameter names in the start-up overrides onto the new ones.

        rclpy keeps the overrides (``--ros-args -p``, params files, ``parameter_overrides``)
        in ``_parameter_overrides`` until each name is declared; mapping them there, before
        declaring, keeps one declared name per parameter.
        """
        migrated = params.migrate_overrides(self._parameter_overrides)
        self._parameter_overrides = migrated.overrides
        for warning in migrated.warnings:
            self.get_logger().warning(f"{warning} (the old name goes in the next release)")

    def _param(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _accepting_parameters(self) -> AbstractContextManager[object]:
        """Held around each remote parameter set: no motion starts between its validation
        and its submission, so success means applied (:mod:`.runtime`)."""
        worker = getattr(self, "_worker", None)  # None until the hardware runs
        return worker.accepting() if worker is not None else contextlib.nullcontext()

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate only; nothing changes here. A mirrored value is the controller's own."""
        if self._mirroring():
            return SetParametersResult(successful=True)
        for prm in parameters:
            reason = self._check_parameter(prm.name, prm.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _check_parameter(self, name: str, value: Any) -> str | None:
        name = params.RUNTIME_ALIASES.get(name, name)
        snap = self._worker.snapshot if self._worker else None
        if name == "pressure_kpa":
            if snap:
                return check_setpoint(value, snap)
            if not self._declaring and value != 0.0:
                return f"pressure_kpa {value!r} refused: {self._refusal}"
            return None
        if name in RUNTIME_CONFIG and snap:
            return check_config(snap, **{name: value})
        if name == "tip_free_folds":
            return Lock.check(self._param("n_folds"), value, "tip_free_folds")
        if name == "backend" and value not in BACKENDS:
            return f"backend {excerpt(value)} is not one of {', '.join(BACKENDS)}"
        if name == "mock_faults" and self._backend is not None:
            return self._backend.check_faults(value)
        section, dot, field = name.partition(".")
        if dot and section in BACKENDS:
            return check_option(section, field, value)
        if dot and section == "lock":
            return check_option("mock", field, value)
        return None

    def _post_set_parameters(self, parameters: list[Parameter]) -> None:
        """Apply validated values (only once the hardware runs; start-up applies the rest)."""
        worker = self._worker
        if worker is None or self._mirroring():
            return
        for prm in parameters:
            value = prm.value
            if prm.name == "pressure_kpa":
                command = setpoint_command(value, SetpointSource.PARAM)
                self._param_ticket = worker.submit_ahead(command)
            elif prm.name in RUNTIME_CONFIG:
                command = reconfigure_command(prm.name, value)
                self._param_ticket = worker.submit_ahead(command)
            elif prm.name == "publish_rate_hz":
                self._timer.timer_period_ns = int(1e9 / value)
                self._timer.reset()
            elif prm.name == "status_rate_hz":
                self._status_timer.timer_period_ns = int(1e9 / value)
                self._status_timer.reset()
            elif prm.name == "mock_faults" and self._backend is not None:
                self._backend.set_faults(value)
            elif prm.name in params.RUNTIME_ALIASES:
                new = params.RUNTIME_ALIASES[prm.name]
                self.get_logger().warning(f"parameter {prm.name!r} is deprecated: use {new!r}")
                self.set_parameters([Parameter(new, value=value)])

    def _mirroring(self) -> bool:
        return bool(getattr(self._mirror, "active", False))

    def _sync_parameters(self) -> None:
        """Write the controller's setpoint into its parameter (the tip preset
        ``tip_free_folds`` changes only through its own parameter, so it needs no mirror).

        Skipped while a parameter set is still on its way to the worker (its ticket resolves
        only once the snapshot shows it; the queue is FIFO), so a fresh set is never
        overwritten with the value it replaces. Runs on the timer and after every service.
        """
        worker = self._worker
        pending = self._param_ticket
        if worker is None or (pending is not None and pending.wait(0.0) is None):
            return
        snap = worker.snapshot  # read after the ticket check: it shows that set
        setpoint = float(snap.setpoint_kpa)
        if self._param("pressure_kpa") != setpoint:
            self._write_mirrored([Parameter("pressure_kpa", value=setpoint)])

    def _write_mirrored(self, changes: list[Parameter]) -> None:
        """Set parameters to the state in force, without validating or applying them."""
        if not changes:
            return
        with self._sync_lock:
            self._mirror.active = True
            try:
                self.set_parameters(changes)
            finally:
                self._mirror.active = False
