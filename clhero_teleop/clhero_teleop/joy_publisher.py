"""joy_publisher: sensor_msgs/Joy from a Linux input device, where the `joy` package is not installed.

On a full ROS install use `ros2 run joy joy_node`. This reads the first gamepad under /dev/input
with the optional `evdev` package (`pip install evdev`) and publishes `joy` like joy_node does:
every axis scaled to [-1, 1] with its sign turned (up and left positive), buttons 0/1 in the
device's code order, on every change and repeated at `autorepeat_rate_hz` (the teleop node
counts a silent pad as released).
"""

from __future__ import annotations

import sys
import threading
from typing import Any, Optional

from rclpy.node import Node
from sensor_msgs.msg import Joy

from clhero_core.ros.parameters import declare_parameter
from clhero_core.ros.qos import STREAM_QOS
from clhero_core.ros.spinning import run_node_main, steady_clock


NO_EVDEV = ("joy_publisher needs the evdev package to read /dev/input (pip install evdev); on a full ROS "
            "install use joy_node: ros2 run joy joy_node")
NO_PAD = "joy_publisher: no gamepad under /dev/input (plugged in? may this user read /dev/input/event*?)"


def find_gamepad(evdev: Any) -> Optional[Any]:
    """The first device with absolute axes and gamepad or joystick buttons."""
    for path in evdev.list_devices():
        device = evdev.InputDevice(path)
        capabilities = device.capabilities()
        keys = capabilities.get(evdev.ecodes.EV_KEY, [])
        if evdev.ecodes.EV_ABS in capabilities and any(
                code in keys for code in (evdev.ecodes.BTN_GAMEPAD, evdev.ecodes.BTN_JOYSTICK)):
            return device
    return None


class JoyPublisherNode(Node):
    def __init__(self, evdev: Any, device: Any, **node_kwargs: Any) -> None:
        super().__init__("joy_publisher", **node_kwargs)
        rate = declare_parameter(self, "autorepeat_rate_hz", 20.0, "Joy repeated this often [Hz]", 1.0, 200.0)
        self.evdev, self.device = evdev, device
        capabilities = device.capabilities(absinfo=True)
        self._axes = {code: info for code, info in capabilities.get(evdev.ecodes.EV_ABS, [])}
        self._axis_codes = sorted(self._axes)
        self._button_codes = sorted(code for code in capabilities.get(evdev.ecodes.EV_KEY, [])
                                    if code >= evdev.ecodes.BTN_MISC)
        self._values = {code: 0.0 for code in self._axis_codes}
        self._pressed = {code: 0 for code in self._button_codes}
        self._lock = threading.Lock()
        self._publisher = self.create_publisher(Joy, "joy", STREAM_QOS)
        self.create_timer(1.0 / rate, self._publish, clock=steady_clock())
        threading.Thread(target=self._read, daemon=True, name="joy_publisher_read").start()
        self.get_logger().info(f"{device.name} ({device.path}): {len(self._axis_codes)} axes, "
                               f"{len(self._button_codes)} buttons")

    def _scaled(self, code: int, value: int) -> float:
        info = self._axes[code]
        middle, half = 0.5 * (info.max + info.min), 0.5 * (info.max - info.min) or 1.0
        return -max(-1.0, min(1.0, (value - middle) / half))

    def _read(self) -> None:
        ecodes = self.evdev.ecodes
        try:
            for event in self.device.read_loop():
                with self._lock:
                    if event.type == ecodes.EV_ABS and event.code in self._values:
                        self._values[event.code] = self._scaled(event.code, event.value)
                    elif event.type == ecodes.EV_KEY and event.code in self._pressed:
                        self._pressed[event.code] = 1 if event.value else 0
                    else:
                        continue
                self._publish()
        except OSError as error:  # unplugged: stop publishing (the teleop node halts on silence)
            self.get_logger().error(f"{self.device.path}: {error}; no more joy messages")
            self._publisher = None

    def _publish(self) -> None:
        publisher = self._publisher
        if publisher is None:
            return
        message = Joy()
        message.header.stamp = self.get_clock().now().to_msg()
        with self._lock:
            message.axes = [float(self._values[code]) for code in self._axis_codes]
            message.buttons = [int(self._pressed[code]) for code in self._button_codes]
        publisher.publish(message)


def main(args: Optional[list[str]] = None) -> None:
    try:
        import evdev
    except ImportError:
        print(NO_EVDEV, file=sys.stderr)
        sys.exit(2)
    device = find_gamepad(evdev)
    if device is None:
        print(NO_PAD, file=sys.stderr)
        sys.exit(2)
    run_node_main(lambda: JoyPublisherNode(evdev, device), args)
