"""The leg odometry as the legs_odometry node runs it, without ROS: its parameters, one
LegOdometry per method fed every leg state, the publishing rate, resets and the IMU.

The node (legs_odometry.py) and the replay over a recording (replay.py) both run this class, so
a replay of the recorded leg states computes what the node computed, to the last bit.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional, Mapping, Sequence

from clhero_core.leg_geometry import ContactWindow
from clhero_core.robot_geometry import DEFAULT_LEG_SHAPE, LEG_SHAPES

from .dead_reckoning import LegOdometry, OdometryEstimate, Pose2D, Uncertainty
from .leg_odometry import (LEG_STIFFNESS_N_PER_M, SIDEWAYS_ROW_WEIGHT, SUPPORTED_WEIGHT_N, THESIS_EFFECTIVE_RADIUS_FACTOR,
                           TOUCH_DOWN_TIME_CONSTANT_S, ArcMethod, ThesisMethod, VelocityMethod)

METHODS = ("arc", "thesis")
IMU_MODES = ("none", "initial_heading", "gyro")
#: Stamps this close to the start of a publication period count as in it [periods]: leg states
#: come on a tick grid of whole nanoseconds, and in seconds times a rate they lose their last bits
#: (1.16 s x 50 Hz = 57.99999999999999), which would put a state on the dot in the period before.
PERIOD_EDGE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class OdometryParameters:
    """The node's estimation parameters (config/clhero_odom.yaml says what each is)."""

    method: str = "arc"
    compare_methods: str = "thesis"
    publish_rate_hz: float = 50.0
    leg_shape: str = DEFAULT_LEG_SHAPE
    max_take_off_angle: float = 1.81058
    min_landing_angle: float = 4.85633
    thesis_effective_radius_factor: float = THESIS_EFFECTIVE_RADIUS_FACTOR
    leg_stiffness: float = LEG_STIFFNESS_N_PER_M
    supported_weight: float = SUPPORTED_WEIGHT_N
    touch_down_time_constant: float = TOUCH_DOWN_TIME_CONSTANT_S
    sideways_row_weight: float = SIDEWAYS_ROW_WEIGHT
    imu_mode: str = "none"
    max_time_step: float = 0.1
    gyro_variance: float = 1e-4
    imu_timeout: float = 0.1
    position_variance_per_m: float = 1e-4
    yaw_variance_per_rad: float = 1e-3
    yaw_variance_per_m: float = 1e-4
    residual_scale: float = 0.02
    linear_velocity_variance: float = 1e-4
    angular_velocity_variance: float = 1e-3

    @property
    def method_names(self) -> list[str]:
        """The published method first, then the compared ones."""
        compared = [name.strip() for name in self.compare_methods.split(",") if name.strip()]
        return [self.method] + [name for name in compared if name != self.method]

    def problems(self) -> list[str]:
        unknown = [name for name in self.method_names if name not in METHODS]
        if self.imu_mode not in IMU_MODES:
            unknown.append(self.imu_mode)
        if self.leg_shape not in LEG_SHAPES:
            unknown.append(self.leg_shape)
        return unknown

    @classmethod
    def from_texts(cls, values: Mapping[str, str]) -> "OdometryParameters":
        """From parameter values as text (a recording's metadata); others keep their defaults."""
        chosen = {}
        for parameter in dataclasses.fields(cls):
            if parameter.name in values:
                text = values[parameter.name]
                chosen[parameter.name] = float(text) if parameter.type == "float" else str(text)
        return cls(**chosen)


class OdometryEstimator:
    """Every method's LegOdometry on the same leg states; which estimates are due for publishing."""

    def __init__(self, parameters: OdometryParameters) -> None:
        problems = parameters.problems()
        if problems:
            raise ValueError(f"unknown method, imu_mode or leg_shape: {', '.join(problems)}")
        self.parameters = parameters
        shape = LEG_SHAPES[parameters.leg_shape]
        window = ContactWindow(parameters.max_take_off_angle, parameters.min_landing_angle)
        uncertainty = Uncertainty(
            position_variance_per_m=parameters.position_variance_per_m,
            yaw_variance_per_rad=parameters.yaw_variance_per_rad, yaw_variance_per_m=parameters.yaw_variance_per_m,
            residual_scale_m_per_s=parameters.residual_scale,
            linear_velocity_variance=parameters.linear_velocity_variance,
            angular_velocity_variance=parameters.angular_velocity_variance)

        def velocity_method(name: str) -> VelocityMethod:
            if name == "thesis":
                return ThesisMethod(window, shape.outer_radius_m, parameters.thesis_effective_radius_factor)
            return ArcMethod(window, shape, parameters.leg_stiffness, parameters.supported_weight,
                             parameters.touch_down_time_constant, parameters.sideways_row_weight)

        self.method = parameters.method
        self.odometries = {name: LegOdometry(velocity_method(name), uncertainty, parameters.max_time_step,
                                             parameters.gyro_variance, parameters.imu_timeout)
                           for name in parameters.method_names}
        self._publish_rate_hz = parameters.publish_rate_hz
        #: The publication period of the last estimate published (-inf: none since the start or a
        #: reset). Periods count from sim time 0, so the stamps do not depend on the first state.
        self._last_published_period = -math.inf
        #: The stamp of the latest leg state handed in (a reset follows it: the replay applies it there).
        self.last_state_stamp_s = 0.0
        #: A reset asked for a leg state not handed in yet: (pose, that state's stamp [s]).
        self._pending_reset: Optional[tuple[Pose2D, float]] = None
        #: Resets done since the caller last took them (pose, the stamp of the state they follow).
        self.resets_done: list[tuple[Pose2D, float]] = []

    def leg_state(self, stamp_s: float, positions: Sequence[float],
                  velocities: Sequence[float]) -> dict[str, OdometryEstimate]:
        """Integrate one leg state in every method; the estimates to publish now (none between two
        publications, none when the published method dropped the state)."""
        estimates = {name: odometry.update(stamp_s, positions, velocities) for name, odometry in self.odometries.items()}
        self.last_state_stamp_s = stamp_s
        period = math.floor(stamp_s * self._publish_rate_hz + PERIOD_EDGE_TOLERANCE)
        if estimates[self.method] is None or period <= self._last_published_period:
            published = {}
        else:
            self._last_published_period = period
            published = {name: estimate for name, estimate in estimates.items() if estimate is not None}
        pending = self._pending_reset
        if pending is not None and stamp_s >= pending[1]:
            self.reset(pending[0])  # after its state, as if asked right then
        return published

    def reset(self, pose: Pose2D, after_state_s: Optional[float] = None) -> None:
        """Every method at `pose`; the next state starts a new integration and is published.

        after_state_s: the reset holds after the leg state of that stamp [s] (a script in step with
        a lockstep simulation names its tick); one not handed in yet is waited for."""
        if after_state_s is not None and after_state_s > self.last_state_stamp_s:
            self._pending_reset = (pose, after_state_s)
            return
        self._pending_reset = None
        for odometry in self.odometries.values():
            odometry.reset(pose)
        self._last_published_period = -math.inf
        self.resets_done.append((pose, self.last_state_stamp_s))

    def set_heading(self, yaw: float) -> None:
        for odometry in self.odometries.values():
            odometry.set_heading(yaw)

    def gyro(self, stamp_s: float, yaw_rate: float) -> None:
        for odometry in self.odometries.values():
            odometry.gyro(stamp_s, yaw_rate)

