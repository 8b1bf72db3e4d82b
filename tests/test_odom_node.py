"""The legs_odometry node over DDS on synthetic leg states: message conventions (REP 105), the
compared method's topic, bad states dropped and counted, ~/reset, the IMU's initial heading."""

from __future__ import annotations

import math
import threading
import time

import pytest
import rclpy
from chain_helpers import wait_until
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu

from clhero_core.angles import quaternion_from_yaw, yaw_from_quaternion
from clhero_core.robot_geometry import TRIPOD_1
from clhero_core.ros.messages import stamp_seconds, time_message
from clhero_core.ros.qos import STATE_QOS
from clhero_core.ros.services import call_blocking
from clhero_core.ros.spinning import SpinThread
from clhero_core.ros.topics import LEGS_STATE
from clhero_msgs.msg import LegState
from clhero_msgs.srv import ResetOdometry
from clhero_odom.legs_odometry import LegsOdometryNode

RATE_HZ = 100.0
#: Between synthetic states, as a publisher at a rate paces them (the burst test sends none).
PUBLISH_PAUSE_S = 0.003


class Harness:
    """A legs_odometry node and a peer node that feeds it and records what it publishes."""

    def __init__(self, context, **parameters) -> None:
        overrides = [Parameter(name, value=value) for name, value in parameters.items()]
        self.odometry_node = LegsOdometryNode(context=context, parameter_overrides=overrides)
        self.peer = rclpy.create_node("odom_test_peer", context=context)
        self.states = self.peer.create_publisher(LegState, LEGS_STATE, STATE_QOS)
        self.imu = self.peer.create_publisher(Imu, "imu", 10)
        self.received: dict[str, list[Odometry]] = {"legs_odom": [], "legs_odom/thesis": []}
        self.diagnostics: list[DiagnosticArray] = []
        self._lock = threading.Lock()
        for topic in self.received:
            self.peer.create_subscription(Odometry, topic, lambda message, topic=topic: self._keep(topic, message), 50)
        self.peer.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 10)
        self.reset_client = self.peer.create_client(ResetOdometry, "/legs_odometry/reset")
        self.spinner = SpinThread([self.odometry_node, self.peer], name="odom_test")
        assert wait_until(lambda: self.states.get_subscription_count() > 0, 10.0)

    def _keep(self, topic: str, message: Odometry) -> None:
        with self._lock:
            self.received[topic].append(message)

    def latest(self, topic: str = "legs_odom") -> Odometry:
        with self._lock:
            return self.received[topic][-1]

    def publish(self, stamp: float, positions, velocities, pause_s: float = PUBLISH_PAUSE_S) -> None:
        message = LegState(pos=[float(p) for p in positions], vel=[float(v) for v in velocities],
                           torq=[0.0] * len(positions))
        message.header.stamp = time_message(stamp)
        self.states.publish(message)
        time.sleep(pause_s)

    def walk(self, start: float, duration: float, leg_rate: float = 1.0) -> float:
        """Tripod 1 standing at 0 rolling at leg_rate, tripod 2 up at pi: straight-ahead walking."""
        steps = int(duration * RATE_HZ)
        for step in range(steps + 1):
            self.publish(start + step / RATE_HZ, [0.0 if leg in TRIPOD_1 else math.pi for leg in range(1, 7)],
                         [leg_rate] * 6)
        return start + steps / RATE_HZ

    def reset(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> ResetOdometry.Response:
        assert self.reset_client.wait_for_service(timeout_sec=10.0)
        response = call_blocking(self.reset_client, ResetOdometry.Request(x=x, y=y, yaw=yaw), 10.0)
        assert response is not None
        return response

    def close(self) -> None:
        self.spinner.stop()
        self.odometry_node.destroy_node()
        self.peer.destroy_node()


@pytest.fixture
def harness(request):
    context = rclpy.context.Context()
    rclpy.init(context=context)
    created = []

    def make(**parameters) -> Harness:
        created.append(Harness(context, **parameters))
        return created[-1]

    yield make
    for item in created:
        item.close()
    rclpy.shutdown(context=context)


def published_after(harness: Harness, stamp: float, topic: str = "legs_odom") -> bool:
    return bool(harness.received[topic]) and stamp_seconds(harness.latest(topic).header.stamp) >= stamp - 1e-6


def test_walking_states_give_rep105_odometry_and_the_compared_method_too(harness):
    robot = harness()
    end = robot.walk(0.0, 1.0)
    assert wait_until(lambda: published_after(robot, end - 0.02) and published_after(robot, end - 0.02,
                                                                                     "legs_odom/thesis"), 10.0)
    message = robot.latest()
    assert (message.header.frame_id, message.child_frame_id) == ("odom", "base_link")
    assert 0.14 < message.twist.twist.linear.x < 0.16  # 2 R less the compression, at 1 rad/s
    assert message.pose.pose.position.x == pytest.approx(message.twist.twist.linear.x * 1.0, rel=0.05)
    assert message.twist.twist.angular.x == 0.0 and message.twist.twist.angular.z == pytest.approx(0.0, abs=1e-9)
    assert 0.0 < message.pose.covariance[0] == message.pose.covariance[7] < message.pose.covariance[14]
    thesis = robot.latest("legs_odom/thesis")
    assert thesis.twist.twist.linear.x == pytest.approx(2 * 0.9125 * 0.080, rel=1e-6)


def test_bad_states_are_dropped_counted_and_never_move_the_pose(harness):
    robot = harness(diagnostics_period=0.2)
    end = robot.walk(0.0, 0.5)
    assert wait_until(lambda: published_after(robot, end - 0.02), 10.0)
    before = robot.latest().pose.pose.position.x
    robot.publish(end, [0.0] * 6, [1.0] * 6)  # a duplicate stamp
    robot.publish(end - 1.0, [0.0] * 6, [1.0] * 6)  # from the past
    robot.publish(end + 0.01, [0.0] * 5, [1.0] * 5)  # five legs
    robot.publish(end + 0.02, [math.nan] * 6, [1.0] * 6)

    def counted() -> dict:
        for array in reversed(robot.diagnostics):
            for status in array.status:
                if status.name == "clhero/legs_odometry/arc":
                    return {value.key: value.value for value in status.values}
        return {}

    assert wait_until(lambda: counted().get("dropped_stamp_not_later") == "2" and
                      counted().get("dropped_wrong_size") == "1" and counted().get("dropped_not_finite") == "1", 10.0)
    later = robot.walk(end + 0.03, 0.2)
    assert wait_until(lambda: published_after(robot, later - 0.02), 10.0)
    assert robot.latest().pose.pose.position.x == pytest.approx(before + 0.2 * robot.latest().twist.twist.linear.x,
                                                                abs=0.005)


def test_reset_puts_the_pose_at_zero_or_at_a_given_pose_and_refuses_nan(harness):
    robot = harness()
    end = robot.walk(0.0, 0.5)
    assert wait_until(lambda: published_after(robot, end - 0.02), 10.0)
    response = robot.reset(1.0, 2.0, math.pi / 2)
    assert response.ans == ResetOdometry.Response.SUCCESS
    end = robot.walk(end + 0.01, 0.5)  # heading +y now
    assert wait_until(lambda: published_after(robot, end - 0.02), 10.0)
    pose = robot.latest().pose.pose
    assert pose.position.x == pytest.approx(1.0, abs=1e-3) and 2.05 < pose.position.y < 2.1
    q = pose.orientation
    assert yaw_from_quaternion(q.w, q.x, q.y, q.z) == pytest.approx(math.pi / 2)
    refused = robot.reset(math.nan, 0.0, 0.0)
    assert refused.ans == ResetOdometry.Response.INVALID_POSE and "nothing changed" in refused.message
    later = robot.walk(end + 0.01, 0.1)
    assert wait_until(lambda: published_after(robot, later - 0.02), 10.0)
    assert robot.latest().pose.pose.position.y > pose.position.y  # it went on from where it was
    assert robot.reset().ans == ResetOdometry.Response.SUCCESS
    last = robot.walk(later + 0.01, 0.1)
    assert wait_until(lambda: published_after(robot, last - 0.02), 10.0)
    assert robot.latest().pose.pose.position.x == pytest.approx(0.1 * robot.latest().twist.twist.linear.x, abs=2e-3)


def test_the_imu_sets_the_initial_heading_with_its_sign(harness):
    robot = harness(imu_mode="initial_heading")
    assert wait_until(lambda: robot.imu.get_subscription_count() > 0, 10.0)
    imu = Imu()
    imu.orientation.w, imu.orientation.x, imu.orientation.y, imu.orientation.z = quaternion_from_yaw(-math.pi / 2)
    robot.imu.publish(imu)
    assert wait_until(lambda: robot.imu.get_subscription_count() == 0, 10.0)  # taken once, then let go
    end = robot.walk(0.0, 1.0)
    assert wait_until(lambda: published_after(robot, end - 0.02), 10.0)
    pose = robot.latest().pose.pose
    assert pose.position.y < -0.1 and abs(pose.position.x) < 1e-3  # walking towards -y: facing -90 deg


def test_turning_states_give_the_yaw_rate_in_angular_z_with_its_sense(harness):
    robot = harness()
    stance = [0.0 if leg in TRIPOD_1 else math.pi for leg in range(1, 7)]
    left_turn = [-1.0 if leg % 2 else 1.0 for leg in range(1, 7)]  # left (odd) legs back, right legs forward
    for step in range(51):
        robot.publish(step / RATE_HZ, stance, left_turn)
    assert wait_until(lambda: published_after(robot, 0.48), 10.0)
    twist = robot.latest().twist.twist
    assert twist.angular.z > 0.3 and twist.angular.x == 0.0 and twist.angular.y == 0.0
    q = robot.latest().pose.pose.orientation
    assert yaw_from_quaternion(q.w, q.x, q.y, q.z) > 0.1  # counter-clockwise seen from above


def test_a_burst_of_states_is_integrated_whole(harness):
    """A node held up for a moment must not lose states: each lost one is distance lost."""
    robot = harness()
    stance = [0.0 if leg in TRIPOD_1 else math.pi for leg in range(1, 7)]
    robot.spinner.stop()  # the node held up: the states wait in its queue
    for step in range(151):
        robot.publish(step / RATE_HZ, stance, [1.0] * 6, pause_s=0.0)
    time.sleep(0.5)  # all delivered to the node's reader before it spins again
    robot.spinner = SpinThread([robot.odometry_node, robot.peer], name="odom_test")
    odometry = robot.odometry_node.odometries["arc"]
    assert wait_until(lambda: odometry.accepted == 151, 10.0), f"{odometry.accepted} of 151 states integrated"
    assert odometry.dropped == {}  # no gap bridged either
