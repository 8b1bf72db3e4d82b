"""What a simulated robot's observer records and its task verbs return: poses, leg samples, state
entries, walk / turn / crossing results (plain records, no ROS)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from nav_msgs.msg import Odometry

from clhero_core.angles import signed_difference, yaw_from_quaternion
from clhero_core.ros.messages import stamp_seconds


class TaskFailed(RuntimeError):
    """A task verb (stand_up, walk, turn, lay_down) was refused or did not finish in time."""


@dataclass(frozen=True)
class PoseSample:
    time: float  # sim time [s]
    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float

    def moved_to(self, later: "PoseSample") -> tuple[float, float]:
        """(along, across) [m]: the displacement to a later pose, along this pose's heading and
        across it (positive = to the left)."""
        dx, dy = later.x - self.x, later.y - self.y
        cos_yaw, sin_yaw = math.cos(self.yaw), math.sin(self.yaw)
        return dx * cos_yaw + dy * sin_yaw, -dx * sin_yaw + dy * cos_yaw

    @property
    def tilt(self) -> float:
        """How far the chassis leans [rad]: the larger of |roll| and |pitch|."""
        return max(abs(self.roll), abs(self.pitch))


@dataclass(frozen=True)
class LegSample:
    time: float
    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    efforts: tuple[float, ...]


@dataclass(frozen=True)
class CommandSample:
    time: float  # the command interface's stamp (sim time)
    source_pattern: str  # "" for the command interface's own halts (stop, e-stop, silent pattern)
    velocities: tuple[float, ...]
    position_command: tuple[bool, ...]


@dataclass(frozen=True)
class StateEntry:
    time: float  # sim time of the pattern's state change
    pattern: str
    state: int


class StateChanges:
    """A pattern's state entries out of its pattern_state stream: the pattern republishes its
    state as a heartbeat, and only a change is an entry (live and from a recording alike)."""

    def __init__(self) -> None:
        self._last_state: dict[str, int] = {}

    def is_entry(self, pattern: str, state: int) -> bool:
        """True when state is new for the pattern (and remembered as its state); False for a heartbeat."""
        if self._last_state.get(pattern) == state:
            return False
        self._last_state[pattern] = state
        return True


def uninterrupted_cycles(entries: Sequence[StateEntry], pattern: str, first_phase: int, phases: Sequence[int],
                         cycles: int) -> tuple[StateEntry, StateEntry] | None:
    """The first and last entries into `first_phase` of the first `cycles` whole cycles that the
    pattern walked without a break, each run's first cycle (from standing) left out; None when
    no run has them yet. A run ends where the pattern enters a state outside `phases` (it was
    started again) or another pattern enters a state (a front end stood the robot up on silence,
    say): a cycle across a break measures the break, not the gait."""
    run: list[StateEntry] = []
    for entry in sorted(entries, key=lambda item: item.time):
        if entry.pattern != pattern or entry.state not in phases:
            run = []
        elif entry.state == first_phase:
            run.append(entry)
            if len(run) >= cycles + 2:
                return run[1], run[cycles + 1]
    return None


@dataclass(frozen=True)
class WalkResult:
    """What one walk task did: ground truth at the first and last counted phase entries."""

    cycles: int
    begin_time: float  # sim time of the start order [s]
    start: PoseSample  # at the first entry of the gait's first phase (TripodState.FIRST_PHASE)
    end: PoseSample  # `cycles` entries of the first phase later

    @property
    def duration_s(self) -> float:
        return self.end.time - self.start.time

    @property
    def distance_m(self) -> float:
        """Distance along the heading the walk started with [m]."""
        return self.start.moved_to(self.end)[0]

    @property
    def drift_m(self) -> float:
        """Drift across the heading the walk started with [m] (positive = to the left)."""
        return self.start.moved_to(self.end)[1]


@dataclass(frozen=True)
class TurnResult:
    direction: str
    begin_time: float
    start: PoseSample
    end: PoseSample  # after the turn stopped and the robot settled
    yaw_turned_rad: float  # unwrapped, positive = counter-clockwise (left)


@dataclass(frozen=True)
class CrossingResult:
    """A pattern walking the robot towards a world x (over a terrain feature): how far it got."""

    pattern: str
    goal_x_m: float
    reached: bool  # the chassis centre passed goal_x_m
    fell: bool  # rolled or pitched past the limit on the way
    start: PoseSample  # at the start order
    end: PoseSample  # when it reached, fell or ran out of time
    max_tilt_rad: float  # largest |roll| or |pitch| on the way

    @property
    def average_speed_m_per_s(self) -> float:
        """Speed along x from the start order to the end [m/s] (stand-up and positioning included)."""
        duration = self.end.time - self.start.time
        return (self.end.x - self.start.x) / duration if duration > 0.0 else math.nan


def crossing_result(pattern: str, goal_x: float, max_tilt_rad: float, start: PoseSample,
                    walked: Sequence[PoseSample]) -> CrossingResult:
    """How a crossing ended: at the first pose past the goal (reached) or tilted past the limit
    (fell), else at the last pose. Judged on the way, not at the last pose: a body that rocks
    back a little after passing the goal (the halt comes later) has still reached it."""
    walked = list(walked) or [start]
    end = next((pose for pose in walked if pose.x >= goal_x or pose.tilt > max_tilt_rad), walked[-1])
    largest_tilt = max(pose.tilt for pose in walked if pose.time <= end.time)
    return CrossingResult(pattern, goal_x, end.x >= goal_x, largest_tilt > max_tilt_rad, start, end, largest_tilt)


def unwrap_yaw_change(poses: Sequence[PoseSample]) -> float:
    """Total yaw change [rad] along a sequence of samples (unwrapped)."""
    return sum(signed_difference(after.yaw, before.yaw) for before, after in zip(poses, poses[1:]))


def nearest_pose(poses: Sequence[PoseSample], sim_time: float) -> PoseSample:
    """The sample nearest to a sim time (poses: not empty)."""
    return min(poses, key=lambda sample: abs(sample.time - sim_time))


def pose_from_odometry(message: Odometry) -> PoseSample:
    position, q = message.pose.pose.position, message.pose.pose.orientation
    roll = math.atan2(2.0 * (q.w * q.x + q.y * q.z), 1.0 - 2.0 * (q.x * q.x + q.y * q.y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (q.w * q.y - q.z * q.x))))
    return PoseSample(stamp_seconds(message.header.stamp), position.x, position.y, position.z, roll, pitch,
                      yaw_from_quaternion(q.w, q.x, q.y, q.z))
