"""The Hokuyo URG-04LX-UG01 laser range finder (thesis 10.1, Fig. 10.1) in MuJoCo.

The sensor turns a mirror at 10 revolutions per second and measures one range every 1/1024 of
a revolution; its scan uses steps 44 to 726 (683 beams over 239.8 deg), step 384 looking forward
(+x of the `laser` frame), angles growing counter-clockwise seen from above (REP 103), as the
Hokuyo's ROS drivers publish them. Ranges 20 mm to 5.6 m; accuracy +-30 mm up to 1 m and +-3 %
of the range beyond (the datasheet's figures), simulated as Gaussian noise of a third of that
bound, clipped to it, so that every reading is within the datasheet's accuracy.

A scan is cast in one call of MuJoCo's batched rays (mj_multiRay) from the `laser` site, at the
moment the scan is published (the real sensor's 0.1 s sweep is not spread over time: at the
robot's speeds it moves under 2 cm during one). The robot's chassis, which carries the sensor, is
not seen; its legs are, where they swing through the scan plane, as on the robot. A leg that can
never come into the field of view (the rear pair, behind the laser's 240 deg) is left out of the
casting (unseen_bodies: a bound on where each leg's geoms can be at any angle and compression),
which saves a quarter of the rays' tests and changes no reading. Out-of-range
readings follow REP 117: +inf where nothing is within range_max, -inf where something is closer
than range_min. The noise of a scan is drawn from (seed, scan time): the same run gives the same
scans, whichever scans anyone listened to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

#: The MJCF site the scans are cast from, and the frame they are published in.
LASER_SITE = "laser"
#: The geom group of the robot's parts the laser can never see; the casting takes group 0 only.
#: (MuJoCo's viewer and renderer draw groups 0-2 alike: nothing changes on a picture.)
UNSEEN_GEOM_GROUP = 1
CAST_GEOM_GROUPS = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)


@dataclass(frozen=True)
class LaserSettings:
    """The URG-04LX-UG01's scan geometry and accuracy (defaults: its datasheet)."""

    first_step: int = 44
    last_step: int = 726
    front_step: int = 384
    steps_per_revolution: int = 1024
    range_min_m: float = 0.02
    range_max_m: float = 5.6
    scan_period_s: float = 0.1
    #: The accuracy bound up to near_range_m [m], and beyond it as a fraction of the range.
    near_accuracy_m: float = 0.03
    near_range_m: float = 1.0
    far_accuracy_fraction: float = 0.03
    noise: bool = True
    seed: int = 1

    def __post_init__(self) -> None:
        if not 0 <= self.first_step <= self.front_step <= self.last_step < self.steps_per_revolution:
            raise ValueError("steps must satisfy 0 <= first_step <= front_step <= last_step < steps_per_revolution")
        if not 0.0 < self.range_min_m < self.range_max_m:
            raise ValueError(f"need 0 < range_min_m < range_max_m, got {self.range_min_m} and {self.range_max_m}")

    @property
    def beam_count(self) -> int:
        return self.last_step - self.first_step + 1

    @property
    def angle_increment_rad(self) -> float:
        return 2.0 * math.pi / self.steps_per_revolution

    @property
    def angle_min_rad(self) -> float:
        return (self.first_step - self.front_step) * self.angle_increment_rad

    @property
    def angle_max_rad(self) -> float:
        return (self.last_step - self.front_step) * self.angle_increment_rad

    @property
    def time_increment_s(self) -> float:
        """The time between two beams of a sweep [s] (LaserScan.time_increment)."""
        return self.scan_period_s / self.steps_per_revolution


def beam_angles(settings: LaserSettings) -> np.ndarray:
    """Each beam's angle in the laser frame [rad], first to last (LaserScan's order)."""
    steps = np.arange(settings.first_step, settings.last_step + 1) - settings.front_step
    return steps * settings.angle_increment_rad


def accuracy_bound_m(ranges_m: np.ndarray, settings: LaserSettings) -> np.ndarray:
    """The datasheet's accuracy at each true range [m]."""
    return np.where(ranges_m <= settings.near_range_m, settings.near_accuracy_m,
                    settings.far_accuracy_fraction * ranges_m)


def within_limits(ranges_m: np.ndarray, settings: LaserSettings) -> np.ndarray:
    """Readings as LaserScan carries them (REP 117): no return (negative) or beyond range_max ->
    +inf, closer than range_min -> -inf, the rest as they are."""
    limited = np.array(ranges_m, dtype=np.float64)
    limited[(limited < 0.0) | (limited > settings.range_max_m)] = math.inf
    limited[(limited >= 0.0) & (limited < settings.range_min_m)] = -math.inf
    return limited


