"""From leg commands to EPOS set-points and from drive readings to leg state (no I/O).

`DriveWiring` says which drive turns which leg and which motors are mounted mirrored (defaults
of the original robot: node = 7 - leg, nodes 1, 3, 5 mirrored). `LegFrame` turns one drive's
unbounded encoder count into the leg angle of the suite's convention (robot_geometry), through
the mounting sense and the leg's homing offset. `plan_set_point` turns one leg's LegCommand
entries into what the drive is sent:

* velocity command -> profile velocity mode, target velocity in motor rpm (mirrored sense);
* position command -> profile position mode, an absolute target in counts reached by turning in
  the sense of the commanded velocity by less than a turn (thesis 6.9.3, as the original did);
  a target within `same_target_tolerance` of where the leg is counts as reached (no full turn,
  the same rule as the simulated drives'); a zero velocity holds the leg (velocity mode, 0);
* new_acel_profile with a non-positive acceleration (an actuator's own halt) -> the default profile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

from clhero_core.angles import TWO_PI, signed_difference
from clhero_core.robot_geometry import LEG_IDS, NUMBER_OF_LEGS

from . import cia402
from .epos_units import (RAD_PER_COUNT, milliamperes_to_leg_torque, rad_per_s2_to_rpm_per_s, rad_per_s_to_rpm,
    rpm_to_rad_per_s, to_int32)

#: The original robot's wiring: leg i is driven by node 7 - i; nodes 1, 3, 5 (legs 6, 4, 2) are
#: mounted mirrored.
DEFAULT_LEG_NODES: tuple[int, ...] = (6, 5, 4, 3, 2, 1)
DEFAULT_MIRRORED_NODES: tuple[int, ...] = (1, 3, 5)


@dataclass(frozen=True)
class DriveWiring:
    """Leg -> CANopen node id (index = leg - 1) and the nodes whose motor turns opposite to the leg."""

    leg_nodes: tuple[int, ...] = DEFAULT_LEG_NODES
    mirrored_nodes: tuple[int, ...] = DEFAULT_MIRRORED_NODES

    def __post_init__(self) -> None:
        if len(self.leg_nodes) != NUMBER_OF_LEGS:
            raise ValueError(f"leg_nodes needs {NUMBER_OF_LEGS} node ids, got {len(self.leg_nodes)}")
        if len(set(self.leg_nodes)) != NUMBER_OF_LEGS or not all(1 <= node <= 127 for node in self.leg_nodes):
            raise ValueError(f"leg_nodes must be {NUMBER_OF_LEGS} different node ids in 1..127, got "
                             f"{list(self.leg_nodes)}")
        stray = set(self.mirrored_nodes) - set(self.leg_nodes)
        if stray:
            raise ValueError(f"mirrored_nodes {sorted(stray)} drive no leg (leg_nodes {list(self.leg_nodes)})")

    def node_of(self, leg: int) -> int:
        return self.leg_nodes[leg - 1]

    def leg_of(self, node_id: int) -> int:
        return self.leg_nodes.index(node_id) + 1

    def sense(self, node_id: int) -> int:
        """+1 when the motor turns with the leg's positive sense, -1 when mirrored."""
        return -1 if node_id in self.mirrored_nodes else 1

    def describe(self, leg: int) -> str:
        node = self.node_of(leg)
        return f"leg {leg} (node {node}{', mirrored' if node in self.mirrored_nodes else ''})"


