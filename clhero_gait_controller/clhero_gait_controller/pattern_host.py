"""Running gait patterns: the life of a pattern process, and the gait_patterns executable.

`pattern_main(build)` is the main() of a pattern executable; gait_patterns runs several patterns
in one process and one executor (`node_group` builds them for a process shared with other nodes,
clhero_bringup's node_host; clhero_robot.run_patterns runs them in a test's thread). Each pattern
stays a separate node (and runnable alone with `ros2 run clhero_gait_controller <pattern>`);
sharing a process saves about 60 MB and a few seconds of discovery per pattern, and one
legs_state_com subscription serves them all. Usage::

    ros2 run clhero_gait_controller gait_patterns --patterns stand_up,alternating_tripod --ros-args ...
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, Callable, Optional, Sequence

import rclpy

from clhero_core.ros.spinning import NodeGroup, run_node_groups

from .clhero_robot import ClheroRobot
from .patterns import PATTERNS


def pattern_group(robots: list[ClheroRobot]) -> NodeGroup:
    """Patterns as a group of a node process: their nodes, their FSM threads started and shut down."""
    def start() -> None:
        for robot in robots:
            robot.start()

    def stop() -> None:
        for robot in robots:
            robot.shutdown()

    return NodeGroup([robot.node for robot in robots], start, stop)


def run_pattern_process(add_robots: Callable[[list[ClheroRobot]], None], args: Optional[list[str]] = None) -> None:
    """The life of a pattern process: add_robots(robots) builds them into the list, and they run
    in one executor until Ctrl-C or SIGTERM (clhero_core.ros.spinning.run_node_groups)."""
    def build(groups: list[NodeGroup]) -> None:
        robots: list[ClheroRobot] = []
        group = pattern_group(robots)
        groups.append(group)
        try:
            add_robots(robots)
        finally:  # what was built before a failure is destroyed too
            group.nodes[:] = [robot.node for robot in robots]

    run_node_groups(build, args)


def pattern_main(build: Callable[[], ClheroRobot], args: Optional[list[str]] = None) -> None:
    """The main() of a pattern executable: init, build the robot, run it, shut down."""
    run_pattern_process(lambda robots: robots.append(build()), args)


def parse_pattern_names(text: str) -> list[str]:
    """Comma-separated pattern names; raises ValueError naming the unknown ones."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in PATTERNS]
    if unknown or not names:
        raise ValueError(f"unknown or no patterns {unknown or text!r}; known: {', '.join(PATTERNS)}")
    return names


def build_patterns(names: Sequence[str], robots: list[ClheroRobot], **node_kwargs: Any) -> None:
    """The named patterns into robots, every one with node_kwargs (cli_args: its own parameters).

    One legs_state_com subscription serves every pattern (the first one's LegStateCache). Each
    node keeps its own clock and says so (use_sim_time as the profile set it): one /clock
    subscription per pattern costs nothing measurable in the lockstep benchmark (6.2-6.8x against
    6.6x with one shared, docs/benchmarks.md)."""
    for name in names:
        if not robots:
            robots.append(PATTERNS[name](**node_kwargs))
            continue
        robots.append(PATTERNS[name](leg_state_cache=robots[0].leg_state_cache, **node_kwargs))


def parse_arguments(arguments: Sequence[str]) -> list[str]:
    """The gait_patterns command line (ROS arguments removed) -> the pattern names; exits with a
    usage error naming the unknown ones."""
    parser = argparse.ArgumentParser(prog="gait_patterns", description=__doc__.split("\n")[0])
    parser.add_argument("--patterns", default=",".join(PATTERNS), help="comma-separated names (default: all)")
    options = parser.parse_args(list(arguments))
    try:
        return parse_pattern_names(options.patterns)
    except ValueError as error:
        parser.error(str(error))


def node_group(arguments: Sequence[str], **node_kwargs: Any) -> NodeGroup:
    """gait_patterns as a group of a shared process (clhero_bringup's node_host)."""
    robots: list[ClheroRobot] = []
    build_patterns(parse_arguments(arguments), robots, **node_kwargs)
    return pattern_group(robots)


def main(args: Optional[list[str]] = None) -> None:
    arguments = list(sys.argv if args is None else args)
    names = parse_arguments(rclpy.utilities.remove_ros_args(arguments)[1:])
    run_pattern_process(lambda robots: build_patterns(names, robots), arguments)


def pattern_entry_point(name: str) -> Callable[[Optional[list[str]]], None]:
    """The main() of the executable of one shipped pattern (`ros2 run clhero_gait_controller <name>`)."""
    build = PATTERNS[name]
    return lambda args=None: pattern_main(build, args)


# The executables of the shipped patterns (setup.py's console_scripts name these).
stand_up = pattern_entry_point("stand_up")
lay_down = pattern_entry_point("lay_down")
alternating_tripod = pattern_entry_point("alternating_tripod")
turn = pattern_entry_point("turn")
step_climb = pattern_entry_point("step_climb")
check_mode = pattern_entry_point("check_mode")
offset_setting = pattern_entry_point("offset_setting")

if __name__ == "__main__":
    main()
