"""bench_control: the test bench's PID (thesis 11.3, Fig. 11.14) as a node.

| topic / service                   | type                       | what                                        |
| /vrpn_mocap/<robot>/pose (in)     | geometry_msgs/PoseStamped  | the robot's trackable                       |
| /vrpn_mocap/<bench>/pose (in)     | geometry_msgs/PoseStamped  | the bench's trackable (its centre)          |
| belt/set_point (out)              | clhero_msgs/BeltSpeed      | the belt's speed, stamped with its capture  |
| /diagnostics (out)                | DiagnosticArray            | running / waiting / the fault and why       |
| ~/reset (service)                 | std_srvs/Trigger           | clear a held fault (refused while its cause |
|                                   |                            | is still there)                             |

Topic names follow the vrpn_mocap driver's (/vrpn_mocap/<tracker>/pose), so the bench runs
unchanged on the lab's motion capture and on the simulation's. Each capture frame (the robot's
pose with the bench's of the same frame: centring.CapturePairing) gives one set-point, stamped
with the frame's time; a check at check_rate_hz stops the belt when a trackable falls silent.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from std_srvs.srv import Trigger

from clhero_core.ros.messages import stamp_seconds, time_message
from clhero_core.ros.parameters import LiveParameter, parameter_declarer
from clhero_core.ros.spinning import run_node_main
from clhero_core.ros.topics import BELT_SET_POINT, DIAGNOSTICS, mocap_pose_topic
from clhero_msgs.msg import BeltSpeed

from .belt import MAX_BELT_ACCELERATION, MAX_BELT_SPEED
from .bench_core import BeltOrder, BenchControl, BenchSettings, BenchState
from .centring import CapturePairing, TrackedPose, Zone
from .pid import OutputLimits, PidGains


def tracked_pose(message: PoseStamped) -> TrackedPose:
    position, orientation = message.pose.position, message.pose.orientation
    return TrackedPose((position.x, position.y, position.z), (orientation.x, orientation.y, orientation.z,
                                                              orientation.w), stamp_seconds(message.header.stamp))


class BenchControlNode(Node):
    def __init__(self, **node_arguments: Any) -> None:
        super().__init__("bench_control", **node_arguments)
        declare = parameter_declarer(self)

        def live(change: Callable[[BenchSettings, Any], BenchSettings]) -> LiveParameter:
            def apply(value: Any) -> None:
                self.control.apply(change(self.control.settings, value))

            return LiveParameter(apply)

        robot_tracker = declare("robot_tracker", "clhero", "The robot's trackable (vrpn_mocap tracker name)")
        bench_tracker = declare("bench_tracker", "test_bench", "The bench's trackable: its centre")
        gains = PidGains(
            declare("proportional_gain", 1.0, "Belt speed per metre the robot is ahead [1/s]", 0.0, 100.0,
                    live=live(lambda s, v: replace(s, gains=replace(s.gains, proportional=v)))),
            declare("integral_gain", 0.3, "... per metre-second [1/s^2]", 0.0, 100.0,
                    live=live(lambda s, v: replace(s, gains=replace(s.gains, integral=v)))),
            declare("derivative_gain", 0.0, "... per metre per second of the robot's approach [1]", 0.0, 100.0,
                    live=live(lambda s, v: replace(s, gains=replace(s.gains, derivative=v)))))
        max_speed = declare("max_belt_speed", MAX_BELT_SPEED, "The belt's top speed [m/s] (thesis eq. 11.13)",
                            0.01, MAX_BELT_SPEED,
                            live=live(lambda s, v: replace(s, limits=OutputLimits(0.0, v))))
        acceleration = declare("max_belt_acceleration", MAX_BELT_ACCELERATION, "The set-point's largest change "
                               "[m/s^2], also when stopping (thesis 11.1.3)", 0.01, MAX_BELT_ACCELERATION,
                               live=live(lambda s, v: replace(s, acceleration=v)))
        pose_timeout_s = declare("pose_timeout_s", 0.25, "A trackable silent this long stops the belt [s]",
                                 0.01, 10.0, live=live(lambda s, v: replace(s, pose_timeout_s=v)))
        safe_zone = Zone(
            declare("safe_half_length_m", 0.6, "The safe zone's half length along the belt [m]", 0.05, 5.0,
                    live=live(lambda s, v: replace(s, safe_zone=replace(s.safe_zone, half_length=v)))),
            declare("safe_half_width_m", 0.3, "The safe zone's half width across the belt [m]", 0.01, 5.0,
                    live=live(lambda s, v: replace(s, safe_zone=replace(s.safe_zone, half_width=v)))))
        capture_volume = Zone(
            declare("capture_half_length_m", 3.0, "The capture volume's half extent along the capture frame's x "
                    "[m]", 0.1, 50.0,
                    live=live(lambda s, v: replace(s, capture_volume=replace(s.capture_volume, half_length=v)))),
            declare("capture_half_width_m", 2.0, "... along its y [m]", 0.1, 50.0,
                    live=live(lambda s, v: replace(s, capture_volume=replace(s.capture_volume, half_width=v)))))
        target_x = declare("target_x_m", 0.0, "Where along the bench the robot is kept [m] (0: the centre)", -2.0,
                           2.0, live=live(lambda s, v: replace(s, target_x=v)))
        tolerance_s = declare("pairing_tolerance_s", 0.002, "Two trackables' poses this close in time belong to one "
                              "capture frame [s]", 0.0, 0.1)
        check_rate_hz = declare("check_rate_hz", 20.0, "How often the trackables' freshness is checked [Hz]",
                                1.0, 1000.0)
        self.control = BenchControl(BenchSettings(gains, OutputLimits(0.0, max_speed), acceleration, pose_timeout_s,
                                                  safe_zone, capture_volume, target_x))
        self.pairing = CapturePairing(tolerance_s)
        self.last_order: BeltOrder | None = None
        self._said = ""
        self._set_point = self.create_publisher(BeltSpeed, BELT_SET_POINT, 10)
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_subscription(PoseStamped, mocap_pose_topic(robot_tracker), self._on_robot, 100)
        self.create_subscription(PoseStamped, mocap_pose_topic(bench_tracker), self._on_bench, 100)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_timer(1.0 / check_rate_hz, self._check)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(f"bench control: {mocap_pose_topic(robot_tracker)} kept at {target_x:+.2f} m of "
                               f"{mocap_pose_topic(bench_tracker)} by {BELT_SET_POINT}")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _received(self, message: PoseStamped, name: str) -> TrackedPose | None:
        try:
            pose = tracked_pose(message)
        except ValueError as error:
            self.get_logger().warning(f"the {name} trackable's pose is refused: {error}", throttle_duration_sec=1.0)
            return None
        self.control.heard(name, self._now())
        return pose

    def _on_robot(self, message: PoseStamped) -> None:
        pose = self._received(message, "robot")
        if pose is not None:
            self._act(self.pairing.robot(pose))

    def _on_bench(self, message: PoseStamped) -> None:
        pose = self._received(message, "bench")
        if pose is not None:
            self._act(self.pairing.bench(pose))

    def _act(self, pairs: list[tuple[TrackedPose, TrackedPose]]) -> None:
        for robot, bench in pairs:
            self._send(self.control.frame(robot, bench), robot.stamp)

    def _check(self) -> None:
        """Between frames: a silent trackable stops the belt (a frame never comes to say so)."""
        now = self._now()
        if self.control.silent(now):
            self._send(self.control.step(now), now)

    def _send(self, order: BeltOrder, stamp: float) -> None:
        self.last_order = order
        message = BeltSpeed(speed=order.speed)
        message.header.stamp = time_message(stamp)
        message.header.frame_id = "bench"
        self._set_point.publish(message)
        if order.reason != self._said:
            if order.reason:
                self.get_logger().error(f"the belt stops: {order.reason}")
            else:
                self.get_logger().info("the belt runs again")
            self._said = order.reason
            self._publish_diagnostics()

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        why = self.control.reset(self._now())
        response.success, response.message = not why, why or "fault cleared: the belt follows the robot again"
        return response

    def _publish_diagnostics(self) -> None:
        order = self.last_order
        state = order.state if order is not None else BenchState.WAITING
        level = {BenchState.RUNNING: DiagnosticStatus.OK, BenchState.WAITING: DiagnosticStatus.WARN,
                 BenchState.FAULT: DiagnosticStatus.ERROR}[state]
        values = [KeyValue(key="state", value=state.value)]
        if order is not None:
            values.append(KeyValue(key="belt_speed", value=f"{order.speed:.3f}"))
            if order.error is not None:
                values.append(KeyValue(key="error_m", value=f"{order.error:+.4f}"))
        message = order.reason if order is not None and order.reason else state.value
        array = DiagnosticArray(status=[DiagnosticStatus(level=level, name="bench_control", message=message,
                                                         values=values)])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array)


def main(args=None) -> None:
    run_node_main(BenchControlNode, args)
