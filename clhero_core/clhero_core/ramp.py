"""A speed that follows its target within an acceleration: the test bench's belt, driven on the
robot's bench (clhero_test_bench.belt_drive) and in MuJoCo (clhero_sim_control's treadmill), and
its set-point (clhero_test_bench.bench_core). Plain Python on the caller's clock."""

from __future__ import annotations

import math


class SpeedRamp:
    """A set-point that follows its target at no more than `acceleration` [m/s^2], on the
    caller's clock; the first value starts from `initial` (a stopped belt), never jumps."""

    def __init__(self, acceleration: float, initial: float = 0.0) -> None:
        self.set_acceleration(acceleration)
        self.value = initial
        self._last_time: float | None = None

    def set_acceleration(self, acceleration: float) -> None:
        if not (math.isfinite(acceleration) and acceleration > 0.0):
            raise ValueError(f"a ramp's acceleration must be positive and finite, got {acceleration}")
        self.acceleration = acceleration

    def step(self, now: float, target: float) -> float:
        """The ramped value at `now` towards `target`; a time that does not advance keeps it."""
        if self._last_time is not None and now > self._last_time:
            largest_change = self.acceleration * (now - self._last_time)
            self.value += max(-largest_change, min(largest_change, target - self.value))
        if self._last_time is None or now > self._last_time:
            self._last_time = now
        return self.value

    def stopped(self) -> bool:
        return self.value == 0.0
