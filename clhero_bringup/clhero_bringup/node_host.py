"""node_host: several of the suite's executables in one process, each node still a node of its own.

A bring-up profile entry with `shares_process_with: <entry>` runs inside that entry's process
(docs/simulation.md "One process for the loop"): the bring-up starts one node_host for the group,
and every entry keeps its own parameter files and values (each node gets them as its own
`cli_args`, never the others'), its name in overrides (`--set command_interface.x=...`) and its
topics and services on DDS. One executor spins them all, so a message between two of them crosses
no process boundary (rclpy-performance.md: 15 us a hop in-process against 250-300 us between
processes). Usage (what the bring-up runs; one --member per entry, in start order)::

    node_host --member '{"package": "clhero_sim_control", "executable": "sim_control_interface",
                         "arguments": [], "ros_args": ["--params-file", "...", "-p", "lockstep:=true"]}' ...
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import sys
from dataclasses import dataclass
from typing import Any, Optional, Sequence

from rclpy.node import Node

from clhero_core.ros.spinning import NodeGroup, run_node_groups

#: The executables that can share a process: (package, executable) -> "module:object", a Node
#: class (a single-node executable without arguments of its own) or a function
#: (arguments, **node_kwargs) -> NodeGroup.
SHAREABLE_EXECUTABLES = {
    ("clhero_sim_control", "sim_control_interface"): "clhero_sim_control.sim_control_interface:SimControlInterfaceNode",
    ("clhero_gait_controller", "command_interface"): "clhero_gait_controller.command_interface:CommandInterfaceNode",
    ("clhero_gait_controller", "gait_patterns"): "clhero_gait_controller.pattern_host:node_group",
    ("clhero_odom", "legs_odometry"): "clhero_odom.legs_odometry:LegsOdometryNode",
}
# Not the gait pattern interface: it waits for the command interface inside a service callback
# (docs/architecture.md "Executors"), which in a shared executor would wait for itself.


@dataclass(frozen=True)
class Member:
    """One profile entry inside a node_host: what to build and the ROS arguments of its nodes."""

    package: str
    executable: str
    arguments: tuple[str, ...] = ()
    ros_args: tuple[str, ...] = ()

    def to_argument(self) -> str:
        return json.dumps({"package": self.package, "executable": self.executable,
                           "arguments": list(self.arguments), "ros_args": list(self.ros_args)})

    @classmethod
    def from_argument(cls, text: str) -> "Member":
        """Parse one --member value; ValueError says what is wrong with it."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise ValueError(f"--member is not JSON: {error}") from None
        if not isinstance(data, dict) or not all(isinstance(data.get(key), str) for key in ("package", "executable")):
            raise ValueError(f"--member {text!r}: needs text 'package' and 'executable'")
        lists = {key: data.get(key, []) for key in ("arguments", "ros_args")}
        if not all(isinstance(value, list) and all(isinstance(item, str) for item in value)
                   for value in lists.values()):
            raise ValueError(f"--member {text!r}: 'arguments' and 'ros_args' must be lists of text")
        member = cls(data["package"], data["executable"], tuple(lists["arguments"]), tuple(lists["ros_args"]))
        shareable_problem = not_shareable(member.package, member.executable)
        if shareable_problem:
            raise ValueError(shareable_problem)
        return member


def not_shareable(package: str, executable: str) -> str:
    """Why an executable cannot run in a node_host ('' when it can)."""
    if (package, executable) in SHAREABLE_EXECUTABLES:
        return ""
    known = ", ".join(f"{p} {e}" for p, e in SHAREABLE_EXECUTABLES)
    return f"{package} {executable} cannot share a process (those that can: {known})"


def build_member(member: Member) -> NodeGroup:
    """The member's nodes, each with the member's own ROS arguments only."""
    module_name, _, attribute = SHAREABLE_EXECUTABLES[(member.package, member.executable)].partition(":")
    target: Any = getattr(importlib.import_module(module_name), attribute)
    node_kwargs = {"cli_args": ["--ros-args", *member.ros_args], "use_global_arguments": False}
    if inspect.isclass(target) and issubclass(target, Node):
        if member.arguments:
            raise ValueError(f"{member.package} {member.executable} takes no arguments, got {list(member.arguments)}")
        return NodeGroup([target(**node_kwargs)])
    return target(list(member.arguments), **node_kwargs)


def parse_members(arguments: Sequence[str]) -> list[Member]:
    parser = argparse.ArgumentParser(prog="node_host", description=__doc__.split("\n")[0])
    parser.add_argument("--member", action="append", required=True, help="one entry of the process (JSON)")
    options = parser.parse_args(list(arguments))
    try:
        return [Member.from_argument(text) for text in options.member]
    except ValueError as error:
        parser.error(str(error))


def main(args: Optional[list[str]] = None) -> None:
    arguments = list(sys.argv if args is None else args)
    members = parse_members(arguments[1:])

    def build(groups: list[NodeGroup]) -> None:
        for member in members:  # one by one: those built before a failure are destroyed
            groups.append(build_member(member))

    run_node_groups(build, arguments[:1])


if __name__ == "__main__":
    main()
