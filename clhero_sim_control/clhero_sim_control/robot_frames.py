"""robot_frames node: the robot description on /robot_description and its frames on /tf.

| topic                     | type                   | what                                              |
|---------------------------|------------------------|---------------------------------------------------|
| joint_states (in)         | sensor_msgs/JointState | the legs' joints (simulation, hw_control_interface) |
| /robot_description (out)  | std_msgs/String        | the URDF (robot_description.py), latched          |
| /tf_static (out)          | tf2_msgs/TFMessage     | the fixed frames: base_footprint, imu, laser, latched |
| /tf (out)                 | tf2_msgs/TFMessage     | the legs' joints, stamped with each joint_states  |

What robot_state_publisher does, for the suite's own robot description; where
robot_state_publisher is installed (a ROS install from apt) this executable runs it instead, with
the same description, so that the frames are its. The odometry's `odom -> base_link` is the leg
odometry's (clhero_odom); `map -> odom` a SLAM's (docs/mapping.md).
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any, Optional

import yaml
from geometry_msgs.msg import TransformStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from clhero_core.robot_frames import JointFrames, Transform
from clhero_core.robot_geometry import LEG_SHAPES
from clhero_core.ros.messages import transform_stamped
from clhero_core.ros.parameters import parameter_declarer
from clhero_core.ros.qos import LATCHED_QOS
from clhero_core.ros.spinning import run_node_main

from .robot_description import robot_description
from .robot_model import RobotModelParameters

NODE_NAME = "robot_frames"
ROBOT_DESCRIPTION_TOPIC = "/robot_description"
TF_TOPIC, TF_STATIC_TOPIC = "/tf", "/tf_static"
JOINT_STATES_TOPIC = "joint_states"
ROBOT_STATE_PUBLISHER = "robot_state_publisher"
#: How often a malformed joint_states message is reported at most [s].
MALFORMED_REPORT_PERIOD_S = 5.0


def transform_message(transform: Transform, stamp: Any, frame_prefix: str = "") -> TransformStamped:
    return transform_stamped(frame_prefix + transform.parent, frame_prefix + transform.child, transform.translation,
                             transform.rotation, stamp)


def joint_positions(message: JointState) -> dict[str, float]:
    """{joint name: position} of a joint_states message; ValueError when its arrays disagree or
    a position is not finite."""
    if len(message.position) != len(message.name):
        raise ValueError(f"{len(message.name)} names but {len(message.position)} positions")
    positions = dict(zip(message.name, message.position))
    bad = sorted(name for name, value in positions.items() if not math.isfinite(value))
    if bad:
        raise ValueError(f"positions not finite for {', '.join(bad)}")
    return positions


class RobotFramesNode(Node):
    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(NODE_NAME, **node_kwargs)
        declare = parameter_declarer(self)
        leg_shape = declare("leg_shape", RobotModelParameters.leg_shape,
                            f"C-leg variant of the description: {', '.join(sorted(LEG_SHAPES))} (the simulation's "
                            "leg_shape, the robot's legs)")
        self._frame_prefix = declare("frame_prefix", "", "Prefix of every frame id (several robots on one /tf)")
        try:
            self.description = robot_description(RobotModelParameters(leg_shape=leg_shape))
        except ValueError as error:
            raise SystemExit(f"{NODE_NAME}: parameter leg_shape: {error}") from None
        self._frames = JointFrames(self.description)
        self._moving = set(self._frames.moving_joint_names)
        self._last_malformed_report = -math.inf
        self.create_publisher(String, ROBOT_DESCRIPTION_TOPIC, LATCHED_QOS).publish(String(data=self.description))
        static = self.create_publisher(TFMessage, TF_STATIC_TOPIC, LATCHED_QOS)
        stamp = self.get_clock().now().to_msg()
        static.publish(TFMessage(transforms=[transform_message(transform, stamp, self._frame_prefix)
                                             for transform in self._frames.static_transforms()]))
        self._tf = self.create_publisher(TFMessage, TF_TOPIC, 10)
        self.create_subscription(JointState, JOINT_STATES_TOPIC, self._on_joint_states, 10)
        self.get_logger().info(f"{self._frames.robot_name}: {len(self._frames.links)} links, "
                               f"{len(self._moving)} moving joints")

    def _on_joint_states(self, message: JointState) -> None:
        try:
            positions = joint_positions(message)
        except ValueError as error:
            now = self.get_clock().now().nanoseconds * 1e-9
            if now - self._last_malformed_report >= MALFORMED_REPORT_PERIOD_S:
                self._last_malformed_report = now
                self.get_logger().warning(f"joint_states dropped: {error}")
            return
        transforms = self._frames.moving_transforms(positions)
        if transforms:
            self._tf.publish(TFMessage(transforms=[transform_message(transform, message.header.stamp,
                                                                     self._frame_prefix)
                                                   for transform in transforms]))


def installed_package(name: str) -> Optional[Path]:
    """The prefix of an ament package on AMENT_PREFIX_PATH, None where it is not installed."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix and (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages" / name).is_file():
            return Path(prefix)
    return None


