"""The arguments the tripod gaits (alternating_tripod, turn) share, declared once."""

from __future__ import annotations

from ..gait_math import AIR_VELOCITY_EXPRESSION, MAX_GROUND_ANGLE
from ..pattern_args import ArgConstraint, ArgSpec
from ..robot_geometry import MAX_LEG_VELOCITY

TRIPOD_ARGS = [
    ArgSpec("ground_angle", "float", 1.047, minimum=0.1, maximum=MAX_GROUND_ANGLE, unit="rad",
            description="Ground sweep angle: each leg is on the ground from -g/2 to +g/2"),
    ArgSpec("ground_velocity", "float", 1.0, minimum=0.01, maximum=MAX_LEG_VELOCITY, unit="rad/s",
            description="Leg speed in the ground phase"),
    ArgSpec("stand_up_velocity", "float", 2.0, minimum=0.1, maximum=12.0, unit="rad/s",
            description="Leg speed while standing up before the gait"),
]

TRIPOD_CONSTRAINTS = [
    ArgConstraint("air_velocity", AIR_VELOCITY_EXPRESSION, maximum=MAX_LEG_VELOCITY, unit="rad/s",
                  description="the aerial leg speed must stay within the motor limit; lower ground_velocity "
                              "or widen ground_angle"),
]
