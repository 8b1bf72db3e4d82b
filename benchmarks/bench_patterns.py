"""Six benchmark patterns in one process (one executor), plus a probe of legs_command.

The active pattern sends a velocity command to every leg at --command-rate-hz; each command's
velocity carries a key, and the probe (a subscriber of legs_command in this process) computes
the latency from just before send_commands() to the command's arrival. legs_state_com arrivals
are counted at every pattern. Results go to a JSON file on shutdown (SIGINT).
"""

from __future__ import annotations

import argparse
import json
import threading
import time

import rclpy
from rclpy.utilities import remove_ros_args

from clhero_core.robot_geometry import ALL_LEGS
from clhero_core.ros.qos import COMMAND_QOS, STATE_QOS
from clhero_core.ros.topics import LEGS_COMMAND, LEGS_STATE_COM
from clhero_gait_controller.clhero_robot import ClheroRobot
from clhero_gait_controller.clhero_robot import run_patterns
from clhero_msgs.msg import LegCommand, LegState

BASE_VELOCITY = 1.0


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--output", required=True)
    parser.add_argument("--patterns", type=int, default=6)
    parser.add_argument("--command-rate-hz", type=float, default=100.0)
    parser.add_argument("--keys", type=int, default=1000, help="distinct velocities the commands cycle through")
    parser.add_argument("--key-step", type=float, default=1.0e-4, help="velocity between two keys [rad/s]")
    options = parser.parse_args(remove_ros_args()[1:])
    rclpy.init()
    sent: dict[int, float] = {}
    latencies: list[float] = []
    state_arrivals: list[float] = []
    lock = threading.Lock()
    sequence = [0]
    send_log: list[tuple[int, float]] = []  # (key, CLOCK_MONOTONIC before send_commands) of every command

    def state_1(robot: ClheroRobot) -> None:
        for _ in robot.state_loop(rate_hz=options.command_rate_hz):
            key = sequence[0] % options.keys
            sequence[0] += 1
            robot.set_leg_velocity(ALL_LEGS, BASE_VELOCITY + key * options.key_step)
            with lock:
                sent[key] = time.monotonic()
                send_log.append((key, sent[key]))
            robot.send_commands()

    robots = []
    for index in range(1, options.patterns + 1):
        robot = ClheroRobot(f"bench_{index}", leg_state_cache=robots[0].leg_state_cache if robots else None)
        robot.attach_state(1, state_1, initial=True)
        robot.buffer_commands(True)
        robots.append(robot)

    def on_command(message: LegCommand) -> None:
        now = time.monotonic()
        if not message.source_pattern:
            return
        key = round((message.vel[0] - BASE_VELOCITY) / options.key_step)
        with lock:
            start = sent.pop(key, None)
            if start is not None:
                latencies.append(now - start)

    def on_state(_message: LegState) -> None:
        state_arrivals.append(time.monotonic())

    robots[0].node.create_subscription(LegCommand, LEGS_COMMAND, on_command, COMMAND_QOS)
    robots[0].node.create_subscription(LegState, LEGS_STATE_COM, on_state, STATE_QOS)
    try:
        run_patterns(robots)
    finally:
        with open(options.output, "w") as handle:
            json.dump({"latencies_s": latencies, "state_arrivals_s": state_arrivals,
                       "commands_sent": sequence[0], "send_log": send_log}, handle)
        for robot in robots:
            robot.node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    main()
