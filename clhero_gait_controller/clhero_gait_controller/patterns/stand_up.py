"""stand_up: every leg to 0 (standing tallest), then hold (thesis 7.2).

From lying (legs up, at pi) the legs turn forward, land in front of the hips and vault the
chassis up. Legs short of 160 deg turn back to 0 the shorter way at 0.8 of the speed.
"""

from __future__ import annotations

from clhero_core.robot_geometry import PATTERN_MAX_LEG_VELOCITY

from ..clhero_robot import ClheroRobot
from ..pattern_args import ArgSpec
from .common import SETTLING_TOLERANCE_DEG, declare_in_position_tolerance, stand_up_state

PATTERN_NAME = "stand_up"

ARGS = [ArgSpec("velocity", "float", 2.0, minimum=0.1, maximum=PATTERN_MAX_LEG_VELOCITY, unit="rad/s",
                description="Leg speed while standing up")]


def build(**robot_kwargs) -> ClheroRobot:
    robot = ClheroRobot(PATTERN_NAME, args=ARGS, **robot_kwargs)
    tolerance = declare_in_position_tolerance(robot, SETTLING_TOLERANCE_DEG)
    robot.attach_state(1, stand_up_state(tolerance, "velocity", next_state=None), initial=True)
    robot.buffer_commands(True)
    return robot
