"""ideal_actuator_interface node: ideal kinematic legs behind `legs_command` / `legs_state`.

Runs the gait controller end to end without physics (tests, demos, benchmarks). Integrates the
legs at `update_rate_hz` and publishes `legs_state` at `state_rate_hz` (node clock).
"""

from __future__ import annotations

from typing import Optional

from rclpy.node import Node

from clhero_gait_controller import ros_common as rc
from clhero_gait_controller.robot_geometry import NUMBER_OF_LEGS
from clhero_msgs.msg import LegCommand, LegState

from .ideal_legs import IdealLegs


class IdealActuatorInterfaceNode(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("ideal_actuator_interface", **node_kwargs)
        self._rate = rc.declare_parameter(self, "state_rate_hz", 200.0,
                                          "Rate of legs_state (and of the integration) [Hz]", 1.0, 5000.0)
        initial = rc.declare_parameter(self, "initial_positions", [0.0] * NUMBER_OF_LEGS,
                                       "Leg angles at start-up [rad], index = leg - 1")
        self._legs = IdealLegs(list(initial))
        self._last_time: Optional[int] = None
        self._state_pub = self.create_publisher(LegState, rc.LEGS_STATE, rc.STATE_QOS)
        self.create_subscription(LegCommand, rc.LEGS_COMMAND, self._on_command, rc.COMMAND_QOS)
        self.create_timer(1.0 / self._rate, self._tick)

    def _on_command(self, message: LegCommand) -> None:
        self._legs.command(message.pos, message.vel, message.position_command)

    def _tick(self) -> None:
        now = self.get_clock().now()
        if self._last_time is not None:
            self._legs.step((now.nanoseconds - self._last_time) * 1e-9)
        self._last_time = now.nanoseconds
        message = LegState(pos=self._legs.positions, vel=self._legs.velocities, torq=[0.0] * NUMBER_OF_LEGS)
        message.header.stamp = now.to_msg()
        self._state_pub.publish(message)


def main(args: Optional[list[str]] = None) -> None:
    rc.run_node_main(IdealActuatorInterfaceNode, args)


if __name__ == "__main__":
    main()
