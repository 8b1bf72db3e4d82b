"""slam node: the map of what the laser sees, and the robot on it (docs/mapping.md "SLAM").

| topic / service      | type                   | what                                                     |
|----------------------|------------------------|----------------------------------------------------------|
| scan (in)            | sensor_msgs/LaserScan  | the laser (the simulation's, or urg_node2 on the robot)  |
| legs_odom (in)       | nav_msgs/Odometry      | the leg odometry: each scan takes its pose at the scan's time |
| map (out, latched)   | nav_msgs/OccupancyGrid | every `map_period_s` of wall time, built in a thread of its own |
| /tf (out)            | tf2_msgs/TFMessage     | map -> odom, at each scan worked on                       |
| ~/diagnostics        | (on /diagnostics)      | scans, keyframes, loop closures, the scans waiting         |

The SLAM itself is slam.py's. A scan waits until the odometry has passed its time (the two poses
around it interpolated), so that every scan is worked on with its own pose, in order, whatever
the speed the stack runs at: the same run gives the same map. The odometry is kept as far back
as the oldest waiting scan, however far behind the SLAM is; a scan older than any odometry (one
that came before the odometry began) is dropped and counted.
"""

from __future__ import annotations

import bisect
import math
import threading
from collections import deque
from typing import Any, Optional

import gtsam
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage

from clhero_core.angles import quaternion_from_yaw, yaw_from_quaternion
from clhero_core.robot_geometry import LASER_MOUNT_POSITION_M
from clhero_core.ros.messages import set_stamp_ns, stamp_ns
from clhero_core.ros.parameters import parameter_declarer
from clhero_core.ros.qos import LATCHED_QOS, MEASUREMENT_QOS
from clhero_core.ros.spinning import process_failure, run_node_main, steady_clock
from clhero_core.ros.topics import DIAGNOSTICS
from clhero_core.threads import start_guarded

from .occupancy_grid import OccupancyMap
from .scan_registration import RegistrationSettings
from .slam import ScanMatchingSlam, SlamSettings

MAP_TOPIC = "map"


def occupancy_message(occupancy: OccupancyMap, frame_id: str, stamp_nanoseconds: int) -> OccupancyGrid:
    message = OccupancyGrid()
    set_stamp_ns(message.header.stamp, stamp_nanoseconds)
    message.header.frame_id = frame_id
    info = message.info
    info.resolution = float(occupancy.resolution_m)
    info.height, info.width = (int(size) for size in occupancy.cells.shape)
    info.origin.position.x, info.origin.position.y = occupancy.origin_xy_m
    info.origin.orientation.w = 1.0
    message.data = occupancy.cells.ravel().tolist()
    return message


def occupancy_of(message: OccupancyGrid) -> OccupancyMap:
    """The grid of an OccupancyGrid message (axis-aligned origin)."""
    cells = np.asarray(message.data, dtype=np.int8).reshape(message.info.height, message.info.width)
    origin = message.info.origin.position
    return OccupancyMap(float(message.info.resolution), (float(origin.x), float(origin.y)), cells)


