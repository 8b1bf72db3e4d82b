"""Running gait patterns: run_patterns, the life of a pattern process, and the gait_patterns executable.

`pattern_main(build)` is the main() of a pattern executable; `run_patterns([...])` runs several
patterns in one process and one executor, as gait_patterns runs the shipped ones. Each pattern
stays a separate node (and runnable alone with `ros2 run clhero_gait_controller <pattern>`);
sharing a process saves about 60 MB and a few seconds of discovery per pattern, and one
legs_state_com subscription serves them all. Usage::

    ros2 run clhero_gait_controller gait_patterns --patterns stand_up,alternating_tripod --ros-args ...
"""

from __future__ import annotations

import argparse
import sys
from typing import Callable, Optional

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter

from clhero_core.ros.spinning import init_for_executable

from .clhero_robot import ClheroRobot, run_patterns
from .patterns import PATTERNS


def run_pattern_process(add_robots: Callable[[list[ClheroRobot]], None], args: Optional[list[str]] = None) -> None:
    """The life of a pattern process: init, add_robots(robots) builds them into the list, run them
    all in one executor, and on the way out (Ctrl-C, SIGTERM, error) destroy every node built."""
    init_for_executable(args)
    robots: list[ClheroRobot] = []
    try:
        add_robots(robots)
        run_patterns(robots)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for robot in robots:
            robot.node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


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


def share_sim_time(robots: list[ClheroRobot]) -> None:
    """Drive every pattern's clock from the first node's time source (if it is on sim time).

    Each rclpy node on sim time handles every /clock message itself; at 100 Hz of sim time and 10x
    real time that is 1000 callbacks a second per node. rclpy has no public accessor for a node's
    TimeSource, hence the private attribute (guarded: without it each node keeps its own clock).
    """
    first = robots[0].node
    time_source = getattr(first, "_time_source", None)
    if time_source is None or not first.get_parameter("use_sim_time").value:
        return
    for robot in robots[1:]:
        time_source.attach_clock(robot.node.get_clock())


def main(args: Optional[list[str]] = None) -> None:
    arguments = list(sys.argv if args is None else args)
    non_ros = rclpy.utilities.remove_ros_args(arguments)
    parser = argparse.ArgumentParser(prog="gait_patterns", description=__doc__.split("\n")[0])
    parser.add_argument("--patterns", default=",".join(PATTERNS), help="comma-separated names (default: all)")
    options = parser.parse_args(non_ros[1:])
    try:
        names = parse_pattern_names(options.patterns)
    except ValueError as error:
        parser.error(str(error))

    def add_robots(robots: list[ClheroRobot]) -> None:
        for name in names:
            if not robots:
                robots.append(PATTERNS[name]())
                continue
            # One legs_state_com subscription and one /clock subscription serve every pattern: the
            # others run on wall time themselves and get the first node's sim time attached below.
            robots.append(PATTERNS[name](leg_state_cache=robots[0].leg_state_cache,
                                               parameter_overrides=[Parameter("use_sim_time", value=False)]))
        share_sim_time(robots)

    run_pattern_process(add_robots, arguments)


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
