"""SLAM on the laser and the leg odometry (thesis ch. 10: what gmapping did there): keyframes
registered against the local map, loop closures, a pose graph, an occupancy grid.

Each scan comes with the odometry's pose at its time. A scan becomes a keyframe once the
odometry has moved keyframe_distance_m or turned keyframe_angle_rad since the last one; it is
registered (scan_registration, small_gicp) against the points of the latest local_map_keyframes
keyframes, from the pose the odometry predicts, and joins the pose graph (GTSAM: Pose2 keyframes,
BetweenFactorPose2 for the odometry's step and for the registration's, each with its own noise).
A keyframe that comes back near an old one (loop_search_radius_m, at least loop_min_separation
keyframes apart) is registered against that one's neighbourhood too; a match that fits well
(loop_min_inlier_fraction) is a loop closure, with a Huber-robust noise, and the graph is
optimised again (Levenberg-Marquardt). `map_from_odom` is the correction a SLAM publishes on
/tf (map -> odom); `occupancy()` the map from every keyframe's scan at its optimised pose.

Everything is a function of the scans and odometry poses given, in their order: the same run
gives the same map, whatever the speed it was computed at.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import gtsam
import numpy as np

from .occupancy_grid import OccupancyMap, build_map
from .scan_registration import RegistrationSettings, register, scan_points, transform_points


@dataclass(frozen=True)
class SlamSettings:
    registration: RegistrationSettings = field(default_factory=RegistrationSettings)
    keyframe_distance_m: float = 0.2
    keyframe_angle_rad: float = 0.15
    local_map_keyframes: int = 8
    #: Then against every keyframe within this distance of the pose found (the map so far there) [m]; 0 = not.
    local_map_radius_m: float = 4.0
    #: A registration is trusted when this share of the scan's points matched.
    min_inlier_fraction: float = 0.5
    #: One standard deviation of the odometry's step between keyframes (x, y [m], yaw [rad]).
    odometry_sigmas: tuple[float, float, float] = (0.05, 0.05, 0.05)
    #: And of a registration's where its Hessian is unusable.
    registration_sigmas: tuple[float, float, float] = (0.02, 0.02, 0.01)
    #: A registration's information is its Hessian times this: consecutive scans' errors are
    #: not independent, so each is trusted less than its own fit says.
    registration_information_scale: float = 0.25
    loop_search_radius_m: float = 2.0
    loop_min_separation: int = 25
    loop_min_inlier_fraction: float = 0.7
    loop_sigmas: tuple[float, float, float] = (0.03, 0.03, 0.02)
    #: Huber's threshold on a loop closure's whitened error.
    loop_robust_threshold: float = 1.0
    map_resolution_m: float = 0.05


@dataclass
class Keyframe:
    index: int
    stamp_s: float
    odometry: gtsam.Pose2
    #: The usable readings in the robot's frame (N x 2) [m], and the scan as taken.
    points: np.ndarray
    angles: np.ndarray
    ranges: np.ndarray


@dataclass
class SlamCounts:
    scans: int = 0
    keyframes: int = 0
    registrations_rejected: int = 0
    loop_closures: int = 0
    loop_candidates: int = 0


class ScanMatchingSlam:
    """The SLAM's state: keyframes, the graph and its estimate."""

    def __init__(self, settings: SlamSettings = SlamSettings(), sensor_pose: gtsam.Pose2 = gtsam.Pose2()) -> None:
        self.settings = settings
        #: The laser's pose in the robot's frame (the robot description's base_link -> laser, in the plane).
        self.sensor_pose = sensor_pose
        self.keyframes: list[Keyframe] = []
        self.graph = gtsam.NonlinearFactorGraph()
        self.estimate = gtsam.Values()
        self.counts = SlamCounts()
        self._odometry_noise = gtsam.noiseModel.Diagonal.Sigmas(np.array(settings.odometry_sigmas))
        self._registration_noise = gtsam.noiseModel.Diagonal.Sigmas(np.array(settings.registration_sigmas))
        self._loop_noise = gtsam.noiseModel.Robust.Create(
            gtsam.noiseModel.mEstimator.Huber.Create(settings.loop_robust_threshold),
            gtsam.noiseModel.Diagonal.Sigmas(np.array(settings.loop_sigmas)))
        self._latest_odometry = gtsam.Pose2()

    # ----------------------------------------------------------------- input
    def add_scan(self, stamp_s: float, odometry: gtsam.Pose2, angle_min_rad: float, angle_increment_rad: float,
                 ranges: np.ndarray) -> bool:
        """One scan with the odometry's pose at its time; True when it became a keyframe."""
        self.counts.scans += 1
        self._latest_odometry = odometry
        if self.keyframes and not self._moved_enough(self.keyframes[-1].odometry, odometry):
            return False
        ranges = np.asarray(ranges, dtype=np.float64)
        angles = angle_min_rad + angle_increment_rad * np.arange(len(ranges))
        points = scan_points(ranges, angle_min_rad, angle_increment_rad, self.sensor_pose, self.settings.registration)
        keyframe = Keyframe(len(self.keyframes), stamp_s, odometry, points, angles, ranges)
        if not self.keyframes:
            self.graph.add(gtsam.PriorFactorPose2(0, odometry, gtsam.noiseModel.Diagonal.Sigmas(np.full(3, 1e-6))))
            self.estimate.insert(0, odometry)
        else:
            self._add_keyframe(keyframe)
        self.keyframes.append(keyframe)
        self.counts.keyframes = len(self.keyframes)
        return True

    def _moved_enough(self, last: gtsam.Pose2, now: gtsam.Pose2) -> bool:
        step = last.between(now)
        return (math.hypot(step.x(), step.y()) >= self.settings.keyframe_distance_m
                or abs(step.theta()) >= self.settings.keyframe_angle_rad)

    def _add_keyframe(self, keyframe: Keyframe) -> None:
        previous = self.keyframes[-1]
        step = previous.odometry.between(keyframe.odometry)
        predicted = self.pose(previous.index).compose(step)
        self.graph.add(gtsam.BetweenFactorPose2(previous.index, keyframe.index, step, self._odometry_noise))
        local = self.keyframes[-self.settings.local_map_keyframes:]
        target = np.vstack([transform_points(self.pose(frame.index), frame.points) for frame in local])
        matched = register(target, keyframe.points, predicted, self.settings.registration)
        if self.settings.local_map_radius_m > 0.0 and matched.converged:
            near = [frame for frame in self.keyframes
                    if math.hypot(self.pose(frame.index).x() - matched.pose.x(),
                                  self.pose(frame.index).y() - matched.pose.y()) <= self.settings.local_map_radius_m]
            target = np.vstack([transform_points(self.pose(frame.index), frame.points) for frame in near])
            matched = register(target, keyframe.points, matched.pose, self.settings.registration)
        if matched.converged and matched.inlier_fraction >= self.settings.min_inlier_fraction:
            self.graph.add(gtsam.BetweenFactorPose2(previous.index, keyframe.index,
                                                    self.pose(previous.index).between(matched.pose),
                                                    self._registration_noise_of(matched.information)))
            self.estimate.insert(keyframe.index, matched.pose)
        else:
            self.counts.registrations_rejected += 1
            self.estimate.insert(keyframe.index, predicted)
        self._close_loop(keyframe)
        self._optimise()

    def _registration_noise_of(self, information: np.ndarray) -> gtsam.noiseModel.Base:
        """A registration's noise from its Hessian (GICP's, in its own covariances' units),
        times registration_information_scale: a direction the geometry leaves nearly free (along a
        corridor) gets the little weight it has, and the odometry decides there."""
        symmetric = 0.5 * (information + information.T)
        if not np.all(np.isfinite(symmetric)) or np.linalg.eigvalsh(symmetric).min() <= 0.0:
            return self._registration_noise
        return gtsam.noiseModel.Gaussian.Information(symmetric * self.settings.registration_information_scale)

    def _close_loop(self, keyframe: Keyframe) -> bool:
        """Register a keyframe against the nearest old one within reach; True when it closed a loop."""
        settings = self.settings
        current = self.pose(keyframe.index)
        candidates = [(math.hypot(self.pose(frame.index).x() - current.x(), self.pose(frame.index).y() - current.y()),
                       frame.index) for frame in self.keyframes[:max(0, keyframe.index - settings.loop_min_separation)]]
        candidates = [item for item in candidates if item[0] <= settings.loop_search_radius_m]
        if not candidates:
            return False
        self.counts.loop_candidates += 1
        _, nearest = min(candidates)
        neighbourhood = self.keyframes[max(0, nearest - 2):nearest + 3]
        target = np.vstack([transform_points(self.pose(frame.index), frame.points) for frame in neighbourhood])
        matched = register(target, keyframe.points, current, settings.registration)
        if not (matched.converged and matched.inlier_fraction >= settings.loop_min_inlier_fraction):
            return False
        self.graph.add(gtsam.BetweenFactorPose2(nearest, keyframe.index, self.pose(nearest).between(matched.pose),
                                                self._loop_noise))
        self.counts.loop_closures += 1
        return True

    def _optimise(self) -> None:
        self.estimate = gtsam.LevenbergMarquardtOptimizer(self.graph, self.estimate).optimize()

    # ----------------------------------------------------------------- output
    def pose(self, index: int) -> gtsam.Pose2:
        return self.estimate.atPose2(index)

    def trajectory(self) -> list[tuple[float, gtsam.Pose2]]:
        """(stamp [s], pose in the map) of every keyframe."""
        return [(frame.stamp_s, self.pose(frame.index)) for frame in self.keyframes]

    @property
    def map_from_odom(self) -> gtsam.Pose2:
        """map -> odom: the latest keyframe's map pose after its odometry pose's inverse."""
        if not self.keyframes:
            return gtsam.Pose2()
        latest = self.keyframes[-1]
        return self.pose(latest.index).compose(latest.odometry.inverse())

    def robot_in_map(self, odometry: gtsam.Pose2) -> gtsam.Pose2:
        return self.map_from_odom.compose(odometry)

    def occupancy(self) -> OccupancyMap:
        if not self.keyframes:
            raise ValueError("no keyframe yet: no map")
        registration = self.settings.registration
        scans = []
        for frame in self.keyframes:
            sensor = self.pose(frame.index).compose(self.sensor_pose)
            ranges = np.where(frame.ranges < registration.min_range_m, np.nan, frame.ranges)  # the legs
            scans.append((sensor, frame.angles, ranges))
        return build_map(scans, self.settings.map_resolution_m, registration.max_range_m)
