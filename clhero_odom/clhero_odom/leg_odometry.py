"""The body's planar velocity from the six leg states alone (thesis 8.2.1), two ways.

Both methods solve the same rigid-body least squares (thesis eqs. 8.20-8.29): a leg in contact
moves its hip over the ground at a forward speed v_i, and with no slip the hip's velocity is
the body's velocity at that point, so for the hip at (x_i, y_i) in the base frame

    vx - y_i wz = v_i        (forward: the leg's rolling speed)
    vy + x_i wz = 0          (sideways: no skid)

(the thesis' rows [1, 0, -d cos(beta); 0, 1, d sin(beta)] with d cos(beta) = y, d sin(beta) = x).
They differ in which legs take part and in v_i:

- `ThesisMethod` (eqs. 8.17-8.19, 8.27): the candidates are the legs inside the contact window
  (eq. 8.17); fewer than 3 -> the robot is at rest (eq. 8.18); the 3 with the highest
  (theta - pi)^2 are kept (eq. 8.19), with equal weights; a leg rolls like a wheel on a
  cycloid, v = R_eff theta_dot (1 + cos theta), R_eff = 0.9125 R (the original's calibration).
- `ArcMethod`: the leg's true shape (robot_geometry / leg_geometry) and its compliance. A
  rolling or pivoting leg moves its hip forward by the hip's height above the contact point
  per radian, so v = theta_dot (lowest_point_depth(theta) - compression): the arc where the C
  rolls, its tip where it pivots (the landing side of the model's leg), less the leg's loaded
  compression instead of a fitted radius. Every leg in the window takes part, weighted by its
  share of the body's weight from a spring model of the legs (`stance_loads`: the deepest
  legs carry it, a leg a few millimetres higher carries nothing); a landing leg's share
  rises with a time constant (it arrives still turning at the aerial speed and slides until its
  compliance has taken the load), a lifting leg's falls at once. The sideways (no-skid) rows
  weigh less than the rolling rows: turning in place, the front and rear legs skid sideways
  like a skid-steered robot's wheels (docs/design-notes.md §9 has the measurements behind
  these choices).

Angles follow robot_geometry's convention (0 = standing tallest, positive = walking forward);
every function takes six-element sequences indexed leg - 1 and checked by the caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Optional, Protocol, Sequence

import numpy as np

from clhero_core.leg_geometry import ContactWindow, lowest_point_depth
from clhero_core.robot_geometry import HIP_POSITIONS_M, LEG_IDS, NUMBER_OF_LEGS, CLegShape

#: The thesis needs a tripod on the ground to call the robot moving (eq. 8.18).
MINIMUM_SUPPORTING_LEGS = 3
#: The methods' calibration (docs/odometry.md), the defaults of both the methods and the node
#: (clhero_odom/config/clhero_odom.yaml ships the same figures): the original's rolling radius
#: factor, the fibreglass leg's radial stiffness, the robot's weight (6.143 kg x 9.81), the
#: touch-down lag and the no-skid rows' weight (calibrated turning in place).
THESIS_EFFECTIVE_RADIUS_FACTOR = 0.9125
LEG_STIFFNESS_N_PER_M = 8166.0
SUPPORTED_WEIGHT_N = 60.26
TOUCH_DOWN_TIME_CONSTANT_S = 0.05
SIDEWAYS_ROW_WEIGHT = 0.6
#: The thesis' method keeps this many legs (eq. 8.19).
THESIS_LEGS_KEPT = 3


@dataclass(frozen=True)
class BodyVelocity:
    """One velocity estimate in the base frame: forward vx and left vy [m/s], yaw rate wz [rad/s]."""

    vx: float
    vy: float
    wz: float
    #: Each leg's share in the solve (index = leg - 1), 0 = not in contact.
    contact_weights: tuple[float, ...]
    #: RMS disagreement of the legs with the rigid-body solution [m/s] (weighted): slip or a wrong
    #: contact guess; 0 for a consistent estimate and for a robot at rest.
    residual_m_per_s: float
    #: False when too few legs could be on the ground (eq. 8.18): the robot is taken to be at rest.
    supported: bool

    @staticmethod
    def at_rest() -> "BodyVelocity":
        return BodyVelocity(0.0, 0.0, 0.0, (0.0,) * NUMBER_OF_LEGS, 0.0, False)


class VelocityMethod(Protocol):
    name: str

    def estimate(self, stamp_s: float, positions: Sequence[float], velocities: Sequence[float]) -> BodyVelocity:
        """The body's velocity from six leg angles [rad] and angular velocities [rad/s] at a time [s]."""

    def reset(self) -> None:
        """Forget what earlier states left (a new integration starts)."""


