"""Declaring node parameters with descriptors (description, range), the way every cleanbot node does it.

A parameter is read-only unless its node declares it dynamic: a node reads most of its parameters once, when it
builds its core objects, and a value set later (`ros2 param set`, a SetParameters request) would be accepted and
then ignored. A read-only parameter's SetParameters request gets successful = false with the reason
("Trying to set a read-only parameter: <name>."); its descriptor says so too (additional_constraints). A node that
declares a parameter `dynamic=True` applies every new value, through on_parameters_set.
"""
from __future__ import annotations

from collections.abc import Callable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node

from cleanbot_tools.errors import UserError

READ_ONLY_NOTE = "read-only: read once at start; restart the node to change it"


def declare(node: Node, name: str, default, description: str, value_range: tuple | None = None,
            dynamic: bool = False):
    """Declare one parameter and return its value; a value outside value_range is a UserError.

    dynamic: the node applies a value set at run time (it must register on_parameters_set for it);
    otherwise the parameter is read-only once declared.
    """
    descriptor = ParameterDescriptor(description=description, read_only=not dynamic)
    if not dynamic:
        descriptor.additional_constraints = READ_ONLY_NOTE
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


def on_parameters_set(node: Node, apply: dict[str, Callable[[object], str]],
                      check: dict[str, Callable[[object], None]] | None = None) -> None:
    """Apply run-time changes of a node's dynamic parameters: apply[name](value) puts the new value to work and
    returns a line for the log. rclpy has checked type, range and read-only before; check[name](value) may
    refuse a value rclpy cannot judge by raising ValueError, whose message becomes the reason. A request whose
    any parameter is refused changes nothing; the accepted ones are applied after all have been checked."""
    check = check or {}

    def validate(parameters) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name in check:
                try:
                    check[parameter.name](parameter.value)
                except ValueError as exc:
                    return SetParametersResult(successful=False, reason=f"parameter '{parameter.name}': {exc}")
        return SetParametersResult(successful=True)

    def after(parameters) -> None:
        for parameter in parameters:
            if parameter.name in apply:
                text = apply[parameter.name](parameter.value)
                node.get_logger().info(f"parameter '{parameter.name}' set to {parameter.value}: {text}")

    node.add_on_set_parameters_callback(validate)
    node.add_post_set_parameters_callback(after)


def declare_dirt_grid(node: Node) -> tuple[float, int, int, float, float]:
    """The dirt map's grid, declared alike by every node that makes one (dirt_map, dirt_spots), with the apartment's
    8 m x 6 m at 0.1 m as the default: (resolution_m, width_cells, height_cells, origin_x_m, origin_y_m), the
    arguments of cleanbot_models.grid.GridGeometry."""
    return (declare(node, "resolution_m", 0.10, "edge length of a dirt-map cell", (0.01, 2.0)),
            declare(node, "width_cells", 80, "cells along x", (1, 100000)),
            declare(node, "height_cells", 60, "cells along y", (1, 100000)),
            declare(node, "origin_x_m", 0.0, "x of the corner of cell (0, 0) in the map frame", (-1e6, 1e6)),
            declare(node, "origin_y_m", 0.0, "y of the corner of cell (0, 0) in the map frame", (-1e6, 1e6)))
