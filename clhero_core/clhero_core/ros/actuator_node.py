"""The actuator node shell: what every actuator interface node does around its back end.

Each actuator interface (`sim_control_interface`, `hw_control_interface`,
`ideal_actuator_interface`) declares `command_timeout_s`, takes `legs_command` (dropping a command
whose arrays do not hold six values), halts every leg when no command has arrived for that long,
and publishes `legs_state`. Silence is judged on `actuator_clock` (sim time on sim time, so a
paused simulation trips nothing; else the steady clock). The simulation keeps its watchdog on its
physics thread, in sim-time steps: with `watchdog_rate_hz=None` the shell only takes the
commands, and the node declares the timeout itself (`declare_command_timeout`).
"""

from __future__ import annotations

import time
from array import array
from typing import Any, Optional

from rclpy.node import Node

from clhero_msgs.msg import LegCommand, LegState

from ..actuator import ActuatorBackEnd, LegStateSample
from ..silence_watchdog import SilenceWatchdog
from .messages import received_command, set_stamp_ns
from .parameters import declare_parameter
from .qos import COMMAND_QOS, MEASUREMENT_QOS
from .spinning import actuator_clock
from .topics import LEGS_COMMAND, LEGS_STATE

#: How long an actuator interface waits for the next legs_command before it halts the legs [s].
DEFAULT_COMMAND_TIMEOUT_S = 0.25
#: How often the shell's watchdog is checked [Hz] (on the actuator clock).
WATCHDOG_RATE_HZ = 100.0


def declare_command_timeout(node: Node, clock_name: str = "s") -> float:
    """The `command_timeout_s` parameter of an actuator interface [s] (`clock_name` says on which clock)."""
    return declare_parameter(node, "command_timeout_s", DEFAULT_COMMAND_TIMEOUT_S,
                             f"Every leg halts when no legs_command arrived for this long [{clock_name}]", 0.01,
                             10.0)


class ActuatorNodeShell:
    """`legs_command` in (with its freshness watchdog), `legs_state` out, for one back end."""

    def __init__(self, node: Node, back_end: ActuatorBackEnd,
                 watchdog_rate_hz: Optional[float] = WATCHDOG_RATE_HZ) -> None:
        self._node = node
        self._back_end = back_end
        #: The legs_command watchdog (None: the back end keeps its own).
        self.watchdog = SilenceWatchdog(declare_command_timeout(node)) if watchdog_rate_hz is not None else None
        self._clock = actuator_clock(node)
        #: The header stamp and the arrival time (time.monotonic()) of the command being taken.
        self.latest_stamp: Any = None
        self.latest_received = 0.0
        self._message = LegState()
        self._homed: list[bool] = []
        # The writer keeps 2.5 s: a reliable writer drops what its history no longer holds, and the
        # readers that must lose no state (the leg odometry, a recorder) may be held up a moment;
        # the control loops' readers keep their own few newest (STATE_QOS, RELAY_INPUT_QOS).
        self._state_pub = node.create_publisher(LegState, LEGS_STATE, MEASUREMENT_QOS)
        node.create_subscription(LegCommand, LEGS_COMMAND, self._on_command, COMMAND_QOS)
        if self.watchdog is not None:
            node.create_timer(1.0 / watchdog_rate_hz, self.check_watchdog, clock=self._clock)

    def _now(self) -> float:
        return self._clock.now().nanoseconds * 1e-9

    def _on_command(self, message: LegCommand) -> None:
        received = time.monotonic()
        command = received_command(self._node, message)
        if command is None:
            return
        if self.watchdog is not None:
            self.watchdog.feed(self._now())
        self.latest_stamp, self.latest_received = message.header.stamp, received
        if not self._back_end.command(command):
            why = getattr(self._back_end, "refusal", "") or "refused"
            self._node.get_logger().warning(f"ignoring {LEGS_COMMAND}: {why}", throttle_duration_sec=2.0)

    def check_watchdog(self) -> bool:
        """Halt every leg if legs_command has been silent too long; True when it just tripped."""
        if self.watchdog is None or not self.watchdog.expired(self._now()):
            return False
        self._back_end.halt()
        self._node.get_logger().warning(
            f"no {LEGS_COMMAND} for {self.watchdog.timeout:g} s: every leg halted "
            f"(command timeout {self.watchdog.trips}); the next command is obeyed")
        return True

    def publish(self, sample: LegStateSample, stamp_ns: int) -> None:
        """Publish one legs_state sample stamped `stamp_ns` (the message is refilled, not rebuilt)."""
        message = self._message
        message.pos = array("d", sample.positions)
        message.vel = array("d", sample.velocities)
        message.torq = array("d", sample.torques)
        if sample.currents:
            message.current = array("d", sample.currents)
        homed = list(sample.homed)
        if homed != self._homed:  # set only when it changes: the field's setter checks every element
            message.homed = self._homed = homed
        set_stamp_ns(message.header.stamp, stamp_ns)
        self._state_pub.publish(message)

    def republish(self) -> None:
        """Publish the last legs_state again, as it was (a lockstep simulation repeating a tick
        that nobody answered yet, for nodes that matched after it)."""
        self._state_pub.publish(self._message)

    @property
    def command_timeouts(self) -> int:
        """How often the watchdog has halted the legs (0 where the back end keeps its own)."""
        return self.watchdog.trips if self.watchdog is not None else 0
