"""slam node: the map of what the laser sees, and the robot on it (docs/mapping.md "SLAM").

| topic / service      | type                   | what                                                     |
|----------------------|------------------------|----------------------------------------------------------|
| scan (in)            | sensor_msgs/LaserScan  | the laser (the simulation's, or urg_node2 on the robot)  |
| legs_odom (in)       | nav_msgs/Odometry      | the leg odometry: each scan takes its pose at the scan's time |
| map (out, latched)   | nav_msgs/OccupancyGrid | every `map_period_s` of wall time, built in a thread of its own |
| /tf (out)            | tf2_msgs/TFMessage     | map -> odom, at each scan worked on                       |
| ~/diagnostics        | (on /diagnostics)      | scans, keyframes, loop closures, scans waiting, repeated   |
| lockstep_ack (out)   | clhero_msgs/LockstepAck | with `lockstep`: the scans worked on                      |

The SLAM itself is slam.py's; scan_feed.py hands it the scans in order, each with the odometry's
pose at its time, so the same run gives the same map whatever the speed the stack runs at.

With `lockstep` (a lockstep simulation, docs/simulation.md) it is a participant a lease ahead, as
the leg odometry is: the barrier waits for it from the first tick (clhero_bringup --slam names
it), it joins at its start, and the simulation never runs more than `lockstep_lease_s` beyond the
newest scan worked on, so the SLAM keeps up at any speed and load. Its subscriptions then take
the scans' and the odometry's history as well: whatever went out before they matched comes too,
so the SLAM maps every scan from the first on every run.
"""

from __future__ import annotations

import math
import threading
from typing import Any, Optional

import gtsam
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from builtin_interfaces.msg import Time as TimeMessage
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage

from clhero_core.angles import quaternion_from_yaw, yaw_from_quaternion
from clhero_core.robot_geometry import LASER_MOUNT_POSITION_M
from clhero_core.ros.messages import set_stamp_ns, stamp_ns, transform_stamped
from clhero_core.ros.parameters import parameter_declarer
from clhero_core.ros.lease_participant import LeaseParticipant
from clhero_core.ros.qos import LATCHED_QOS, MEASUREMENT_HISTORY_QOS, MEASUREMENT_QOS
from clhero_core.ros.spinning import process_failure, run_node_main, steady_clock
from clhero_core.ros.topics import DIAGNOSTICS, LEGS_ODOM, SCAN
from clhero_core.threads import start_guarded

from .occupancy_grid import OccupancyMap
from .scan_feed import Scan, ScanFeed
from .slam import ScanMatchingSlam, SlamSettings, settings_from_parameters

MAP_TOPIC = "map"
#: The lease's bounds [s of sim time]: over two scan periods (a scan waits for the odometry to pass
#: it), and well under what the scan subscription's queue holds.
LEASE_MIN_S, LEASE_MAX_S = 0.25, 20.0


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


def pose_of_odometry(message: Odometry) -> gtsam.Pose2:
    """An Odometry message's pose on the plane."""
    pose = message.pose.pose
    orientation = pose.orientation
    return gtsam.Pose2(pose.position.x, pose.position.y,
                       yaw_from_quaternion(orientation.w, orientation.x, orientation.y, orientation.z))


def scan_of(message: LaserScan) -> Scan:
    return Scan(stamp_ns(message.header.stamp), message.angle_min, message.angle_increment, message.ranges)


