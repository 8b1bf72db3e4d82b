"""Leg commands as plain data: the per-leg command table, its validation and its halting form.

The one schema of a leg command in the suite: the Clhero_robot library builds requests with it,
the command interface validates and latches them, and every actuator interface (MuJoCo, the
ideal legs, the EPOS drives) reads `legs_command` through `LegCommandSet.from_message`. The
message arrays are unbounded so that a receiver sees how many values a sender really sent
(fixed-size arrays are padded with whatever memory held by the client-side conversion);
`size_problem` says when they are not one per leg. Units: rad, rad/s, rad/s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from .angles import TWO_PI, wrap_to_2pi
from .robot_geometry import MAX_LEG_VELOCITY, NUMBER_OF_LEGS

#: The largest acceleration or deceleration the command interface accepts by default [rad/s^2].
MAX_LEG_ACCELERATION = 5000.0

#: Library defaults of the thesis: profile speed 2*pi rad/s, acceleration = deceleration 1200 rad/s^2.
DEFAULT_VELOCITY = 2.0 * math.pi
DEFAULT_ACCELERATION = 1200.0


def _zeros() -> list[float]:
    return [0.0] * NUMBER_OF_LEGS


def _falses() -> list[bool]:
    return [False] * NUMBER_OF_LEGS


@dataclass
class LegCommandSet:
    """Six per-leg commands; `new_command` marks the legs a request really commands."""

    pos: list[float] = field(default_factory=_zeros)
    vel: list[float] = field(default_factory=_zeros)
    acel: list[float] = field(default_factory=_zeros)
    decel: list[float] = field(default_factory=_zeros)
    new_acel_profile: list[bool] = field(default_factory=_falses)
    position_command: list[bool] = field(default_factory=_falses)
    new_command: list[bool] = field(default_factory=_falses)

    #: The arrays of a LegCommandRequest; a LegCommand (legs_command) has all but new_command.
    FIELDS = ("pos", "vel", "acel", "decel", "new_acel_profile", "position_command", "new_command")
    _BOOLEAN_FIELDS = ("new_acel_profile", "position_command", "new_command")

    @classmethod
    def halt(cls, default_profile: bool = False) -> "LegCommandSet":
        """Velocity 0 on every leg: the one meaning of halting in the suite.

        The command interface's halt keeps each drive's last profile; an actuator's own halt
        (its command watchdog) asks for the drive's default deceleration (`default_profile`:
        new_acel_profile with acel = decel = 0, which every actuator reads as "its default").
        """
        return cls(new_command=[True] * NUMBER_OF_LEGS,
                   new_acel_profile=[default_profile] * NUMBER_OF_LEGS)

    @classmethod
    def from_message(cls, message: Any) -> "LegCommandSet":
        """The arrays of a LegCommand or LegCommandRequest (any object with those attributes).

        Sizes are kept as sent (check `size_problem`); a message without `new_command`
        (LegCommand) commands every leg.
        """
        values: dict[str, list] = {}
        for name in cls.FIELDS:
            array = getattr(message, name, None)
            if array is None:
                values[name] = [True] * NUMBER_OF_LEGS
            elif name in cls._BOOLEAN_FIELDS:
                values[name] = [bool(value) for value in array]
            else:
                values[name] = [float(value) for value in array]
        return cls(**values)

    def fill_message(self, message: Any) -> Any:
        """Write the arrays into a LegCommand or LegCommandRequest (those it has); returns it."""
        for name in self.FIELDS:
            if hasattr(message, name):
                setattr(message, name, list(getattr(self, name)))
        return message

    def size_problem(self) -> str:
        """'' when every array has one value per leg, else which one does not."""
        for name in self.FIELDS:
            count = len(getattr(self, name))
            if count != NUMBER_OF_LEGS:
                return f"{name} has {count} elements, {NUMBER_OF_LEGS} expected"
        return ""

    def command_identity(self) -> tuple:
        """What the command asks the drives to do, without the one-shot new_acel_profile flag.

        The command interface re-sends its latched table with that flag cleared: equal
        identities mean a re-send, which changes nothing at an actuator.
        """
        return tuple(tuple(getattr(self, name)) for name in self.FIELDS if name != "new_acel_profile")

    def leg_identity(self, index: int) -> tuple:
        """What the command asks one leg's drive to do (command_identity, for the leg at `index`)."""
        return tuple(getattr(self, name)[index] for name in self.FIELDS if name != "new_acel_profile")

    def copy(self) -> "LegCommandSet":
        return replace(self, **{name: list(getattr(self, name)) for name in self.FIELDS})

    @property
    def is_empty(self) -> bool:
        return not any(self.new_command)

    def set_leg(self, index: int, *, position_command: bool, pos: float, vel: float,
                acel: float, decel: float, new_acel_profile: bool) -> None:
        """Write the command of the leg at array index `index` and flag it."""
        self.position_command[index] = position_command
        self.pos[index] = pos
        self.vel[index] = vel
        self.new_acel_profile[index] = new_acel_profile
        self.acel[index] = acel if new_acel_profile else 0.0
        self.decel[index] = decel if new_acel_profile else 0.0
        self.new_command[index] = True

    def discard_sent(self, sent: "LegCommandSet") -> None:
        """Unflag the legs whose command equals the one in `sent` (a newer command stays)."""
        for index in range(NUMBER_OF_LEGS):
            if sent.new_command[index] and all(getattr(self, name)[index] == getattr(sent, name)[index]
                                               for name in self.FIELDS):
                self.new_command[index] = False

    def merge(self, update: "LegCommandSet") -> None:
        """Overwrite the legs flagged in `update` (sparse, per-leg commands)."""
        for index in range(NUMBER_OF_LEGS):
            if update.new_command[index]:
                for name in self.FIELDS:
                    getattr(self, name)[index] = getattr(update, name)[index]