@dataclass
class LegFrame:
    """One leg's angle from its drive's count: angle = wrap(sense * count * rad/count + offset)."""

    sense: int
    offset: float = 0.0  # [rad]

    def angle(self, counts: int) -> float:
        return (self.sense * counts * RAD_PER_COUNT + self.offset) % TWO_PI

    def offset_for(self, counts: int, declared_angle: float) -> float:
        """The offset that makes the leg read `declared_angle` at `counts` (homing)."""
        return (declared_angle - self.sense * counts * RAD_PER_COUNT) % TWO_PI

    def counts_for_turn(self, leg_turn: float) -> int:
        """Motor counts of a leg rotation [rad] (signed)."""
        return int(round(self.sense * leg_turn / RAD_PER_COUNT))

    def velocity(self, rpm: float) -> float:
        return self.sense * rpm_to_rad_per_s(rpm)

    def torque(self, milliamperes: float) -> float:
        return self.sense * milliamperes_to_leg_torque(milliamperes)

    def current(self, milliamperes: float) -> float:
        """Motor current [A] in the leg's sense (positive drives the leg forward)."""
        return self.sense * milliamperes * 1e-3


@dataclass(frozen=True)
class ProfileDefaults:
    """What a drive uses when a command gives no profile (SI at the leg)."""

    acceleration: float = 1200.0  # rad/s^2 (the library's default)
    same_target_tolerance: float = math.radians(1.0)  # rad


@dataclass(frozen=True)
class SetPoint:
    """What one drive is to do, in its own units."""

    mode: int  # cia402.PROFILE_POSITION_MODE or PROFILE_VELOCITY_MODE
    target_velocity_rpm: int = 0  # profile velocity mode
    target_position: int = 0  # INTEGER32 counts, profile position mode
    profile_velocity_rpm: int = 0  # profile position mode
    acceleration_rpm_per_s: Optional[int] = None  # None: keep the drive's current profile
    deceleration_rpm_per_s: Optional[int] = None


def plan_set_point(frame: LegFrame, counts: int, position_command: bool, pos: float, vel: float, acel: float,
                   decel: float, new_acel_profile: bool, defaults: ProfileDefaults = ProfileDefaults()) -> SetPoint:
    """One leg's command entries -> the drive's set-point (module docstring)."""
    acceleration = deceleration = None
    if new_acel_profile:
        acceleration = rad_per_s2_to_rpm_per_s(acel if acel > 0.0 else defaults.acceleration)
        deceleration = rad_per_s2_to_rpm_per_s(decel if decel > 0.0 else defaults.acceleration)
    if not position_command or vel == 0.0:  # a position command at zero speed holds the leg
        velocity = 0.0 if position_command else vel
        return SetPoint(cia402.PROFILE_VELOCITY_MODE, frame.sense * rad_per_s_to_rpm(velocity),
                        acceleration_rpm_per_s=acceleration, deceleration_rpm_per_s=deceleration)
    here = frame.angle(counts)
    offset = signed_difference(pos % TWO_PI, here)
    if abs(offset) <= defaults.same_target_tolerance:
        turn = offset
    else:
        sense = 1.0 if vel > 0.0 else -1.0
        turn = sense * ((sense * offset) % TWO_PI)
    target = to_int32(counts + frame.counts_for_turn(turn))
    return SetPoint(cia402.PROFILE_POSITION_MODE, target_position=target,
                    profile_velocity_rpm=max(1, rad_per_s_to_rpm(abs(vel))),
                    acceleration_rpm_per_s=acceleration, deceleration_rpm_per_s=deceleration)


@dataclass(frozen=True)
class LegReading:
    """One leg's state as legs_state carries it."""

    position: float  # [rad] in [0, 2*pi)
    velocity: float  # [rad/s]
    torque: float  # [N m] at the leg
    current: float  # [A]


def leg_reading(frame: LegFrame, counts: int, velocity_rpm: int, current_ma: int) -> LegReading:
    return LegReading(frame.angle(counts), frame.velocity(velocity_rpm), frame.torque(current_ma),
                      frame.current(current_ma))


def leg_frames(wiring: DriveWiring, offsets: Sequence[float]) -> list[LegFrame]:
    """The six legs' frames (index = leg - 1) from the wiring and the homing offsets."""
    return [LegFrame(wiring.sense(wiring.node_of(leg)), offsets[leg - 1]) for leg in LEG_IDS]
