"""alternating_tripod: the closed-loop alternating tripod gait (thesis 7.4, original 5.1).

States: 1 stand up; 2 legs positioning (tripod 1 forward to its take-off angle, tripod 2
backwards to its landing angle); 3 tripod 1 aerial, tripod 2 on the ground; 4 the swap; 3 and 4
alternate, each switching once every leg is within `in_position_tolerance` of its target. The
args are read at every state entry, so update_args changes a running gait at the next phase.

Beyond the thesis: `direction: backward` walks backwards (every leg's phases mirrored; the
positioning too), and `steering` walks on an arc (gait_math: the two sides sweep different
angles in the same phase time). A change of direction takes effect at the next start (the legs
stand where the old sense put them); a change of steering at the next phase.
"""

from __future__ import annotations

from clhero_core.robot_geometry import TRIPOD_1, TRIPOD_2

from ..clhero_robot import ClheroRobot
from .common import move_and_wait
from .tripod import WALKING_ARGS, WALKING_CONSTRAINTS, TripodState, attach_tripod_gait, leg_senses, tripod_phases

PATTERN_NAME = "alternating_tripod"
ARGS = WALKING_ARGS


def position_legs(robot: ClheroRobot, tolerance: float) -> None:
    """State 2: tripod 1 on to its take-off angle, tripod 2 back (at twice the speed) to its
    landing angle, in the walking sense (forward: tripod 1 turns forward)."""
    gait, senses = tripod_phases(robot), leg_senses(robot, None)
    moves = {leg: (gait.take_off_for(leg, senses[leg]), senses[leg] * gait.ground_velocity) for leg in TRIPOD_1}
    moves.update({leg: (gait.landing_for(leg, senses[leg]), -2.0 * senses[leg] * gait.ground_velocity)
                  for leg in TRIPOD_2})
    move_and_wait(robot, moves, tolerance, next_state=TripodState.FIRST_PHASE)


def build(**robot_kwargs) -> ClheroRobot:
    robot = ClheroRobot(PATTERN_NAME, args=WALKING_ARGS, constraints=WALKING_CONSTRAINTS, **robot_kwargs)
    attach_tripod_gait(robot, position_legs, first_aerial=TRIPOD_1)
    robot.buffer_commands(True)
    return robot
