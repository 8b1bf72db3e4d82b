"""Gait maths of the thesis' patterns (ch. 7): tripod phases, derived speeds, stand-up moves.

Plain functions on plain numbers; the pattern nodes (patterns/) only sequence them.

A tripod gait sweeps each leg through the ground phase, from the landing angle 2*pi - g/2
through 0 to the take-off angle g/2 (g = ground_angle), at the ground velocity, and through the
rest of the turn (the aerial phase, 2*pi - g) at the aerial velocity, chosen so that both phases
take the same time: w_air = w_ground (2*pi - g) / g. A leg turning backwards (turning in place)
runs the same phases mirrored: it lands at g/2 and takes off at 2*pi - g/2.

Steering (walking on an arc): with `steering` s the left legs sweep g (1 - s) and the right legs
g (1 + s) in the same phase time g / w_ground, so the right side walks (1 + s) / (1 - s) times as
far as the left and the robot turns left for s > 0 (counter-clockwise seen from above). Each
side's aerial speed covers its own aerial angle in that time: the narrow side's is the higher.

Beyond the thesis, two of RHexLib's walk parameters (docs/gait-search.md): a flight velocity
w_f, a floor on the aerial speed (the aerial tripod flies at max(w_f, w_air) and, when faster
than w_air, lands early and waits: both tripods on the ground for part of the phase, a duty
factor above one half; 0 keeps the thesis' equal phases), and a stance centre c (RHexLib's leg
offset), the angle the ground sweep is centred on: the legs land at c - g/2 and take off at
c + g/2 (0: centred under the hip, the thesis' gait).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Optional, Sequence

from clhero_core.angles import TWO_PI, is_near, signed_difference
from clhero_core.robot_geometry import LEFT_LEGS, LEG_IDS, MAX_LEG_VELOCITY, THESIS_MAX_TAKE_OFF_RAD

#: Widest ground sweep: both contact ends at the maximum take-off angle (the original's limit).
MAX_GROUND_ANGLE = 2.0 * THESIS_MAX_TAKE_OFF_RAD
#: Furthest stance centre from under the hip either way [rad]: a fifth of the contact window, so
#: that the default sweep (60 deg) keeps inside the window at either end.
MAX_STANCE_CENTRE = 0.2 * MAX_GROUND_ANGLE


def air_velocity(ground_angle: float, ground_velocity: float, steering: float = 0.0,
                 flight_time_share: float = 1.0) -> float:
    """The flight (aerial) speed of a leg [rad/s]: the rest of the circle, 2 pi minus its ground
    sweep, in `flight_time_share` of the time the ground sweep takes (1: the tripod's equal
    phases; 0.5: step_climb's pairs). With steering, the narrow side's: its sweep is
    ground_angle (1 - |steering|) at ground_velocity (1 - |steering|), so its phase time is the
    same and its flight the longest. The one formula: air_velocity_expression is its text."""
    return ground_velocity * (TWO_PI - ground_angle * (1.0 - abs(steering))) / (ground_angle * flight_time_share)


def air_velocity_expression(steered: bool = False, flight_time_share: float = 1.0) -> str:
    """air_velocity as an ArgConstraint expression over a pattern's args (ground_angle,
    ground_velocity, and steering when steered), for the manager to check before a start."""
    narrow = "ground_angle * (1 - abs(steering))" if steered else "ground_angle"
    return f"ground_velocity * (2 * pi - {narrow}) / (ground_angle * {flight_time_share!r})"


#: The tripod's aerial velocity, without and with steering (the narrow side's), as ArgConstraint
#: expressions over its args.
AIR_VELOCITY_EXPRESSION = air_velocity_expression()
STEERED_AIR_VELOCITY_EXPRESSION = air_velocity_expression(steered=True)
WIDE_SIDE_SWEEP_EXPRESSION = "ground_angle * (1 + abs(steering))"
#: The walking gait's wide side's sweep with its stance centre: twice the farthest its legs reach
#: from under the hip (within the contact window: both ends at most MAX_GROUND_ANGLE / 2 away).
CENTRED_WIDE_SIDE_SWEEP_EXPRESSION = f"{WIDE_SIDE_SWEEP_EXPRESSION} + 2 * abs(stance_centre)"
#: Largest |steering|: the narrow side keeps a fifth of the sweep.
MAX_STEERING = 0.8
#: Stand-up: legs at or beyond this angle turn forward to 0 (the thesis' sense), legs short of it
#: turn back (the shorter way) at STAND_UP_BACKWARD_FACTOR of the speed (original tripod pattern).
STAND_UP_REVERSE_BELOW_RAD = math.radians(160.0)
STAND_UP_BACKWARD_FACTOR = 0.8


@dataclass(frozen=True)
class TripodPhases:
    """Angles and speeds of a tripod gait with ground sweep `ground_angle` [rad]."""

    ground_angle: float
    ground_velocity: float
    steering: float = 0.0
    #: Floor on the aerial speed [rad/s] (0: the equal phases' speed).
    flight_velocity: float = 0.0
    #: The angle the ground sweep is centred on [rad] (0: under the hip).
    stance_centre: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 < self.ground_angle < TWO_PI:
            raise ValueError(f"ground_angle must be in (0, 2*pi), got {self.ground_angle}")
        if not self.ground_velocity > 0.0:
            raise ValueError(f"ground_velocity must be positive, got {self.ground_velocity}")
        if not abs(self.steering) <= MAX_STEERING:
            raise ValueError(f"steering must be within +-{MAX_STEERING}, got {self.steering}")
        if not 0.0 < self.ground_angle * (1.0 + abs(self.steering)) < TWO_PI:
            raise ValueError(f"the wide side's sweep {self.ground_angle * (1.0 + abs(self.steering))} is not in "
                             "(0, 2*pi)")
        if not self.flight_velocity >= 0.0:
            raise ValueError(f"flight_velocity must be 0 or positive, got {self.flight_velocity}")
        if not abs(self.stance_centre) <= MAX_STANCE_CENTRE:
            raise ValueError(f"stance_centre must be within +-{MAX_STANCE_CENTRE:.4f} rad, got {self.stance_centre}")

    def side(self, leg: int) -> "TripodPhases":
        """The phases of one leg's side: its own sweep and speeds, the same phase time."""
        if self.steering == 0.0:
            return self
        scale = 1.0 - self.steering if leg in LEFT_LEGS else 1.0 + self.steering
        return TripodPhases(self.ground_angle * scale, self.ground_velocity * scale,
                            flight_velocity=self.flight_velocity, stance_centre=self.stance_centre)

    @property
    def air_angle(self) -> float:
        return TWO_PI - self.ground_angle

    @property
    def air_velocity(self) -> float:
        """Aerial speed [rad/s]: the one that makes both phases last the same time, or the flight
        velocity where that is faster (the aerial tripod then lands early and waits)."""
        return max(self.flight_velocity, air_velocity(self.ground_angle, self.ground_velocity))

    @property
    def take_off_angle(self) -> float:
        return (self.stance_centre + 0.5 * self.ground_angle) % TWO_PI

    @property
    def landing_angle(self) -> float:
        return (self.stance_centre - 0.5 * self.ground_angle) % TWO_PI

    @property
    def half_period(self) -> float:
        """Duration of one phase (a half-cycle) [s]."""
        return self.ground_angle / self.ground_velocity

    def phase_command(self, on_ground: bool, sense: float) -> tuple[float, float]:
        """(target angle, signed velocity) of a leg entering the ground or aerial phase.

        sense +1 = turning forward (walking forward), -1 = turning backwards.
        """
        forward = sense > 0.0
        if on_ground:
            return (self.take_off_angle if forward else self.landing_angle), sense * self.ground_velocity
        return (self.landing_angle if forward else self.take_off_angle), sense * self.air_velocity


    def take_off_for(self, leg: int, sense: float) -> float:
        """Where the leg leaves the ground turning in `sense` (+1 forward, -1 backwards)."""
        side = self.side(leg)
        return side.take_off_angle if sense > 0.0 else side.landing_angle

    def landing_for(self, leg: int, sense: float) -> float:
        """Where the leg lands turning in `sense`."""
        side = self.side(leg)
        return side.landing_angle if sense > 0.0 else side.take_off_angle

    def half_step(self, on_ground: Sequence[int], aerial: Sequence[int],
                  senses: Optional[Mapping[int, float]] = None) -> dict[int, tuple[float, float]]:
        """{leg: (target, signed velocity)} of one phase; senses per leg (default: all forward);
        each leg on its side's sweep."""
        moves = {leg: self.side(leg).phase_command(True, senses[leg] if senses else 1.0) for leg in on_ground}
        moves.update({leg: self.side(leg).phase_command(False, senses[leg] if senses else 1.0) for leg in aerial})
        return moves


