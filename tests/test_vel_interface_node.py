"""clhero_vel_interface in-process: Twist or TwistStamped by parameter, malformed commands
dropped and counted; the vel_limits command."""

from __future__ import annotations

import math
import subprocess
import time

import pytest
import rclpy
from chain_helpers import wait_until
from geometry_msgs.msg import Twist, TwistStamped, Vector3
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


def test_an_order_waiting_for_its_answer_holds_nothing_of_the_node(context):
    """The gait pattern interface takes 1.5 s to answer: meanwhile the vel interface's executor
    goes on taking cmd_vel (a bad one is dropped at once), and the order's answer is taken when
    it comes."""
    from rclpy.executors import SingleThreadedExecutor

    from clhero_core.ros.topics import GAIT_PATTERN_CONTROL
    from clhero_msgs.srv import GaitPatternControl

    node = VelInterfaceNode(context=context)
    peer = rclpy.create_node("vel_test_cmd", context=context)
    publisher = peer.create_publisher(Twist, CMD_VEL, 10)
    slow = rclpy.create_node("slow_gait_pattern_interface", context=context)
    orders: list[str] = []

    def answer_late(request, response):
        orders.append(request.order)
        time.sleep(1.5)  # in its own executor thread
        response.ans = GaitPatternControl.Response.SUCCESS
        return response

    slow.create_service(GaitPatternControl, GAIT_PATTERN_CONTROL, answer_late)
    slow_spinner = SpinThread([slow], SingleThreadedExecutor(context=context), name="slow_gpi")
    spinner = SpinThread([node, peer], name="vel_test")
    try:
        assert wait_until(lambda: publisher.get_subscription_count() > 0, 10.0)
        publisher.publish(Twist(linear=Vector3(x=0.05)))
        assert wait_until(lambda: orders == ["start"], 10.0)  # the walk's start, now waiting 1.5 s
        started = time.monotonic()
        publisher.publish(Twist(linear=Vector3(x=math.nan)))
        assert wait_until(lambda: node.dropped == 1, 1.0)
        assert time.monotonic() - started < 1.0  # taken while the order waits, not after
        assert node._in_flight is not None
        # answered: the walk was started, and as cmd_vel has been silent since, the stand is ordered
        assert wait_until(lambda: orders == ["start", "start"], 5.0)
        assert wait_until(lambda: node._in_flight is None and node._sent is not None
                          and node._sent.pattern == "stand_up", 5.0)
    finally:
        spinner.stop()
        slow_spinner.stop()
        node.destroy_node()
        peer.destroy_node()
        slow.destroy_node()


def test_the_node_defaults_are_the_mapping_and_calibration_defaults(context):
    """One place for them (velocity_mapping's dataclasses): the YAML sets none, the node declares those."""
    from pathlib import Path

    import yaml

    config = yaml.safe_load((Path(__file__).resolve().parents[1] / "clhero_teleop" / "config" /
                             "vel_interface.yaml").read_text())["clhero_vel_interface"]["ros__parameters"]
    assert set(config) == {"stamped", "cmd_vel_timeout_s", "control_rate_hz", "leg_shape"}
    node = VelInterfaceNode(context=context)
    try:
        assert node.settings == MappingSettings()
    finally:
        node.destroy_node()
