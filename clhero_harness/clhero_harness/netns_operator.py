"""An operator's stream in a two-host test, run inside the operator's network namespace: a pad
(sensor_msgs/Joy) or a navigation stack (geometry_msgs/Twist on cmd_vel), 20 Hz until SIGTERM.
A line `release` on stdin lets go of every button and axis (the stream goes on), `press` holds
them again: the same participant, so no rediscovery comes between.

    python -m clhero_harness.netns_operator joy --axis 5=1.0 --button 6
    python -m clhero_harness.netns_operator cmd_vel --linear 0.1
    python -m clhero_harness.netns_operator probe

`probe` is an operator's GaitCommander (benchmarks/network.py): it prints when its node is up,
when the robot's status was discovered and when the robot hears it, then answers lines: `start` / `stop` (the tripod, with
the order's monotonic send and answer times) and `await_link` (when the robot's operator_link
is fresh again and lists it), one JSON line each.
"""

from __future__ import annotations

import argparse
import json
import signal
import time
import sys
import threading

import rclpy
from geometry_msgs.msg import Twist
from sensor_msgs.msg import Joy

from clhero_core.ros.qos import STREAM_QOS
from clhero_gait_controller.commander import GaitCommander, operator_identity

PERIOD_S = 0.05
#: The probe's link is back when the robot's operator_link is younger than this [s].
FRESH_LINK_S = 0.6


def reply(payload: dict) -> None:
    print(json.dumps(payload), flush=True)


def await_link(commander: GaitCommander, timeout: float = 60.0) -> None:
    """Until the robot's operator_link is fresh and lists this operator."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        link = commander.link()
        if link.robot_silence_s < FRESH_LINK_S and link.heard_by_robot:
            return
        time.sleep(0.01)


def probe() -> None:
    commander = GaitCommander("operator_probe", operator_id=operator_identity("probe"))
    reply({"node_up": time.monotonic()})
    commander.wait_for_status(lambda status: True, 60.0)
    reply({"discovered": time.monotonic()})
    await_link(commander)
    reply({"heard": time.monotonic()})  # the robot hears it: its orders may move the robot now
    for line in sys.stdin:
        request = line.strip()
        if request in ("start", "stop"):
            sent = time.monotonic()
            answer = commander.start("alternating_tripod") if request == "start" else commander.stop("alternating_tripod")
            reply({"sent": sent, "answered": time.monotonic(), "ok": answer.ok, "message": answer.message})
        elif request == "await_link":
            await_link(commander)
            reply({"back": time.monotonic()})
        elif request == "quit":
            break
    commander.close()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("stream", choices=("joy", "cmd_vel", "probe"))
    parser.add_argument("--axis", action="append", default=[], help="INDEX=VALUE")
    parser.add_argument("--button", action="append", type=int, default=[])
    parser.add_argument("--linear", type=float, default=0.0)
    parser.add_argument("--angular", type=float, default=0.0)
    options = parser.parse_args()
    rclpy.init()
    if options.stream == "probe":
        probe()
        rclpy.try_shutdown()
        return
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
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
