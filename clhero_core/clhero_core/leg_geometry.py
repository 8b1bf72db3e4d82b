"""Planar geometry of a C-leg on flat ground: contact window and step-length predictions.

All functions take a CLegShape (robot_geometry) and leg angles in the suite's convention
(0 = standing tallest, positive = walking-forward sense; angles may be negative or unwrapped).
A point of the leg's outer circle at arc angle phi (around the C's centre, from the hip,
positive through the front) lies, at leg angle theta, at a depth below the hip of

    R cos(theta) - R cos(phi + theta)

so the circle's lowest point is phi = pi - theta (rolling contact, depth R (1 + cos theta)) when
that point is on the arc, and otherwise one of the arc's ends (tip contact).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .robot_geometry import HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M, CLegShape

#: Resolution of the contact-window scan before the boundaries are refined by bisection [rad].
WINDOW_SCAN_STEP_RAD = math.radians(0.05)
#: Integration steps of the hip-height integral (Simpson) per radian of sweep.
INTEGRATION_STEPS_PER_RAD = 400


def _on_arc(shape: CLegShape, phi: float) -> bool:
    """True when arc angle phi (any winding) lies on the leg's arc."""
    span = shape.arc_end_rad - shape.arc_start_rad
    return math.fmod(phi - shape.arc_start_rad, 2.0 * math.pi) % (2.0 * math.pi) <= span + 1e-12


def lowest_point_depth(shape: CLegShape, leg_angle: float) -> float:
    """How far below the hip the leg's lowest point is [m] (its hip height when standing on it)."""
    radius = shape.outer_radius_m
    if _on_arc(shape, math.pi - leg_angle):
        return radius * (1.0 + math.cos(leg_angle))
    return max(radius * (math.cos(leg_angle) - math.cos(phi + leg_angle))
               for phi in (shape.arc_start_rad, shape.arc_end_rad))


def rolls_on_arc(shape: CLegShape, leg_angle: float) -> bool:
    """True when the leg touches flat ground with its arc (rolling), False on its tip."""
    return _on_arc(shape, math.pi - leg_angle)


@dataclass(frozen=True)
class ContactWindow:
    """Leg angles at which the leg can reach the floor while the chassis rests on it [rad]."""

    max_take_off: float  # in (0, pi): the last forward angle of possible contact
    min_landing: float  # in (pi, 2*pi): the first angle of possible contact coming round

    def contains(self, leg_angle: float) -> bool:
        wrapped = leg_angle % (2.0 * math.pi)
        return wrapped <= self.max_take_off or wrapped >= self.min_landing


def contact_window(shape: CLegShape,
                   hip_height_above_chassis_bottom: float = HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M) -> ContactWindow:
    """Where the leg reaches lower than the chassis bottom (the thesis' eq. 8.16 limits)."""

    def reaches(angle: float) -> bool:
        return lowest_point_depth(shape, angle) >= hip_height_above_chassis_bottom

    def boundary(inside: float, outside: float) -> float:
        for _ in range(60):
            middle = 0.5 * (inside + outside)
            inside, outside = (middle, outside) if reaches(middle) else (inside, middle)
        return inside

    def first_exit(sense: float) -> float:
        angle = 0.0
        while reaches(angle + sense * WINDOW_SCAN_STEP_RAD):
            angle += sense * WINDOW_SCAN_STEP_RAD
            if abs(angle) > math.pi:
                raise ValueError(f"{shape.name}: the leg reaches the floor all round at this hip height")
        return boundary(angle, angle + sense * WINDOW_SCAN_STEP_RAD)

    return ContactWindow(max_take_off=first_exit(+1.0), min_landing=2.0 * math.pi + first_exit(-1.0))


def geometric_half_step(shape: CLegShape, ground_angle: float) -> float:
    """Forward travel of one ground phase [m]: the integral of hip height over the sweep.

    With no slip the hip advances dx/dtheta = its height above the contact (rolling or pivoting
    on the tip), so a ground sweep from -ground_angle/2 to +ground_angle/2 moves the body by
    the integral of lowest_point_depth. Body pitch, leg compliance and the handover between
    tripods are ignored.
    """
    steps = max(2, int(ground_angle * INTEGRATION_STEPS_PER_RAD) // 2 * 2)
    start, width = -0.5 * ground_angle, ground_angle / steps
    total = lowest_point_depth(shape, start) + lowest_point_depth(shape, start + ground_angle)
    for index in range(1, steps):
        total += (4.0 if index % 2 else 2.0) * lowest_point_depth(shape, start + index * width)
    return total * width / 3.0


def cycloid_average_speed(leg_radius: float, ground_velocity: float, take_off_angle: float,
                          landing_angle: float) -> float:
    """The thesis' eq. 9.13: average forward speed of a tripod gait with a rolling-cycloid leg.

    v = R vm / ap [ap - sin(phi2 + pi) + sin(phi1 + pi)], with the sweep from phi1 (landing,
    given as a negative angle or in (pi, 2*pi)) to phi2 (take-off) and ap = phi2 - phi1.
    """
    phi1 = landing_angle - 2.0 * math.pi if landing_angle > math.pi else landing_angle
    phi2 = take_off_angle
    sweep = phi2 - phi1
    return leg_radius * ground_velocity / sweep * (sweep - math.sin(phi2 + math.pi) + math.sin(phi1 + math.pi))


def cycloid_half_step(leg_radius: float, ground_angle: float) -> float:
    """Distance per half-step of eq. 9.13 for a sweep symmetric about 0: R (ap + 2 sin(ap/2))."""
    return leg_radius * (ground_angle + 2.0 * math.sin(0.5 * ground_angle))
