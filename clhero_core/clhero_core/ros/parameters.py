"""ROS parameters with descriptors: every clhero parameter says what it is and its range, and
either takes effect when set at run time or is read-only (docs/architecture.md "Parameters").

A parameter is read-only unless it is declared with a `LiveParameter`: then a set is first
checked (the descriptor's range by rclpy, then the parameter's own check, for every parameter of
the set before any is applied) and applied only once the whole set was accepted (rclpy's
post-set callback), so a set either takes effect whole or changes nothing and says why.
`use_sim_time`, which rclpy declares on every node, is refused at run time: the bring-up profile
fixes it at start (sim time in simulation, wall time on the robot).
"""

from __future__ import annotations

import functools
import weakref
from dataclasses import dataclass
from typing import Any, Callable, Optional

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.node import Node
from rclpy.parameter import Parameter

#: Why a run-time set of use_sim_time is refused.
USE_SIM_TIME_REFUSAL = ("use_sim_time is fixed when the node starts (the bring-up profile: sim time in simulation, "
                        "wall time on the robot); restart the node to change it")


def accept_any(value: Any) -> str:
    """The check of a live parameter whose descriptor's range says everything: accept."""
    return ""


@dataclass(frozen=True)
class LiveParameter:
    """How a parameter takes effect at run time: check(value) says why a value is refused ('' =
    accepted; the descriptor's range was checked before it), apply(value) makes it take effect
    (called once every parameter of the set was accepted, on the executor's thread)."""

    apply: Callable[[Any], None]
    check: Callable[[Any], str] = accept_any


class LiveParameters:
    """A node's live parameters and its one pair of set callbacks (check, then apply)."""

    def __init__(self, node: Node) -> None:
        self._parameters: dict[str, LiveParameter] = {}
        node.add_on_set_parameters_callback(self._check)
        node.add_post_set_parameters_callback(self._apply)

    def add(self, name: str, live: LiveParameter) -> None:
        self._parameters[name] = live

    def _check(self, parameters: list[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == "use_sim_time":
                return SetParametersResult(successful=False, reason=USE_SIM_TIME_REFUSAL)
            live = self._parameters.get(parameter.name)
            if live is None:
                continue  # read-only ones were refused by rclpy before this
            why = live.check(parameter.value)
            if why:
                return SetParametersResult(successful=False, reason=f"{parameter.name}: {why}")
        return SetParametersResult(successful=True)

    def _apply(self, parameters: list[Parameter]) -> None:
        for parameter in parameters:
            live = self._parameters.get(parameter.name)
            if live is not None:
                live.apply(parameter.value)


_LIVE_PARAMETERS: "weakref.WeakKeyDictionary[Node, LiveParameters]" = weakref.WeakKeyDictionary()


def live_parameters(node: Node) -> LiveParameters:
    """The node's LiveParameters, made (and its callbacks added) on first use."""
    registry = _LIVE_PARAMETERS.get(node)
    if registry is None:
        registry = _LIVE_PARAMETERS[node] = LiveParameters(node)
    return registry


def declare_parameter(node: Node, name: str, default: Any, description: str,
                      minimum: Optional[float] = None, maximum: Optional[float] = None,
                      read_only: bool = True, live: Optional[LiveParameter] = None) -> Any:
    """Declare a parameter with a descriptor (and a range for numbers); return its value.

    Read-only unless `live` says how it takes effect at run time (then read_only is ignored)."""
    registry = live_parameters(node)  # every clhero node refuses use_sim_time at run time
    descriptor = ParameterDescriptor(description=description, read_only=read_only and live is None)
    if minimum is not None and maximum is not None and not isinstance(default, bool):
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(minimum), to_value=int(maximum), step=0)]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(minimum),
                                                                  to_value=float(maximum), step=0.0)]
    value = _declare(node, name, default, descriptor)
    if live is not None:  # after the declaration, whose own set callbacks must not apply the start value
        why = live.check(value)
        if why:
            raise ValueError(f"parameter {name} = {value!r}: {why}")
        registry.add(name, live)
    return value


def _declare(node: Node, name: str, default: Any, descriptor: ParameterDescriptor) -> Any:
    try:
        return node.declare_parameter(name, default, descriptor).value
    except InvalidParameterTypeException:
        # `-p name:=2` for a float parameter arrives as an integer: accept it as the float it means.
        override = node.get_parameter_overrides().get(name) if hasattr(node, "get_parameter_overrides") \
            else getattr(node, "_parameter_overrides", {}).get(name)
        if not (isinstance(default, float) and override is not None and override.type_ == Parameter.Type.INTEGER):
            raise
        return node.declare_parameter(name, float(override.value), descriptor, ignore_override=True).value


def parameter_declarer(node: Node) -> Callable[..., Any]:
    """declare_parameter bound to a node: the short `declare(name, default, description, minimum,
    maximum[, live=...])` of a node's parameter list."""
    return functools.partial(declare_parameter, node)
