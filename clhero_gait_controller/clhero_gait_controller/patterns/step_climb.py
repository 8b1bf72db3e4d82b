"""step_climb: a wave gait for climbing a step (beyond the thesis, which names stair climbing as
future work, 12.2).

In front of a step higher than 10 cm the alternating tripod stands still: a swinging front leg
is held by the riser and the closed-loop phase waits for it; and with three legs on the ground,
two on one side, it rolls as it crosses an edge. This gait moves the legs in side pairs (front
5-6, middle 3-4, rear 1-2) and swings one pair at a time, front first, so four legs push at
every moment and the left and right legs of a pair meet the edge together; a phase that waits
too long ends anyway. Each leg sweeps ground_angle on the ground over two phases (two thirds of
a cycle, half the sweep in each) and the rest of the circle in the third, so the aerial speed is
twice the tripod's for the same args (declared as a constraint). In MuJoCo it climbs 16 cm
steps (README, terrain benchmark; docs/design-notes.md §11); on flat ground it is slower than
the tripod (0.085 against 0.148 m/s) and rocks.

States: 1 stand up; 2 legs positioning (front pair forward to its take-off angle, middle pair
standing at 0, rear pair back to its landing angle); 3 front pair aerial; 4 middle pair aerial;
5 rear pair aerial; 3 -> 4 -> 5 -> 3, each switching once every leg is within
`in_position_tolerance` of its target, or after `phase_timeout_factor` times the phase's nominal
time (a leg pressing against the riser, or hooked on the edge, would otherwise stall the climb).
The args are re-read at every state entry.
"""

from __future__ import annotations

from clhero_core.robot_geometry import FRONT_PAIR, MAX_LEG_VELOCITY, MIDDLE_PAIR, PATTERN_MAX_LEG_VELOCITY, REAR_PAIR

from ..clhero_robot import ClheroRobot
from ..gait_math import MAX_GROUND_ANGLE, TripodPhases, air_velocity, air_velocity_expression
from ..pattern_args import ArgConstraint, ArgSpec
from .common import declare_in_position_tolerance, move_and_wait, stand_up_state
from .tripod import IN_POSITION_TOLERANCE_DEG

PATTERN_NAME = "step_climb"
#: The pairs in swing order: the front pair reaches over the edge first.
SWING_ORDER = (FRONT_PAIR, MIDDLE_PAIR, REAR_PAIR)
#: Swinging pair's state, by pair: 3, 4, 5 (state 2 is the positioning).
FIRST_PHASE_STATE = 3

ARGS = [
    ArgSpec("ground_angle", "float", 0.8, minimum=0.1, maximum=MAX_GROUND_ANGLE, unit="rad",
            description="Ground sweep angle: each leg is on the ground from -g/2 to +g/2, over two phases "
                        "(0.8 rad: short phases keep the body low while the front is on the edge)"),
    ArgSpec("ground_velocity", "float", 1.0, minimum=0.01, maximum=MAX_LEG_VELOCITY, unit="rad/s",
            description="Leg speed on the ground"),
    ArgSpec("stand_up_velocity", "float", 2.0, minimum=0.1, maximum=PATTERN_MAX_LEG_VELOCITY, unit="rad/s",
            description="Leg speed while standing up before the gait"),
    ArgSpec("phase_timeout_factor", "float", 2.0, minimum=1.0, maximum=100.0,
            description="A phase ends after this many times its nominal time even if a leg is not in "
                        "position (a leg pressed against the riser must not stall the climb)"),
]

#: The swinging pair covers the rest of the circle in half the time the ground pairs sweep.
FLIGHT_TIME_SHARE = 0.5
AIR_VELOCITY_EXPRESSION = air_velocity_expression(flight_time_share=FLIGHT_TIME_SHARE)
CONSTRAINTS = [
    ArgConstraint("air_velocity", AIR_VELOCITY_EXPRESSION, maximum=MAX_LEG_VELOCITY, unit="rad/s",
                  description="the swinging pair's speed (the rest of the circle in half the ground time) must "
                              "stay within the motor limit; lower ground_velocity or widen ground_angle"),
]


def swing_velocity(ground_angle: float, ground_velocity: float) -> float:
    """Speed of the swinging pair [rad/s]: 2 pi - g in the time the ground pairs sweep g/2."""
    return air_velocity(ground_angle, ground_velocity, flight_time_share=FLIGHT_TIME_SHARE)


def phase_moves(swinging: int, ground_angle: float, ground_velocity: float) -> dict[int, tuple[float, float]]:
    """{leg: (target, velocity)} of the phase in which SWING_ORDER[swinging] swings: it goes from
    its take-off angle round to its landing angle; the pair that swung last goes from its landing
    angle to 0, the one before it from 0 to its take-off angle."""
    window = TripodPhases(ground_angle, ground_velocity)  # the tripod's contact window
    take_off, landing = window.take_off_angle, window.landing_angle
    just_landed = SWING_ORDER[(swinging - 1) % len(SWING_ORDER)]
    mid_stance = SWING_ORDER[(swinging - 2) % len(SWING_ORDER)]
    moves = {leg: (landing, swing_velocity(ground_angle, ground_velocity)) for leg in SWING_ORDER[swinging]}
    moves.update({leg: (0.0, ground_velocity) for leg in just_landed})
    moves.update({leg: (take_off, ground_velocity) for leg in mid_stance})
    return moves


def phase_time(ground_angle: float, ground_velocity: float) -> float:
    """Nominal duration of one phase [s]: the ground pairs sweep half the ground angle."""
    return 0.5 * ground_angle / ground_velocity


def positioning_moves(ground_angle: float, ground_velocity: float) -> dict[int, tuple[float, float]]:
    """State 2 from standing: the first pair to swing forward to its take-off angle, the last back
    (at twice the speed) to its landing angle, the middle one at 0."""
    first, middle, last = SWING_ORDER
    window = TripodPhases(ground_angle, ground_velocity)
    moves = {leg: (window.take_off_angle, ground_velocity) for leg in first}
    moves.update({leg: (0.0, ground_velocity) for leg in middle})
    moves.update({leg: (window.landing_angle, -2.0 * ground_velocity) for leg in last})
    return moves


def build(**robot_kwargs) -> ClheroRobot:
    robot = ClheroRobot(PATTERN_NAME, args=ARGS, constraints=CONSTRAINTS, **robot_kwargs)
    tolerance = declare_in_position_tolerance(robot, IN_POSITION_TOLERANCE_DEG)

    def position(robot: ClheroRobot) -> None:
        move_and_wait(robot, positioning_moves(robot.arg("ground_angle"), robot.arg("ground_velocity")), tolerance,
                      next_state=FIRST_PHASE_STATE)

    def phase(swinging: int):
        next_state = FIRST_PHASE_STATE + (swinging + 1) % len(SWING_ORDER)

        def run(robot: ClheroRobot) -> None:
            ground_angle, ground_velocity = robot.arg("ground_angle"), robot.arg("ground_velocity")
            move_and_wait(robot, phase_moves(swinging, ground_angle, ground_velocity), tolerance, next_state,
                          give_up_after_s=robot.arg("phase_timeout_factor") * phase_time(ground_angle, ground_velocity))

        return run

    robot.attach_state(1, stand_up_state(tolerance, "stand_up_velocity", next_state=2), initial=True)
    robot.attach_state(2, position)
    for swinging in range(len(SWING_ORDER)):
        robot.attach_state(FIRST_PHASE_STATE + swinging, phase(swinging))
    robot.buffer_commands(True)
    return robot
