"""clhero_vel_interface in-process: Twist or TwistStamped by parameter, malformed commands
dropped and counted; the vel_limits command."""

from __future__ import annotations

import math
import subprocess

import pytest
import rclpy
from chain_helpers import wait_until
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.parameter import Parameter

from clhero_bringup.processes import executable_path
from clhero_core.ros.spinning import SpinThread
from clhero_teleop.vel_interface import CMD_VEL, VelInterfaceNode
from clhero_teleop.velocity_mapping import MappingSettings, max_speed


@pytest.fixture
def context():
    context = rclpy.context.Context()
    rclpy.init(context=context)
    yield context
    rclpy.shutdown(context=context)


@pytest.mark.parametrize("stamped, message_type", [(False, Twist), (True, TwistStamped)])
def test_the_message_type_follows_the_parameter_and_bad_values_are_dropped(context, stamped, message_type):
    node = VelInterfaceNode(context=context, parameter_overrides=[Parameter("stamped", value=stamped)])
    peer = rclpy.create_node("vel_test_peer", context=context)
    publisher = peer.create_publisher(message_type, CMD_VEL, 10)
    spinner = SpinThread([node, peer], name="vel_test")
    try:
        assert wait_until(lambda: publisher.get_subscription_count() > 0, 10.0)
        message = message_type()
        twist = message.twist if stamped else message
        twist.linear.x, twist.angular.z = math.nan, 0.2
        publisher.publish(message)
        assert wait_until(lambda: node.dropped == 1, 10.0)
        assert node._latest is None
        twist.linear.x = 0.1
        publisher.publish(message)
        assert wait_until(lambda: node._latest is not None, 10.0)
        assert node._latest[:2] == (0.1, 0.2)
    finally:
        spinner.stop()
        node.destroy_node()
        peer.destroy_node()


def test_vel_limits_prints_the_reachable_speeds():
    result = subprocess.run([str(executable_path("clhero_teleop", "vel_limits"))], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0
    lines = result.stdout.splitlines()
    fastest = f"{max_speed(MappingSettings()):.3f}"  # the calibration's fastest walk (velocity_mapping)
    assert lines[0].startswith("leg") and lines[1].startswith("c160") and fastest in lines[1]
