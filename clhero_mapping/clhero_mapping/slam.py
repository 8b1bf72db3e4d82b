"""SLAM on the laser and the leg odometry (thesis ch. 10: what gmapping did there): keyframes
registered against the local map, loop closures, a pose graph, an occupancy grid.

Each scan comes with the odometry's pose at its time. A scan becomes a keyframe once the
odometry has moved keyframe_distance_m or turned keyframe_angle_rad since the last one; it is
registered (scan_registration, small_gicp) against the points of the latest local_map_keyframes
keyframes, from the pose the odometry predicts, and then against each of the latest
pairwise_keyframes keyframes on its own; it joins the pose graph (GTSAM: Pose2 keyframes,
BetweenFactorPose2 for the odometry's step and for each pairwise registration, each with its own
noise: the registration's Hessian, so a corridor's length is left to the odometry). The many
factors a keyframe gets average the registrations' errors, which one factor a keyframe would add
up along the way (docs/mapping.md "SLAM").
A keyframe that comes back near an old one (loop_search_radius_m, at least loop_min_separation
keyframes apart) is registered against that one's neighbourhood too; a match that fits well
(loop_min_inlier_fraction) is a loop closure, with a Huber-robust noise. The whole graph is solved
again at each keyframe (Levenberg-Marquardt). `map_from_odom` is the correction a SLAM publishes on
/tf (map -> odom); `occupancy()` the map from every keyframe's scan at its optimised pose.

Everything is a function of the scans and odometry poses given, in their order: the same run
gives the same map, whatever the speed it was computed at.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from dataclasses import replace
from typing import Any, Mapping, Optional

import gtsam
import numpy as np

from clhero_core.robot_geometry import LASER_MOUNT_POSITION_M

from .occupancy_grid import OccupancyMap, build_map
from .scan_registration import RegistrationSettings, beam_angles, register, scan_points, transform_points


@dataclass(frozen=True)
class SlamSettings:
    registration: RegistrationSettings = field(default_factory=RegistrationSettings)
    keyframe_distance_m: float = 0.2
    keyframe_angle_rad: float = 0.15
    local_map_keyframes: int = 8
    #: Then against each of the latest this many keyframes on its own, from the pose the local map
    #: gave: one factor each, so that the graph averages their errors (a registration's yaw is good
    #: to about 0.2 deg with this laser; one factor a keyframe lets them add up along the way).
    pairwise_keyframes: int = 8
    #: A registration is trusted when this share of the scan's points matched.
    min_inlier_fraction: float = 0.5
    #: One standard deviation of the odometry's step between keyframes (x, y [m], yaw [rad]).
    odometry_sigmas: tuple[float, float, float] = (0.05, 0.05, 0.05)
    #: And of a registration's where its Hessian is unusable.
    registration_sigmas: tuple[float, float, float] = (0.02, 0.02, 0.01)
    #: A registration's information is its Hessian times this: the pairwise registrations of a
    #: keyframe share its scan and their errors are not independent, so each is trusted far less
    #: than its own fit says.
    registration_information_scale: float = 0.05
    loop_search_radius_m: float = 3.0
    loop_min_separation: int = 25
    #: A loop is looked for at every this many keyframes, from guesses up to loop_search_offset_m
    #: from the estimate (in x and y), loop_search_step_m apart.
    loop_attempt_every: int = 3
    loop_search_offset_m: float = 1.0
    loop_search_step_m: float = 0.5
    loop_min_inlier_fraction: float = 0.8
    #: The least information a loop's registration must have in every direction of the plane
    #: [1/m^2 of GICP's Hessian]: the hall and the room have tens of thousands, a corridor along
    #: its length under a thousand.
    loop_min_information: float = 5000.0
    loop_sigmas: tuple[float, float, float] = (0.03, 0.03, 0.02)
    #: Huber's threshold on a loop closure's whitened error.
    loop_robust_threshold: float = 1.0
    map_resolution_m: float = 0.05


def settings_from_parameters(parameters: Mapping[str, Any]) -> tuple[SlamSettings, gtsam.Pose2]:
    """The SLAM's settings and the laser's pose in base_link from the slam node's parameters (by
    their names, as the node has them or a recording kept them; one missing keeps its default)."""
    defaults = SlamSettings()
    registration = replace(defaults.registration, **{name: float(parameters[name]) for name in
                                                     ("min_range_m", "max_range_m") if name in parameters})
    chosen = {name: float(parameters[name]) for name in ("keyframe_distance_m", "keyframe_angle_rad",
                                                         "loop_search_radius_m", "map_resolution_m")
              if name in parameters}
    sensor = gtsam.Pose2(*(float(parameters.get(name, default)) for name, default in
                           (("laser_x_m", LASER_MOUNT_POSITION_M[0]), ("laser_y_m", LASER_MOUNT_POSITION_M[1]),
                            ("laser_yaw_rad", 0.0))))
    return replace(defaults, registration=registration, **chosen), sensor


def moved_enough(last: gtsam.Pose2, now: gtsam.Pose2, settings: SlamSettings) -> bool:
    """The keyframe rule: the odometry has moved keyframe_distance_m or turned keyframe_angle_rad."""
    step = last.between(now)
    return (math.hypot(step.x(), step.y()) >= settings.keyframe_distance_m
            or abs(step.theta()) >= settings.keyframe_angle_rad)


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
        #: Every factor so far, and the estimate: the whole graph solved again (Levenberg-Marquardt,
        #: from the last estimate) at each keyframe. iSAM2, tried in its place, let the corridor's
        #: loop closures pull the map apart (wall precision 32 % against 90 % on the tour of docs/mapping.md).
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
        angles = beam_angles(angle_min_rad, angle_increment_rad, len(ranges))
        points = scan_points(ranges, angles, self.sensor_pose, self.settings.registration)
        keyframe = Keyframe(len(self.keyframes), stamp_s, odometry, points, angles, ranges)
        if not self.keyframes:
            factors, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
            factors.add(gtsam.PriorFactorPose2(0, odometry, gtsam.noiseModel.Diagonal.Sigmas(np.full(3, 1e-6))))
            values.insert(0, odometry)
            self._solve(factors, values)
        else:
            self._add_keyframe(keyframe)
        self.keyframes.append(keyframe)
        self.counts.keyframes = len(self.keyframes)
        return True

    def _moved_enough(self, last: gtsam.Pose2, now: gtsam.Pose2) -> bool:
        return moved_enough(last, now, self.settings)

    def _add_keyframe(self, keyframe: Keyframe) -> None:
        previous = self.keyframes[-1]
        step = previous.odometry.between(keyframe.odometry)
        predicted = self.pose(previous.index).compose(step)
        factors, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        factors.add(gtsam.BetweenFactorPose2(previous.index, keyframe.index, step, self._odometry_noise))
        local = self.keyframes[-self.settings.local_map_keyframes:]
        target = np.vstack([transform_points(self.pose(frame.index), frame.points) for frame in local])
        matched = register(target, keyframe.points, predicted, self.settings.registration)
        found = matched.pose if self._usable(matched) else predicted
        registered = 0
        for frame in self.keyframes[-self.settings.pairwise_keyframes:]:
            pair = register(transform_points(self.pose(frame.index), frame.points), keyframe.points, found,
                            self.settings.registration)
            if self._usable(pair):
                factors.add(gtsam.BetweenFactorPose2(frame.index, keyframe.index, self.pose(frame.index).between(pair.pose),
                                                     self._registration_noise_of(pair.information)))
                registered += 1
        if not registered:
            self.counts.registrations_rejected += 1
        values.insert(keyframe.index, found)
        loop = self._loop_closure(keyframe, found)
        if loop is not None:
            factors.add(loop)
        self._solve(factors, values)

    def _usable(self, matched) -> bool:
        """A registration to build on: most of the scan fitted. One that ran out of iterations
        still creeping along a corridor counts too: its Hessian says how little it knows there."""
        return matched.inlier_fraction >= self.settings.min_inlier_fraction and bool(np.all(np.isfinite(matched.information)))

    def _registration_noise_of(self, information: np.ndarray) -> gtsam.noiseModel.Base:
        """A registration's noise from its Hessian (GICP's, in its own covariances' units),
        times registration_information_scale: a direction the geometry leaves nearly free (along a
        corridor) gets the little weight it has, and the odometry decides there."""
        symmetric = 0.5 * (information + information.T)
        if not np.all(np.isfinite(symmetric)) or np.linalg.eigvalsh(symmetric).min() <= 0.0:
            return self._registration_noise
        return gtsam.noiseModel.Gaussian.Information(symmetric * self.settings.registration_information_scale)

    def _loop_closure(self, keyframe: Keyframe, current: gtsam.Pose2) -> Optional[gtsam.NonlinearFactor]:
        """Register a keyframe (now at `current`) against the nearest old one within reach, from a grid of guesses
        around its estimate (the drift on coming back may be a metre or more); the best fit is a
        loop closure where it fits well and the geometry there pins every direction down
        (loop_min_information: not along a corridor, where a door frame may pass for another).
        The loop's factor, or None."""
        settings = self.settings
        if keyframe.index % settings.loop_attempt_every:
            return None
        candidates = [(math.hypot(self.pose(frame.index).x() - current.x(), self.pose(frame.index).y() - current.y()),
                       frame.index) for frame in self.keyframes[:max(0, keyframe.index - settings.loop_min_separation)]]
        candidates = [item for item in candidates if item[0] <= settings.loop_search_radius_m]
        if not candidates:
            return None
        self.counts.loop_candidates += 1
        _, nearest = min(candidates)
        neighbourhood = self.keyframes[max(0, nearest - 2):nearest + 3]
        target = np.vstack([transform_points(self.pose(frame.index), frame.points) for frame in neighbourhood])
        offsets = np.arange(-settings.loop_search_offset_m, settings.loop_search_offset_m + 1e-9,
                            settings.loop_search_step_m)
        best = None
        for dx in offsets:
            for dy in offsets:
                guess = gtsam.Pose2(current.x() + dx, current.y() + dy, current.theta())
                matched = register(target, keyframe.points, guess, settings.registration)
                if matched.converged and (best is None or matched.inlier_fraction > best.inlier_fraction):
                    best = matched
        if best is None or best.inlier_fraction < settings.loop_min_inlier_fraction:
            return None
        if np.linalg.eigvalsh(0.5 * (best.information[:2, :2] + best.information[:2, :2].T)).min() \
                < settings.loop_min_information:
            return None
        self.counts.loop_closures += 1
        return gtsam.BetweenFactorPose2(nearest, keyframe.index, self.pose(nearest).between(best.pose),
                                        self._loop_noise)

    def _solve(self, factors: gtsam.NonlinearFactorGraph, values: gtsam.Values) -> None:
        for index in range(factors.size()):
            self.graph.add(factors.at(index))
        self.estimate.insert(values)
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

    def map_inputs(self) -> list[tuple[gtsam.Pose2, np.ndarray, np.ndarray]]:
        """Every keyframe's scan at its sensor's optimised pose, the legs' readings left out: what
        the map is built from (a snapshot, for a map built elsewhere while the SLAM goes on)."""
        minimum = self.settings.registration.min_range_m
        return [(self.pose(frame.index).compose(self.sensor_pose), frame.angles,
                 np.where(frame.ranges < minimum, np.nan, frame.ranges)) for frame in self.keyframes]

    def occupancy_of(self, scans: list[tuple[gtsam.Pose2, np.ndarray, np.ndarray]]) -> OccupancyMap:
        return build_map(scans, self.settings.map_resolution_m, self.settings.registration.max_range_m)

    def occupancy(self) -> OccupancyMap:
        """The map now."""
        if not self.keyframes:
            raise ValueError("no keyframe yet: no map")
        return self.occupancy_of(self.map_inputs())
