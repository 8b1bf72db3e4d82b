"""The simulated test bench's belt motor (terrain.TreadmillWorld; thesis 11.1.3): what the belt
runs at, from the set-points bench_control sends, on the simulation's clock.

A set-point carries the capture stamp of the motion-capture pose it was computed from, and acts
`set_point_delay_s` after that stamp (the bench's own reaction: a Firmata write and the driver's
PWM). In lockstep that makes the belt the same on every run: once bench_control has answered a
first time, the physics does not step past a capture's due time until the set-point of that
capture has come (await_set_points), as it does for the legs' commands; running free, a set-point
acts at its due time or, if that has passed, at once. Silence is a fault: a belt whose set-point
is older than `set_point_timeout_s` of sim time ramps to a stop. The speed follows its target
within the motor's acceleration and its top speed (the world's).
"""

from __future__ import annotations

import bisect
import math
import threading
from collections import deque
from dataclasses import dataclass
from typing import Optional

from clhero_core.ramp import SpeedRamp
from clhero_core.silence_watchdog import SilenceWatchdog

from .terrain import TreadmillWorld


@dataclass(frozen=True)
class TreadmillSettings:
    set_point_timeout_s: float  # [s of sim time]
    set_point_delay_s: float  # [s of sim time] after the capture stamp
    lockstep: bool
    #: bench_control is part of the stack: in lockstep its set-points are awaited from the first
    #: capture on (else from its first set-point, which a run may hear at different sim times).
    expected: bool = False


class Treadmill:
    """Thread-safe: set_point comes from the executor, the rest from the physics thread."""

    def __init__(self, world: TreadmillWorld, settings: TreadmillSettings) -> None:
        self.world, self.settings = world, settings
        self.ramp = SpeedRamp(world.acceleration_mps2)
        self.watchdog = SilenceWatchdog(settings.set_point_timeout_s)
        self.target = 0.0
        self._condition = threading.Condition()
        self._due: list[tuple[float, int, float]] = []  # (due time, arrival index, speed)
        self._arrivals = 0
        self._awaited: deque[float] = deque()  # capture stamps published, their set-point not come yet
        self.answered = settings.expected  # bench_control is waited for (in lockstep)
        self.set_points = 0

    def captured(self, stamp: float) -> None:
        """A robot pose with this capture stamp went out: its set-point is owed (lockstep)."""
        if self.settings.lockstep:
            with self._condition:
                if self.answered:
                    self._awaited.append(stamp)

    def set_point(self, speed: float, capture_stamp: float, now: float) -> str:
        """A set-point [m/s] computed from the capture at capture_stamp, heard at sim time now;
        '' when taken, else why not (nothing changes)."""
        if not math.isfinite(speed) or speed < 0.0:
            return f"refused: a belt set-point is finite and 0 or more, got {speed}"
        if speed > self.world.max_speed_mps:
            return f"refused: {speed:.3f} m/s is beyond the belt's {self.world.max_speed_mps:.3f} m/s"
        due = capture_stamp + self.settings.set_point_delay_s if capture_stamp > 0.0 else now
        with self._condition:
            bisect.insort(self._due, (max(due, now) if not self.settings.lockstep else due, self._arrivals, speed))
            self._arrivals += 1
            self.set_points += 1
            while self._awaited and self._awaited[0] <= capture_stamp:
                self._awaited.popleft()
            self.answered = True
            self._condition.notify_all()
        return ""

    def owed_before(self, until: float) -> Optional[float]:
        """The oldest capture whose set-point is due by `until` and has not come; None when none."""
        with self._condition:
            if self._awaited and self._awaited[0] + self.settings.set_point_delay_s <= until:
                return self._awaited[0]
            return None

    def await_set_points(self, until: float, timeout_wall_s: float) -> bool:
        """Wait until no set-point due by `until` is owed (lockstep); False when timeout_wall_s
        passed first."""
        with self._condition:
            return self._condition.wait_for(lambda: not self._awaited or self._awaited[0] +
                                            self.settings.set_point_delay_s > until, timeout_wall_s)

    def give_up(self) -> None:
        """bench_control does not answer: nothing is owed any more (the belt stops on its
        set-point's silence) until it answers again, when it is waited for again."""
        with self._condition:
            self._awaited.clear()
            self.answered = False

    def speed(self, now: float) -> float:
        """The belt's speed at sim time now [m/s]: the due set-points taken, the silence checked,
        the ramp stepped."""
        with self._condition:
            while self._due and self._due[0][0] <= now:
                _, _, self.target = self._due.pop(0)
                self.watchdog.feed(now)
        if self.watchdog.expired(now) or self.watchdog.tripped:
            self.target = 0.0
        return self.ramp.step(now, self.target)

    @property
    def silent(self) -> bool:
        return self.watchdog.tripped
