"""legs_odometry: the CLHeRo's pose from its leg states (thesis ch. 8), as nav_msgs/Odometry.

| topic / service           | type                            | what                                     |
|---------------------------|---------------------------------|------------------------------------------|
| legs_state (in)           | clhero_msgs/LegState            | every state is integrated (stamps used)  |
| imu (in, optional)        | sensor_msgs/Imu                 | imu_mode initial_heading or gyro         |
| legs_odom (out)           | nav_msgs/Odometry               | `method`; frame odom, child base_link    |
| legs_odom/<method> (out)  | nav_msgs/Odometry               | each of `compare_methods`, same states   |
| /tf (out)                 | tf2_msgs/TFMessage              | odom -> base_link (`publish_tf`)         |
| /diagnostics (out)        | diagnostic_msgs/DiagnosticArray | states used, dropped (by reason)         |
| ~/reset (service)         | clhero_msgs/ResetOdometry       | pose to zero or to a given pose          |
| ~/resets (out, latched)   | geometry_msgs/PoseStamped       | each reset: its pose, after which state  |
| lockstep_ack (out)        | clhero_msgs/LockstepAck         | with `lockstep`: the states worked on    |

REP 105: the pose in the odom frame, the twist in the child (base) frame. Stamps are the leg
states' own, so the output is right under sim time too. The maths is plain Python
(leg_odometry: the two velocity methods; dead_reckoning: checks, fusion, integration; estimator:
the methods side by side as this node runs them, which replay.py runs again over a recording).

With `lockstep` (a lockstep simulation, docs/simulation.md) it is a participant of the barrier a
lease ahead (`lockstep_lease_s`), waited for from the first tick (the sim profile names it): the
simulation never runs further ahead of the estimate, so no leg state is ever lost to a full queue
and the estimate is the same at any speed and load. Its estimates are transient local: a
follower that subscribed late (the SLAM, a recorder) still gets them from the first.
"""

from __future__ import annotations

import math
from typing import Any, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from tf2_msgs.msg import TFMessage

from clhero_core.angles import quaternion_from_yaw, yaw_from_quaternion
from clhero_core.robot_geometry import LEG_SHAPES
from clhero_core.ros.lease_participant import LeaseParticipant
from clhero_core.ros.messages import stamp_ns, stamp_seconds, time_message, transform_stamped
from clhero_core.ros.parameters import parameter_declarer
from clhero_core.ros.qos import MEASUREMENT_HISTORY_QOS
from clhero_core.ros.spinning import run_node_main, steady_clock
from clhero_core.ros.topics import DIAGNOSTICS, LEGS_ODOM, LEGS_STATE
from clhero_msgs.msg import LegState
from clhero_msgs.srv import ResetOdometry

from .dead_reckoning import GAP_BRIDGED, OdometryEstimate, Pose2D
from .estimator import IMU_MODES, METHODS, OdometryEstimator, OdometryParameters


TF_TOPIC = "/tf"
#: Every reset, announced: the pose it set, stamped with the latest leg state integrated before it
#: (the replay of a recording applies it right after that state). Latched, so a late recorder has them.
RESETS_TOPIC = "~/resets"
RESETS_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Every leg state counts (a lost one is distance lost): a queue of 1 s of 200 Hz states, where the
#: control loops' STATE_QOS keeps 5 and a node held up for 25 ms would lose states.
LEG_STATE_QUEUE = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
#: In lockstep the simulation runs at most a lease ahead of the estimate: less than the queue holds.
MAX_LEASE_S = 0.5
#: Variance reported for what leg odometry does not estimate (z, roll, pitch): unknown.
UNKNOWN_VARIANCE = 1e6


