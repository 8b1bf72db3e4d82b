"""Where the robot is on the bench (thesis 11.2-11.3): the two trackables' poses from motion
capture, the robot's position in the bench's frame, and the zones it must stay in.

The bench's trackable marks the centre of the belt's walking area; its x axis points along the
belt towards the bench's front (the way the robot walks), y to the left, z up (REP 103). The
PID's input is the robot's x in that frame: positive when the robot is ahead of the centre.
The safe zone is a rectangle around the centre, inside the belt and the side barriers (11.1.1);
the capture volume is the box in which the cameras see the markers well (Fig. 11.13).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TrackedPose:
    """A trackable's pose as motion capture gives it (geometry_msgs/PoseStamped): position [m],
    orientation as a unit quaternion (x, y, z, w), the capture's time stamp [s]."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    stamp: float

    def __post_init__(self) -> None:
        values = (*self.position, *self.orientation, self.stamp)
        if not all(math.isfinite(value) for value in values):
            raise ValueError(f"a tracked pose must be finite, got {values}")
        norm = math.sqrt(sum(component * component for component in self.orientation))
        if abs(norm - 1.0) > 1e-3:
            raise ValueError(f"a tracked pose's orientation must be a unit quaternion, got norm {norm:.4f}")


def rotate_into(orientation: tuple[float, float, float, float], vector: tuple[float, float, float]
                ) -> tuple[float, float, float]:
    """The vector, given in the world frame, in the frame of `orientation` (R^T v)."""
    x, y, z, w = orientation
    # rotation by the conjugate quaternion: v' = v + 2 q' x (q' x v + w v), q' = (-x, -y, -z)
    qx, qy, qz = -x, -y, -z
    vx, vy, vz = vector
    tx = 2.0 * (qy * vz - qz * vy)
    ty = 2.0 * (qz * vx - qx * vz)
    tz = 2.0 * (qx * vy - qy * vx)
    return (vx + w * tx + (qy * tz - qz * ty), vy + w * ty + (qz * tx - qx * tz), vz + w * tz + (qx * ty - qy * tx))


def position_on_bench(robot: TrackedPose, bench: TrackedPose) -> tuple[float, float, float]:
    """The robot's position in the bench's frame [m]."""
    offset = tuple(r - b for r, b in zip(robot.position, bench.position))
    return rotate_into(bench.orientation, offset)


@dataclass(frozen=True)
class Zone:
    """An axis-aligned box around an origin: half-extents along x and y [m] (z is not limited)."""

    half_length: float
    half_width: float

    def __post_init__(self) -> None:
        if not (self.half_length > 0.0 and self.half_width > 0.0):
            raise ValueError(f"a zone's half-extents must be positive, got {self.half_length}, {self.half_width}")

    def contains(self, x: float, y: float) -> bool:
        """Inside or on the edge."""
        return abs(x) <= self.half_length and abs(y) <= self.half_width

    def why_outside(self, x: float, y: float, what: str) -> str:
        """'' inside; otherwise which edge the point is beyond, and by how much."""
        if abs(x) > self.half_length:
            edge = "front" if x > 0.0 else "rear"
            return f"{what}: {abs(x) - self.half_length:.3f} m beyond its {edge} edge (x {x:+.3f} m)"
        if abs(y) > self.half_width:
            side = "left" if y > 0.0 else "right"
            return f"{what}: {abs(y) - self.half_width:.3f} m beyond its {side} edge (y {y:+.3f} m)"
        return ""


class CapturePairing:
    """The robot's pose of each capture frame with the bench's pose of the same frame.

    A motion-capture frame gives every trackable at one instant, and the two arrive on two
    topics in either order; the control must see them together, or which bench pose meets which
    robot pose would depend on delivery order (and the same run in simulation would differ). A
    robot pose is paired once a bench pose stamped no earlier than `tolerance_s` before it has
    come, with the heard bench pose nearest to it in time. Unpaired robot poses wait, at most
    `max_waiting` of them (the oldest dropped: the bench's silence is then the control's fault)."""

    def __init__(self, tolerance_s: float, max_waiting: int = 240) -> None:
        if not tolerance_s >= 0.0:
            raise ValueError(f"a pairing tolerance is 0 or more, got {tolerance_s}")
        self.tolerance_s, self.max_waiting = tolerance_s, max_waiting
        self._robot: list[TrackedPose] = []
        self._bench: list[TrackedPose] = []

    def robot(self, pose: TrackedPose) -> list[tuple[TrackedPose, TrackedPose]]:
        self._robot.append(pose)
        del self._robot[:-self.max_waiting]
        return self._pairs()

    def bench(self, pose: TrackedPose) -> list[tuple[TrackedPose, TrackedPose]]:
        self._bench.append(pose)
        return self._pairs()

    def _pairs(self) -> list[tuple[TrackedPose, TrackedPose]]:
        pairs = []
        self._robot.sort(key=lambda pose: pose.stamp)
        self._bench.sort(key=lambda pose: pose.stamp)
        while self._robot and self._bench and self._bench[-1].stamp >= self._robot[0].stamp - self.tolerance_s:
            robot = self._robot.pop(0)
            nearest = min(self._bench, key=lambda pose: (abs(pose.stamp - robot.stamp), pose.stamp))
            pairs.append((robot, nearest))
            # bench poses older than the nearest one can never be nearer to a later robot pose
            del self._bench[:self._bench.index(nearest)]
        return pairs
