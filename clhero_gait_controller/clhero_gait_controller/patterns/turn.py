"""turn: turning in place with an alternating tripod (thesis 7.5, original 5.3).

Arg `direction` left (counter-clockwise seen from above) or right. The inner side's legs run the
tripod phases backwards. States: 1 stand up; 2 positioning without moving the supporting legs
(tripod 1 stays at 0, tripod 2 swings forward to pi); 3 tripod 1 on the ground, tripod 2 aerial;
4 the swap; 3 and 4 alternate. Same args and defaults as alternating_tripod, re-read at every
state entry.
"""

from __future__ import annotations

import math

from clhero_core.robot_geometry import TRIPOD_2

from ..clhero_robot import ClheroRobot
from ..pattern_args import ArgSpec
from .common import move_and_wait
from .tripod import TRIPOD_ARGS, TRIPOD_CONSTRAINTS, TripodState, attach_tripod_gait

PATTERN_NAME = "turn"
ARGS = [ArgSpec("direction", "choice", "left", choices=("left", "right"),
                description="Turn left (counter-clockwise seen from above) or right")] + TRIPOD_ARGS
#: Positioning swings tripod 2 up at this multiple of the stand-up speed (original turn_left).
POSITIONING_SPEED_FACTOR = 2.0


def position_legs(robot: ClheroRobot, tolerance: float) -> None:
    """State 2: tripod 1 stays where standing up left it (at 0, holding); tripod 2 swings up to pi."""
    speed = POSITIONING_SPEED_FACTOR * robot.arg("stand_up_velocity")
    move_and_wait(robot, {leg: (math.pi, speed) for leg in TRIPOD_2}, tolerance, next_state=TripodState.FIRST_PHASE)


def build(**robot_kwargs) -> ClheroRobot:
    robot = ClheroRobot(PATTERN_NAME, args=ARGS, constraints=TRIPOD_CONSTRAINTS, **robot_kwargs)
    attach_tripod_gait(robot, position_legs, first_aerial=TRIPOD_2, direction_arg="direction")
    robot.buffer_commands(True)
    return robot
