"""lay_down: every leg backwards to the rest angle (pi), lowering the chassis onto the floor.

Backwards, as in the thesis (7.3): turning forwards would swing the legs' tips under the chassis.
"""

from __future__ import annotations

import math

from clhero_core.robot_geometry import ALL_LEGS, PATTERN_MAX_LEG_VELOCITY

from ..clhero_robot import ClheroRobot
from ..pattern_args import ArgSpec
from .common import SETTLING_TOLERANCE_DEG, declare_in_position_tolerance, move_and_wait

PATTERN_NAME = "lay_down"

ARGS = [
    ArgSpec("velocity", "float", 1.5, minimum=0.1, maximum=PATTERN_MAX_LEG_VELOCITY, unit="rad/s",
            description="Leg speed while laying down (turning backwards)"),
    ArgSpec("rest_angle", "float", math.pi, minimum=math.radians(120.0), maximum=math.radians(240.0), unit="rad",
            description="Leg angle to rest at, legs up (the thesis' stand-by position is pi)"),
]


def build(**robot_kwargs) -> ClheroRobot:
    robot = ClheroRobot(PATTERN_NAME, args=ARGS, **robot_kwargs)
    tolerance = declare_in_position_tolerance(robot, SETTLING_TOLERANCE_DEG)

    def state_1(robot: ClheroRobot) -> None:
        rest, velocity = robot.arg("rest_angle"), -robot.arg("velocity")
        move_and_wait(robot, {leg: (rest, velocity) for leg in ALL_LEGS}, tolerance, next_state=None)

    robot.attach_state(1, state_1, initial=True)
    robot.buffer_commands(True)
    return robot
