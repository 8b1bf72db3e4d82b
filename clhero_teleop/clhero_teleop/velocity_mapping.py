"""From a commanded body velocity (cmd_vel) to a tripod gait, and the speeds the robot can reach.

The thesis (9.3, eqs. 9.13-9.15) gives the average forward speed of a tripod gait of sweep g
and ground velocity w: one phase walks a half-step in g / w. Here the half-step is the leg's
no-slip geometry (leg_geometry.geometric_half_step: the cycloid where the C rolls, its tip where
it pivots) times a step efficiency that grows at low leg speeds, and a phase lasts g / w (in
lockstep the phase ends on the tick its legs arrive: no wait beyond a tick):

    v = min(max_step_efficiency, step_efficiency + slow_step_rad_per_s / w) * half_step(g) * w / g

(`GaitCalibration`, measured on the MuJoCo robot: docs/design-notes.md §10), linear in w.
Turning in place, each side's legs run the same gait
in opposite senses and the yaw rate is 2 v_side / effective_track: the effective track (wider
than the hips' 0.578 m) carries the skid of the front and rear legs. On an arc (both speeds
non-zero) the walking gait steers: the sides sweep g (1 -+ s) in the same phase time, so they
walk at v (1 -+ s) and the yaw rate is 2 v s / effective_arc_track; the mean speed drops by
(1 - arc_speed_loss s^2) (the sides fight each other through the skidding legs).

When the aerial speed would pass `max_air_velocity`, the sweep is widened in steps and w
recomputed (the original widened it without recomputing w). A wider sweep needs a slightly
higher w for the same speed, so a command that needs w beyond the calibrated
`max_ground_velocity` at the starting sweep is beyond reach: it is clamped to the fastest
reachable speed, and the plan says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from clhero_core.leg_geometry import geometric_half_step
from clhero_core.robot_geometry import LEG_SHAPES, PATTERN_MAX_LEG_VELOCITY, CLegShape
from clhero_gait_controller.gait_math import MAX_STEERING, air_velocity

WALK_PATTERN = "alternating_tripod"
TURN_PATTERN = "turn"
IDLE_PATTERN = "stand_up"


@dataclass(frozen=True)
class GaitCalibration:
    """How the simulated robot's gait differs from the nominal one (docs/design-notes.md §10)."""

    step_efficiency: float = 0.960  # walked / geometric half-step, fast (the term that stays at any w)
    slow_step_rad_per_s: float = 0.0387  # ... plus this / w: slow steps walk further [rad/s]
    max_step_efficiency: float = 1.086  # ... up to this (measured at 0.3 rad/s and at 0.16)
    effective_track_m: float = 0.73  # turning in place: yaw rate = 2 v_side / track
    effective_arc_track_m: float = 0.88  # walking on an arc: yaw rate = 2 v s / track
    arc_speed_loss: float = 0.8  # on an arc the robot walks (1 - loss s^2) of the straight speed

    def efficiency(self, ground_velocity: float) -> float:
        """Walked / geometric half-step at this ground velocity."""
        return min(self.max_step_efficiency, self.step_efficiency + self.slow_step_rad_per_s / ground_velocity)


@dataclass(frozen=True)
class MappingSettings:
    shape: CLegShape = LEG_SHAPES["c160"]
    calibration: GaitCalibration = field(default_factory=GaitCalibration)
    ground_angle: float = math.radians(60.0)  # the sweep the gait starts from [rad]
    max_ground_angle: float = math.radians(100.0)  # the widest sweep it widens to (the original's) [rad]
    ground_angle_step: float = math.radians(5.0)
    max_air_velocity: float = PATTERN_MAX_LEG_VELOCITY  # [rad/s]
    #: The fastest ground velocity used: the calibration's range (beyond it the gait's waits grow
    #: faster than the model: 0.25 m/s asked for 1.85 rad/s and walked 16 % short) [rad/s].
    max_ground_velocity: float = 1.6
    min_ground_velocity: float = 0.01  # the pattern args' floor [rad/s]
    min_linear_speed: float = 0.01  # below it the speed is zero [m/s]
    min_angular_speed: float = 0.01  # [rad/s]


@dataclass(frozen=True)
class GaitPlan:
    """What to run for a commanded velocity; `expected_*` is what the calibration predicts."""

    pattern: str
    args: dict[str, object]
    expected_speed: float = 0.0  # [m/s]
    expected_yaw_rate: float = 0.0  # [rad/s]
    clamped: Optional[str] = None  # why the command was reduced, when it was

    def args_text(self) -> str:
        return ", ".join(f"{name}: {_format(value)}" for name, value in self.args.items())


def _format(value: object) -> str:
    return f"{value:.4f}" if isinstance(value, float) else str(value)


def side_speed(settings: MappingSettings, ground_angle: float, ground_velocity: float) -> float:
    """The calibrated average speed of one side's legs walking the gait [m/s]."""
    calibration = settings.calibration
    return calibration.efficiency(ground_velocity) * geometric_half_step(settings.shape, ground_angle) * \
        ground_velocity / ground_angle


def ground_velocity_for(settings: MappingSettings, speed: float, ground_angle: float) -> Optional[float]:
    """The ground velocity [rad/s] that walks `speed` [m/s] at this sweep; None beyond reach."""
    calibration = settings.calibration
    if calibration.step_efficiency <= 0.0:
        return None
    # speed = half_step * efficiency(w) * w / g solved for w: linear where the efficiency is
    # e + e_slow / w, proportional below the w where it reaches its cap.
    swept_rate = abs(speed) * ground_angle / geometric_half_step(settings.shape, ground_angle)  # = efficiency * w
    velocity = (swept_rate - calibration.slow_step_rad_per_s) / calibration.step_efficiency
    if calibration.efficiency(max(velocity, settings.min_ground_velocity)) >= calibration.max_step_efficiency:
        velocity = swept_rate / calibration.max_step_efficiency
    if velocity > settings.max_ground_velocity:
        return None
    return max(settings.min_ground_velocity, velocity)


