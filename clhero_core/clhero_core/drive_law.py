"""The simulated drives: leg commands in, motor torques out (plain Python + numpy, no ROS, no MuJoCo).

Each leg behaves like an EPOS drive in profile mode. A motion profile generator moves a
reference angle, and a PD (+ integral while holding) torque loop makes the leg follow it:

* velocity command: the reference speed ramps to the commanded velocity at the commanded
  acceleration (deceleration when slowing down) and the reference angle integrates it;
* position command: the reference travels towards the target in the commanded turning sense
  (the sign of the velocity), at the commanded speed (velocity phase), then brakes on the
  deceleration ramp v = sqrt(2 * deceleration * remaining) and stops exactly on the target, where
  the leg is held (position hold, with an integral term that removes the sag under body weight).
  This is the thesis' emulation (velocity phase, deceleration ramp, position hold near the target)
  with the profile on the reference rather than on the measured angle: the reference always
  arrives, so arrival does not depend on the load (the thesis' gains with a 2 deg rule deadlocked,
  docs/design-notes.md §3);
* a target within `same_target_tolerance` of where the reference already is counts as reached
  (no full turn for a re-sent or already reached target); an identical command re-sent by the
  command interface changes nothing; mode switches keep the reference continuous;
* the reference never leads the leg by more than `max_following_error` (a stalled leg does not
  wind up); torque is limited to the peak torque, and to the continuous torque while the
  I^2 t estimate (first order, the winding's thermal time constant) is above it; no torque is
  applied that would drive a leg faster than the motor's maximum speed.

Non-positive accelerations or decelerations (e.g. the command interface's halt) mean the drive's
default profile (`default_acceleration`).

The profile runs once per control period (`control_period`, 5 ms = 200 Hz by default) and the
PD part is evaluated by MuJoCo at every physics step (a `general` actuator with gain kp and bias
-kp q - kv qd, so that implicitfast integrates the damping implicitly: an explicit kv = 2 N m s/rad on a
1.6e-3 kg m^2 leg is at the edge of stability at 1 ms). `Drive.update` therefore returns the
actuator input u with kp (u - q) - kv qd = the limited torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from .angles import TWO_PI, signed_difference
from .leg_commands import LegCommandSet
from .robot_geometry import CONTINUOUS_LEG_TORQUE_NM, MAX_LEG_VELOCITY, NUMBER_OF_LEGS, PEAK_LEG_TORQUE_NM


@dataclass(frozen=True)
class DriveParameters:
    """Gains and limits of the simulated drives (SI units)."""

    position_gain: float = 100.0  # N m / rad (docs/design-notes.md §3: the thesis' 20 sagged 3-4 deg)
    velocity_gain: float = 2.0  # N m s / rad
    hold_integral_gain: float = 200.0  # N m / (rad s), active while a leg is settled (holding)
    hold_integral_limit: float = 4.0  # N m
    max_following_error: float = 0.5  # rad
    default_acceleration: float = 1200.0  # rad/s^2 (the library's default profile)
    same_target_tolerance: float = math.radians(1.0)  # rad
    max_velocity: float = MAX_LEG_VELOCITY  # rad/s
    peak_torque: float = PEAK_LEG_TORQUE_NM  # N m
    continuous_torque: float = CONTINUOUS_LEG_TORQUE_NM  # N m
    thermal_time_constant: float = 2.7  # s (winding, from the drive's DCF)

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"drive parameter {name} must be finite and >= 0, got {value}")
        if self.continuous_torque > self.peak_torque:
            raise ValueError("continuous_torque must not exceed peak_torque")


class Drive:
    """One leg's drive: command intake, motion profile, torque loop and limits."""

    def __init__(self, parameters: DriveParameters, joint_angle: float = 0.0) -> None:
        self.parameters = parameters
        self.position_mode = False
        self.commanded_velocity = 0.0  # signed [rad/s]
        self.target = 0.0  # wrapped [rad]
        self.goal = 0.0  # unwrapped target of the reference [rad]
        self.acceleration = parameters.default_acceleration
        self.deceleration = parameters.default_acceleration
        self.reference = float(joint_angle)  # unwrapped [rad]
        self.reference_velocity = 0.0
        self.holding = False  # position mode: the reference has reached the goal
        self.integral = 0.0  # [N m]
        self.heat = 0.0  # filtered torque^2 [N^2 m^2]
        self.torque = 0.0  # last torque [N m]
        self.angle = float(joint_angle)  # last measured angle [rad, unwrapped]
        #: Power stage on. A disabled drive applies no torque (the leg turns freely) and, once
        #: enabled, holds where the leg is.
        self.enabled = True

    # ----------------------------------------------------------------- commands
    def command(self, pos: float, vel: float, acel: float, decel: float, new_acel_profile: bool,
                position_command: bool) -> None:
        """Apply one leg's LegCommand entries; non-finite values leave the command unchanged."""
        if not all(math.isfinite(value) for value in (pos, vel, acel, decel)):
            return
        if new_acel_profile:
            self.set_profile(acel, decel)
        velocity = max(-self.parameters.max_velocity, min(self.parameters.max_velocity, vel))
        if position_command:
            self._position_command(pos % TWO_PI, velocity)
        else:
            self.position_mode, self.commanded_velocity, self.holding = False, velocity, False

    def set_profile(self, acceleration: float, deceleration: float) -> None:
        """A new acceleration / deceleration [rad/s^2]; non-positive = the default profile."""
        default = self.parameters.default_acceleration
        self.acceleration = acceleration if acceleration > 0.0 else default
        self.deceleration = deceleration if deceleration > 0.0 else default

    def move_to(self, goal: float, speed: float) -> None:
        """Profile position to an unwrapped goal [rad] at speed [rad/s]: the EPOS's absolute
        target, which may be more than a turn away (the leg commands' form is `command`)."""
        if not (math.isfinite(goal) and math.isfinite(speed)):
            return
        speed = min(abs(speed), self.parameters.max_velocity)
        self.position_mode, self.target, self.goal, self.integral = True, goal % TWO_PI, float(goal), 0.0
        self.commanded_velocity = math.copysign(speed, goal - self.reference)
        self.holding = goal == self.reference or speed == 0.0
        if self.holding:
            self.goal = self.reference
            self.reference_velocity = 0.0

    def enable(self, enabled: bool) -> None:
        """Power stage on or off; switching it on holds the leg where it is."""
        if enabled and not self.enabled:
            self.reference, self.reference_velocity, self.integral = self.angle, 0.0, 0.0
            self.position_mode, self.goal, self.target, self.holding = True, self.angle, self.angle % TWO_PI, True
            self.commanded_velocity = 0.0
        self.enabled = enabled

    def _position_command(self, target: float, velocity: float) -> None:
        tolerance = self.parameters.same_target_tolerance
        if (self.position_mode and abs(signed_difference(target, self.target)) <= tolerance
                and math.copysign(1.0, velocity) == math.copysign(1.0, self.commanded_velocity)):
            self.commanded_velocity = velocity  # a re-sent command (or a new speed): keep the move
            return
        self.position_mode, self.target, self.commanded_velocity = True, target, velocity
        self.integral = 0.0
        offset = signed_difference(target, self.reference % TWO_PI)
        if abs(offset) <= tolerance or velocity == 0.0:
            # Already there (settle on the target, no full turn), or a zero-speed move (stay).
            self.goal = self.reference + (offset if abs(offset) <= tolerance else 0.0)
            self.reference, self.reference_velocity, self.holding = self.goal, 0.0, True
            return
        sense = 1.0 if velocity > 0.0 else -1.0
        self.goal = self.reference + sense * ((sense * offset) % TWO_PI)
        self.holding = False

    # ----------------------------------------------------------------- control period
    def update(self, dt: float, angle: float, velocity: float) -> float:
        """Advance the profile by dt; return the actuator input u (see the module docstring)."""
        parameters = self.parameters
        self.angle = angle
        if not self.enabled:  # no torque: u such that kp (u - q) - kv qd = 0
            self.reference, self.reference_velocity, self.integral, self.torque = angle, velocity, 0.0, 0.0
            return angle + parameters.velocity_gain * velocity / parameters.position_gain
        self._advance_profile(dt)
        # Settled: holding a reached target, or at velocity 0 with the reference stopped. A
        # settled leg keeps its reference and integrates the error; a moving one never leads
        # the leg by more than the following error (no wind-up when it is blocked).
        settled = self.holding if self.position_mode else (
            self.commanded_velocity == 0.0 and self.reference_velocity == 0.0)
        if settled:
            limit = parameters.hold_integral_limit
            error = self.reference - angle
            self.integral = max(-limit, min(limit, self.integral + parameters.hold_integral_gain * error * dt))
        else:
            lead = max(-parameters.max_following_error,
                       min(parameters.max_following_error, self.reference - angle))
            self.reference, self.integral = angle + lead, 0.0
        # The PD input holds for the coming period, whose end the profile has just reached: aim
        # at its middle, so that the held target neither leads nor lags the profile on average.
        target = self.reference - 0.5 * dt * self.reference_velocity
        torque = (parameters.position_gain * (target - angle)
                  + parameters.velocity_gain * (self.reference_velocity - velocity) + self.integral)
        if abs(velocity) >= parameters.max_velocity and torque * velocity > 0.0:
            torque = 0.0  # at the motor's top speed: no torque that would speed it up
        limit = parameters.continuous_torque if math.sqrt(self.heat) > parameters.continuous_torque \
            else parameters.peak_torque
        torque = max(-limit, min(limit, torque))
        if parameters.thermal_time_constant > 0.0:
            self.heat += (torque * torque - self.heat) * min(1.0, dt / parameters.thermal_time_constant)
        self.torque = torque
        return angle + (torque + parameters.velocity_gain * velocity) / parameters.position_gain

    def _advance_profile(self, dt: float) -> None:
        if self.position_mode and self.holding:
            return
        if self.position_mode:
            remaining = self.goal - self.reference
            # The discrete form of v = sqrt(2 a d): braking by a * dt per period still stops on the goal.
            braking_step = self.deceleration * dt
            braking_speed = braking_step * (math.sqrt(0.25 + 2.0 * abs(remaining) / (braking_step * dt)) - 0.5)
            desired = math.copysign(min(abs(self.commanded_velocity), braking_speed), remaining)
        else:
            remaining, desired = 0.0, self.commanded_velocity
        current = self.reference_velocity
        speeding_up = abs(desired) > abs(current) and desired * current >= 0.0
        rate = (self.acceleration if speeding_up else self.deceleration) * dt
        self.reference_velocity = current + max(-rate, min(rate, desired - current))
        step = self.reference_velocity * dt
        if self.position_mode and abs(remaining) <= abs(step) + 1e-12:
            self.reference, self.reference_velocity, self.holding = self.goal, 0.0, True
        else:
            self.reference += step


