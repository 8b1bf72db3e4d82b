"""The robot's side of a two-host test, run inside the robot's network namespace (network_namespaces.RobotSide starts it).

    ip netns exec <robot> env ... python -m clhero_harness.netns_robot --log-dir DIR [--profile hil] [--discovery-server PORT]

The `sim` (or `hil`) stack at 1x real time (clhero_bringup's profile, with the discovery server when asked)
and clhero_teleop_joy, watched from here: MuJoCo's ground truth and the gait manager's status are
read in the robot's namespace, where they are true whatever the link does. One JSON line per
request on stdin: `pose`, `status`, `stand` (stop what is active, stand up), `walk` (the tripod
ordered from the robot itself), `await_motion` (answers when a leg turns faster than
MOVING_RAD_PER_S, with the monotonic time it was seen: the clock is the machine's, shared by
both namespaces), `legs_received` (how many leg states the robot side has received, with the
wall time: what a recorder elsewhere should have of the same span), `quit`; the first line out
says it is ready.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from clhero_bringup.discovery_server import client_address
from clhero_bringup.processes import NodeProcess
from clhero_bringup.profiles import share_file
from clhero_harness.sim_session import SimulatedRobot


#: A leg turning faster than this is moving (await_motion) [rad/s].
MOVING_RAD_PER_S = 0.5
#: How often await_motion looks at the latest leg state [s].
MOTION_POLL_S = 0.002


def reply(payload: dict) -> None:
    sys.stdout.write(json.dumps(payload) + "\n")
    sys.stdout.flush()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--log-dir", type=Path, required=True)
    parser.add_argument("--discovery-server", type=int)
    parser.add_argument("--profile", choices=("sim", "hil"), default="sim")
    options = parser.parse_args()
    if options.discovery_server is not None:
        os.environ["ROS_DISCOVERY_SERVER"] = client_address(options.discovery_server)
    started = time.monotonic()
    # Its operators drive it on wall time from the other host: it stays out of the lockstep barrier.
    with SimulatedRobot(real_time_factor=1.0, profile=options.profile, log_dir=options.log_dir, pin_cpus=False,
                        in_step=False,
                        discovery_server_port=options.discovery_server) as robot:
        teleop = NodeProcess.executable("clhero_teleop", "clhero_teleop_joy",
                                        ros_args=["--params-file", str(share_file("clhero_teleop/config/teleop_joy.yaml"))],
                                        log_path=options.log_dir / "clhero_teleop_joy.log")
        try:
            robot.stand_up()
            reply({"ready": True, "ready_after_s": time.monotonic() - started})
            for line in sys.stdin:
                request = line.strip()
                if request == "pose":
                    pose = robot.latest_pose()
                    reply({"time": pose.time, "x": pose.x, "y": pose.y, "yaw": pose.yaw, "wall": time.monotonic()})
                elif request == "status":
                    status = robot.orders.status()
                    reply({"active": status.active_pattern, "paused": status.paused,
                           "walk_operator": status.walk_operator_id, "last_event": status.last_event})
                elif request == "stand":
                    status = robot.orders.status()
                    if status.active_pattern:
                        robot.orders.stop(status.active_pattern)
                    robot.stand_up()
                    reply({"ok": True})
                elif request == "walk":
                    answer = robot.orders.start("alternating_tripod")
                    reply({"ok": answer.ok, "message": answer.message})
                elif request == "await_motion":
                    deadline = time.monotonic() + 30.0
                    while time.monotonic() < deadline and not any(
                            abs(velocity) > MOVING_RAD_PER_S for velocity in robot.latest_legs().velocities):
                        time.sleep(MOTION_POLL_S)
                    seen = time.monotonic()
                    reply({"moving": seen, "timed_out": seen >= deadline})
                elif request == "legs_received":
                    reply({"count": len(robot.observer.legs), "wall_ns": time.time_ns()})
                elif request == "quit":
                    break
                else:
                    reply({"error": f"unknown request {request!r}"})
        finally:
            teleop.stop()


if __name__ == "__main__":
    main()