def _feasible(settings: MappingSettings, speed: float, steering: float) -> Optional[tuple[float, float]]:
    """(ground angle, ground velocity) walking `speed` with `steering`, widening the sweep as needed."""
    angle = settings.ground_angle
    while angle * (1.0 + abs(steering)) <= settings.max_ground_angle + 1e-9:
        velocity = ground_velocity_for(settings, speed, angle)
        if velocity is not None and air_velocity(angle, velocity, steering) <= settings.max_air_velocity:
            return angle, velocity  # ground_velocity_for keeps it within [min, max]_ground_velocity
        angle += settings.ground_angle_step
    return None


def max_steering(settings: MappingSettings) -> float:
    """The largest |steering|: the pattern's limit, or where the wide side reaches the widest sweep."""
    return min(MAX_STEERING, settings.max_ground_angle / settings.ground_angle - 1.0)


def max_speed(settings: MappingSettings, steering: float = 0.0) -> float:
    """The fastest walk [m/s] (bisection on the feasibility of a speed)."""
    low, high = 0.0, 2.0
    for _ in range(50):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if _feasible(settings, middle, steering) else (low, middle)
    return low


def plan(settings: MappingSettings, linear: float, angular: float) -> GaitPlan:
    """The gait for a commanded forward speed [m/s] and yaw rate [rad/s] (both finite)."""
    calibration = settings.calibration
    # "slower is zero" at a threshold of 0 too: zero is never a walk or a turn (no arc of infinite steering)
    walking = linear != 0.0 and abs(linear) >= settings.min_linear_speed
    turning = angular != 0.0 and abs(angular) >= settings.min_angular_speed
    if not walking and not turning:
        return GaitPlan(IDLE_PATTERN, {})
    if not walking:  # turn in place: each side at |w| track / 2
        wanted = abs(angular) * calibration.effective_track_m / 2.0
        reduced = None
        found = _feasible(settings, wanted, 0.0)
        if found is None:
            wanted = max_speed(settings)
            found = _feasible(settings, wanted, 0.0)
            reduced = f"yaw rate {angular:+.3f} rad/s is beyond reach: turning at " \
                      f"{math.copysign(2.0 * wanted / calibration.effective_track_m, angular):+.3f} rad/s"
        angle, velocity = found
        yaw_rate = math.copysign(2.0 * side_speed(settings, angle, velocity) / calibration.effective_track_m, angular)
        return GaitPlan(TURN_PATTERN, {"direction": "left" if angular > 0.0 else "right", "ground_angle": angle,
                                       "ground_velocity": velocity}, 0.0, yaw_rate, reduced)
    steering = angular * calibration.effective_arc_track_m / (2.0 * linear) + 0.0  # no -0.0 in the args
    reduced = None
    if abs(steering) > max_steering(settings):
        steering = math.copysign(max_steering(settings), steering)
        reduced = f"an arc of radius {abs(linear / angular):.3f} m is too tight: steering at {steering:+.2f}"
    arc_factor = 1.0 - calibration.arc_speed_loss * steering * steering
    speed = abs(linear) / arc_factor
    found = _feasible(settings, speed, steering)
    if found is None:
        speed = max_speed(settings, steering)
        found = _feasible(settings, speed, steering)
        reduced = (reduced + "; " if reduced else "") + f"speed {linear:+.3f} m/s is beyond reach: walking at " \
            f"{math.copysign(speed * arc_factor, linear):+.3f} m/s"
    angle, velocity = found
    achieved = math.copysign(side_speed(settings, angle, velocity) * arc_factor, linear)
    return GaitPlan(WALK_PATTERN, {"direction": "forward" if linear > 0.0 else "backward", "ground_angle": angle,
                                   "ground_velocity": velocity, "steering": steering}, achieved,
                    2.0 * achieved * steering / calibration.effective_arc_track_m, reduced)


@dataclass(frozen=True)
class VelocityLimits:
    leg_shape: str
    max_forward_speed: float  # [m/s], backward the same
    min_forward_speed: float  # [m/s] at the gait's slowest ground velocity
    max_yaw_rate: float  # [rad/s] turning in place
    min_turn_radius: float  # [m] walking on an arc at the largest steering


def velocity_limits(settings: MappingSettings) -> VelocityLimits:
    calibration = settings.calibration
    fastest = max_speed(settings)
    return VelocityLimits(settings.shape.name, fastest,
                          side_speed(settings, settings.ground_angle, settings.min_ground_velocity),
                          2.0 * fastest / calibration.effective_track_m,
                          calibration.effective_arc_track_m / (2.0 * max_steering(settings)))


def limits_table(settings: MappingSettings) -> str:
    """The reachable speeds of every leg shape, as a text table (the vel_limits command)."""
    lines = [f"{'leg':<6} {'forward/backward [m/s]':>24} {'yaw rate in place [rad/s]':>26} "
             f"{'tightest arc radius [m]':>24}"]
    for name in sorted(LEG_SHAPES):
        limits = velocity_limits(MappingSettings(**{**settings.__dict__, "shape": LEG_SHAPES[name]}))
        lines.append(f"{name:<6} {limits.min_forward_speed:>10.3f} .. {limits.max_forward_speed:<10.3f} "
                     f"{0.0:>12.3f} .. {limits.max_yaw_rate:<10.3f} {limits.min_turn_radius:>18.3f}")
    return "\n".join(lines)