class LegDrives:
    """The six drives: leg commands in, actuator inputs out (index = leg - 1).

    Joint angles given to `update` and `reset` are unwrapped (as MuJoCo integrates them);
    commanded targets are in [0, 2*pi) as in every message.
    """

    def __init__(self, parameters: DriveParameters = DriveParameters(), count: int = NUMBER_OF_LEGS) -> None:
        self.parameters = parameters
        self.drives = [Drive(parameters) for _ in range(count)]

    def reset(self, joint_angles: Sequence[float]) -> None:
        """Drives enabled at the legs' current angles, velocity 0 (holding where they are)."""
        self.drives = [Drive(self.parameters, float(angle)) for angle in joint_angles]

    def command(self, command: LegCommandSet) -> None:
        """Each drive takes its own leg's entries (index = leg - 1) of a six-leg command."""
        for index, drive in enumerate(self.drives):
            drive.command(command.pos[index], command.vel[index], command.acel[index], command.decel[index],
                          command.new_acel_profile[index], command.position_command[index])

    def update(self, dt: float, joint_angles: Sequence[float], joint_velocities: Sequence[float]) -> list[float]:
        return [drive.update(dt, angle, velocity)
                for drive, angle, velocity in zip(self.drives, joint_angles, joint_velocities)]

    @property
    def torques(self) -> list[float]:
        return [drive.torque for drive in self.drives]

