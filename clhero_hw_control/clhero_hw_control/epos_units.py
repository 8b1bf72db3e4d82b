"""EPOS drive units <-> SI units at the leg, in one place (thesis 6.9.3; docs/design-notes.md §8).

The drives count in quadcounts (qc) of the motor encoder, rpm and rpm/s of the motor shaft, and
mA of motor current. Every conversion goes through the gear ratio 529:16, accelerations included
(the original forgot it there, so its "1200 rad/s^2" was 38 rad/s^2 at the leg).

    leg angle [rad]        = qc * 2*pi / (4000 * 529/16)       (132 250 qc per leg turn)
    leg speed [rad/s]      = rpm * 2*pi / 60 / (529/16)        (1 rad/s = 315.72 rpm)
    leg accel [rad/s^2]    = rpm/s * 2*pi / 60 / (529/16)
    leg torque [N m]       = A * 0.0263 N m/A * 529/16         (no gear losses modelled)

The drive's position actual value (0x6064) is a 32-bit counter; `PositionUnwrapper` follows it
across its wrap-around so that a leg turning for hours never jumps.
"""

from __future__ import annotations

import math

from clhero_core.robot_geometry import ENCODER_COUNTS_PER_MOTOR_TURN, GEAR_RATIO, LEG_TORQUE_PER_AMPERE

#: Encoder counts per leg revolution (132 250).
COUNTS_PER_LEG_TURN = ENCODER_COUNTS_PER_MOTOR_TURN * GEAR_RATIO
RAD_PER_COUNT = 2.0 * math.pi / COUNTS_PER_LEG_TURN
#: Motor rpm per leg rad/s (315.72); the same factor turns rad/s^2 into rpm/s.
RPM_PER_RAD_PER_S = 60.0 / (2.0 * math.pi) * GEAR_RATIO

INT32_RANGE = 1 << 32


def counts_to_rad(counts: float) -> float:
    return counts * RAD_PER_COUNT


def rad_to_counts(angle_rad: float) -> int:
    """Nearest whole count of a leg angle [rad]."""
    return int(round(angle_rad / RAD_PER_COUNT))


def rpm_to_rad_per_s(rpm: float) -> float:
    return rpm / RPM_PER_RAD_PER_S


def rad_per_s_to_rpm(velocity: float) -> int:
    """Nearest whole motor rpm of a leg speed (rounded, not truncated as in the original)."""
    return int(round(velocity * RPM_PER_RAD_PER_S))


def rpm_per_s_to_rad_per_s2(rpm_per_s: float) -> float:
    return rpm_per_s / RPM_PER_RAD_PER_S


def rad_per_s2_to_rpm_per_s(acceleration: float) -> int:
    """Motor rpm/s of a leg acceleration, through the gear ratio; at least 1 (0 is not a profile)."""
    return max(1, int(round(acceleration * RPM_PER_RAD_PER_S)))


def milliamperes_to_leg_torque(milliamperes: float) -> float:
    """Leg torque [N m] of a motor current [mA]."""
    return milliamperes * 1e-3 * LEG_TORQUE_PER_AMPERE


def leg_torque_to_milliamperes(torque_nm: float) -> int:
    return int(round(torque_nm / LEG_TORQUE_PER_AMPERE * 1e3))


def to_int32(value: int) -> int:
    """A whole number as the drive's INTEGER32 counter shows it (two's complement wrap)."""
    value = (int(value) + (1 << 31)) % INT32_RANGE - (1 << 31)
    return value


def int32_difference(newer: int, older: int) -> int:
    """Signed difference of two INTEGER32 counter readings, across the wrap-around."""
    return to_int32(newer - older)


class PositionUnwrapper:
    """Follows the drive's 32-bit position counter into an unbounded count (software multi-turn).

    Valid while the counter moves less than half its range between two readings (2^31 qc is
    16 000 leg turns: never, at 200 readings per second).
    """

    def __init__(self) -> None:
        self._last_raw: int | None = None
        self.counts = 0

    def update(self, raw: int) -> int:
        if self._last_raw is None:
            self.counts = raw
        else:
            self.counts += int32_difference(raw, self._last_raw)
        self._last_raw = raw
        return self.counts
