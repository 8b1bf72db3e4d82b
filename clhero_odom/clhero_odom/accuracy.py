"""How far an odometry estimate is from the ground truth (the accuracy benchmark, the walk report
and the end-to-end tests all measure it the same way).

Both trajectories are sequences of samples with `time` [s], `x`, `y` [m] and `yaw` [rad] in one
frame (the odometry reset to the true pose where the run starts). Errors are taken at the truth's
sample times against the estimate's sample nearest in time.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import asdict, dataclass
from typing import Protocol, Sequence

#: The truth's path length is summed over samples at least this far apart [s]: the body's
#: rocking on its compliant legs between them is not travel.
PATH_SAMPLE_PERIOD_S = 0.5


class PlanarSample(Protocol):
    time: float
    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class TrajectoryError:
    path_length_m: float  # the truth's, sampled every PATH_SAMPLE_PERIOD_S
    final_position_error_m: float
    true_yaw_change_rad: float  # unwrapped
    estimated_yaw_change_rad: float  # unwrapped
    rms_position_error_m: float  # along the path
    max_position_error_m: float

    @property
    def final_error_share_of_path(self) -> float:
        return self.final_position_error_m / self.path_length_m if self.path_length_m > 0.0 else math.nan

    @property
    def yaw_error_rad(self) -> float:
        return self.estimated_yaw_change_rad - self.true_yaw_change_rad

    @property
    def yaw_error_share(self) -> float:
        """Yaw error as a share of the true turn (for turns; NaN when the truth did not turn)."""
        return self.yaw_error_rad / abs(self.true_yaw_change_rad) if self.true_yaw_change_rad else math.nan

    def as_dict(self) -> dict[str, float]:
        """The measured fields and the derived ones (for the reports' JSON)."""
        return {**asdict(self), "final_error_share_of_path": self.final_error_share_of_path,
                "yaw_error_rad": self.yaw_error_rad, "yaw_error_share": self.yaw_error_share}


def unwrapped_yaw_change(samples: Sequence[PlanarSample]) -> float:
    """The total turn along the samples [rad], counting whole turns."""
    return sum(math.remainder(after.yaw - before.yaw, 2.0 * math.pi) for before, after in zip(samples, samples[1:]))


def path_length(samples: Sequence[PlanarSample], period_s: float = PATH_SAMPLE_PERIOD_S) -> float:
    """Distance along the samples [m], from points at least period_s apart (and the last one)."""
    if not samples:
        return 0.0
    points, next_time = [samples[0]], samples[0].time + period_s
    for sample in samples[1:]:
        if sample.time >= next_time:
            points.append(sample)
            next_time = sample.time + period_s
    if points[-1] is not samples[-1]:
        points.append(samples[-1])
    return sum(math.hypot(after.x - before.x, after.y - before.y) for before, after in zip(points, points[1:]))


def nearest(samples: Sequence[PlanarSample], times: Sequence[float], when: float) -> PlanarSample:
    """The sample nearest in time to `when` (times: the samples' times, ascending)."""
    index = bisect.bisect_left(times, when)
    candidates = [i for i in (index - 1, index) if 0 <= i < len(samples)]
    return samples[min(candidates, key=lambda i: abs(times[i] - when))]


def trajectory_error(truth: Sequence[PlanarSample], estimate: Sequence[PlanarSample]) -> TrajectoryError:
    """Compare an estimate with the truth over the truth's time span (both non-empty)."""
    if not truth or not estimate:
        raise ValueError("trajectory_error needs samples of both the truth and the estimate")
    times = [sample.time for sample in estimate]
    errors = []
    for sample in truth:
        matched = nearest(estimate, times, sample.time)
        errors.append(math.hypot(matched.x - sample.x, matched.y - sample.y))
    begin, end = nearest(estimate, times, truth[0].time), nearest(estimate, times, truth[-1].time)
    spanned = [sample for sample in estimate if begin.time <= sample.time <= end.time]
    return TrajectoryError(
        path_length_m=path_length(truth), final_position_error_m=errors[-1],
        true_yaw_change_rad=unwrapped_yaw_change(truth), estimated_yaw_change_rad=unwrapped_yaw_change(spanned),
        rms_position_error_m=math.sqrt(sum(error * error for error in errors) / len(errors)),
        max_position_error_m=max(errors))
