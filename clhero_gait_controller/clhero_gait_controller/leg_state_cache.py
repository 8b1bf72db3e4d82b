"""The latest leg state as the patterns see it (legs_state_com), shared by the patterns of a process."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Optional

from rclpy.node import Node

from clhero_core.ros.messages import has_six_legs, stamp_ns, stamp_seconds
from clhero_core.ros.qos import STATE_QOS
from clhero_core.ros.topics import LEGS_STATE_COM
from clhero_msgs.msg import LegState

from .pattern_ticks import PatternTicks



class LegStateUnavailable(RuntimeError):
    """No leg state has arrived from the command interface within the wait."""


@dataclass(frozen=True)
class LegStateSnapshot:
    """The latest leg state (arrays indexed leg - 1)."""

    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    efforts: tuple[float, ...]
    currents: tuple[float, ...]
    stamp_s: float
    received_monotonic_s: float

    @property
    def age_s(self) -> float:
        return time.monotonic() - self.received_monotonic_s


class LegStateCache:
    """The latest legs_state_com, from one subscription on `node`.

    Each ClheroRobot makes its own; patterns that share a process can share one (pass
    `leg_state_cache=first_robot.leg_state_cache`), which saves a 200-500 Hz deserialisation per
    extra pattern. The message is converted to a snapshot only when a getter asks for it.
    """

    def __init__(self, node: Node, lockstep: bool = False) -> None:
        """lockstep: the leg states are a lockstep simulation's ticks (`ticks`, pattern_ticks.py)."""
        self._condition = threading.Condition()
        self._message: Optional[LegState] = None
        self._received = 0.0
        self._snapshot: Optional[LegStateSnapshot] = None
        #: The process' ticks and acknowledgements in a lockstep simulation (None otherwise).
        self.ticks = PatternTicks(node) if lockstep else None
        node.create_subscription(LegState, LEGS_STATE_COM, self._on_leg_state, STATE_QOS)

    def _on_leg_state(self, message: LegState) -> None:
        if not has_six_legs(message):
            return
        with self._condition:
            self._message, self._received, self._snapshot = message, time.monotonic(), None
            self._condition.notify_all()
        if self.ticks is not None:  # after the state is in: a pattern woken by the tick reads it
            stamp = message.header.stamp
            self.ticks.on_leg_state(stamp_ns(stamp))

    def latest(self, timeout: float) -> Optional[LegStateSnapshot]:
        """The latest state, waiting up to timeout for the first one; None if none came."""
        with self._condition:
            if self._message is None:
                self._condition.wait_for(lambda: self._message is not None, timeout)
            if self._message is None:
                return None
            if self._snapshot is None:
                message = self._message
                self._snapshot = LegStateSnapshot(
                    tuple(message.pos.tolist()), tuple(message.vel.tolist()), tuple(message.torq.tolist()),
                    tuple(message.current.tolist()), stamp_seconds(message.header.stamp),
                    self._received)
            return self._snapshot