def rigid_body_rows(hip_positions: dict[int, tuple[float, float]] = HIP_POSITIONS_M) -> np.ndarray:
    """The 12 x 3 matrix of the rows above, two per leg (forward, sideways), legs in id order."""
    rows = []
    for leg in LEG_IDS:
        x, y = hip_positions[leg]
        rows.append((1.0, 0.0, -y))
        rows.append((0.0, 1.0, x))
    return np.array(rows)


def solve_twist(rows: np.ndarray, leg_speeds: Sequence[float], weights: Sequence[float],
                sideways_row_weight: float = 1.0) -> tuple[np.ndarray, float]:
    """Weighted least squares (vx, vy, wz) over the legs; and the weighted RMS residual [m/s].

    Each leg contributes its forward row with target leg_speeds[i] and weight weights[i], and
    its sideways row with target 0 and weight weights[i] * sideways_row_weight. Needs the
    weighted rows to have rank 3 (two distinct legs).
    """
    weight_rows = np.repeat(np.asarray(weights, dtype=float), 2) * np.tile((1.0, sideways_row_weight), NUMBER_OF_LEGS)
    targets = np.zeros(2 * NUMBER_OF_LEGS)
    targets[0::2] = leg_speeds
    root = np.sqrt(weight_rows)
    twist, *_ = np.linalg.lstsq(rows * root[:, None], targets * root, rcond=None)
    residuals = rows @ twist - targets
    total = float(weight_rows.sum())
    rms = math.sqrt(float(weight_rows @ residuals ** 2) / total) if total > 0.0 else 0.0
    return twist, rms


@dataclass(frozen=True)
class ThesisMethod:
    """The thesis' leg odometry (eqs. 8.17-8.19, 8.27), bugs of the original aside."""

    window: ContactWindow
    leg_radius_m: float
    #: R_eff / R: the original's calibrated rolling radius (0.073 m for the 80 mm leg).
    effective_radius_factor: float = THESIS_EFFECTIVE_RADIUS_FACTOR
    hip_positions: dict[int, tuple[float, float]] = field(default_factory=lambda: dict(HIP_POSITIONS_M))
    name: str = "thesis"

    def contact_legs(self, positions: Sequence[float]) -> list[int]:
        """Indices of the 3 legs taken as the support, or [] when fewer than 3 can touch (eq. 8.18)."""
        candidates = [index for index, angle in enumerate(positions) if self.window.contains(angle)]
        if len(candidates) < MINIMUM_SUPPORTING_LEGS:
            return []

        def score(index: int) -> float:  # eq. 8.19 on the wrapped angle: pi^2 standing tallest, 0 at pi
            return (positions[index] % (2.0 * math.pi) - math.pi) ** 2

        return sorted(sorted(candidates, key=score, reverse=True)[:THESIS_LEGS_KEPT])

    def leg_speed(self, angle: float, rate: float) -> float:
        """Eq. 8.27: R_eff (theta_dot - theta_dot cos(pi + theta))."""
        return self.effective_radius_factor * self.leg_radius_m * rate * (1.0 - math.cos(math.pi + angle))

    @cached_property
    def rows(self) -> np.ndarray:
        """rigid_body_rows of the hips, built once (the method runs at the leg-state rate)."""
        return rigid_body_rows(self.hip_positions)

    def reset(self) -> None:
        """Nothing to forget: the thesis' method has no memory."""

    def estimate(self, stamp_s: float, positions: Sequence[float], velocities: Sequence[float]) -> BodyVelocity:
        legs = self.contact_legs(positions)
        if not legs:
            return BodyVelocity.at_rest()
        weights = [1.0 if index in legs else 0.0 for index in range(NUMBER_OF_LEGS)]
        speeds = [self.leg_speed(angle, rate) for angle, rate in zip(positions, velocities)]
        twist, rms = solve_twist(self.rows, speeds, weights)
        return BodyVelocity(float(twist[0]), float(twist[1]), float(twist[2]), tuple(weights), rms, True)


def hip_speed(rate: float, depth: float, compression_m: float) -> float:
    """A leg's hip speed over its contact: theta_dot times the (compressed) hip height above it."""
    return rate * (depth - compression_m)


