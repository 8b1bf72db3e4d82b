"""Motion capture in MuJoCo: the trackables' poses as an OptiTrack system gives them over VRPN
(thesis 11.2: 120 Hz here, the robot's chassis and the bench), with noise and latency.

An OptiTrack system of this size measures a well-seen rigid body to a fraction of a millimetre
and a small fraction of a degree, and delivers a frame a few milliseconds after its exposure; by
default the simulation adds Gaussian noise of `position_noise_m` per axis (0.2 mm) and a rotation
of `angle_noise_rad` (1 mrad, 0.06 deg) about a random axis, and publishes each capture
`latency_s` (5 ms) after it, stamped with its capture time (docs/test-bench.md "Motion
capture"). The noise comes from a generator seeded by `seed`: the same run gives the same noise.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from clhero_core.lockstep import stamp_ns_of


@dataclass(frozen=True)
class MocapSettings:
    rate_hz: float = 120.0
    latency_s: float = 0.005
    position_noise_m: float = 0.0002
    angle_noise_rad: float = 0.001
    seed: int = 1


@dataclass(frozen=True)
class Capture:
    """A trackable's pose at capture time `stamp` [s]: position [m], orientation (x, y, z, w)."""

    tracker: str
    stamp: float
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]


def _multiply(a: tuple[float, float, float, float], b: tuple[float, float, float, float]
              ) -> tuple[float, float, float, float]:
    """Quaternion product a b, both (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


class MocapStream:
    """Captures taken at their schedule, delivered `latency_s` later, in capture order."""

    def __init__(self, settings: MocapSettings) -> None:
        if not settings.rate_hz > 0.0:
            raise ValueError(f"a capture rate must be positive, got {settings.rate_hz}")
        self.settings = settings
        self._latency_ns = stamp_ns_of(settings.latency_s)
        self._random = np.random.default_rng(settings.seed)
        self._pending: deque[Capture] = deque()

    def noisy(self, tracker: str, stamp: float, position, orientation) -> Capture:
        settings, random = self.settings, self._random
        offset = random.normal(0.0, settings.position_noise_m, 3)
        axis = random.normal(0.0, 1.0, 3)
        axis /= max(float(np.linalg.norm(axis)), 1e-12)
        angle = float(random.normal(0.0, settings.angle_noise_rad))
        half = 0.5 * angle
        turn = (*(math.sin(half) * axis), math.cos(half))
        noisy_orientation = _multiply(tuple(float(value) for value in turn), tuple(orientation))
        return Capture(tracker, stamp, tuple(float(p + o) for p, o in zip(position, offset)), noisy_orientation)

    def capture(self, captures: list[Capture]) -> None:
        """Frames taken now (noisy already): delivered latency_s after their stamp."""
        self._pending.extend(captures)

    def delivered(self, now: float) -> list[Capture]:
        """The captures whose delivery time has come by sim time now, oldest first."""
        out = []
        now_ns = stamp_ns_of(now)
        while self._pending and stamp_ns_of(self._pending[0].stamp) + self._latency_ns <= now_ns:
            out.append(self._pending.popleft())
        return out
