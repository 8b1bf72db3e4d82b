"""What the tripod gaits (alternating_tripod, turn) share: their args, the half-step of a phase, and
the four states of the thesis' tripod gaits (7.4, 7.5).
"""

from __future__ import annotations

from enum import IntEnum
from typing import Callable, Optional, Sequence

from clhero_core.robot_geometry import MAX_LEG_VELOCITY, PATTERN_MAX_LEG_VELOCITY, TRIPOD_1, TRIPOD_2

from ..clhero_robot import ClheroRobot
from ..gait_math import (AIR_VELOCITY_EXPRESSION, CENTRED_WIDE_SIDE_SWEEP_EXPRESSION, MAX_GROUND_ANGLE,
    MAX_STANCE_CENTRE, MAX_STEERING, STEERED_AIR_VELOCITY_EXPRESSION, TripodPhases, turning_senses, walking_senses)
from ..pattern_args import ArgConstraint, ArgSpec
from .common import declare_in_position_tolerance, move_and_wait, stand_up_state

class TripodState(IntEnum):
    """The states of the thesis' tripod gaits (7.4, 7.5), as the pattern publishes them."""

    STAND_UP = 1
    POSITION_LEGS = 2
    #: The first tripod swings (in the air) while the other is on the ground.
    FIRST_PHASE = 3
    #: The second tripod swings while the first is on the ground.
    SECOND_PHASE = 4


#: The gait's walking states: one entry into each is a half-step; one into FIRST_PHASE, a cycle.
PHASE_STATES = (TripodState.FIRST_PHASE, TripodState.SECOND_PHASE)

#: How close every leg must be to its target before the next phase [deg] (a closed-loop gait
#: that waits for exact arrival stalls on the stance legs' sag).
IN_POSITION_TOLERANCE_DEG = 5.0

TRIPOD_ARGS = [
    ArgSpec("ground_angle", "float", 1.047, minimum=0.1, maximum=MAX_GROUND_ANGLE, unit="rad",
            description="Ground sweep angle: each leg is on the ground from -g/2 to +g/2"),
    ArgSpec("ground_velocity", "float", 1.0, minimum=0.01, maximum=MAX_LEG_VELOCITY, unit="rad/s",
            description="Leg speed in the ground phase"),
    ArgSpec("stand_up_velocity", "float", 2.0, minimum=0.1, maximum=PATTERN_MAX_LEG_VELOCITY, unit="rad/s",
            description="Leg speed while standing up before the gait"),
]

TRIPOD_CONSTRAINTS = [
    ArgConstraint("air_velocity", AIR_VELOCITY_EXPRESSION, maximum=MAX_LEG_VELOCITY, unit="rad/s",
                  description="the aerial leg speed must stay within the motor limit; lower ground_velocity "
                              "or widen ground_angle"),
]


#: The walking gait's own args (alternating_tripod): its sense and its steering on an arc.
WALKING_ARGS = TRIPOD_ARGS + [
    ArgSpec("direction", "choice", "forward", choices=("forward", "backward"),
            description="Walk forward (+x) or backward (every leg's phases mirrored)"),
    ArgSpec("steering", "float", 0.0, minimum=-MAX_STEERING, maximum=MAX_STEERING,
            description="Walk on an arc: left legs sweep ground_angle (1 - steering), right legs "
                        "ground_angle (1 + steering), in the same phase time; > 0 turns left"),
    ArgSpec("flight_velocity", "float", 0.0, minimum=0.0, maximum=MAX_LEG_VELOCITY, unit="rad/s",
            description="Least aerial leg speed: faster than the equal phases' speed, the aerial tripod lands "
                        "early and both tripods stand together until the phase ends; 0 = equal phases"),
    ArgSpec("stance_centre", "float", 0.0, minimum=-MAX_STANCE_CENTRE, maximum=MAX_STANCE_CENTRE, unit="rad",
            description="Angle the ground sweep is centred on (RHexLib's leg offset): legs land at "
                        "stance_centre - g/2 and take off at stance_centre + g/2; > 0 ahead of the hip"),
]

WALKING_CONSTRAINTS = [
    ArgConstraint("air_velocity", STEERED_AIR_VELOCITY_EXPRESSION, maximum=MAX_LEG_VELOCITY, unit="rad/s",
                  description="the narrow side's aerial leg speed must stay within the motor limit; lower "
                              "ground_velocity or steering, or widen ground_angle (flight_velocity is within it "
                              "by its range)"),
    ArgConstraint("wide_side_sweep", CENTRED_WIDE_SIDE_SWEEP_EXPRESSION, maximum=MAX_GROUND_ANGLE, unit="rad",
                  description="the wide side's sweep, off centre by stance_centre, must stay within the contact "
                              "window; lower ground_angle, steering or |stance_centre|"),
]


def tripod_phases(robot: ClheroRobot) -> TripodPhases:
    """The phase geometry of the current args (re-read at every state entry)."""
    def optional(name: str) -> float:
        return robot.arg(name) if robot.has_arg(name) else 0.0

    return TripodPhases(robot.arg("ground_angle"), robot.arg("ground_velocity"), optional("steering"),
                        optional("flight_velocity"), optional("stance_centre"))


def leg_senses(robot: ClheroRobot, turn_arg: Optional[str]) -> Optional[dict[int, float]]:
    """Each leg's turning sense: turning in place in the direction turn_arg names, else walking in
    the `direction` arg's sense (forward where the pattern has none)."""
    if turn_arg is not None:
        return turning_senses(robot.arg(turn_arg))
    return walking_senses(robot.arg("direction")) if robot.has_arg("direction") else None


def half_step(robot: ClheroRobot, on_ground: Sequence[int], aerial: Sequence[int],
              turn_arg: Optional[str] = None) -> dict[int, tuple[float, float]]:
    """{leg: (target, signed velocity)} of one phase: walking, or turning in the direction turn_arg names."""
    return tripod_phases(robot).half_step(on_ground, aerial, leg_senses(robot, turn_arg))


def attach_tripod_gait(robot: ClheroRobot, position_legs: Callable[[ClheroRobot, float], None],
                       first_aerial: Sequence[int], direction_arg: Optional[str] = None) -> None:
    """The four states of the thesis' tripod gaits (TripodState): stand up, position_legs(robot,
    tolerance), then the two phases alternating, first_aerial swinging in FIRST_PHASE while the other
    tripod is on the ground; with direction_arg, the phases turn in place in the direction that arg
    names."""
    tolerance = declare_in_position_tolerance(robot, IN_POSITION_TOLERANCE_DEG)
    second_aerial = TRIPOD_2 if tuple(first_aerial) == TRIPOD_1 else TRIPOD_1

    def phase(aerial: Sequence[int], on_ground: Sequence[int], next_state: int) -> Callable[[ClheroRobot], None]:
        def run(robot: ClheroRobot) -> None:
            move_and_wait(robot, half_step(robot, on_ground, aerial, direction_arg), tolerance, next_state)

        return run

    robot.attach_state(TripodState.STAND_UP,
                       stand_up_state(tolerance, "stand_up_velocity", next_state=TripodState.POSITION_LEGS),
                       initial=True)
    robot.attach_state(TripodState.POSITION_LEGS, lambda robot: position_legs(robot, tolerance))
    robot.attach_state(TripodState.FIRST_PHASE,
                       phase(first_aerial, second_aerial, next_state=TripodState.SECOND_PHASE))
    robot.attach_state(TripodState.SECOND_PHASE,
                       phase(second_aerial, first_aerial, next_state=TripodState.FIRST_PHASE))