def stance_loads(depths: Sequence[Optional[float]], stiffness: float, weight: float) -> list[float]:
    """Each leg's share of the body's weight [N] on flat ground, from how deep it reaches [m].

    The legs are springs of `stiffness` [N/m]: with the floor at depth h below the hips, a leg
    reaching d > h carries stiffness (d - h), and h is where the loads add up to `weight`
    (the deepest legs first; None = a leg that cannot touch). Body tilt is neglected.
    """
    reaching = sorted((depth for depth in depths if depth is not None), reverse=True)
    floor_depth = -math.inf
    for count in range(1, len(reaching) + 1):
        floor_depth = (sum(reaching[:count]) - weight / stiffness) / count
        if count == len(reaching) or floor_depth >= reaching[count]:
            break
    return [0.0 if depth is None else stiffness * max(0.0, depth - floor_depth) for depth in depths]


@dataclass
class ArcMethod:
    """Leg odometry on the leg's real arc geometry and a compliant-leg load model."""

    window: ContactWindow
    shape: CLegShape
    #: The stance legs' radial stiffness [N/m] (thesis: fibreglass leg, 8166 N/m).
    leg_stiffness_n_per_m: float = LEG_STIFFNESS_N_PER_M
    #: The weight the legs carry [N] (the whole robot's).
    supported_weight_n: float = SUPPORTED_WEIGHT_N
    #: A leg's share rises towards its load with this time constant after touch-down [s] (and
    #: falls at once at lift-off): a landing leg still turning at the aerial speed slides until
    #: its compliance has taken the load.
    touch_down_time_constant_s: float = TOUCH_DOWN_TIME_CONSTANT_S
    #: Weight of the no-skid (sideways) rows against the rolling rows: below 1, turning in place
    #: lets the front and rear legs skid sideways, as a skid-steered robot's do.
    sideways_row_weight: float = SIDEWAYS_ROW_WEIGHT
    hip_positions: dict[int, tuple[float, float]] = field(default_factory=lambda: dict(HIP_POSITIONS_M))
    name: str = "arc"

    def __post_init__(self) -> None:
        self._shares: Optional[list[float]] = None
        self._last_stamp: Optional[float] = None

    @cached_property
    def rows(self) -> np.ndarray:
        """rigid_body_rows of the hips, built once (the method runs at the leg-state rate)."""
        return rigid_body_rows(self.hip_positions)

    def reset(self) -> None:
        self._shares, self._last_stamp = None, None

    def depths(self, positions: Sequence[float]) -> list[Optional[float]]:
        """How far below its hip each leg reaches [m]; None outside the contact window."""
        return [lowest_point_depth(self.shape, angle) if self.window.contains(angle) else None for angle in positions]

    def load_shares(self, stamp_s: float, depths: Sequence[Optional[float]]) -> list[float]:
        """Each leg's share of the weight (0..1), lagging behind the load model at touch-down."""
        loads = stance_loads(depths, self.leg_stiffness_n_per_m, self.supported_weight_n)
        shares = [load / self.supported_weight_n for load in loads]
        previous, step = self._shares, None if self._last_stamp is None else stamp_s - self._last_stamp
        if previous is not None and step is not None and self.touch_down_time_constant_s > 0.0:
            blend = min(1.0, step / self.touch_down_time_constant_s)
            shares = [share if share < old else old + (share - old) * blend for share, old in zip(shares, previous)]
        self._shares, self._last_stamp = shares, stamp_s
        return shares

    def leg_speed(self, angle: float, rate: float, compression_m: float = 0.0) -> float:
        """The hip's forward speed over its contact point: its height above it times theta_dot."""
        return hip_speed(rate, lowest_point_depth(self.shape, angle), compression_m)

    def estimate(self, stamp_s: float, positions: Sequence[float], velocities: Sequence[float]) -> BodyVelocity:
        depths = self.depths(positions)
        if sum(1 for depth in depths if depth is not None) < MINIMUM_SUPPORTING_LEGS:
            self.load_shares(stamp_s, [None] * NUMBER_OF_LEGS)
            return BodyVelocity.at_rest()
        shares = self.load_shares(stamp_s, depths)
        if sum(1 for share in shares if share > 0.0) < 2:  # the lag has not let two legs take the load yet
            return BodyVelocity.at_rest()
        speeds = [hip_speed(rate, depth, share * self.supported_weight_n / self.leg_stiffness_n_per_m)
                  if share > 0.0 else 0.0 for rate, depth, share in zip(velocities, depths, shares)]
        twist, rms = solve_twist(self.rows, speeds, shares, self.sideways_row_weight)
        return BodyVelocity(float(twist[0]), float(twist[1]), float(twist[2]), tuple(shares), rms, True)
