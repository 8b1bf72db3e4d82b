"""The bench's belt (thesis 11.1.2-11.1.3): its speed against the motor's, the PWM duty that
drives it, and the drive that ramps it within the motor's acceleration.

The drum has an external diameter of 50 mm and the pulleys are 1:1, so the motor turns at
v / (2 pi R_drum) * 60 rpm: 763.94 rpm at the bench's 2 m/s (eq. 11.13). The belt was sized for
2 m/s^2 without slip (11.1.3). The XY-14AS driver takes a PWM duty of 0.1 % to 100 % as its
speed set-point; the speed a duty gives is not linear (friction, the belt's load), so it is a
measured table (docs/test-bench.md "Calibrating the belt").
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Sequence

from clhero_core.ramp import SpeedRamp
from clhero_core.silence_watchdog import SilenceWatchdog

#: The drum's external radius [m] (50 mm diameter, 11.1.2).
DRUM_RADIUS_M = 0.025
#: Motor pulley turns per drum turn (1:1, 11.1.2).
PULLEY_RATIO = 1.0
#: The bench's top speed [m/s] and the acceleration its motor was chosen for [m/s^2] (11.1.3).
MAX_BELT_SPEED = 2.0
MAX_BELT_ACCELERATION = 2.0
#: The XY-14AS driver's effective duty range [fraction of the period] (11.1.3): below its
#: lowest duty the motor does not turn, so a lower set-point is a stop (duty 0).
MIN_DRIVER_DUTY = 0.001
MAX_DRIVER_DUTY = 1.0


def motor_rpm(belt_speed: float, drum_radius: float = DRUM_RADIUS_M, pulley_ratio: float = PULLEY_RATIO) -> float:
    """The motor's speed [rpm] that moves the belt at belt_speed [m/s] (thesis eq. 11.13)."""
    return belt_speed / (2.0 * math.pi * drum_radius) * 60.0 * pulley_ratio


@dataclass(frozen=True)
class DutyCalibration:
    """Measured pairs of belt speed [m/s] and PWM duty [0..1], both strictly increasing from the
    driver's lowest duty; between two pairs the duty is interpolated linearly."""

    speeds: tuple[float, ...]
    duties: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.speeds) != len(self.duties) or len(self.speeds) < 2:
            raise ValueError(f"a duty calibration needs two or more (speed, duty) pairs of equal length, got "
                             f"{len(self.speeds)} speeds and {len(self.duties)} duties")
        for name, values in (("speeds", self.speeds), ("duties", self.duties)):
            if not all(math.isfinite(value) for value in values):
                raise ValueError(f"the calibration's {name} must be finite, got {list(values)}")
            if any(later <= earlier for earlier, later in zip(values, values[1:])):
                raise ValueError(f"the calibration's {name} must increase strictly, got {list(values)}")
        if self.speeds[0] < 0.0:
            raise ValueError(f"the calibration's speeds start at 0 or above, got {self.speeds[0]}")
        if self.duties[0] < MIN_DRIVER_DUTY or self.duties[-1] > MAX_DRIVER_DUTY:
            raise ValueError(f"the calibration's duties must lie in the driver's range [{MIN_DRIVER_DUTY}, "
                             f"{MAX_DRIVER_DUTY}], got {self.duties[0]} .. {self.duties[-1]}")

    @classmethod
    def from_lists(cls, speeds: Sequence[float], duties: Sequence[float]) -> "DutyCalibration":
        return cls(tuple(float(value) for value in speeds), tuple(float(value) for value in duties))

    @property
    def max_speed(self) -> float:
        """The fastest calibrated speed [m/s]: a faster set-point is clamped to it."""
        return self.speeds[-1]

    def duty(self, speed: float) -> float:
        """The duty for a belt speed [m/s]: 0 (stopped) below the first calibrated speed or for a
        speed that is not positive; the last duty at and beyond the fastest."""
        if not math.isfinite(speed):
            raise ValueError(f"a belt speed must be finite, got {speed}")
        if speed <= 0.0 or speed < self.speeds[0]:
            return 0.0
        return _between(self.speeds, self.duties, speed)

    def speed(self, duty: float) -> float:
        """The belt speed a duty gives [m/s] (the table read backwards): the belt's speed as far
        as the bench knows it, which has no encoder."""
        if duty < self.duties[0]:
            return 0.0
        return _between(self.duties, self.speeds, duty)


def _between(xs: Sequence[float], ys: Sequence[float], x: float) -> float:
    """y at x on the increasing table (xs, ys), linear between its points, the last y beyond."""
    if x >= xs[-1]:
        return ys[-1]
    upper = bisect.bisect_right(xs, x)
    lower = upper - 1
    share = (x - xs[lower]) / (xs[upper] - xs[lower])
    return ys[lower] + share * (ys[upper] - ys[lower])


@dataclass(frozen=True)
class BeltStep:
    duty: float  # the PWM duty to write [0..1]
    speed: float  # the ramped speed it stands for [m/s]
    silent: bool  # the set-point is stale: the belt is ramping to a stop
    travel: float  # how far the belt has run since the drive started [m] (the speed's integral)


class BeltDrive:
    """The belt motor's side: the newest set-point, fresh for `set_point_timeout_s`, ramped at the
    motor's acceleration and turned into a duty by the calibration. On silence the target is 0."""

    def __init__(self, calibration: DutyCalibration, acceleration: float, set_point_timeout_s: float) -> None:
        self.calibration = calibration
        self.ramp = SpeedRamp(acceleration)
        self.watchdog = SilenceWatchdog(set_point_timeout_s)
        self.target = 0.0
        self.travel = 0.0
        self._last: tuple[float, float] | None = None  # (time, speed) of the last step

    def set_point(self, speed: float, now: float) -> str:
        """Take a set-point [m/s] heard at `now`; '' when taken as it is, else what was done or why
        it was refused (a refused one changes nothing)."""
        if not math.isfinite(speed):
            return f"refused: a belt speed must be finite, got {speed}"
        if speed < 0.0:
            return f"refused: the belt runs one way, a set-point is 0 or more, got {speed:+.3f} m/s"
        self.watchdog.feed(now)
        self.target = min(speed, self.calibration.max_speed)
        if speed > self.calibration.max_speed:
            return (f"clamped: {speed:.3f} m/s is beyond the calibrated {self.calibration.max_speed:.3f} m/s")
        return ""

    def step(self, now: float) -> BeltStep:
        self.watchdog.expired(now)
        silent = self.watchdog.tripped or self.watchdog.last_fed is None
        speed = self.ramp.step(now, 0.0 if silent else self.target)
        if self._last is not None and now > self._last[0]:
            self.travel += 0.5 * (self._last[1] + speed) * (now - self._last[0])
        self._last = (now, speed)
        return BeltStep(self.calibration.duty(speed), speed, silent, self.travel)
