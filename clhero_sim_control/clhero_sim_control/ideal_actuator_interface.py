"""ideal_actuator_interface node: ideal kinematic legs behind `legs_command` / `legs_state`.

Runs the gait controller end to end without physics (tests, demos, benchmarks). Integrates the
legs at `state_rate_hz` and publishes `legs_state` at that rate (node clock). Like every actuator
interface it halts every leg when no `legs_command` has arrived for `command_timeout_s` (on sim
time when use_sim_time, else the steady clock), and drops commands whose arrays do not hold six values.
"""

from __future__ import annotations

from typing import Optional

from rclpy.node import Node

from clhero_core.leg_commands import LegCommandSet
from clhero_core.robot_geometry import NUMBER_OF_LEGS
from clhero_core.ros.messages import received_command
from clhero_core.ros.parameters import declare_parameter
from clhero_core.ros.qos import COMMAND_QOS, STATE_QOS
from clhero_core.ros.spinning import actuator_clock, run_node_main
from clhero_core.ros.topics import LEGS_COMMAND, LEGS_STATE
from clhero_core.silence_watchdog import SilenceWatchdog
from clhero_msgs.msg import LegCommand, LegState

from .ideal_legs import IdealLegs


class IdealActuatorInterfaceNode(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("ideal_actuator_interface", **node_kwargs)
        self._rate = declare_parameter(self, "state_rate_hz", 200.0,
                                          "Rate of legs_state (and of the integration) [Hz]", 1.0, 5000.0)
        initial = declare_parameter(self, "initial_positions", [0.0] * NUMBER_OF_LEGS,
                                       "Leg angles at start-up [rad], index = leg - 1")
        timeout = declare_parameter(self, "command_timeout_s", 0.25,
                                       "Every leg halts when no legs_command arrived for this long [s]",
                                       0.01, 10.0, read_only=True)
        self._legs = IdealLegs(list(initial))
        self._watchdog = SilenceWatchdog(timeout)
        self._watchdog_clock = actuator_clock(self)
        self._last_time: Optional[int] = None
        self._state_pub = self.create_publisher(LegState, LEGS_STATE, STATE_QOS)
        self.create_subscription(LegCommand, LEGS_COMMAND, self._on_command, COMMAND_QOS)
        self.create_timer(1.0 / self._rate, self._tick)

    def _watchdog_now(self) -> float:
        return self._watchdog_clock.now().nanoseconds * 1e-9

    def _on_command(self, message: LegCommand) -> None:
        command = received_command(self, message)
        if command is None:
            return
        self._watchdog.feed(self._watchdog_now())
        self._legs.command(command)

    def _tick(self) -> None:
        if self._watchdog.expired(self._watchdog_now()):
            self._legs.command(LegCommandSet.halt(default_profile=True))
            self.get_logger().warning(f"no {LEGS_COMMAND} for {self._watchdog.timeout:g} s: every leg halted "
                                      f"(command timeout {self._watchdog.trips}); the next command is obeyed")
        now = self.get_clock().now()
        if self._last_time is not None:
            self._legs.step((now.nanoseconds - self._last_time) * 1e-9)
        self._last_time = now.nanoseconds
        message = LegState(pos=self._legs.positions, vel=self._legs.velocities, torq=[0.0] * NUMBER_OF_LEGS)
        message.header.stamp = now.to_msg()
        self._state_pub.publish(message)

    @property
    def command_timeouts(self) -> int:
        """How often the command watchdog has halted the legs."""
        return self._watchdog.trips


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(IdealActuatorInterfaceNode, args)


if __name__ == "__main__":
    main()
