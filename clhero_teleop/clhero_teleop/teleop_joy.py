"""clhero_teleop_joy: a gamepad drives the gait patterns, or the velocity in stick mode (thesis 9.2).

| topic / service          | type                          | what                                      |
|--------------------------|-------------------------------|-------------------------------------------|
| joy (in)                 | sensor_msgs/Joy               | from joy_node (full ROS) or joy_publisher |
| gait_manager_status (in) | clhero_msgs/GaitManagerStatus | the active pattern and whether it is paused |
| gait_pattern_control     | (client)                      | start / continue / pause                  |
| cmd_vel (out, sticks)    | geometry_msgs/Twist           | use_sticks: for the cmd_vel interface     |

The logic is pad_mapping.PadTeleop: press = start (or continue the paused pattern it started),
release = pause, nothing without the enable button, a silent pad counts as released.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Optional

import yaml
from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import Twist
from rclpy.node import Node
from sensor_msgs.msg import Joy

from clhero_core.ros.parameters import parameter_declarer
from clhero_core.ros.qos import STREAM_QOS
from clhero_core.ros.spinning import run_node_main, steady_clock
from clhero_gait_controller.commander import GaitCommander

from .pad_mapping import CONTINUE, PAUSE, START, PadMapping, PadReading, PadTeleop

DEFAULT_MAPPING = "pad_rumblepad2.yaml"


def load_mapping(path: str) -> PadMapping:
    file = Path(path) if path else Path(get_package_share_directory("clhero_teleop")) / "config" / DEFAULT_MAPPING
    return PadMapping.from_mapping(yaml.safe_load(file.read_text()) or {})


class TeleopJoyNode(Node):
    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("clhero_teleop_joy", **node_kwargs)
        declare = parameter_declarer(self)
        mapping_file = declare("mapping_file", "", "Pad mapping YAML (empty: the RumblePad 2 one)")
        timeout = declare("joy_timeout_s", 0.5, "A pad silent this long counts as released [s]", 0.05, 10.0)
        rate = declare("rate_hz", 20.0, "How often the pad is looked at [Hz]", 1.0, 200.0)
        self.use_sticks = declare("use_sticks", False, "The sticks drive cmd_vel instead of patterns")
        self.teleop = PadTeleop(load_mapping(mapping_file), timeout)
        self.commander = GaitCommander(f"{self.get_name()}_orders", namespace=self.get_namespace(),
                                       context=self.context)
        self._reading: Optional[PadReading] = None
        self._stick_moving = False
        self.create_subscription(Joy, "joy", self._on_joy, STREAM_QOS)
        self._cmd_vel = self.create_publisher(Twist, "cmd_vel", 10) if self.use_sticks else None
        self.create_timer(1.0 / rate, self._tick, clock=steady_clock())
        actions = ", ".join(f"{action.name} -> {action.pattern}" for action in self.teleop.mapping.actions)
        self.get_logger().info(f"pad: {'sticks -> cmd_vel' if self.use_sticks else actions}; enable button "
                               f"{self.teleop.mapping.enable_button}")

    def _on_joy(self, message: Joy) -> None:
        self._reading = PadReading(list(message.axes), list(message.buttons), time.monotonic())

    def _tick(self) -> None:
        now = time.monotonic()
        if self.use_sticks:
            linear, angular = self.teleop.stick_velocity(self._reading, now)
            moving = linear != 0.0 or angular != 0.0
            if moving or self._stick_moving:  # a zero once on release, then quiet
                twist = Twist()
                twist.linear.x, twist.angular.z = linear, angular
                self._cmd_vel.publish(twist)
            self._stick_moving = moving
            return
        status = self.commander.status()
        active, paused = (status.active_pattern, status.paused) if status is not None else ("", False)
        for order in self.teleop.update(self._reading, now, active, paused):
            call = {START: lambda o: self.commander.start(o.pattern, o.args),
                    CONTINUE: lambda o: self.commander.resume(o.pattern),
                    PAUSE: lambda o: self.commander.pause(o.pattern)}[order.order]
            result = call(order)
            if result.ok:  # two call sites: an rclpy call site keeps the severity of its first call
                self.get_logger().info(f"{order.order} {order.pattern}: {result.message}")
            else:
                self.get_logger().warning(f"{order.order} {order.pattern} refused ({result.code}): {result.message}")

    def destroy_node(self) -> None:
        self.commander.close()
        super().destroy_node()


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(TeleopJoyNode, args)