class OdometryHistory:
    """The odometry's poses since the oldest scan still to be worked on, for the pose at a
    scan's time. Kept for every waiting scan however far the SLAM is behind (a SLAM that falls
    behind must not lose its scans' poses); with no scan waiting, keep_s of them."""

    def __init__(self, keep_s: float) -> None:
        self._keep_ns = int(keep_s * 1e9)
        self._stamps: deque[int] = deque()
        self._poses: deque[gtsam.Pose2] = deque()

    def add(self, stamp_nanoseconds: int, pose: gtsam.Pose2) -> None:
        if self._stamps and stamp_nanoseconds <= self._stamps[-1]:
            return  # not newer: a repeat
        self._stamps.append(stamp_nanoseconds)
        self._poses.append(pose)

    def forget_before(self, oldest_needed_ns: Optional[int]) -> None:
        """Drop the poses no scan needs: before the one just ahead of oldest_needed_ns (the oldest
        waiting scan's stamp), or, with none waiting, older than keep_s before the newest."""
        if not self._stamps:
            return
        limit = self._stamps[-1] - self._keep_ns if oldest_needed_ns is None else oldest_needed_ns
        while len(self._stamps) > 1 and self._stamps[1] <= limit:
            self._stamps.popleft()
            self._poses.popleft()

    @property
    def newest_ns(self) -> Optional[int]:
        return self._stamps[-1] if self._stamps else None

    def at(self, stamp_nanoseconds: int) -> Optional[gtsam.Pose2]:
        """The pose at a time within the history, interpolated on the plane; None outside it."""
        if not self._stamps or not self._stamps[0] <= stamp_nanoseconds <= self._stamps[-1]:
            return None
        after = bisect.bisect_left(self._stamps, stamp_nanoseconds)
        if self._stamps[after] == stamp_nanoseconds:
            return self._poses[after]
        before_stamp, after_stamp = self._stamps[after - 1], self._stamps[after]
        share = (stamp_nanoseconds - before_stamp) / (after_stamp - before_stamp)
        step = self._poses[after - 1].between(self._poses[after])
        return self._poses[after - 1].compose(gtsam.Pose2(share * step.x(), share * step.y(), share * step.theta()))


