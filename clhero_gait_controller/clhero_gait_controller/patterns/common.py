"""Building blocks the gait patterns share: the in-position tolerance and "move, then wait".

A pattern state usually commands some legs to targets and waits until they are there; these
helpers do that on the Clhero_robot API (buffered commands, re-sent until accepted).
"""

from __future__ import annotations

import math
from typing import Callable, Mapping, Optional

from clhero_core.ros.parameters import declare_parameter

from ..clhero_robot import ClheroRobot
from ..gait_math import stand_up_moves

#: Loop rate of the pattern states [Hz] (the original ran its states at 100 Hz).
STATE_RATE_HZ = 100.0
#: How close a leg must be to its target for the patterns that stand or lie still (stand_up,
#: lay_down) [deg]: the thesis' 2 deg. The tripod gaits use tripod.IN_POSITION_TOLERANCE_DEG.
SETTLING_TOLERANCE_DEG = 2.0


def declare_in_position_tolerance(robot: ClheroRobot, default_deg: float) -> float:
    """The `in_position_tolerance` parameter [rad]: how close a leg must be to its target."""
    return declare_parameter(robot.node, "in_position_tolerance", math.radians(default_deg),
                                "A leg this close to its target counts as arrived [rad]", 1e-4, 1.0)


def move_and_wait(robot: ClheroRobot, moves: Mapping[int, tuple[float, float]], tolerance: float,
                  next_state: Optional[int], give_up_after_s: float = math.inf) -> None:
    """Send each leg of moves {leg: (target [rad], signed velocity [rad/s])}; loop while the state
    is active; once every moved leg is within tolerance, or give_up_after_s [s of the node's clock]
    after the state began (a leg held by an obstacle; robot.now_s), go to next_state (None: stay and hold)."""
    for leg, (target, velocity) in moves.items():
        robot.set_leg_position(leg, target, velocity=velocity)
    sent = robot.send_commands() if moves else True
    legs = list(moves)
    targets = [target for target, _ in moves.values()]
    began = robot.now_s()
    for _ in robot.state_loop(rate_hz=STATE_RATE_HZ):
        if not sent:  # refused or unanswered: try again
            sent = robot.send_commands()
        elif next_state is not None and (not legs or robot.legs_at(targets, tolerance, legs=legs)
                                         or robot.now_s() - began >= give_up_after_s):
            robot.transition(next_state)


def stand_up_state(tolerance: float, velocity_arg: str,
                   next_state: Optional[int]) -> Callable[[ClheroRobot], None]:
    """A state taking every leg to 0 (standing) at the speed of arg velocity_arg, then next_state."""

    def stand(robot: ClheroRobot) -> None:
        moves = stand_up_moves(robot.leg_positions(), robot.arg(velocity_arg), tolerance)
        move_and_wait(robot, {leg: (0.0, velocity) for leg, velocity in moves.items()}, tolerance, next_state)

    return stand
