"""A laser scan as points, and two scans' (or a scan's and a map's) registration with small_gicp.

A 2D scan is registered as 3D points on vertical sheets: each reading becomes a short column
(SHEET_OFFSETS_M above and below the scan plane), so that the local covariances GICP estimates
are those of the walls, vertical planes whose normals lie in the scan plane, and not the
degenerate ones of a single plane of points. small_gicp registers in 3D; the result is taken
back to the plane (x, y, yaw), the only degrees of freedom a planar robot on a planar map has.
Poses are gtsam.Pose2 (map frame, SI units).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import gtsam
import numpy as np
import small_gicp

#: The sheet a reading is stretched into, above and below the scan plane [m].
SHEET_OFFSETS_M = (-0.1, 0.0, 0.1)


@dataclass(frozen=True)
class RegistrationSettings:
    """How scans are filtered, thinned and registered."""

    #: Readings nearer than this are dropped: the robot's own legs swing through the scan plane
    #: at 0.21-0.28 m beside the chassis (docs/mapping.md).
    min_range_m: float = 0.35
    #: And beyond this (the thesis' maxUrange for gmapping, 10.2).
    max_range_m: float = 5.5
    #: Voxel size the points are thinned to before registration [m].
    downsampling_m: float = 0.05
    #: Farthest a point may be from its match [m].
    max_correspondence_m: float = 0.5
    max_iterations: int = 30
    #: Registration stops when an iteration changes the pose by less than these: far under a
    #: keyframe's odometry error (0.2 m at 3 % is 6 mm), so that it is corrected, not kept.
    rotation_epsilon_rad: float = 1e-4
    translation_epsilon_m: float = 1e-4


@dataclass(frozen=True)
class Registration:
    """A registration's outcome: the source's pose in the target's frame and how well it fits."""

    pose: gtsam.Pose2
    converged: bool
    #: The share of the source's (thinned) points that found a match within max_correspondence_m.
    inlier_fraction: float
    #: The registration's Hessian in the plane, (x, y, yaw) in the source's frame (GTSAM's Pose2
    #: tangent order): large where the geometry pins the pose down, small along a corridor.
    information: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))


def beam_angles(angle_min_rad: float, angle_increment_rad: float, count: int) -> np.ndarray:
    """A LaserScan's beam angles [rad], first to last (its angle_min and angle_increment)."""
    return angle_min_rad + angle_increment_rad * np.arange(count)


def scan_points(ranges: Sequence[float], angles: np.ndarray, sensor_pose: gtsam.Pose2,
                settings: RegistrationSettings) -> np.ndarray:
    """The usable readings of a scan (at their beam angles) as (x, y) points in the robot's frame
    (N x 2) [m]."""
    ranges = np.asarray(ranges, dtype=np.float64)
    usable = np.isfinite(ranges) & (ranges >= settings.min_range_m) & (ranges <= settings.max_range_m)
    in_sensor = np.column_stack((ranges[usable] * np.cos(angles[usable]), ranges[usable] * np.sin(angles[usable])))
    return transform_points(sensor_pose, in_sensor)


def transform_points(pose: gtsam.Pose2, points: np.ndarray) -> np.ndarray:
    """Points (N x 2) from a pose's frame into its parent's."""
    if len(points) == 0:
        return np.empty((0, 2))
    rotation = pose.rotation().matrix()
    return points @ rotation.T + np.array([pose.x(), pose.y()])


def as_sheets(points: np.ndarray) -> np.ndarray:
    """(x, y) points as 3D points on vertical sheets (N * len(SHEET_OFFSETS_M) x 3)."""
    return np.vstack([np.column_stack((points, np.full(len(points), offset))) for offset in SHEET_OFFSETS_M])


def _matrix(pose: gtsam.Pose2) -> np.ndarray:
    transform = np.eye(4)
    transform[:2, :2] = pose.rotation().matrix()
    transform[:2, 3] = (pose.x(), pose.y())
    return transform


def _planar(transform: np.ndarray) -> gtsam.Pose2:
    return gtsam.Pose2(float(transform[0, 3]), float(transform[1, 3]), math.atan2(transform[1, 0], transform[0, 0]))


def register(target_points: np.ndarray, source_points: np.ndarray, guess: gtsam.Pose2,
             settings: RegistrationSettings) -> Registration:
    """The source points' frame in the target points' frame, starting from guess (small_gicp's
    GICP on the sheets); not converged where either has too few points to register."""
    if len(target_points) < 10 or len(source_points) < 10:
        return Registration(guess, False, 0.0)
    target = small_gicp.voxelgrid_sampling(as_sheets(target_points), settings.downsampling_m).points()[:, :3]
    source = small_gicp.voxelgrid_sampling(as_sheets(source_points), settings.downsampling_m).points()[:, :3]
    result = small_gicp.align(target, source, _matrix(guess), registration_type="GICP",
                              downsampling_resolution=settings.downsampling_m,
                              max_correspondence_distance=settings.max_correspondence_m, num_threads=1,
                              max_iterations=settings.max_iterations, rotation_epsilon=settings.rotation_epsilon_rad,
                              translation_epsilon=settings.translation_epsilon_m)
    planar = [3, 4, 2]  # small_gicp's tangent is (rx, ry, rz, tx, ty, tz)
    return Registration(_planar(result.T_target_source), bool(result.converged),
                        min(1.0, result.num_inliers / len(source)), np.asarray(result.H)[np.ix_(planar, planar)])