def odometry_message(estimate: OdometryEstimate, odom_frame: str, base_frame: str) -> Odometry:
    """REP 105 Odometry: pose in odom_frame, twist in base_frame, diagonal covariances."""
    message = Odometry()
    message.header.stamp = time_message(estimate.stamp_s)
    message.header.frame_id = odom_frame
    message.child_frame_id = base_frame
    pose, velocity = estimate.pose, estimate.velocity
    message.pose.pose.position.x, message.pose.pose.position.y = pose.x, pose.y
    orientation = message.pose.pose.orientation
    orientation.w, orientation.x, orientation.y, orientation.z = quaternion_from_yaw(pose.yaw)
    message.twist.twist.linear.x, message.twist.twist.linear.y = velocity.vx, velocity.vy
    message.twist.twist.angular.z = velocity.wz
    message.pose.covariance = _diagonal(estimate.position_variance, estimate.position_variance, estimate.yaw_variance)
    message.twist.covariance = _diagonal(estimate.linear_velocity_variance, estimate.linear_velocity_variance,
                                         estimate.angular_velocity_variance)
    return message


def _diagonal(x: float, y: float, yaw: float) -> list[float]:
    covariance = [0.0] * 36
    for index, value in enumerate((x, y, UNKNOWN_VARIANCE, UNKNOWN_VARIANCE, UNKNOWN_VARIANCE, yaw)):
        covariance[7 * index] = value
    return covariance


def reset_message(pose: Pose2D, after_state_stamp_s: float, odom_frame: str) -> PoseStamped:
    """A reset's announcement on RESETS_TOPIC."""
    message = PoseStamped()
    message.header.stamp = time_message(after_state_stamp_s)
    message.header.frame_id = odom_frame
    message.pose.position.x, message.pose.position.y = pose.x, pose.y
    orientation = message.pose.orientation
    orientation.w, orientation.x, orientation.y, orientation.z = quaternion_from_yaw(pose.yaw)
    return message


def transform_message(message: Odometry) -> TransformStamped:
    """The odom -> base_link transform of an Odometry message (on the plane: no height)."""
    position, orientation = message.pose.pose.position, message.pose.pose.orientation
    return transform_stamped(message.header.frame_id, message.child_frame_id, (position.x, position.y, 0.0),
                             (orientation.w, orientation.x, orientation.y, orientation.z), message.header.stamp)


