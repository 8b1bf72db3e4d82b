"""From leg states to a pose: input checks, yaw-rate fusion, integration and its uncertainty.

`LegOdometry.update` takes one leg state (stamp, six angles and angular velocities), asks a
velocity method (leg_odometry) for the body's twist, optionally replaces the yaw rate by its
fusion with a gyro's, and integrates the pose in the odom frame with the trapezoid rule on the
odom-frame velocities (thesis eq. 8.29 and the integration after it). Input it cannot trust is
dropped and counted by reason, never integrated: wrong sizes, non-finite numbers, a stamp that
is not later than the last one (duplicates, out of order, a clock that went back). A gap longer
than `max_time_step_s` is bridged without integrating (the robot's motion in it is unknown) and
counted.

Uncertainty (docs/design-notes.md §9): the position variance grows with the distance travelled,
faster while the legs disagree (slip, uncertain contact); the yaw variance with the angle turned
and the distance; the twist variance is a floor plus the legs' disagreement.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Optional, Sequence

from clhero_core.robot_geometry import NUMBER_OF_LEGS

from .leg_odometry import BodyVelocity, VelocityMethod

#: Drop reasons, as counted in `LegOdometry.dropped`.
DROP_WRONG_SIZE = "wrong_size"
DROP_NOT_FINITE = "not_finite"
DROP_NOT_LATER = "stamp_not_later"
GAP_BRIDGED = "gap_bridged"


@dataclass(frozen=True)
class Uncertainty:
    """How the estimate's variances grow (see the module docstring)."""

    position_variance_per_m: float = 1e-4  # [m^2 per m travelled]: 1 cm standard deviation after 1 m
    yaw_variance_per_rad: float = 1e-3  # [rad^2 per rad turned]
    yaw_variance_per_m: float = 1e-4  # [rad^2 per m travelled]
    #: Leg disagreement [m/s] at which the variance grows twice as fast.
    residual_scale_m_per_s: float = 0.02
    linear_velocity_variance: float = 1e-4  # [(m/s)^2] floor
    angular_velocity_variance: float = 1e-3  # [(rad/s)^2] floor


@dataclass(frozen=True)
class Pose2D:
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0


@dataclass(frozen=True)
class OdometryEstimate:
    """The odometry after one leg state."""

    stamp_s: float
    pose: Pose2D
    velocity: BodyVelocity  # base frame; wz the fused yaw rate when a gyro was used
    position_variance: float  # [m^2], x and y each
    yaw_variance: float  # [rad^2]
    linear_velocity_variance: float
    angular_velocity_variance: float
    distance_m: float  # path length integrated since the last reset
    gyro_used: bool


@dataclass
class _GyroSample:
    stamp_s: float
    yaw_rate: float


def fuse_yaw_rates(legs_rate: float, legs_variance: float, gyro_rate: float,
                   gyro_variance: float) -> tuple[float, float]:
    """Inverse-variance weighted mean of two yaw rates, and its variance."""
    weight_legs, weight_gyro = 1.0 / legs_variance, 1.0 / gyro_variance
    total = weight_legs + weight_gyro
    return (weight_legs * legs_rate + weight_gyro * gyro_rate) / total, 1.0 / total


def _all_finite(values: Sequence[float]) -> bool:
    return all(math.isfinite(value) for value in values)


