"""The bench's control (thesis 11.3): the robot kept at the centre of the belt by the belt's speed.

Plain Python on the caller's clock (the node's: sim time in simulation). Each step takes the
newest poses of the two trackables, and gives the belt's speed set-point:
- no pose of either yet: the belt stays stopped (WAITING);
- both fresh, the robot in the capture volume and in the safe zone: the PID on the robot's x on
  the bench, ramped within the belt's acceleration (RUNNING);
- a pose stream silent for its timeout, the robot outside the capture volume or the safe zone:
  the belt ramps to a stop and the fault is held, with its reason, until reset() (which refuses
  while the fault's cause is still there). Silence is a fault (docs/design-notes.md §6).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Optional

from clhero_core.ramp import SpeedRamp
from clhero_core.silence_watchdog import SilenceWatchdog

from .centring import TrackedPose, Zone, position_on_bench
from .pid import OutputLimits, Pid, PidGains


class BenchState(enum.Enum):
    WAITING = "waiting"    # not both trackables heard yet: belt stopped
    RUNNING = "running"    # the PID drives the belt
    FAULT = "fault"        # stopping or stopped for a reason, until reset


@dataclass(frozen=True)
class BenchSettings:
    gains: PidGains
    limits: OutputLimits  # the belt's speed range [m/s] (it runs one way: lowest 0)
    acceleration: float  # the belt's largest acceleration, also when it stops [m/s^2]
    pose_timeout_s: float  # a trackable silent for longer is a fault [s]
    safe_zone: Zone  # around the bench's centre, in its frame
    capture_volume: Zone  # around the capture system's origin, in its frame
    target_x: float = 0.0  # where on the bench the robot is kept [m] (0: the centre)


@dataclass(frozen=True)
class BeltOrder:
    """One step's result: the belt's set-point and why."""

    speed: float  # [m/s]
    state: BenchState
    reason: str  # the fault's reason ('' unless FAULT)
    error: Optional[float]  # the robot's x on the bench minus the target [m]; None without poses
    robot_on_bench: Optional[tuple[float, float, float]]  # [m], in the bench's frame


class BenchControl:
    def __init__(self, settings: BenchSettings) -> None:
        self.settings = settings
        self.pid = Pid(settings.gains, settings.limits)
        self.ramp = SpeedRamp(settings.acceleration)
        self.watchdogs = {name: SilenceWatchdog(settings.pose_timeout_s) for name in ("robot", "bench")}
        self.poses: dict[str, Optional[TrackedPose]] = {"robot": None, "bench": None}
        self.fault = ""

    def apply(self, settings: BenchSettings) -> None:
        """New settings (parameters set at run time), from the next step on."""
        self.settings = settings
        self.pid.set_gains(settings.gains)
        self.pid.set_limits(settings.limits)
        self.ramp.set_acceleration(settings.acceleration)
        for watchdog in self.watchdogs.values():
            watchdog.set_timeout(settings.pose_timeout_s)

    def pose(self, trackable: str, pose: TrackedPose, now: float) -> None:
        """A pose of 'robot' or 'bench' heard at `now` (the receiver's clock)."""
        self.poses[trackable] = pose
        self.heard(trackable, now)

    def heard(self, trackable: str, now: float) -> None:
        """The trackable's stream spoke at `now` (the receiver's clock): it is fresh."""
        self.watchdogs[trackable].feed(now)

    def frame(self, robot: TrackedPose, bench: TrackedPose) -> BeltOrder:
        """One capture frame (the two trackables at one instant): the step at its time."""
        self.poses["robot"], self.poses["bench"] = robot, bench
        return self.step(robot.stamp)

    def silent(self, now: float) -> bool:
        """A trackable is silent now (the belt must stop, though no frame comes to say so)."""
        for watchdog in self.watchdogs.values():
            watchdog.expired(now)
        return any(watchdog.tripped for watchdog in self.watchdogs.values())

    def cause(self, now: float) -> tuple[str, Optional[tuple[float, float, float]]]:
        """Why the belt must not run now ('' when it may), and the robot's place on the bench."""
        for name, watchdog in self.watchdogs.items():
            watchdog.expired(now)
            if watchdog.tripped:
                return f"the {name} trackable's pose is silent (more than {self.settings.pose_timeout_s:.3f} s)", None
        robot, bench = self.poses["robot"], self.poses["bench"]
        if robot is None or bench is None:
            return "", None
        outside = self.settings.capture_volume.why_outside(robot.position[0], robot.position[1],
                                                           "the robot left the capture volume")
        if outside:
            return outside, None
        on_bench = position_on_bench(robot, bench)
        return self.settings.safe_zone.why_outside(on_bench[0], on_bench[1], "the robot left the safe zone"), on_bench

    def step(self, now: float) -> BeltOrder:
        cause, on_bench = self.cause(now)
        if cause and not self.fault:
            self.fault = cause
        if self.fault:
            self.pid.reset()
            return BeltOrder(self.ramp.step(now, 0.0), BenchState.FAULT, self.fault, None, on_bench)
        if on_bench is None:
            self.pid.reset()
            return BeltOrder(self.ramp.step(now, 0.0), BenchState.WAITING, "", None, None)
        error = on_bench[0] - self.settings.target_x
        wanted = self.pid.update(now, on_bench[0], self.settings.target_x)
        return BeltOrder(self.ramp.step(now, wanted), BenchState.RUNNING, "", error, on_bench)

    def reset(self, now: float) -> str:
        """Clear a held fault; '' when cleared, else why not (its cause is still there)."""
        cause, _ = self.cause(now)
        if cause:
            return f"the fault cannot be cleared: {cause}"
        self.fault = ""
        self.pid.reset()
        return ""