class SlamNode(Node):
    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("slam", **node_kwargs)
        declare = parameter_declarer(self)
        defaults, registration = SlamSettings(), RegistrationSettings()
        settings = SlamSettings(
            registration=RegistrationSettings(
                min_range_m=declare("min_range_m", registration.min_range_m, "Readings nearer are dropped (the "
                                    "legs swing through the scan plane beside the chassis) [m]", 0.0, 10.0),
                max_range_m=declare("max_range_m", registration.max_range_m, "Readings beyond are dropped (the "
                                    "thesis' maxUrange, 10.2) [m]", 0.1, 100.0)),
            keyframe_distance_m=declare("keyframe_distance_m", defaults.keyframe_distance_m,
                                        "A scan becomes a keyframe after this much travel [m]", 0.01, 10.0),
            keyframe_angle_rad=declare("keyframe_angle_rad", defaults.keyframe_angle_rad,
                                       "Or this much turn [rad]", 0.01, 3.0),
            loop_search_radius_m=declare("loop_search_radius_m", defaults.loop_search_radius_m,
                                         "Old keyframes this near are tried for a loop closure [m]", 0.0, 50.0),
            map_resolution_m=declare("map_resolution_m", defaults.map_resolution_m, "Map cell size [m]", 0.01, 1.0))
        sensor = gtsam.Pose2(declare("laser_x_m", LASER_MOUNT_POSITION_M[0], "The laser in base_link: x [m]",
                                     -5.0, 5.0),
                             declare("laser_y_m", LASER_MOUNT_POSITION_M[1], "y [m]", -5.0, 5.0),
                             declare("laser_yaw_rad", 0.0, "yaw [rad]", -math.pi, math.pi))
        self._map_frame = declare("map_frame", "map", "The map's frame")
        self._odom_frame = declare("odom_frame", "odom", "The odometry's frame (its poses' parent)")
        map_period = declare("map_period_s", 5.0, "How often the map is published [s of wall time: a script "
                             "holding a lockstep tick still gets the map of every scan so far]", 0.1, 600.0)
        self._history = OdometryHistory(declare("odometry_buffer_s", 10.0, "Odometry kept with no scan waiting "
                                                "[s of its stamps] (with scans waiting: back to the oldest)", 0.5, 600.0))
        self.slam = ScanMatchingSlam(settings, sensor)
        self._lock = threading.Lock()  # the SLAM's state, between this executor and the map thread
        self._waiting: deque[LaserScan] = deque()
        self._dropped = 0
        self._latest_stamp_ns = 0
        self._map_requested = threading.Event()
        self._map_pub = self.create_publisher(OccupancyGrid, MAP_TOPIC, LATCHED_QOS)
        self._tf_pub = self.create_publisher(TFMessage, "/tf", 10)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        self.create_subscription(Odometry, declare("odom_topic", "legs_odom", "The odometry"), self._on_odometry,
                                 MEASUREMENT_QOS)
        self.create_subscription(LaserScan, declare("scan_topic", "scan", "The laser's scans"), self._on_scan,
                                 MEASUREMENT_QOS)
        self.create_timer(map_period, self._map_requested.set, clock=steady_clock())
        self.create_timer(1.0, self._publish_diagnostics, clock=steady_clock())
        self._running = True
        self._map_thread = start_guarded(self._build_maps, "slam_map", process_failure(self))

    # ----------------------------------------------------------------- input
    def _on_odometry(self, message: Odometry) -> None:
        pose = message.pose.pose
        orientation = pose.orientation
        self._history.add(stamp_ns(message.header.stamp), gtsam.Pose2(
            pose.position.x, pose.position.y,
            yaw_from_quaternion(orientation.w, orientation.x, orientation.y, orientation.z)))
        self._work()

    def _on_scan(self, message: LaserScan) -> None:
        self._waiting.append(message)
        self._work()

    def _work(self) -> None:
        """The scans the odometry has passed, in order."""
        newest = self._history.newest_ns
        while self._waiting and newest is not None and stamp_ns(self._waiting[0].header.stamp) <= newest:
            scan = self._waiting.popleft()
            stamp = stamp_ns(scan.header.stamp)
            odometry = self._history.at(stamp)
            if odometry is None:
                self._dropped += 1
                continue
            with self._lock:
                self.slam.add_scan(stamp * 1e-9, odometry, scan.angle_min, scan.angle_increment,
                                   np.asarray(scan.ranges, dtype=np.float64))
                correction = self.slam.map_from_odom
            self._latest_stamp_ns = stamp
            self._publish_correction(correction, stamp)
        self._history.forget_before(stamp_ns(self._waiting[0].header.stamp) if self._waiting else None)

    def _publish_correction(self, correction: gtsam.Pose2, stamp_nanoseconds: int) -> None:
        transform = TransformStamped()
        set_stamp_ns(transform.header.stamp, stamp_nanoseconds)
        transform.header.frame_id, transform.child_frame_id = self._map_frame, self._odom_frame
        transform.transform.translation.x, transform.transform.translation.y = correction.x(), correction.y()
        rotation = transform.transform.rotation
        rotation.w, rotation.x, rotation.y, rotation.z = quaternion_from_yaw(correction.theta())
        self._tf_pub.publish(TFMessage(transforms=[transform]))

    # ----------------------------------------------------------------- output
    def _build_maps(self) -> None:
        """The map thread: a map whenever one is due and there are keyframes (building one takes
        about 10 ms a keyframe: never on the executor, which takes the scans meanwhile)."""
        while self._running:
            if not self._map_requested.wait(0.2):
                continue
            self._map_requested.clear()
            with self._lock:
                if not self.slam.keyframes:
                    continue
                scans = self.slam.map_inputs()
                stamp = self._latest_stamp_ns
            occupancy = self.slam.occupancy_of(scans)
            if self._running:
                self._map_pub.publish(occupancy_message(occupancy, self._map_frame, stamp))

    def _publish_diagnostics(self) -> None:
        counts = self.slam.counts
        status = DiagnosticStatus(name="slam", hardware_id="laser", level=DiagnosticStatus.OK,
                                  message=f"{counts.keyframes} keyframes, {counts.loop_closures} loop closures")
        if self._dropped:
            status.level = DiagnosticStatus.WARN
            status.message += f", {self._dropped} scans dropped (older than the odometry kept)"
        status.values = [KeyValue(key=key, value=str(value)) for key, value in (
            ("scans", counts.scans), ("keyframes", counts.keyframes), ("loop_closures", counts.loop_closures),
            ("registrations_rejected", counts.registrations_rejected), ("scans_waiting", len(self._waiting)),
            ("scans_dropped", self._dropped))]
        message = DiagnosticArray(status=[status])
        message.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(message)

    def destroy_node(self) -> None:
        self._running = False
        self._map_requested.set()
        self._map_thread.join(timeout=5.0)
        super().destroy_node()


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(SlamNode, args)
