"""Parameters declared once, on the config dataclass's field: default, doc, unit, range, read-only.

The pattern of generate_parameter_library (ros2_control's controllers): one entry per
parameter, from which the node's declarations, the validation and the docs' table are
all generated. Here the entry is the dataclass field itself::

    @dataclass(frozen=True)
    class CommandParams:
        goal_tolerance_rad: float = param(0.02, "reached within this tip angle", "rad", 1e-4, 0.5)

        def __post_init__(self) -> None:
            check_fields(self)

Pure (no rclpy): the cores import it; ``vel_gripper_common.parameters.specs_from`` turns the
fields into the node's descriptors.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import MISSING, Field, dataclass, field, fields
from typing import Any, TypeVar

T = TypeVar("T")

#: The key of a field's metadata that holds its :class:`ParamMeta`.
PARAM_KEY = "vel_gripper_param"


@dataclass(frozen=True)
class ParamMeta:
    """What a ROS parameter needs beyond the field's name and default."""

    doc: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    read_only: bool = False


def param(
    default: Any,
    doc: str,
    unit: str = "",
    low: float | None = None,
    high: float | None = None,
    *,
    read_only: bool = False,
) -> Any:
    """A dataclass field that is also a ROS parameter (see the module docstring)."""
    meta = ParamMeta(doc, unit, low, high, read_only)
    return field(default=default, metadata={PARAM_KEY: meta})


@dataclass(frozen=True)
class ParamField:
    """One parameter field of a config class: name, default, metadata."""

    name: str
    default: Any
    meta: ParamMeta


def param_fields(cls: type) -> list[ParamField]:
    """The fields of ``cls`` made with :func:`param`, in declaration order."""
    out = []
    for f in fields(cls):
        meta = f.metadata.get(PARAM_KEY)
        if meta is not None:
            out.append(ParamField(f.name, _default(f), meta))
    return out


def config_from(cls: type[T], value: Callable[[str], Any], prefix: str = "", **given: Any) -> T:
    """A ``cls`` whose parameter fields are read with ``value(prefix + name)``; ``given``
    replaces some of them (a checked value, a change under validation)."""
    read = {p.name: value(prefix + p.name) for p in param_fields(cls) if p.name not in given}
    return cls(**read, **given)


def _default(f: Field[Any]) -> Any:
    if f.default is not MISSING:
        return f.default
    if f.default_factory is not MISSING:
        return f.default_factory()
    raise TypeError(f"parameter field {f.name!r} has no default")


def range_reason(name: str, value: Any, meta: ParamMeta) -> str | None:
    """Why ``value`` is not a valid ``name`` (its type against a number's, its range), or None."""
    if meta.low is None or meta.high is None:
        return None
    unit = f" {meta.unit}" if meta.unit else ""
    number = isinstance(value, int | float) and not isinstance(value, bool)
    if not (number and math.isfinite(value) and meta.low <= value <= meta.high):
        return f"{name} = {value!r}{unit} must be in [{meta.low:g}, {meta.high:g}]{unit}"
    return None


def check_fields(obj: Any) -> None:
    """Raise ValueError naming the first parameter field of ``obj`` outside its range."""
    for p in param_fields(type(obj)):
        reason = range_reason(p.name, getattr(obj, p.name), p.meta)
        if reason is not None:
            raise ValueError(reason)


def markdown_table(rows: list[tuple[str, ParamField]]) -> str:
    """The docs' parameter table from ``(ROS name, field)`` rows."""
    lines = list(MARKDOWN_HEADER)
    for name, p in rows:
        m = p.meta
        unit = f" {m.unit}" if m.unit else ""
        span = "" if m.low is None or m.high is None else f"[{m.low:g}, {m.high:g}]{unit}"
        lines.append(markdown_row(name, p.default, span, m.read_only, m.doc))
    return "\n".join(lines) + "\n"


#: The docs' parameter tables' header (both table makers use it).
MARKDOWN_HEADER = ("| name | default | range | read-only | what |", "|---|---|---|---|---|")


def markdown_row(name: str, default: Any, span: str, read_only: bool, doc: str) -> str:
    """One row of a docs' parameter table."""
    if isinstance(default, bool):
        shown = str(default).lower()
    elif isinstance(default, int | float):
        shown = f"{default:g}"
    elif isinstance(default, str):
        shown = f"`{default}`" if default else '`""`'
    else:
        shown = f"`{default}`"
    cell = doc.replace("|", "\\|")  # a literal bar would end the cell
    return f"| `{name}` | {shown} | {span} | {'yes' if read_only else 'no'} | {cell} |"
