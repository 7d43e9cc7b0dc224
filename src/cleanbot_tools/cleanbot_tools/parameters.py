"""Declaring node parameters with descriptors (description, range), the way every cleanbot node does it."""
from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

from cleanbot_tools.errors import UserError


def declare(node: Node, name: str, default, description: str, value_range: tuple | None = None,
            read_only: bool = False):
    """Declare one parameter and return its value; a value outside value_range is a UserError."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if value_range is not None:
        low, high = value_range
        if isinstance(default, bool) or not isinstance(default, (int, float)):
            raise TypeError(f"parameter '{name}': a range needs a numeric default")
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
        else:
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)
            ]
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except Exception as exc:  # rclpy raises InvalidParameterValueException for out-of-range overrides
        raise UserError(f"parameter '{name}': {str(exc).splitlines()[0]}") from None
    if value_range is not None and not value_range[0] <= value <= value_range[1]:
        raise UserError(f"parameter '{name}' = {value} is outside [{value_range[0]}, {value_range[1]}]")
    return value
