"""An operator's stream in a two-host test, run inside the operator's network namespace: a pad
(sensor_msgs/Joy) or a navigation stack (geometry_msgs/Twist on cmd_vel), 20 Hz until SIGTERM.
A line `release` on stdin lets go of every button and axis (the stream goes on), `press` holds
them again: the same participant, so no rediscovery comes between.

    python tests/netns_operator.py joy --axis 5=1.0 --button 6
    python tests/netns_operator.py cmd_vel --linear 0.1
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

import rclpy
from geometry_msgs.msg import Twist
from sensor_msgs.msg import Joy

from clhero_core.ros.qos import STREAM_QOS

PERIOD_S = 0.05


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("stream", choices=("joy", "cmd_vel"))
    parser.add_argument("--axis", action="append", default=[], help="INDEX=VALUE")
    parser.add_argument("--button", action="append", type=int, default=[])
    parser.add_argument("--linear", type=float, default=0.0)
    parser.add_argument("--angular", type=float, default=0.0)
    options = parser.parse_args()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    rclpy.init()
    node = rclpy.create_node(f"operator_{options.stream}")
    if options.stream == "joy":
        axes = dict((int(index), float(value)) for index, value in (item.split("=") for item in options.axis))
        message = Joy(axes=[axes.get(index, 0.0) for index in range(6)],
                      buttons=[1 if index in options.button else 0 for index in range(12)])
        publisher = node.create_publisher(Joy, "joy", STREAM_QOS)
    else:
        message = Twist()
        message.linear.x, message.angular.z = options.linear, options.angular
        publisher = node.create_publisher(Twist, "cmd_vel", STREAM_QOS)
    released = Joy(axes=[0.0] * 6, buttons=[0] * 12) if options.stream == "joy" else Twist()
    holding = threading.Event()
    holding.set()

    def follow_stdin() -> None:
        for line in sys.stdin:
            {"release": holding.clear, "press": holding.set}.get(line.strip(), lambda: None)()

    threading.Thread(target=follow_stdin, daemon=True).start()
    while not stop.wait(PERIOD_S):
        sample = message if holding.is_set() else released
        if isinstance(sample, Joy):
            sample.header.stamp = node.get_clock().now().to_msg()
        publisher.publish(sample)
    node.destroy_node()
    rclpy.try_shutdown()
    sys.exit(0)


if __name__ == "__main__":
    main()