def walking_senses(direction: str) -> dict[int, float]:
    """Every leg forward (direction forward) or every leg backwards (backward: the same phases
    mirrored, the robot walks towards -x)."""
    if direction not in ("forward", "backward"):
        raise ValueError(f"direction must be 'forward' or 'backward', got {direction!r}")
    return {leg: (1.0 if direction == "forward" else -1.0) for leg in LEG_IDS}


def turning_senses(direction: str) -> dict[int, float]:
    """Leg turning sense for turning in place: the inner side's legs run backwards.

    A left (counter-clockwise seen from above) turn runs the left legs backwards and the right
    legs forwards; a right turn the opposite.
    """
    if direction not in ("left", "right"):
        raise ValueError(f"direction must be 'left' or 'right', got {direction!r}")
    reversed_side = LEFT_LEGS if direction == "left" else tuple(leg for leg in LEG_IDS if leg not in LEFT_LEGS)
    return {leg: (-1.0 if leg in reversed_side else 1.0) for leg in LEG_IDS}


def stand_up_moves(positions: Sequence[float], velocity: float, tolerance: float) -> dict[int, float]:
    """{leg: signed velocity} taking every leg to 0 to stand (positions indexed leg - 1).

    Legs already within tolerance of 0 get a short move the nearer way, so that every leg is
    commanded (a leg keeps its previous command otherwise).
    """
    moves = {}
    for leg, position in zip(LEG_IDS, positions):
        if is_near(position, 0.0, tolerance):
            moves[leg] = STAND_UP_BACKWARD_FACTOR * abs(velocity) * (-1.0 if signed_difference(position, 0.0) > 0.0
                                                                      else 1.0)
            continue
        forward = position % TWO_PI >= STAND_UP_REVERSE_BELOW_RAD
        moves[leg] = abs(velocity) if forward else -STAND_UP_BACKWARD_FACTOR * abs(velocity)
    return moves


def max_ground_velocity(ground_angle: float, max_air_velocity: float = MAX_LEG_VELOCITY) -> float:
    """The fastest ground velocity whose aerial velocity stays within max_air_velocity [rad/s]
    (air_velocity is linear in the ground velocity)."""
    return max_air_velocity / air_velocity(ground_angle, 1.0)