def robot_state_publisher_command(prefix: Path, parameters_file: Path, ros_arguments: list[str]) -> list[str]:
    """robot_state_publisher with the suite's description (a parameters file) under this node's
    name, with the arguments this executable was given."""
    return [str(prefix / "lib" / ROBOT_STATE_PUBLISHER / ROBOT_STATE_PUBLISHER), "--ros-args",
            "-r", f"__node:={NODE_NAME}", "--params-file", str(parameters_file), *ros_arguments]


def _ros_arguments(argv: list[str]) -> list[str]:
    """The --ros-args part of a command line, without its markers."""
    if "--ros-args" not in argv:
        return []
    return [argument for argument in argv[argv.index("--ros-args") + 1:] if argument != "--ros-args"]


def leg_shape_and_other_arguments(ros_arguments: list[str]) -> tuple[str, list[str]]:
    """This node's leg_shape as its ROS arguments set it (parameter files, then `-p` values, the
    later winning, as rclpy reads them) and the arguments without the `-p leg_shape:=` ones."""
    leg_shape, others = RobotModelParameters.leg_shape, []
    index = 0
    while index < len(ros_arguments):
        argument = ros_arguments[index]
        following = ros_arguments[index + 1] if index + 1 < len(ros_arguments) else ""
        if argument == "--params-file" and following:
            settings = yaml.safe_load(Path(following).read_text()) or {}
            for scope in ("/**", NODE_NAME, "/" + NODE_NAME):
                leg_shape = settings.get(scope, {}).get("ros__parameters", {}).get("leg_shape", leg_shape)
        if argument == "-p" and following.startswith("leg_shape:="):
            leg_shape = following.split(":=", 1)[1]
            index += 2
            continue
        others.append(argument)
        index += 1
    return leg_shape, others


def main(args: Optional[list[str]] = None) -> None:
    prefix = installed_package(ROBOT_STATE_PUBLISHER)
    if prefix is None:
        run_node_main(RobotFramesNode, args)
        return
    leg_shape, ros_arguments = leg_shape_and_other_arguments(_ros_arguments(list(sys.argv[1:] if args is None
                                                                                 else args)))
    settings = {NODE_NAME: {"ros__parameters": {
        "robot_description": robot_description(RobotModelParameters(leg_shape=leg_shape))}}}
    handle, name = tempfile.mkstemp(prefix="clhero_robot_description_", suffix=".yaml")
    with os.fdopen(handle, "w") as file:
        yaml.safe_dump(settings, file)
    command = robot_state_publisher_command(prefix, Path(name), ros_arguments)
    print(f"{NODE_NAME}: {ROBOT_STATE_PUBLISHER} is installed; the frames are its ({command[0]})", flush=True)
    os.execv(command[0], command)


if __name__ == "__main__":
    main()
