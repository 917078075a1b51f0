"""Parameter tables: one ``ParamSpec`` row per parameter, declared with a descriptor.

A node lists its parameters as data and declares them with :func:`declare_all`; rclpy
enforces each range and ``read_only`` before any on-set callback runs. Every node serves
its parameters through :class:`CheckedParameterService`.
"""

from __future__ import annotations

import contextlib
import difflib
from collections.abc import Callable, Iterable
from contextlib import AbstractContextManager
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParameters, SetParametersAtomically
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_service import ParameterService

from vel_gripper_common.fields import MARKDOWN_HEADER, ParamField, markdown_row, param_fields


def descriptor(
    description: str,
    *,
    read_only: bool = False,
    float_range: tuple[float, float] | None = None,
    int_range: tuple[int, int] | None = None,
) -> ParameterDescriptor:
    """A ParameterDescriptor; rclpy enforces the range before any on-set callback runs."""
    d = ParameterDescriptor(description=description, read_only=read_only)
    if float_range:
        d.floating_point_range = [
            FloatingPointRange(from_value=float_range[0], to_value=float_range[1], step=0.0)
        ]
    if int_range:
        d.integer_range = [IntegerRange(from_value=int_range[0], to_value=int_range[1], step=1)]
    return d


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its name, default (which fixes its type), description and limits."""

    name: str
    default: Any
    description: str
    float_range: tuple[float, float] | None = None
    int_range: tuple[int, int] | None = None
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        return descriptor(
            self.description,
            read_only=self.read_only,
            float_range=self.float_range,
            int_range=self.int_range,
        )


def spec_of(p: ParamField, prefix: str = "", span: tuple[float, float] | None = None) -> ParamSpec:
    """The :class:`ParamSpec` of a :func:`~vel_gripper_common.fields.param` field, named
    ``prefix + name``; ``span`` replaces a range that depends on the node (a fold count)."""
    low_high = span or (
        None if p.meta.low is None or p.meta.high is None else (p.meta.low, p.meta.high)
    )
    doc = f"{p.meta.doc}, {p.meta.unit}" if p.meta.unit else p.meta.doc
    integer = isinstance(p.default, int) and not isinstance(p.default, bool)
    return ParamSpec(
        prefix + p.name,
        p.default,
        doc,
        float_range=None if integer or low_high is None else (low_high[0], low_high[1]),
        int_range=(int(low_high[0]), int(low_high[1])) if integer and low_high else None,
        read_only=p.meta.read_only,
    )


def specs_from(
    cls: type, prefix: str = "", spans: dict[str, tuple[float, float]] | None = None
) -> list[ParamSpec]:
    """The parameter table of a config class: one row per ``param`` field, in order."""
    return [spec_of(p, prefix, (spans or {}).get(p.name)) for p in param_fields(cls)]


def markdown_of(specs: Iterable[ParamSpec]) -> str:
    """The docs' parameter table of a node's rows, in declaration order."""
    lines = list(MARKDOWN_HEADER)
    for spec in specs:
        low_high = spec.float_range or spec.int_range
        span = "" if low_high is None else f"[{low_high[0]:g}, {low_high[1]:g}]"
        lines.append(markdown_row(spec.name, spec.default, span, spec.read_only, spec.description))
    return "\n".join(lines) + "\n"


def declare_all(node: Node, specs: Iterable[ParamSpec]) -> None:
    """Declare every row in order (so the node's on-set callback validates launch values)."""
    for spec in specs:
        node.declare_parameter(spec.name, spec.default, spec.descriptor())


class UnknownParameterError(ValueError):
    """A parameter override (``-p``, a params file, ``--set``) names no declared parameter."""


def refuse_unknown_overrides(node: Node) -> None:
    """Raise :class:`UnknownParameterError` when an override names a parameter the node
    never declared, with the nearest declared name: rclpy ignores such an override in
    silence, so a misspelt ``pressur_kpa:=10.0`` would launch at the default."""
    # rclpy 7.1 keeps the overrides and the declared parameters in these two dicts and
    # offers no public accessor for the overrides.
    declared = sorted(node._parameters)
    unknown = sorted(set(node._parameter_overrides) - set(declared))
    if not unknown:
        return
    named = []
    for name in unknown:
        near = difflib.get_close_matches(name, declared, n=1)
        named.append(f"{name!r} (did you mean {near[0]!r}?)" if near else repr(name))
    raise UnknownParameterError(
        f"{node.get_fully_qualified_name()} has no parameter {', '.join(named)}: "
        f"an override must name one of its {len(declared)} declared parameters"
    )


def unknown_type_reason(msg: ParameterMsg) -> str | None:
    """Why a wire ``rcl_interfaces/Parameter`` has a type byte rclpy cannot read, or None."""
    known = sorted(t.value for t in Parameter.Type)
    if msg.value.type in known:
        return None
    return (
        f"parameter {msg.name!r}: ParameterValue.type {msg.value.type} is not a parameter "
        f"type (one of {known[0]}..{known[-1]})"
    )


class CheckedParameterService(ParameterService):
    """rclpy's parameter services, except that a set request with an unknown
    ``ParameterValue.type`` byte is refused with a reason: rclpy's own raises
    ``ValueError`` inside the service callback, which ends the executor's spin and with
    it the node (a remote set with a bad type byte killed it in 4 of 4 runs). Overrides the two set
    callbacks of ``rclpy.parameter_service.ParameterService`` (rclpy 7.1); create the
    node with ``start_parameter_services=False`` and then this service.

    ``guard`` (e.g. the driver's :meth:`~vel_gripper_driver.runtime.HardwareWorker.accepting`)
    is held around each set request, its validation and its on-set/post-set callbacks."""

    def __init__(
        self, node: Node, guard: Callable[[], AbstractContextManager[object]] | None = None
    ) -> None:
        self._guard = guard or contextlib.nullcontext
        super().__init__(node)  # type: ignore[no-untyped-call]  # rclpy's is untyped

    def _set_parameters_callback(
        self, request: SetParameters.Request, response: SetParameters.Response
    ) -> SetParameters.Response:
        for p in request.parameters:  # one by one, as rclpy does, so each gets its result
            reason = unknown_type_reason(p)
            if reason is not None:
                response.results.append(SetParametersResult(successful=False, reason=reason))
                continue
            one = SetParameters.Response()
            with self._guard():
                super()._set_parameters_callback(  # type: ignore[no-untyped-call]
                    SetParameters.Request(parameters=[p]), one
                )
            response.results.extend(one.results)
        return response

    def _set_parameters_atomically_callback(
        self, request: SetParametersAtomically.Request, response: SetParametersAtomically.Response
    ) -> SetParametersAtomically.Response:
        reasons = [r for p in request.parameters if (r := unknown_type_reason(p)) is not None]
        if reasons:
            response.result = SetParametersResult(successful=False, reason="; ".join(reasons))
            return response
        with self._guard():
            super()._set_parameters_atomically_callback(  # type: ignore[no-untyped-call]
                request, response
            )
        return response


USE_SIM_TIME = "use_sim_time"


def serve_parameters(
    node: Node,
    wall_clock_reason: str,
    guard: Callable[[], AbstractContextManager[object]] | None = None,
) -> CheckedParameterService:
    """The parameter rules of every node: serve them through
    :class:`CheckedParameterService` (the node is made with
    ``start_parameter_services=False``), and refuse ``use_sim_time`` true, at start-up
    (ValueError) and at run time (a refused set), because ``wall_clock_reason``.

    rclpy's TimeSource switches the clock inside its own on-set callback; this one,
    added later, runs first, so a refused set never reaches it (otherwise the sim froze
    for good waiting for the /clock it publishes, and the driver went silent).
    ``guard``: see :class:`CheckedParameterService`.
    """
    service = CheckedParameterService(node, guard)
    refusal = f"{USE_SIM_TIME} true is not supported: {wall_clock_reason}"
    if node.get_parameter(USE_SIM_TIME).value is True:
        raise ValueError(refusal)

    def check(params: list[Parameter]) -> SetParametersResult:
        if any(p.name == USE_SIM_TIME and p.value is True for p in params):
            return SetParametersResult(successful=False, reason=refusal)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(check)
    return service