@dataclass
class LegOdometry:
    """Dead reckoning on one velocity method; not thread-safe (one node callback feeds it)."""

    method: VelocityMethod
    uncertainty: Uncertainty = field(default_factory=Uncertainty)
    max_time_step_s: float = 0.1
    #: Gyro yaw-rate noise variance [(rad/s)^2] and how old a gyro sample may be to be fused [s].
    gyro_variance: float = 1e-4
    gyro_timeout_s: float = 0.1

    def __post_init__(self) -> None:
        self.dropped: Counter[str] = Counter()
        self.accepted = 0
        self._gyro: Optional[_GyroSample] = None
        self.reset()

    def reset(self, pose: Pose2D = Pose2D()) -> None:
        """Put the pose at `pose` with no uncertainty; the next state starts a new integration."""
        self.pose = pose
        self.position_variance = 0.0
        self.yaw_variance = 0.0
        self.distance_m = 0.0
        self._last_stamp: Optional[float] = None
        self._last_world_velocity = (0.0, 0.0, 0.0)
        self.latest: Optional[OdometryEstimate] = None
        self.method.reset()

    def set_heading(self, yaw: float) -> None:
        """Put the heading at `yaw` [rad] (an IMU's initial orientation), the position unchanged."""
        self.pose = Pose2D(self.pose.x, self.pose.y, yaw)

    def gyro(self, stamp_s: float, yaw_rate: float) -> bool:
        """A gyro's yaw rate [rad/s] about the base frame's z axis; False (and ignored) if unusable."""
        if not (math.isfinite(stamp_s) and math.isfinite(yaw_rate)):
            self.dropped["gyro_" + DROP_NOT_FINITE] += 1
            return False
        self._gyro = _GyroSample(stamp_s, yaw_rate)
        return True

    def update(self, stamp_s: float, positions: Sequence[float],
               velocities: Sequence[float]) -> Optional[OdometryEstimate]:
        """Integrate one leg state; None (and counted) when it is dropped."""
        if len(positions) != NUMBER_OF_LEGS or len(velocities) != NUMBER_OF_LEGS:
            self.dropped[DROP_WRONG_SIZE] += 1
            return None
        if not (math.isfinite(stamp_s) and _all_finite(positions) and _all_finite(velocities)):
            self.dropped[DROP_NOT_FINITE] += 1
            return None
        if self._last_stamp is not None and stamp_s <= self._last_stamp:
            self.dropped[DROP_NOT_LATER] += 1
            return None
        velocity = self.method.estimate(stamp_s, positions, velocities)
        unit = self.uncertainty
        disagreement = 1.0 + velocity.residual_m_per_s / unit.residual_scale_m_per_s
        linear_variance = unit.linear_velocity_variance + velocity.residual_m_per_s ** 2
        angular_variance = unit.angular_velocity_variance * disagreement ** 2
        gyro_used = False
        gyro = self._gyro
        if gyro is not None and abs(stamp_s - gyro.stamp_s) <= self.gyro_timeout_s:
            fused, angular_variance = fuse_yaw_rates(velocity.wz, angular_variance, gyro.yaw_rate, self.gyro_variance)
            velocity = BodyVelocity(velocity.vx, velocity.vy, fused, velocity.contact_weights,
                                    velocity.residual_m_per_s, velocity.supported)
            gyro_used = True
        step = None if self._last_stamp is None else stamp_s - self._last_stamp
        if step is not None and step > self.max_time_step_s:
            self.dropped[GAP_BRIDGED] += 1
            step = None
        self._integrate(velocity, step, disagreement)
        self._last_stamp = stamp_s
        self.accepted += 1
        self.latest = OdometryEstimate(stamp_s, self.pose, velocity, self.position_variance, self.yaw_variance,
                                       linear_variance, angular_variance, self.distance_m, gyro_used)
        return self.latest

    def _integrate(self, velocity: BodyVelocity, step: Optional[float], disagreement: float) -> None:
        """Trapezoid rule on yaw rate, then on the odom-frame velocity at the old and new heading."""
        if step is None:  # the first state (or one after a gap): nothing to integrate over
            self._last_world_velocity = self._world_velocity(velocity, self.pose.yaw)
            return
        previous_vx, previous_vy, previous_wz = self._last_world_velocity
        yaw = self.pose.yaw + 0.5 * (previous_wz + velocity.wz) * step
        world = self._world_velocity(velocity, yaw)
        dx = 0.5 * (previous_vx + world[0]) * step
        dy = 0.5 * (previous_vy + world[1]) * step
        turned = abs(yaw - self.pose.yaw)
        travelled = math.hypot(dx, dy)
        self.pose = Pose2D(self.pose.x + dx, self.pose.y + dy, math.atan2(math.sin(yaw), math.cos(yaw)))
        self._last_world_velocity = world
        self.distance_m += travelled
        unit = self.uncertainty
        self.position_variance += unit.position_variance_per_m * travelled * disagreement
        self.yaw_variance += (unit.yaw_variance_per_rad * turned + unit.yaw_variance_per_m * travelled) * disagreement

    @staticmethod
    def _world_velocity(velocity: BodyVelocity, yaw: float) -> tuple[float, float, float]:
        cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
        return (cos_yaw * velocity.vx - sin_yaw * velocity.vy, sin_yaw * velocity.vx + cos_yaw * velocity.vy,
                velocity.wz)