def noisy(true_ranges_m: np.ndarray, settings: LaserSettings, scan_time_ns: int) -> np.ndarray:
    """The true ranges with the sensor's noise (none where no ray hit, nor when noise is off)."""
    if not settings.noise:
        return np.array(true_ranges_m, dtype=np.float64)
    bound = accuracy_bound_m(true_ranges_m, settings)
    generator = np.random.default_rng([settings.seed, scan_time_ns])
    error = np.clip(generator.normal(0.0, 1.0, true_ranges_m.shape) * bound / 3.0, -bound, bound)
    return np.where(true_ranges_m >= 0.0, true_ranges_m + error, true_ranges_m)


def unseen_bodies(model: mujoco.MjModel, settings: LaserSettings, carrier: str = "base_link") -> list[int]:
    """The bodies hung on the carrier (the legs' hubs, the Cs) that no beam can reach at any joint
    position: all of a moving part's geoms lie within a sphere about where its hinge meets the
    carrier (its reach at the model's rest position, plus its slides' travel), and a sphere whose
    disc in the plane lies wholly behind the field of view, seen from the laser, is never hit."""
    carrier_id = model.body(carrier).id
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rotation = data.xmat[carrier_id].reshape(3, 3)
    laser = rotation.T @ (data.site_xpos[model.site(LASER_SITE).id] - data.xpos[carrier_id])
    half_field = 0.5 * (settings.last_step - settings.first_step) * settings.angle_increment_rad
    unseen = []
    for part in (body for body in range(model.nbody) if model.body_parentid[body] == carrier_id and body != carrier_id):
        family = [body for body in range(model.nbody) if _descends_from(model, body, part)]
        centre = data.xpos[part]
        reach = max((np.linalg.norm(data.geom_xpos[geom] - centre) + model.geom_rbound[geom]
                     for geom in range(model.ngeom) if model.geom_bodyid[geom] in family), default=0.0)
        reach += sum(float(np.ptp(model.jnt_range[joint])) for joint in range(model.njnt)
                     if model.jnt_bodyid[joint] in family and model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_SLIDE)
        offset = rotation.T @ (centre - data.xpos[carrier_id]) - laser
        distance = math.hypot(offset[0], offset[1])
        if distance <= reach:
            continue  # around the laser itself: it may be anywhere
        bearing = abs(math.atan2(offset[1], offset[0]))
        if bearing - math.asin(reach / distance) > half_field:
            unseen += family
    return unseen


def _descends_from(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body != 0:
        if body == ancestor:
            return True
        body = model.body_parentid[body]
    return ancestor == 0


class SimulatedLaser:
    """Casts the URG-04LX's scans in a compiled model with a `laser` site on the body `carrier`.
    Puts the robot's parts it can never see (unseen_bodies) into UNSEEN_GEOM_GROUP."""

    def __init__(self, model: mujoco.MjModel, settings: LaserSettings = LaserSettings(),
                 carrier: str = "base_link") -> None:
        self.settings = settings
        self._model = model
        self._site = model.site(LASER_SITE).id
        self._carrier = model.body(carrier).id
        hidden = set(unseen_bodies(model, settings, carrier))
        for geom in range(model.ngeom):
            if model.geom_bodyid[geom] in hidden:
                model.geom_group[geom] = UNSEEN_GEOM_GROUP
        angles = beam_angles(settings)
        #: Beam directions in the laser frame, one row each.
        self._directions = np.column_stack((np.cos(angles), np.sin(angles), np.zeros_like(angles)))
        count = settings.beam_count
        self._world_directions = np.empty((count, 3))
        self._geoms = np.empty(count, dtype=np.int32)
        self._distances = np.empty(count)

    def true_ranges(self, data: mujoco.MjData) -> np.ndarray:
        """Each beam's distance to the nearest surface [m] (-1 where none within range_max)."""
        origin = data.site_xpos[self._site].copy()
        rotation = data.site_xmat[self._site].reshape(3, 3)
        np.matmul(self._directions, rotation.T, out=self._world_directions)
        mujoco.mj_multiRay(self._model, data, origin, self._world_directions.ravel(), CAST_GEOM_GROUPS, True,
                           self._carrier,
                           self._geoms, self._distances, None, self.settings.beam_count, self.settings.range_max_m)
        return self._distances.copy()

    def scan(self, data: mujoco.MjData, scan_time_ns: int) -> np.ndarray:
        """One scan as LaserScan.ranges carries it [m] (float32, REP 117 limits)."""
        ranges = within_limits(noisy(self.true_ranges(data), self.settings, scan_time_ns), self.settings)
        return ranges.astype(np.float32)
