"""Parameter tables: one ``ParamSpec`` row per parameter, declared with a descriptor.

A node lists its parameters as data and declares them with :func:`declare_all`; rclpy
enforces each range and ``read_only`` before any on-set callback runs.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node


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


def declare_all(node: Node, specs: Iterable[ParamSpec]) -> None:
    """Declare every row in order (so the node's on-set callback validates launch values)."""
    for spec in specs:
        node.declare_parameter(spec.name, spec.default, spec.descriptor())
