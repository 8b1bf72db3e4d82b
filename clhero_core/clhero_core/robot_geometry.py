r"""The CLHeRo's geometry and conventions, defined once for the whole suite.

Layout A of the original robot description (docs/design-notes.md §1), seen from above,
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

The C-leg, seen from the robot's right side (x forward to the right, z up), at leg angle 0::

          .-~~~-.            The hip (motor axis, o) sits on the C's outer circle, whose
        o'       `.          centre (+) is one outer radius below it. The arc runs around the
       /  hip      \         centre from 20 deg behind the hip, through the front, past the
                    |        bottom to 30 deg beyond it (230 deg, as in the original leg
            +       |        mesh), so the convex side faces forward. A positive leg angle turns
                    |        the C so that its bottom moves backwards (walking forward); the
       \          /         leg rolls on its arc from -30 deg to its take-off angle, and
        `-.____.-'           touches on its tip (the lower arc end) before -30 deg.
          tip

Arc angles (`arc_start_rad`, `arc_end_rad`) are measured around the C's centre from the hip,
positive through the front. The geometry maths on this shape is in leg_geometry.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

NUMBER_OF_LEGS = 6
LEG_IDS: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
ALL_LEGS: tuple[int, ...] = LEG_IDS

TRIPOD_1: tuple[int, ...] = (1, 4, 5)
TRIPOD_2: tuple[int, ...] = (2, 3, 6)

#: Side pairs (left, right) from the front: the wave gait's units (patterns/step_climb.py).
FRONT_PAIR: tuple[int, ...] = (5, 6)
MIDDLE_PAIR: tuple[int, ...] = (3, 4)
REAR_PAIR: tuple[int, ...] = (1, 2)

LEFT_LEGS: tuple[int, ...] = (1, 3, 5)
RIGHT_LEGS: tuple[int, ...] = (2, 4, 6)

#: The joints joint_states names, in its order (the robot description's, docs/mapping.md): each
#: leg's angle (`leg_N`, about the hip), then its compliance (`leg_N_compliance`, along the C).
JOINT_STATE_NAMES: tuple[str, ...] = tuple(f"leg_{leg}" for leg in LEG_IDS) + \
    tuple(f"leg_{leg}_compliance" for leg in LEG_IDS)

#: Hip positions in the base frame [m] (x forward, y left), by leg id.
HIP_POSITIONS_M: dict[int, tuple[float, float]] = {
    1: (-0.235, +0.233),
    2: (-0.235, -0.233),
    3: (0.0, +0.289),
    4: (0.0, -0.289),
    5: (+0.235, +0.233),
    6: (+0.235, -0.233),
}

#: Motor limits at the leg (Maxon MCD EPOS 60 W, 2.6 A continuous / 9 A peak, Kt 0.0263 N m/A,
#: gear 529:16, 12000 rpm): docs/design-notes.md §2.
GEAR_RATIO = 529.0 / 16.0
#: Motor torque constant [N m/A] and encoder resolution (1000 lines, quadrature: 4000 counts per
#: motor turn), thesis 6.9.3.
TORQUE_CONSTANT_NM_PER_A = 0.0263
ENCODER_COUNTS_PER_MOTOR_TURN = 4000
MAX_MOTOR_SPEED_RPM = 12000.0
CONTINUOUS_MOTOR_CURRENT_A = 2.6
PEAK_MOTOR_CURRENT_A = 9.0
#: Leg torque per motor current [N m/A] (no gear losses modelled).
LEG_TORQUE_PER_AMPERE = TORQUE_CONSTANT_NM_PER_A * GEAR_RATIO
MAX_LEG_VELOCITY = MAX_MOTOR_SPEED_RPM * 2.0 * math.pi / 60.0 / GEAR_RATIO  # 38.0 rad/s
#: The fastest the patterns' velocity arguments turn a leg to a position (stand-up, lay-down, the
#: check mode, the gaits' stand-up) and the cmd_vel interface's aerial limit [rad/s]: about a
#: third of MAX_LEG_VELOCITY, leaving the drives' torque to the compliant legs' loads.
PATTERN_MAX_LEG_VELOCITY = 12.0
CONTINUOUS_LEG_TORQUE_NM = CONTINUOUS_MOTOR_CURRENT_A * LEG_TORQUE_PER_AMPERE  # 2.26 N m
PEAK_LEG_TORQUE_NM = PEAK_MOTOR_CURRENT_A * LEG_TORQUE_PER_AMPERE  # 7.83 N m

#: The thesis' contact limits for the 160 mm leg (eq. 8.16): a leg can touch the ground only for
#: angles in [0, THESIS_MAX_TAKE_OFF] or [THESIS_MIN_LANDING, 2*pi).
THESIS_MAX_TAKE_OFF_RAD = math.radians(103.7287)
THESIS_MIN_LANDING_RAD = math.radians(241.954)


@dataclass(frozen=True)
class CLegShape:
    """One C-leg variant: an arc of the outer circle through the hip (see the sketch above)."""

    name: str
    outer_radius_m: float
    width_m: float
    wall_thickness_m: float
    arc_start_rad: float
    arc_end_rad: float
    mass_kg: float


#: The leg variants of the original descriptions (clegs_leg_80 and clegs_leg_100 meshes).
LEG_SHAPES: dict[str, CLegShape] = {
    "c160": CLegShape("c160", outer_radius_m=0.080, width_m=0.050, wall_thickness_m=0.0024,
                      arc_start_rad=math.radians(-20.0), arc_end_rad=math.radians(210.0), mass_kg=0.062),
    "c200": CLegShape("c200", outer_radius_m=0.100, width_m=0.050, wall_thickness_m=0.003,
                      arc_start_rad=math.radians(-20.0), arc_end_rad=math.radians(210.0), mass_kg=0.096),
}
DEFAULT_LEG_SHAPE = "c160"

#: Height of the hip axes above the chassis bottom. Chosen so that the 160 mm leg's arc touches
#: the floor at exactly the thesis' maximum take-off angle when the chassis rests on the floor:
#: R (1 + cos 103.7287 deg) = 61.0 mm (the homing reference of the offset mode).
HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M = 0.0610

#: Chassis box (original mesh footprint 600 x 400 mm; the legs sit outside it, |y| >= 208 mm).
CHASSIS_LENGTH_M = 0.60
CHASSIS_WIDTH_M = 0.40
CHASSIS_HEIGHT_M = 0.10

#: The Hokuyo URG-04LX-UG01 laser range finder (thesis 10.1, Fig. 10.1: on the chassis' top, at
#: the front, looking forward): its scan plane's centre in the base frame [m]. x: 50 mm behind the
#: chassis' front face; z: the chassis' top (39 mm above the hips) plus the sensor's optical
#: centre, taken as 45 mm above its base (the sensor is 50 x 50 x 70 mm).
LASER_MOUNT_POSITION_M: tuple[float, float, float] = (0.25, 0.0, 0.084)
#: The sensor's case (width, depth, height) [m], for the model's looks.
LASER_CASE_SIZE_M: tuple[float, float, float] = (0.05, 0.05, 0.07)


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
