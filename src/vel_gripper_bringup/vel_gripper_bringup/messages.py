"""ROS messages to and from the client's plain values: parameters, diagnostics, status."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue

from vel_gripper_interfaces.msg import GripperStatus

from .state import DriverStatus


def parameter_msg(name: str, value: bool | int | float | str) -> ParameterMsg:
    """A parameter message typed after the Python value (bool before int: bool is an int)."""
    if isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    elif isinstance(value, int):
        v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    elif isinstance(value, float):
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    elif isinstance(value, str):
        v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    else:
        raise TypeError(f"parameter {name}: unsupported value type {type(value).__name__}")
    return ParameterMsg(name=name, value=v)


_VALUE_FIELDS = {
    ParameterType.PARAMETER_BOOL: "bool_value",
    ParameterType.PARAMETER_INTEGER: "integer_value",
    ParameterType.PARAMETER_DOUBLE: "double_value",
    ParameterType.PARAMETER_STRING: "string_value",
}


def parameter_value(value: ParameterValue) -> bool | int | float | str | None:
    """The Python value of a scalar ParameterValue (None for unset or array types)."""
    field_name = _VALUE_FIELDS.get(value.type)
    return None if field_name is None else getattr(value, field_name)


def diagnostic_level(status: DiagnosticStatus) -> int:
    level = status.level
    return int.from_bytes(level, "little") if isinstance(level, bytes) else int(level)


def driver_status(msg: GripperStatus) -> DriverStatus:
    """The driver's ``status`` message as plain values."""
    return DriverStatus(
        mode=msg.mode,
        free_folds=int(msg.free_folds),
        locked_folds=int(msg.locked_folds),
        setpoint_kpa=float(msg.setpoint_kpa),
        measured_kpa=float(msg.measured_kpa),
        tendon_homed=bool(msg.tendon_homed),
        tendon_engaged=bool(msg.tendon_engaged),
        tendon_moving=bool(msg.tendon_moving),
        faults=tuple(msg.faults),
        stamp_s=msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
    )
