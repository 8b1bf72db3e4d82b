"""The odometry against motion capture on the bench (thesis ch. 8, indoor scenario 1, Table 8.6):
the robot's travel over the belt, and the errors of an odometry's estimate of it over a trial.

On the bench the robot walks on a belt that carries it back, so what it walked is what the
cameras see it move plus what the belt ran meanwhile: travel(t) = x(t) - x(begin) + belt(t) -
belt(begin), with the belt's run the integral of its speed (the bench has no encoder: the drive
reports its speed and that integral as belt/state's travel; the simulation its strip's own). The leg odometry estimates the same travel from the legs. Over
a trial both are compared along the robot's heading at the trial's start, at each estimate: the
mean squared error and the largest error, and the final error and distances.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Callable, Sequence


@dataclass(frozen=True)
class Sample:
    """A time [s] and a planar pose [m, m, rad] (a capture or an estimate)."""

    time: float
    x: float
    y: float
    yaw: float = 0.0


@dataclass(frozen=True)
class TrialErrors:
    capture_distance_m: float  # what the robot walked, by capture and belt
    odometry_distance_m: float  # what the odometry says it walked
    mse_m2: float  # mean squared error of the travel over the trial's estimates
    max_error_m: float
    final_error_m: float
    samples: int

    @property
    def distance_error_percent(self) -> float:
        """|odometry - capture| / capture, as the thesis gives it (1.97 %)."""
        return 100.0 * abs(self.odometry_distance_m - self.capture_distance_m) / self.capture_distance_m


class BeltRun:
    """How far the belt ran [m] from its first state to a time: the trapezoidal integral of its
    (time, speed) states, the last speed held after the last state. Built once, asked in log time."""

    def __init__(self, states: Sequence[tuple[float, float]]) -> None:
        self.states = list(states)
        self.times = [time for time, _ in self.states]
        self.cumulative = [0.0]
        for (t0, v0), (t1, v1) in zip(self.states, self.states[1:]):
            self.cumulative.append(self.cumulative[-1] + 0.5 * (v0 + v1) * (t1 - t0))

    def __call__(self, until: float) -> float:
        states = self.states
        if not states or until <= states[0][0]:
            return 0.0
        index = bisect.bisect_right(self.times, until) - 1
        t0, v0 = states[index]
        if index + 1 >= len(states):
            return self.cumulative[index] + v0 * (until - t0)
        t1, v1 = states[index + 1]
        v_end = v0 + (v1 - v0) * (until - t0) / (t1 - t0) if t1 > t0 else v1
        return self.cumulative[index] + 0.5 * (v0 + v_end) * (until - t0)


def belt_run(states: Sequence[tuple[float, float]], until: float) -> float:
    """BeltRun(states)(until), for one question."""
    return BeltRun(states)(until)


class Track:
    """Samples in time order, interpolated at any time in log time (built once)."""

    def __init__(self, samples: Sequence[Sample]) -> None:
        self.samples = list(samples)
        self.times = [sample.time for sample in self.samples]

    def at(self, time: float) -> Sample:
        return _interpolated(self.samples, self.times, time)


def interpolated(samples: Sequence[Sample], time: float) -> Sample:
    """The sample at `time`, linear between the two around it (held beyond the ends)."""
    return _interpolated(samples, [sample.time for sample in samples], time)


def _interpolated(samples: Sequence[Sample], times: Sequence[float], time: float) -> Sample:
    index = bisect.bisect_left(times, time)
    if index == 0:
        return samples[0]
    if index >= len(samples):
        return samples[-1]
    before, after = samples[index - 1], samples[index]
    share = (time - before.time) / (after.time - before.time) if after.time > before.time else 1.0
    yaw = before.yaw + share * math.remainder(after.yaw - before.yaw, 2.0 * math.pi)
    return Sample(time, before.x + share * (after.x - before.x), before.y + share * (after.y - before.y), yaw)


def along(start: Sample, later: Sample, heading: float) -> float:
    """The displacement from start to later along a heading [m]."""
    return (later.x - start.x) * math.cos(heading) + (later.y - start.y) * math.sin(heading)


class TravelTrack:
    """How far the belt had run at a time, from (time, travel) states (belt/state's travel),
    linear between them."""

    def __init__(self, states: Sequence[tuple[float, float]]) -> None:
        self.states = list(states)
        self.times = [time for time, _ in self.states]

    def __call__(self, time: float) -> float:
        index = bisect.bisect_left(self.times, time)
        if index == 0:
            return self.states[0][1]
        if index >= len(self.states):
            return self.states[-1][1]
        (t0, r0), (t1, r1) = self.states[index - 1], self.states[index]
        return r0 + (r1 - r0) * (time - t0) / (t1 - t0) if t1 > t0 else r1


def trial_errors(estimates: Sequence[Sample], captures: Sequence[Sample], belt: Callable[[float], float],
                 begin: float, end: float) -> TrialErrors:
    """The odometry's estimates against the captured travel on the belt between begin and end
    [s], along the robot's captured heading at begin; belt(t): how far the belt had run at t
    (BeltRun of its speeds, or TravelTrack of its reported travel). A capture after `end` is not
    the trial's (on the bench the robot is put back on the centre for the next trial at once): an
    estimate at the end is compared with the last capture before it, never interpolated towards
    one taken after the robot was moved."""
    inside = [estimate for estimate in estimates if begin <= estimate.time <= end]
    if len(inside) < 2:
        raise ValueError(f"a trial needs two estimates or more between {begin:.3f} and {end:.3f} s, got {len(inside)}")
    captured, ran = Track([capture for capture in captures if capture.time <= end]), belt
    start_capture = captured.at(begin)
    start_estimate = interpolated(estimates, begin)
    heading = start_capture.yaw
    belt_at_begin = ran(begin)
    errors = []
    for estimate in inside:
        travelled = along(start_capture, captured.at(estimate.time), heading) + ran(estimate.time) - belt_at_begin
        estimated = along(start_estimate, estimate, start_estimate.yaw)
        errors.append((estimated, travelled))
    squared = [(estimated - travelled) ** 2 for estimated, travelled in errors]
    final_estimated, final_travelled = errors[-1]
    return TrialErrors(final_travelled, final_estimated, sum(squared) / len(squared), math.sqrt(max(squared)),
                       abs(final_estimated - final_travelled), len(errors))


@dataclass(frozen=True)
class PathErrors:
    """An odometry against capture over a circuit on flat ground (scenario 2)."""

    capture_length_m: float
    odometry_length_m: float
    final_position_error_m: float
    final_yaw_error_rad: float
    max_position_error_m: float

    @property
    def final_error_percent(self) -> float:
        return 100.0 * self.final_position_error_m / self.capture_length_m


#: A path's length is summed over samples this far apart [s]: summed capture to capture (8 ms),
#: the capture noise alone would add millimetres per second.
PATH_SAMPLING_S = 0.1


def path_length(samples: Sequence[Sample], interval_s: float = PATH_SAMPLING_S) -> float:
    kept = samples[:1]
    for sample in samples[1:]:
        if sample.time - kept[-1].time >= interval_s:
            kept.append(sample)
    if samples and kept[-1] is not samples[-1]:
        kept.append(samples[-1])
    return sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(kept, kept[1:]))


def path_errors(estimates: Sequence[Sample], captures: Sequence[Sample], begin: float, end: float) -> PathErrors:
    """Both in the same frame (the odometry reset to the captured pose at begin)."""
    inside = [estimate for estimate in estimates if begin <= estimate.time <= end]
    captured = [capture for capture in captures if begin <= capture.time <= end]
    if len(inside) < 2 or len(captured) < 2:
        raise ValueError(f"a circuit needs estimates and captures between {begin:.3f} and {end:.3f} s")
    track = Track(captures)
    distances = [math.hypot(estimate.x - truth.x, estimate.y - truth.y)
                 for estimate in inside for truth in (track.at(estimate.time),)]
    final_truth = track.at(inside[-1].time)
    return PathErrors(path_length(captured), path_length(inside), distances[-1],
                      abs(math.remainder(inside[-1].yaw - final_truth.yaw, 2.0 * math.pi)), max(distances))
