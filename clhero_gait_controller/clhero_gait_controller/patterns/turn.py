"""turn: turning in place with an alternating tripod (thesis 7.5, original 5.3).

Arg `direction` left (counter-clockwise seen from above) or right. The inner side's legs run the
tripod phases backwards. States: 1 stand up; 2 positioning without moving the supporting legs
(tripod 1 stays at 0, tripod 2 swings forward to pi); 3 tripod 1 on the ground, tripod 2 aerial;
4 the swap; 3 and 4 alternate. Same args and defaults as alternating_tripod, re-read at every
state entry.
"""

from __future__ import annotations

import math
from typing import Sequence

from ..clhero_robot import ClheroRobot, pattern_main
from ..gait_math import TripodPhases, turning_senses
from ..pattern_args import ArgSpec
from ..robot_geometry import TRIPOD_2
from .common import attach_tripod_gait, declare_in_position_tolerance, move_and_wait
from .tripod_args import TRIPOD_ARGS, TRIPOD_CONSTRAINTS

PATTERN_NAME = "turn"
ARGS = [ArgSpec("direction", "choice", "left", choices=("left", "right"),
                description="Turn left (counter-clockwise seen from above) or right")] + TRIPOD_ARGS
#: Positioning swings tripod 2 up at this multiple of the stand-up speed (original turn_left).
POSITIONING_SPEED_FACTOR = 2.0


def half_step(robot: ClheroRobot, on_ground: Sequence[int], aerial: Sequence[int]) -> dict:
    gait = TripodPhases(robot.arg("ground_angle"), robot.arg("ground_velocity"))
    return gait.half_step(on_ground, aerial, turning_senses(robot.arg("direction")))


def build(**robot_kwargs) -> ClheroRobot:
    robot = ClheroRobot(PATTERN_NAME, args=ARGS, constraints=TRIPOD_CONSTRAINTS, **robot_kwargs)
    tolerance = declare_in_position_tolerance(robot, default_deg=5.0)

    def position_legs(robot: ClheroRobot) -> None:
        speed = POSITIONING_SPEED_FACTOR * robot.arg("stand_up_velocity")
        # Tripod 1 stays where standing up left it (at 0, holding): only tripod 2 moves.
        move_and_wait(robot, {leg: (math.pi, speed) for leg in TRIPOD_2}, tolerance, next_state=3)

    attach_tripod_gait(robot, tolerance, position_legs, half_step, first_aerial=TRIPOD_2)
    robot.buffer_commands(True)
    return robot


def main(args: list[str] | None = None) -> None:
    pattern_main(build, args)


if __name__ == "__main__":
    main()