@dataclass(frozen=True)
class CommandLimits:
    """What the command interface accepts (ROS parameters of the command interface)."""

    max_velocity: float = MAX_LEG_VELOCITY
    max_acceleration: float = MAX_LEG_ACCELERATION


def validate_command(command: LegCommandSet, limits: CommandLimits) -> str:
    """Return '' when the request may be accepted, else why not (the request is refused whole)."""
    problem = command.size_problem()
    if problem:
        return problem
    for name in ("pos", "vel", "acel", "decel"):
        for index, value in enumerate(getattr(command, name)):
            if not math.isfinite(value):
                return f"{name}[{index}] (leg {index + 1}) is not finite: {value}"
    if command.is_empty:
        return "no leg is flagged in new_command"
    for index in range(NUMBER_OF_LEGS):
        if not command.new_command[index]:
            continue
        leg = index + 1
        velocity = command.vel[index]
        if abs(velocity) > limits.max_velocity:
            return f"leg {leg}: |vel| {abs(velocity):.3f} rad/s exceeds the limit {limits.max_velocity} rad/s"
        if command.position_command[index]:
            if velocity == 0.0:
                return f"leg {leg}: a position command needs a nonzero velocity (its sign is the turning sense)"
            if abs(command.pos[index]) > TWO_PI:
                return f"leg {leg}: pos {command.pos[index]:.3f} rad is outside [-2*pi, 2*pi]"
        if command.new_acel_profile[index]:
            for name in ("acel", "decel"):
                value = getattr(command, name)[index]
                if not 0.0 < value <= limits.max_acceleration:
                    return (f"leg {leg}: {name} {value:.3f} rad/s^2 is outside "
                            f"(0, {limits.max_acceleration}] rad/s^2")
    return ""


def latched_limit_violation(table: LegCommandSet, limits: CommandLimits) -> str:
    """Why a latched table, as the drives now run it, breaks limits ('' = it does not): every
    leg's velocity, and the acceleration profile of every leg that moves (a limit lowered at run
    time must not leave a faster leg turning)."""
    for index in range(NUMBER_OF_LEGS):
        leg, velocity = index + 1, table.vel[index]
        if abs(velocity) > limits.max_velocity:
            return f"leg {leg}: |vel| {abs(velocity):.3f} rad/s exceeds the limit {limits.max_velocity} rad/s"
        if velocity != 0.0:
            for name in ("acel", "decel"):
                value = getattr(table, name)[index]
                if value > limits.max_acceleration:
                    return f"leg {leg}: {name} {value:.3f} rad/s^2 exceeds the limit {limits.max_acceleration} rad/s^2"
    return ""


def normalised(command: LegCommandSet) -> LegCommandSet:
    """A copy with position targets wrapped to [0, 2*pi)."""
    result = command.copy()
    result.pos = [wrap_to_2pi(value) for value in result.pos]
    return result
