"""Scans and the odometry into the SLAM, in order and each with its own pose (no ROS): what the
slam node does with its two inputs, and what slam_replay does with a recording's.

A scan waits until the odometry has passed its time; its pose is then the odometry's, interpolated
between the two poses around the scan's stamp, so the result does not depend on how the two
streams interleave on their way or on the speed they come at. The odometry is kept as far back as
the oldest waiting scan, however far behind the SLAM is; a scan older than any odometry (one that
came before the odometry began) is dropped and counted.
"""

from __future__ import annotations

import bisect
import contextlib
from collections import deque
from dataclasses import dataclass
from typing import Optional, Sequence

import gtsam
import numpy as np

from .slam import ScanMatchingSlam


class OdometryHistory:
    """The odometry's poses since the oldest scan still to be worked on, for the pose at a
    scan's time. Kept for every waiting scan however far the SLAM is behind (a SLAM that falls
    behind must not lose its scans' poses); with no scan waiting, keep_s of them."""

    def __init__(self, keep_s: float) -> None:
        self._keep_ns = int(keep_s * 1e9)
        self._stamps: deque[int] = deque()
        self._poses: deque[gtsam.Pose2] = deque()

    def add(self, stamp_nanoseconds: int, pose: gtsam.Pose2) -> None:
        if self._stamps and stamp_nanoseconds <= self._stamps[-1]:
            return  # not newer: a repeat
        self._stamps.append(stamp_nanoseconds)
        self._poses.append(pose)

    def forget_before(self, oldest_needed_ns: Optional[int]) -> None:
        """Drop the poses no scan needs: before the one just ahead of oldest_needed_ns (the oldest
        waiting scan's stamp), or, with none waiting, older than keep_s before the newest."""
        if not self._stamps:
            return
        limit = self._stamps[-1] - self._keep_ns if oldest_needed_ns is None else oldest_needed_ns
        while len(self._stamps) > 1 and self._stamps[1] <= limit:
            self._stamps.popleft()
            self._poses.popleft()

    @property
    def newest_ns(self) -> Optional[int]:
        return self._stamps[-1] if self._stamps else None

    def at(self, stamp_nanoseconds: int) -> Optional[gtsam.Pose2]:
        """The pose at a time within the history, interpolated on the plane; None outside it."""
        if not self._stamps or not self._stamps[0] <= stamp_nanoseconds <= self._stamps[-1]:
            return None
        after = bisect.bisect_left(self._stamps, stamp_nanoseconds)
        if self._stamps[after] == stamp_nanoseconds:
            return self._poses[after]
        before_stamp, after_stamp = self._stamps[after - 1], self._stamps[after]
        share = (stamp_nanoseconds - before_stamp) / (after_stamp - before_stamp)
        step = self._poses[after - 1].between(self._poses[after])
        return self._poses[after - 1].compose(gtsam.Pose2(share * step.x(), share * step.y(), share * step.theta()))


@dataclass(frozen=True)
class Scan:
    """A LaserScan's content: its stamp [ns], first beam's angle and step [rad], ranges [m]."""

    stamp_ns: int
    angle_min_rad: float
    angle_increment_rad: float
    ranges: Sequence[float]


@dataclass(frozen=True)
class WorkedScan:
    """A scan the feed handed to the SLAM, and the SLAM's map -> odom right after it (None: the
    scan was older than any odometry, and not mapped)."""

    stamp_ns: int
    map_from_odom: Optional[gtsam.Pose2]

    @property
    def mapped(self) -> bool:
        return self.map_from_odom is not None


class ScanFeed:
    """The slam node's inputs in order. Not thread-safe: one caller (the node's executor, or a
    replay) feeds it; the SLAM it feeds may be read under the caller's own lock."""

    def __init__(self, slam: ScanMatchingSlam, odometry_keep_s: float) -> None:
        self.slam = slam
        self.history = OdometryHistory(odometry_keep_s)
        self._waiting: deque[Scan] = deque()
        self.dropped = 0
        #: Scans left out as repeats of one already taken (ScanFeed.scan).
        self.repeats = 0
        self._newest_scan_ns: Optional[int] = None
        #: The stamp of the newest scan in the SLAM [ns] (None before the first), changed with it:
        #: read under the same lock, it is the stamp of what the SLAM holds.
        self.latest_stamp_ns: Optional[int] = None

    @property
    def waiting(self) -> int:
        return len(self._waiting)

    def odometry(self, stamp_nanoseconds: int, pose: gtsam.Pose2) -> None:
        self.history.add(stamp_nanoseconds, pose)

    def scan(self, scan: Scan) -> None:
        """A scan, to be worked once the odometry passes it; one not newer than the last is a
        repeat (a lockstep simulation publishes its first outputs again until the first tick is
        answered, as many times as that takes) and is left out, as the odometry's repeats are."""
        if self._newest_scan_ns is not None and scan.stamp_ns <= self._newest_scan_ns:
            self.repeats += 1
            return
        self._newest_scan_ns = scan.stamp_ns
        self._waiting.append(scan)

    def work(self, lock=contextlib.nullcontext()) -> list[WorkedScan]:
        """The waiting scans the odometry has passed, into the SLAM in order (under `lock`, a
        context manager, while the SLAM changes)."""
        worked = []
        newest = self.history.newest_ns
        while self._waiting and newest is not None and self._waiting[0].stamp_ns <= newest:
            scan = self._waiting.popleft()
            odometry = self.history.at(scan.stamp_ns)
            if odometry is None:
                self.dropped += 1
                worked.append(WorkedScan(scan.stamp_ns, None))
                continue
            with lock:
                self.slam.add_scan(scan.stamp_ns * 1e-9, odometry, scan.angle_min_rad, scan.angle_increment_rad,
                                   np.asarray(scan.ranges, dtype=np.float64))
                self.latest_stamp_ns = scan.stamp_ns
                worked.append(WorkedScan(scan.stamp_ns, self.slam.map_from_odom))
        self.history.forget_before(self._waiting[0].stamp_ns if self._waiting else None)
        return worked
