"""ideal_actuator_interface node: ideal kinematic legs behind `legs_command` / `legs_state`.

Runs the gait controller end to end without physics (tests, demos, benchmarks). Integrates the
legs at `state_rate_hz` and publishes `legs_state` at that rate (node clock). Like every actuator
interface (clhero_core.ros.actuator_node) it halts every leg when no `legs_command` has arrived for
`command_timeout_s` (on sim time when use_sim_time, else the steady clock), and drops commands
whose arrays do not hold six values.
"""

from __future__ import annotations

from typing import Optional

from rclpy.node import Node

from clhero_core.robot_geometry import NUMBER_OF_LEGS
from clhero_core.ros.actuator_node import ActuatorNodeShell
from clhero_core.ros.parameters import declare_parameter
from clhero_core.ros.spinning import run_node_main

from .ideal_legs import IdealLegs


class IdealActuatorInterfaceNode(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("ideal_actuator_interface", **node_kwargs)
        self._rate = declare_parameter(self, "state_rate_hz", 200.0,
                                       "Rate of legs_state (and of the integration) [Hz]", 1.0, 5000.0)
        initial = declare_parameter(self, "initial_positions", [0.0] * NUMBER_OF_LEGS,
                                    "Leg angles at start-up [rad], index = leg - 1")
        self._legs = IdealLegs(list(initial))
        self._shell = ActuatorNodeShell(self, self._legs, watchdog_rate_hz=self._rate)
        self._last_time: Optional[int] = None
        self.create_timer(1.0 / self._rate, self._tick)

    def _tick(self) -> None:
        now = self.get_clock().now()
        if self._last_time is not None:
            self._legs.step((now.nanoseconds - self._last_time) * 1e-9)
        self._last_time = now.nanoseconds
        self._shell.publish(self._legs.leg_state(), now.nanoseconds)

    @property
    def command_timeouts(self) -> int:
        """How often the command watchdog has halted the legs."""
        return self._shell.command_timeouts


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(IdealActuatorInterfaceNode, args)


if __name__ == "__main__":
    main()
