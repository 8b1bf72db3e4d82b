"""ROS parameters with descriptors: every clhero parameter says what it is and its range."""

from __future__ import annotations

import functools
from typing import Any, Callable, Optional

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter

def declare_parameter(node: Node, name: str, default: Any, description: str,
                      minimum: Optional[float] = None, maximum: Optional[float] = None,
                      read_only: bool = False) -> Any:
    """Declare a parameter with a descriptor (and a range for numbers); return its value."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if minimum is not None and maximum is not None:
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(minimum), to_value=int(maximum), step=0)]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(minimum),
                                                                  to_value=float(maximum), step=0.0)]
    try:
        return node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException:
        # `-p name:=2` for a float parameter arrives as an integer: accept it as the float it means.
        override = node.get_parameter_overrides().get(name) if hasattr(node, "get_parameter_overrides") \
            else getattr(node, "_parameter_overrides", {}).get(name)
        if not (isinstance(default, float) and override is not None and override.type_ == Parameter.Type.INTEGER):
            raise
        return node.declare_parameter(name, float(override.value), descriptor, ignore_override=True).value


def parameter_declarer(node: Node, read_only: bool = False) -> Callable[..., Any]:
    """declare_parameter bound to a node (and to read_only unless a call says otherwise): the short
    `declare(name, default, description, minimum, maximum)` of a node's parameter list."""
    return functools.partial(declare_parameter, node, read_only=read_only)
