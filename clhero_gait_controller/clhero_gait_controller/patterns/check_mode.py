"""check_mode: the thesis' worked example (section 6.8) and the reference for writing patterns.

Checks that the actuators are free and turn both ways: state 1 sends every leg to +90 deg turning
forward (positive velocity), state 2 to 270 deg turning backwards; it loops until stopped.
"""

from __future__ import annotations

import math

from clhero_core.robot_geometry import ALL_LEGS, PATTERN_MAX_LEG_VELOCITY

from ..clhero_robot import ClheroRobot
from ..pattern_args import ArgSpec

PATTERN_NAME = "check_mode"
FORWARD_TARGET = math.radians(90.0)
BACKWARD_TARGET = math.radians(270.0)
#: A leg within 2 deg of its target has arrived (the thesis' threshold).
ARRIVAL_TOLERANCE = math.radians(2.0)

ARGS = [ArgSpec("velocity", "float", math.pi, minimum=0.1, maximum=PATTERN_MAX_LEG_VELOCITY, unit="rad/s",
                description="Leg speed of both moves (forward in state 1, backwards in state 2)")]


def go_to(robot: ClheroRobot, target: float, velocity: float, next_state: int) -> None:
    """Command every leg to target, then wait for arrival and move on to next_state."""
    robot.set_leg_position(ALL_LEGS, target, velocity=velocity)
    sent = robot.send_commands()
    for _ in robot.state_loop(rate_hz=100.0):
        if not sent:  # the command interface refused or did not answer: try again
            sent = robot.send_commands()
        elif robot.legs_at(target, ARRIVAL_TOLERANCE):
            robot.transition(next_state)


def state_1(robot: ClheroRobot) -> None:
    go_to(robot, FORWARD_TARGET, +robot.arg("velocity"), next_state=2)


def state_2(robot: ClheroRobot) -> None:
    go_to(robot, BACKWARD_TARGET, -robot.arg("velocity"), next_state=1)


def build(**robot_kwargs) -> ClheroRobot:
    robot = ClheroRobot(PATTERN_NAME, args=ARGS, **robot_kwargs)
    robot.attach_state(1, state_1, initial=True)
    robot.attach_state(2, state_2)
    robot.buffer_commands(True)
    return robot