class SlamNode(Node):
    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("slam", **node_kwargs)
        declare = parameter_declarer(self)
        defaults = SlamSettings()
        parameters = {
            "min_range_m": declare("min_range_m", defaults.registration.min_range_m, "Readings nearer are dropped "
                                   "(the legs swing through the scan plane beside the chassis) [m]", 0.0, 10.0),
            "max_range_m": declare("max_range_m", defaults.registration.max_range_m, "Readings beyond are dropped "
                                   "(the thesis' maxUrange, 10.2) [m]", 0.1, 100.0),
            "keyframe_distance_m": declare("keyframe_distance_m", defaults.keyframe_distance_m,
                                           "A scan becomes a keyframe after this much travel [m]", 0.01, 10.0),
            "keyframe_angle_rad": declare("keyframe_angle_rad", defaults.keyframe_angle_rad, "Or this much turn [rad]",
                                          0.01, 3.0),
            "loop_search_radius_m": declare("loop_search_radius_m", defaults.loop_search_radius_m,
                                            "Old keyframes this near are tried for a loop closure [m]", 0.0, 50.0),
            "map_resolution_m": declare("map_resolution_m", defaults.map_resolution_m, "Map cell size [m]", 0.01, 1.0),
            "laser_x_m": declare("laser_x_m", LASER_MOUNT_POSITION_M[0], "The laser in base_link: x [m]", -5.0, 5.0),
            "laser_y_m": declare("laser_y_m", LASER_MOUNT_POSITION_M[1], "y [m]", -5.0, 5.0),
            "laser_yaw_rad": declare("laser_yaw_rad", 0.0, "yaw [rad]", -math.pi, math.pi)}
        settings, sensor = settings_from_parameters(parameters)
        self._map_frame = declare("map_frame", "map", "The map's frame")
        self._odom_frame = declare("odom_frame", "odom", "The odometry's frame (its poses' parent)")
        map_period = declare("map_period_s", 5.0, "How often the map is published [s of wall time: a script "
                             "holding a lockstep tick still gets the map of every scan so far]", 0.1, 600.0)
        odometry_keep_s = declare("odometry_buffer_s", 10.0, "Odometry kept with no scan waiting [s of its stamps] "
                                  "(with scans waiting: back to the oldest)", 0.5, 600.0)
        lockstep = declare("lockstep", False, "Lockstep simulation: a participant a lease ahead, so that every "
                           "scan is mapped and the map is the same at any speed and load (docs/mapping.md)")
        lease_s = declare("lockstep_lease_s", 1.0, "How far the simulation may run ahead of the newest scan worked "
                          "on in lockstep [s of sim time]", LEASE_MIN_S, LEASE_MAX_S)
        self.slam = ScanMatchingSlam(settings, sensor)
        self._feed = ScanFeed(self.slam, odometry_keep_s)
        self._lock = threading.Lock()  # the SLAM's state, between this executor and the map thread
        self._map_requested = threading.Event()
        self._map_pub = self.create_publisher(OccupancyGrid, MAP_TOPIC, LATCHED_QOS)
        self._tf_pub = self.create_publisher(TFMessage, "/tf", 10)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        # In lockstep the inputs' history too: what went out before these subscriptions matched
        # (the simulation's and the odometry's publishers keep it). Volatile otherwise, which a
        # driver's volatile publisher (urg_node2) also matches.
        inputs_qos = MEASUREMENT_HISTORY_QOS if lockstep else MEASUREMENT_QOS
        self.create_subscription(Odometry, declare("odom_topic", LEGS_ODOM, "The odometry"), self._on_odometry,
                                 inputs_qos)
        self.create_subscription(LaserScan, declare("scan_topic", SCAN, "The laser's scans"), self._on_scan,
                                 inputs_qos)
        self._lease = LeaseParticipant(self, lease_s) if lockstep else None
        if self._lease is not None:  # waited for from the first tick (clhero_bringup --slam): join at once
            self._lease.join()
        self.create_timer(map_period, self._map_requested.set, clock=steady_clock())
        self.create_timer(1.0, self._publish_diagnostics, clock=steady_clock())
        self._running = True
        self._map_thread = start_guarded(self._build_maps, "slam_map", process_failure(self))

    # ----------------------------------------------------------------- input
    def _on_odometry(self, message: Odometry) -> None:
        self._feed.odometry(stamp_ns(message.header.stamp), pose_of_odometry(message))
        self._work()

    def _on_scan(self, message: LaserScan) -> None:
        self._feed.scan(scan_of(message))
        self._work()

    def _work(self) -> None:
        """The scans the odometry has passed, in order (scan_feed.ScanFeed)."""
        for worked in self._feed.work(self._lock):
            if worked.mapped:
                self._publish_correction(worked.map_from_odom, worked.stamp_ns)
            if self._lease is not None:  # the scans up to this one are worked on
                self._lease.done(worked.stamp_ns)

    def _publish_correction(self, correction: gtsam.Pose2, stamp_nanoseconds: int) -> None:
        stamp = TimeMessage()
        set_stamp_ns(stamp, stamp_nanoseconds)
        self._tf_pub.publish(TFMessage(transforms=[transform_stamped(
            self._map_frame, self._odom_frame, (correction.x(), correction.y(), 0.0),
            quaternion_from_yaw(correction.theta()), stamp)]))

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
                stamp = self._feed.latest_stamp_ns
            occupancy = self.slam.occupancy_of(scans)
            if self._running:
                self._map_pub.publish(occupancy_message(occupancy, self._map_frame, stamp))

    def _publish_diagnostics(self) -> None:
        counts = self.slam.counts
        status = DiagnosticStatus(name="slam", hardware_id="laser", level=DiagnosticStatus.OK,
                                  message=f"{counts.keyframes} keyframes, {counts.loop_closures} loop closures")
        dropped = self._feed.dropped
        if dropped:
            status.level = DiagnosticStatus.WARN
            status.message += f", {dropped} scans dropped (older than the odometry kept)"
        status.values = [KeyValue(key=key, value=str(value)) for key, value in (
            ("scans", counts.scans), ("keyframes", counts.keyframes), ("loop_closures", counts.loop_closures),
            ("registrations_rejected", counts.registrations_rejected), ("scans_waiting", self._feed.waiting),
            ("scans_dropped", dropped), ("scans_repeated", self._feed.repeats))]
        message = DiagnosticArray(status=[status])
        message.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(message)

    def destroy_node(self) -> None:
        if self._lease is not None:
            self._lease.leave()
        self._running = False
        self._map_requested.set()
        self._map_thread.join(timeout=5.0)
        super().destroy_node()


def main(args: Optional[list[str]] = None) -> None:
    run_node_main(SlamNode, args)
