"""Wrap-aware leg angle helpers (angles in rad; see robot_geometry for the convention).

Every comparison of leg angles in the suite goes through these functions, so that a leg at
359.5 deg is 0.5 deg from 0 (the original compared raw values and mis-handled the wrap).
"""

from __future__ import annotations

import math
from typing import Iterable

TWO_PI = 2.0 * math.pi


def wrap_to_2pi(angle: float) -> float:
    """Wrap an angle to [0, 2*pi)."""
    wrapped = math.fmod(angle, TWO_PI)
    if wrapped < 0.0:
        wrapped += TWO_PI
    # fmod of a tiny negative number plus 2*pi rounds to exactly 2*pi.
    return 0.0 if wrapped >= TWO_PI else wrapped


def signed_difference(angle: float, reference: float) -> float:
    """The shortest signed rotation from reference to angle, in [-pi, pi)."""
    return wrap_to_2pi(angle - reference + math.pi) - math.pi


def angular_distance(angle: float, reference: float) -> float:
    """Unsigned shortest distance between two angles, in [0, pi]."""
    return abs(signed_difference(angle, reference))


def is_near(angle: float, target: float, tolerance: float) -> bool:
    """True when angle is within tolerance of target, across the 0 / 2*pi wrap."""
    return angular_distance(angle, target) <= tolerance


def all_near(angles: Iterable[float], target: float | Iterable[float], tolerance: float) -> bool:
    """True when every angle is within tolerance of its target (one target or one per angle)."""
    angle_list = list(angles)
    targets = [target] * len(angle_list) if isinstance(target, (int, float)) else list(target)
    if len(targets) != len(angle_list):
        raise ValueError("one target per angle expected")
    return all(is_near(a, t, tolerance) for a, t in zip(angle_list, targets))


def distance_in_sense(start: float, target: float, sense: float) -> float:
    """How far a leg turning in the given sense (sign) travels from start to target, in [0, 2*pi)."""
    if sense == 0.0:
        raise ValueError("a turning sense must be positive or negative")
    if sense > 0.0:
        return wrap_to_2pi(target - start)
    return wrap_to_2pi(start - target)


def yaw_from_quaternion(w: float, x: float, y: float, z: float) -> float:
    """Heading [rad] of an orientation quaternion (rotation about the world z axis), signed."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a rotation by yaw [rad] about the z axis."""
    return math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)
