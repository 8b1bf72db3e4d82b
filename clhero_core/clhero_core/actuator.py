"""The actuator back-end interface: what every actuator interface drives behind `legs_command`.

The MuJoCo simulation, the EPOS master and the ideal kinematic legs each take a six-leg command,
halt every leg, and say where the legs are; `ActuatorBackEnd` declares that, and
`clhero_core.ros.actuator_node.ActuatorNodeShell` is the one node shell around it (the
`legs_command` intake with its freshness watchdog, `legs_state` publishing). Plain Python.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, Sequence, runtime_checkable

from .leg_commands import LegCommandSet


@dataclass(frozen=True)
class LegStateSample:
    """One sample of the six legs (index = leg - 1; SI units: rad, rad/s, N m, A)."""

    positions: Sequence[float]
    velocities: Sequence[float]
    torques: Sequence[float]
    #: Motor currents, where the back end measures them (empty otherwise).
    currents: Sequence[float] = ()
    #: Whether each leg's angle is referenced (homed), where the back end can lose it (empty otherwise).
    homed: Sequence[bool] = field(default=())


@runtime_checkable
class ActuatorBackEnd(Protocol):
    """Legs that take commands: the simulation, the EPOS master, the ideal legs."""

    def command(self, command: LegCommandSet) -> bool:
        """Take a six-leg command; False when it was refused (its `refusal` says why, where it has one)."""

    def halt(self) -> None:
        """Halt every leg on its default deceleration (and hold it there)."""

    def leg_state(self) -> LegStateSample:
        """Where the legs are now."""