class LegsOdometryNode(Node):
    """The ROS shell around dead_reckoning.LegOdometry (one per method)."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("legs_odometry", **node_kwargs)
        declare = parameter_declarer(self)
        defaults = OdometryParameters()
        method = declare("method", defaults.method, f"Velocity method of legs_odom: {' | '.join(METHODS)}")
        compared = declare("compare_methods", defaults.compare_methods, "Methods also published on "
                                                                        "legs_odom/<method>, comma-separated")
        self.odom_frame = declare("odom_frame", "odom", "Frame of the pose")
        self.base_frame = declare("base_frame", "base_link", "Child frame (of the twist)")
        publish_tf = declare("publish_tf", True, "Publish odom -> base_link on /tf")
        parameters = OdometryParameters(
            method=method, compare_methods=compared,
            publish_rate_hz=declare("publish_rate_hz", defaults.publish_rate_hz,
                                    "Odometry messages per second of leg-state time", 1.0, 1000.0),
            leg_shape=declare("leg_shape", defaults.leg_shape, f"C-leg: {' | '.join(sorted(LEG_SHAPES))}"),
            max_take_off_angle=declare("max_take_off_angle", defaults.max_take_off_angle,
                                       "Last angle of possible contact [rad] (eq. 8.17)", 0.0, math.pi),
            min_landing_angle=declare("min_landing_angle", defaults.min_landing_angle,
                                      "First angle of possible contact [rad] (eq. 8.17)", math.pi, 2.0 * math.pi),
            thesis_effective_radius_factor=declare("thesis_effective_radius_factor",
                                                   defaults.thesis_effective_radius_factor,
                                                   "Thesis method: R_eff / R", 0.1, 2.0),
            leg_stiffness=declare("leg_stiffness", defaults.leg_stiffness, "Arc method: radial leg stiffness [N/m]",
                                  1.0, 1e7),
            supported_weight=declare("supported_weight", defaults.supported_weight,
                                     "Arc method: the robot's weight [N]", 0.1, 1e4),
            touch_down_time_constant=declare("touch_down_time_constant", defaults.touch_down_time_constant,
                                             "Arc method: landing legs take load this slowly [s]", 0.0, 1.0),
            sideways_row_weight=declare("sideways_row_weight", defaults.sideways_row_weight,
                                        "Arc method: no-skid rows against rolling rows", 0.0, 1.0),
            imu_mode=declare("imu_mode", defaults.imu_mode, f"IMU use: {' | '.join(IMU_MODES)}"),
            position_variance_per_m=declare("position_variance_per_m", defaults.position_variance_per_m,
                                            "[m^2 per m travelled]", 0.0, 1.0),
            yaw_variance_per_rad=declare("yaw_variance_per_rad", defaults.yaw_variance_per_rad,
                                         "[rad^2 per rad turned]", 0.0, 1.0),
            yaw_variance_per_m=declare("yaw_variance_per_m", defaults.yaw_variance_per_m, "[rad^2 per m travelled]",
                                       0.0, 1.0),
            residual_scale=declare("residual_scale", defaults.residual_scale,
                                   "Leg disagreement doubling the growth [m/s]", 1e-6, 10.0),
            linear_velocity_variance=declare("linear_velocity_variance", defaults.linear_velocity_variance,
                                             "[(m/s)^2]", 0.0, 10.0),
            angular_velocity_variance=declare("angular_velocity_variance", defaults.angular_velocity_variance,
                                              "[(rad/s)^2]", 1e-9, 10.0),
            max_time_step=declare("max_time_step", defaults.max_time_step,
                                  "Longer gaps are bridged, not integrated [s]", 1e-3, 10.0),
            gyro_variance=declare("gyro_variance", defaults.gyro_variance, "Gyro yaw-rate variance [(rad/s)^2]",
                                  1e-12, 10.0),
            imu_timeout=declare("imu_timeout", defaults.imu_timeout,
                                "Gyro samples older than this are not fused [s]", 1e-3, 10.0))
        imu_topic = declare("imu_topic", "imu", "sensor_msgs/Imu topic")
        lockstep = declare("lockstep", False, "Lockstep simulation: a participant a lease ahead, so that the "
                                              "simulation never outruns the estimate (docs/simulation.md)")
        lease_s = declare("lockstep_lease_s", 0.25, "How far the simulation may run ahead of the estimate in "
                                                    "lockstep [s of sim time]; below the input queue's 1 s",
                          0.01, MAX_LEASE_S)
        diagnostics_period = declare("diagnostics_period", 1.0, "/diagnostics period [s of wall time]", 0.1, 60.0)
        self.estimator = OdometryEstimator(parameters)
        self.odometries = self.estimator.odometries
        self.method, self.imu_mode = method, parameters.imu_mode
        names = parameters.method_names
        self._odometry_publishers = {name: self.create_publisher(Odometry, LEGS_ODOM if name == method else
                                                        f"{LEGS_ODOM}/{name}", MEASUREMENT_HISTORY_QOS) for name in names}
        self._tf_publisher = self.create_publisher(TFMessage, TF_TOPIC, 10) if publish_tf else None
        self._resets = self.create_publisher(PoseStamped, RESETS_TOPIC, RESETS_QOS)
        self.create_subscription(LegState, LEGS_STATE, self._on_leg_state, LEG_STATE_QUEUE)
        self._imu_subscription = self.create_subscription(Imu, imu_topic, self._on_imu, 50) \
            if self.imu_mode != "none" else None
        self.create_service(ResetOdometry, "~/reset", self._on_reset)
        self._lease = LeaseParticipant(self, lease_s) if lockstep else None
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_timer(diagnostics_period, self._publish_diagnostics, clock=steady_clock())
        self.get_logger().info(f"leg odometry: {method} on {LEGS_ODOM}" +
                               (f", compared with {', '.join(names[1:])}" if len(names) > 1 else "") +
                               f"; imu {self.imu_mode}")

    # ----------------------------------------------------------------- inputs
    def _on_leg_state(self, message: LegState) -> None:
        estimates = self.estimator.leg_state(stamp_seconds(message.header.stamp), message.pos, message.vel)
        self._announce_resets()
        for name, estimate in estimates.items():
            odometry = odometry_message(estimate, self.odom_frame, self.base_frame)
            self._odometry_publishers[name].publish(odometry)
            if name == self.method and self._tf_publisher is not None:
                self._tf_publisher.publish(TFMessage(transforms=[transform_message(odometry)]))
        if self._lease is not None:  # the leg states up to this one are in the estimate
            self._lease.done(stamp_ns(message.header.stamp))

    def destroy_node(self) -> None:
        if self._lease is not None:
            self._lease.leave()
        super().destroy_node()

    def _on_imu(self, message: Imu) -> None:
        stamp = stamp_seconds(message.header.stamp)
        if self.imu_mode == "gyro":
            self.estimator.gyro(stamp, message.angular_velocity.z)
            return
        q = message.orientation
        yaw = yaw_from_quaternion(q.w, q.x, q.y, q.z)
        if not math.isfinite(yaw) or (q.w, q.x, q.y, q.z) == (0.0, 0.0, 0.0, 0.0):
            return  # no orientation in this message (REP 145: covariance[0] = -1); wait for one
        self.estimator.set_heading(yaw)
        self.get_logger().info(f"initial heading from {message.header.frame_id or 'the IMU'}: "
                               f"{math.degrees(yaw):+.1f} deg")
        self.destroy_subscription(self._imu_subscription)
        self._imu_subscription = None

    def _on_reset(self, request: ResetOdometry.Request, response: ResetOdometry.Response) -> ResetOdometry.Response:
        values = (request.x, request.y, request.yaw)
        if not all(math.isfinite(value) for value in values):
            response.ans = ResetOdometry.Response.INVALID_POSE
            response.message = f"x, y and yaw must be finite numbers, got {values}: nothing changed"
            return response
        at_stamp_s = request.at_stamp_ns * 1e-9 if request.at_stamp_ns >= 0 else None
        self.estimator.reset(Pose2D(*values), at_stamp_s)
        self._announce_resets()
        response.ans = ResetOdometry.Response.SUCCESS
        response.message = (f"pose set to x {request.x:.3f} m, y {request.y:.3f} m, "
                            f"yaw {math.degrees(request.yaw):.1f} deg")
        return response

    def _announce_resets(self) -> None:
        while self.estimator.resets_done:
            pose, after_state_s = self.estimator.resets_done.pop(0)
            self._resets.publish(reset_message(pose, after_state_s, self.odom_frame))

    # ----------------------------------------------------------------- diagnostics
    def _publish_diagnostics(self) -> None:
        statuses = []
        for name, odometry in self.odometries.items():
            latest: Optional[OdometryEstimate] = odometry.latest
            values = {"states_used": odometry.accepted, **{f"dropped_{reason}": count
                                                           for reason, count in sorted(odometry.dropped.items())}}
            if latest is not None:
                values.update(distance_m=f"{latest.distance_m:.3f}", supported=latest.velocity.supported,
                              leg_disagreement_m_per_s=f"{latest.velocity.residual_m_per_s:.4f}")
            dropped = sum(count for reason, count in odometry.dropped.items() if reason != GAP_BRIDGED)
            level = DiagnosticStatus.WARN if dropped else DiagnosticStatus.OK
            statuses.append(DiagnosticStatus(
                level=level, name=f"clhero/legs_odometry/{name}", hardware_id="legs_state",
                message=f"{dropped} leg states dropped" if dropped else "ok",
                values=[KeyValue(key=key, value=str(value)) for key, value in values.items()]))
        array = DiagnosticArray(status=statuses)
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array)


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(LegsOdometryNode, args)
