"""Ideal kinematic legs: each leg does exactly what it is told, with no dynamics.

A stand-in for the motors when the gait controller is tested without physics (the MuJoCo
interface models the real dynamics). It keeps the contract every actuator interface honours:
velocity commands; position commands that travel in the commanded turning sense (the sign of the
velocity) at |velocity| and hold at the target; switching between the two at any time; a repeated
identical position command does not restart a move (commands are re-sent periodically).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

from clhero_core.actuator import LegStateSample
from clhero_core.angles import angular_distance, distance_in_sense, wrap_to_2pi
from clhero_core.leg_commands import LegCommandSet
from clhero_core.robot_geometry import NUMBER_OF_LEGS

#: A position target this close to the current one is the same command (the original used 0.2 deg).
SAME_TARGET_TOLERANCE = math.radians(0.2)


@dataclass
class LegMotion:
    """What one leg is doing."""

    position: float = 0.0
    velocity: float = 0.0
    target: Optional[float] = None  # None = velocity control
    sense: float = 0.0
    speed: float = 0.0
    remaining: float = 0.0  # distance still to travel to the target [rad]


class IdealLegs:
    """Six ideal legs; `command` applies a LegCommand's arrays, `step` advances time."""

    def __init__(self, initial_positions: Optional[Sequence[float]] = None) -> None:
        positions = initial_positions or [0.0] * NUMBER_OF_LEGS
        self.legs = [LegMotion(position=wrap_to_2pi(p)) for p in positions]

    def command(self, command: LegCommandSet) -> bool:
        """Apply a six-leg command (accelerations are ignored: the legs have no dynamics)."""
        for leg, target, velocity, is_position in zip(self.legs, command.pos, command.vel, command.position_command):
            if not (math.isfinite(target) and math.isfinite(velocity)):
                continue
            if not is_position:
                leg.target, leg.velocity = None, velocity
                continue
            target = wrap_to_2pi(target)
            sense = math.copysign(1.0, velocity) if velocity != 0.0 else 0.0
            same = (leg.target is not None and angular_distance(target, leg.target) <= SAME_TARGET_TOLERANCE
                    and sense == leg.sense)
            leg.speed = abs(velocity)
            if same:
                continue
            leg.target, leg.sense = target, sense
            leg.remaining = 0.0 if sense == 0.0 or angular_distance(leg.position, target) <= SAME_TARGET_TOLERANCE \
                else distance_in_sense(leg.position, target, sense)
        return True

    def halt(self) -> None:
        """Stop every leg where it is (ideal legs stop at once)."""
        self.command(LegCommandSet.halt(default_profile=True))

    def leg_state(self) -> LegStateSample:
        return LegStateSample(self.positions, self.velocities, [0.0] * NUMBER_OF_LEGS)

    def step(self, dt: float) -> None:
        for leg in self.legs:
            if leg.target is None:
                leg.position = wrap_to_2pi(leg.position + leg.velocity * dt)
                continue
            travel = leg.speed * dt
            if travel >= leg.remaining:
                leg.position, leg.remaining, leg.velocity = leg.target, 0.0, 0.0
            else:
                leg.position = wrap_to_2pi(leg.position + leg.sense * travel)
                leg.remaining -= travel
                leg.velocity = leg.sense * leg.speed

    @property
    def positions(self) -> list[float]:
        return [leg.position for leg in self.legs]

    @property
    def velocities(self) -> list[float]:
        return [leg.velocity for leg in self.legs]
