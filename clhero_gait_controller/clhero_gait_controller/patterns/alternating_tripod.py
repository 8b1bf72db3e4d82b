"""alternating_tripod: the closed-loop alternating tripod gait (thesis 7.4, original 5.1).

States: 1 stand up; 2 legs positioning (tripod 1 forward to its take-off angle, tripod 2
backwards to its landing angle); 3 tripod 1 aerial, tripod 2 on the ground; 4 the swap; 3 and 4
alternate, each switching once every leg is within `in_position_tolerance` of its target. The
args are read at every state entry, so update_args changes a running gait at the next phase.
"""

from __future__ import annotations

from typing import Sequence

from ..clhero_robot import ClheroRobot, pattern_main
from ..gait_math import TripodPhases
from ..robot_geometry import TRIPOD_1, TRIPOD_2
from .common import attach_tripod_gait, declare_in_position_tolerance, move_and_wait
from .tripod_args import TRIPOD_ARGS, TRIPOD_CONSTRAINTS

PATTERN_NAME = "alternating_tripod"
ARGS = TRIPOD_ARGS


def phases(robot: ClheroRobot) -> TripodPhases:
    return TripodPhases(robot.arg("ground_angle"), robot.arg("ground_velocity"))


def half_step(robot: ClheroRobot, on_ground: Sequence[int], aerial: Sequence[int]) -> dict:
    return phases(robot).half_step(on_ground, aerial)


def build(**robot_kwargs) -> ClheroRobot:
    robot = ClheroRobot(PATTERN_NAME, args=TRIPOD_ARGS, constraints=TRIPOD_CONSTRAINTS, **robot_kwargs)
    tolerance = declare_in_position_tolerance(robot, default_deg=5.0)

    def position_legs(robot: ClheroRobot) -> None:
        gait = phases(robot)
        moves = {leg: (gait.take_off_angle, +gait.ground_velocity) for leg in TRIPOD_1}
        moves.update({leg: (gait.landing_angle, -2.0 * gait.ground_velocity) for leg in TRIPOD_2})
        move_and_wait(robot, moves, tolerance, next_state=3)

    attach_tripod_gait(robot, tolerance, position_legs, half_step, first_aerial=TRIPOD_1)
    robot.buffer_commands(True)
    return robot


def main(args: list[str] | None = None) -> None:
    pattern_main(build, args)


if __name__ == "__main__":
    main()
