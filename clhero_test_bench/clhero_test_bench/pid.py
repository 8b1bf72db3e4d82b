"""The bench's PID (thesis 11.3, Fig. 11.14): the robot's distance from the bench's centre in, the
belt's speed out.

Plain Python on the caller's clock. Three choices make it safe on a belt a robot stands on:
- derivative on the measurement, not on the error, and none on the first sample: a start, a
  reset or a changed set-point gives no kick;
- the output is clamped to its limits and the integral grows only while the output is not
  pushed further into the limit it is at (conditional integration): a robot held against the
  belt's top speed, or standing behind the centre with the belt stopped, winds nothing up;
- a time step that is not positive (a repeated or reordered sample) changes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional


@dataclass(frozen=True)
class PidGains:
    """Proportional [1/s], integral [1/s^2] and derivative [1] gains: belt speed [m/s] per metre
    of error, per metre-second, per metre per second."""

    proportional: float
    integral: float = 0.0
    derivative: float = 0.0

    def __post_init__(self) -> None:
        for name in ("proportional", "integral", "derivative"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"the PID's {name} gain must be finite and not negative, got {value}")


@dataclass(frozen=True)
class OutputLimits:
    """The output's range [m/s]."""

    lowest: float
    highest: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lowest) and math.isfinite(self.highest) and self.lowest < self.highest):
            raise ValueError(f"output limits must be finite with lowest < highest, got {self.lowest}, {self.highest}")

    def clamp(self, value: float) -> float:
        return min(self.highest, max(self.lowest, value))


class Pid:
    """error = measurement - target (positive: the robot is ahead of the centre, the belt must
    carry it back faster); output = Kp e + Ki integral(e) + Kd d(measurement)/dt, clamped (the
    derivative of the measurement: that of the error when the target holds still)."""

    def __init__(self, gains: PidGains, limits: OutputLimits) -> None:
        self.gains = gains
        self.limits = limits
        self.reset()

    def reset(self) -> None:
        """Forget the past: the next update starts from a zero integral and no derivative."""
        self.integral = 0.0
        self._last_time: Optional[float] = None
        self._last_measurement: Optional[float] = None
        self.output = self.limits.clamp(0.0)

    def set_gains(self, gains: PidGains) -> None:
        """New gains from the next update on; the integral's contribution is kept (bumpless). The
        integral only runs while its gain is positive, so turning it on starts it from zero."""
        if self.gains.integral > 0.0 and gains.integral > 0.0:
            self.integral *= self.gains.integral / gains.integral
        else:
            self.integral = 0.0
        self.gains = gains

    def set_limits(self, limits: OutputLimits) -> None:
        self.limits = limits
        self.output = limits.clamp(self.output)

    def update(self, now: float, measurement: float, target: float = 0.0) -> float:
        """The output for a measurement taken at `now` [s]."""
        if not (math.isfinite(now) and math.isfinite(measurement) and math.isfinite(target)):
            raise ValueError(f"a PID sample must be finite, got t={now}, measurement={measurement}, target={target}")
        error = measurement - target
        if self._last_time is None:
            derivative, step = 0.0, 0.0  # the first sample: nothing to differentiate or integrate over
        else:
            step = now - self._last_time
            if step <= 0.0:
                return self.output  # a repeated or reordered sample: nothing new
            derivative = (measurement - self._last_measurement) / step
        gains = self.gains

        def law(integral: float) -> float:
            return gains.proportional * error + gains.integral * integral + gains.derivative * derivative

        unclamped = law(self.integral)
        saturated_high = unclamped >= self.limits.highest and error > 0.0
        saturated_low = unclamped <= self.limits.lowest and error < 0.0
        if gains.integral > 0.0 and not (saturated_high or saturated_low):
            self.integral += error * step
            unclamped = law(self.integral)
        self._last_time, self._last_measurement = now, measurement
        self.output = self.limits.clamp(unclamped)
        return self.output
