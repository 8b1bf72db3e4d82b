"""The CLHeRo's geometry and conventions, defined once for the whole suite.

Layout A of the original robot description (original-implementation.md 10.1), seen from above,
x forward, y left::

             front (+x)
        5 (+0.235, +0.233)   6 (+0.235, -0.233)
     3 (0, +0.289)               4 (0, -0.289)
        1 (-0.235, +0.233)   2 (-0.235, -0.233)
             rear

Odd legs are on the left (+y), even legs on the right. Tripods: {1, 4, 5} and {2, 3, 6}.

Leg angle convention (every message, every module): the angle of a leg about its hip axis
(the robot's +y axis), in [0, 2*pi) rad. 0 = the C-leg perpendicular to the ground, the robot
standing tallest; positive = the walking-forward sense (the leg's ground contact moves backwards,
so the robot moves towards +x): a right-hand rotation about +y, which is clockwise when seen from
the robot's right side with the robot walking to the right (the thesis' "clockwise"). A
forward-turning leg passes 0 -> pi/2 -> pi -> 3*pi/2 -> 2*pi.

Legs are numbered 1..6 in the API; message arrays use index = leg - 1.
"""

from __future__ import annotations

import math
from typing import Iterable, Sequence

NUMBER_OF_LEGS = 6
LEG_IDS: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
ALL_LEGS: tuple[int, ...] = LEG_IDS

TRIPOD_1: tuple[int, ...] = (1, 4, 5)
TRIPOD_2: tuple[int, ...] = (2, 3, 6)

LEFT_LEGS: tuple[int, ...] = (1, 3, 5)
RIGHT_LEGS: tuple[int, ...] = (2, 4, 6)

#: Hip positions in the base frame [m] (x forward, y left), by leg id.
HIP_POSITIONS_M: dict[int, tuple[float, float]] = {
    1: (-0.235, +0.233),
    2: (-0.235, -0.233),
    3: (0.0, +0.289),
    4: (0.0, -0.289),
    5: (+0.235, +0.233),
    6: (+0.235, -0.233),
}

#: Sense of rotation that walks the robot forward (the sign of a forward leg velocity).
FORWARD_SENSE = +1.0

FULL_TURN_RAD = 2.0 * math.pi


def leg_index(leg: int) -> int:
    """Message array index of a leg id; raises ValueError for anything but 1..6."""
    if isinstance(leg, bool) or not isinstance(leg, int) or leg not in LEG_IDS:
        raise ValueError(f"leg id must be an integer in 1..{NUMBER_OF_LEGS}, got {leg!r}")
    return leg - 1


def as_leg_list(legs: int | Iterable[int]) -> list[int]:
    """Accept one leg id or an iterable of ids; validate them; keep order, drop duplicates."""
    ids = [legs] if isinstance(legs, int) else list(legs)
    if not ids:
        raise ValueError("no leg given")
    unique: list[int] = []
    for leg in ids:
        leg_index(leg)
        if leg not in unique:
            unique.append(leg)
    return unique


def side_of(leg: int) -> str:
    """'left' for odd legs (+y), 'right' for even legs."""
    leg_index(leg)
    return "left" if leg in LEFT_LEGS else "right"


def tripod_of(leg: int) -> int:
    """1 or 2: the tripod the leg belongs to."""
    leg_index(leg)
    return 1 if leg in TRIPOD_1 else 2


def per_leg(values: Sequence[float]) -> dict[int, float]:
    """Map a six-element array (index = leg - 1) to {leg id: value}."""
    if len(values) != NUMBER_OF_LEGS:
        raise ValueError(f"expected {NUMBER_OF_LEGS} values, got {len(values)}")
    return {leg: float(values[leg - 1]) for leg in LEG_IDS}
