"""The chapter-5 gait study's core: what one walk measures, how a run is judged, the sweep's CSV.

The thesis (chapter 5) studied the alternating tripod against the ground sweep angle alpha_GSA
and the ground velocity omega_G: distance per step, apex (the body's highest point) per step,
Lambda (the vertical oscillation between the apex and the transition between tripods) and
distance per time, and drew the region where the robot walks (Fig. 5.23). A "step" there is one
tripod's stance: one phase of the gait (half a cycle).

This module is plain Python (no ROS): `measure_walk` turns the recorded ground truth, leg states
and phase entries of one walk into `WalkMeasures`; `judge` names the outcome (walks, too slow,
exceeds the motor, falls); `StudyTable` is the sweep's CSV, rewritten atomically after every
run so that an interrupted sweep resumes from what it wrote; `thesis_trends` checks the
relations the thesis states. gait_study_runner.py runs the walks on the simulated stack.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Optional, Sequence

from clhero_core.atomic_files import write_text_atomically
from clhero_core.leg_geometry import cycloid_half_step
from clhero_core.robot_geometry import MAX_LEG_VELOCITY, PEAK_LEG_TORQUE_NM
from clhero_gait_controller.gait_math import air_velocity

if TYPE_CHECKING:  # the records of sim_session (which imports rclpy; this module does not)
    from .sim_session import LegSample, PoseSample

GRAVITY_M_PER_S2 = 9.81
#: Outcomes of a run (the stability region's classes).
WALKS, TOO_SLOW, EXCEEDS_MOTOR, FALLS = "walks", "too slow", "exceeds the motor", "falls"
OUTCOMES = (WALKS, TOO_SLOW, EXCEEDS_MOTOR, FALLS)
#: A transition's height is looked for this share of a step either side of its phase entry
#: (transition_height).
TRANSITION_SEARCH_SHARE = 0.25


@dataclass(frozen=True)
class Judgement:
    """Limits that decide a run's outcome."""

    #: Tilted further than this (roll or pitch) = fell [rad].
    max_tilt_rad: float = math.radians(45.0)
    #: Slower than this on average = too slow to count as walking [m/s] (the thesis' lower bound
    #: on the sweep angle is "a reasonable travelled distance").
    min_speed_m_per_s: float = 0.02
    #: A step shorter than this share of eq. 9.13's = the legs slip or stall (too slow to walk).
    min_step_share: float = 0.5
    #: Slower than this share of the nominal speed (eq. 9.13's step per phase time) = the drives
    #: cannot swing the aerial tripod round in the phase time, and every phase waits for it.
    min_timing_share: float = 0.5
    #: The drives at their peak torque for more than this share of the samples = exceeds the motor.
    max_saturated_share: float = 0.05
    #: |torque| within this of the peak counts as saturated [N m].
    saturation_margin_nm: float = 0.05
    #: Turning more than this per metre walked = not straight [deg/m]; a walk shorter than
    #: min_distance_for_heading_m has no heading rate (not straight).
    max_heading_change_deg_per_m: float = 5.0
    min_distance_for_heading_m: float = 0.05


@dataclass(frozen=True)
class WalkMeasures:
    """What one walk at (ground_angle, ground_velocity) measured over its counted steps (SI units)."""

    ground_angle_deg: float
    ground_velocity_rad_per_s: float
    outcome: str
    steps: int
    distance_per_step_m: float
    predicted_step_m: float  # thesis eq. 9.13 (rolling cycloid)
    apex_m: float  # mean over the steps of the chassis' highest point (hip height)
    lambda_m: float  # mean over the steps of apex minus the height at the transitions (transition_height)
    average_speed_m_per_s: float
    nominal_speed_m_per_s: float  # eq. 9.13's step per phase time (ground_angle / ground_velocity)
    cost_of_transport: float  # drive energy (sum |torque x velocity| dt) / (weight x distance)
    peak_torque_nm: float
    rms_torque_nm: float
    saturated_share: float  # share of leg samples at the peak torque
    max_tilt_deg: float
    heading_change_deg_per_m: float
    lateral_drift_m: float
    straight: bool
    air_velocity_rad_per_s: float
    note: str = ""

    @property
    def key(self) -> tuple[float, float]:
        return grid_key(self.ground_angle_deg, self.ground_velocity_rad_per_s)


def grid_key(ground_angle_deg: float, ground_velocity: float) -> tuple[float, float]:
    """The identity of a grid point (rounded, so that a CSV round trip finds it again)."""
    return round(float(ground_angle_deg), 3), round(float(ground_velocity), 4)


def refused_run(ground_angle_deg: float, ground_velocity: float, leg_radius_m: float, reason: str,
                outcome: str = EXCEEDS_MOTOR) -> WalkMeasures:
    """A grid point the gait could not walk at all (its args refused, or it never started)."""
    nan = math.nan
    angle = math.radians(ground_angle_deg)
    predicted = cycloid_half_step(leg_radius_m, angle)
    return WalkMeasures(ground_angle_deg, ground_velocity, outcome, 0, nan, predicted, nan, nan, nan,
                        predicted * ground_velocity / angle, nan, nan, nan, nan, nan, nan, nan, False,
                        air_velocity(angle, ground_velocity), reason)


def _trapezoid(times: Sequence[float], values: Sequence[float]) -> float:
    return sum(0.5 * (values[i] + values[i + 1]) * (times[i + 1] - times[i]) for i in range(len(times) - 1))


def measure_walk(ground_angle_deg: float, ground_velocity: float, poses: Sequence["PoseSample"],
                 legs: Sequence["LegSample"], boundaries: Sequence[float], mass_kg: float, leg_radius_m: float,
                 judgement: Judgement = Judgement(), peak_torque_nm: float = PEAK_LEG_TORQUE_NM) -> WalkMeasures:
    """Measure a walk between consecutive phase entries (`boundaries`, sim times: each interval is
    one step) from ground-truth poses and leg states (with torques)."""
    angle = math.radians(ground_angle_deg)
    predicted = cycloid_half_step(leg_radius_m, angle)
    aerial = air_velocity(angle, ground_velocity)
    begin, end = boundaries[0], boundaries[-1]
    window = [pose for pose in poses if begin <= pose.time <= end]
    if len(boundaries) < 2 or len(window) < 2:
        return refused_run(ground_angle_deg, ground_velocity, leg_radius_m, "no whole step recorded", TOO_SLOW)
    tilt = max(pose.tilt for pose in window)
    distances, apexes, lambdas = [], [], []
    step_duration = (end - begin) / (len(boundaries) - 1)
    for step_begin, step_end in zip(boundaries, boundaries[1:]):
        inside = [pose for pose in window if step_begin <= pose.time <= step_end]
        if not inside:
            continue
        first, last = _pose_at(window, step_begin), _pose_at(window, step_end)
        distances.append(first.moved_to(last)[0])
        apex = max(pose.z for pose in inside)
        apexes.append(apex)
        lambdas.append(apex - 0.5 * (transition_height(poses, step_begin, step_duration)
                                     + transition_height(poses, step_end, step_duration)))
    start, finish = window[0], window[-1]
    along, across = start.moved_to(finish)
    duration = finish.time - start.time
    heading_change = math.degrees(abs(sum(math.remainder(b.yaw - a.yaw, 2.0 * math.pi)
                                          for a, b in zip(window, window[1:]))))
    counted = [sample for sample in legs if begin <= sample.time <= end]
    times = [sample.time for sample in counted]
    power = [sum(abs(torque * velocity) for torque, velocity in zip(sample.efforts, sample.velocities))
             for sample in counted]
    energy = _trapezoid(times, power) if len(counted) > 1 else math.nan
    torques = [abs(torque) for sample in counted for torque in sample.efforts]
    peak = max(torques) if torques else math.nan
    rms = math.sqrt(sum(t * t for t in torques) / len(torques)) if torques else math.nan
    saturated = (sum(1 for t in torques if t >= peak_torque_nm - judgement.saturation_margin_nm) / len(torques)
                 if torques else 0.0)
    distance_per_step = sum(distances) / len(distances) if distances else math.nan
    speed = along / duration if duration > 0.0 else math.nan
    per_metre = heading_change / along if along > judgement.min_distance_for_heading_m else math.inf
    straight = per_metre <= judgement.max_heading_change_deg_per_m
    cost_of_transport = energy / (mass_kg * GRAVITY_M_PER_S2 * along) if along > 0.0 else math.nan
    measures = WalkMeasures(
        ground_angle_deg, ground_velocity, WALKS, len(distances), distance_per_step, predicted,
        sum(apexes) / len(apexes) if apexes else math.nan, sum(lambdas) / len(lambdas) if lambdas else math.nan,
        speed, predicted * ground_velocity / angle, cost_of_transport, peak, rms, saturated,
        math.degrees(tilt), per_metre, across, straight, aerial)
    outcome, note = judge(measures, judgement)
    return replace(measures, outcome=outcome, note=note)


def transition_height(poses: Sequence["PoseSample"], phase_entry: float, step_duration: float) -> float:
    """The chassis' height at a tripod transition [m]: its lowest point within a quarter step of
    the phase entry. Between two transitions the height is one hump (apex mid-step; Lambda is the
    oscillation between apex and transition, thesis ch. 5),
    so the trough is the transition itself; the phase entry is only when the pattern saw its legs
    arrive, tens of ms of sim time late on a loaded machine at a real-time factor of 2, and the
    height there is already on the next hump's rising side."""
    reach = TRANSITION_SEARCH_SHARE * step_duration
    return min(pose.z for pose in poses if abs(pose.time - phase_entry) <= reach)


def measured_until(boundaries: Sequence[float]) -> float:
    """The sim time up to which measure_walk reads samples: the last boundary and the search
    for its transition's height after it (a quarter step)."""
    if len(boundaries) < 2:
        return boundaries[-1] if boundaries else -math.inf
    step_duration = (boundaries[-1] - boundaries[0]) / (len(boundaries) - 1)
    return boundaries[-1] + TRANSITION_SEARCH_SHARE * step_duration


def _pose_at(poses: Sequence["PoseSample"], time: float) -> "PoseSample":
    return min(poses, key=lambda pose: abs(pose.time - time))


def judge(measures: WalkMeasures, judgement: Judgement = Judgement()) -> tuple[str, str]:
    """(outcome, why) of a measured walk: falls, exceeds the motor, too slow, or walks."""
    if measures.max_tilt_deg > math.degrees(judgement.max_tilt_rad):
        return FALLS, f"tilted {measures.max_tilt_deg:.0f} deg"
    if measures.air_velocity_rad_per_s > MAX_LEG_VELOCITY:
        return EXCEEDS_MOTOR, f"aerial speed {measures.air_velocity_rad_per_s:.1f} rad/s > {MAX_LEG_VELOCITY:.1f}"
    if measures.saturated_share > judgement.max_saturated_share:
        return EXCEEDS_MOTOR, f"at the peak torque {100 * measures.saturated_share:.0f} % of the time"
    timing = measures.average_speed_m_per_s / measures.nominal_speed_m_per_s
    if not timing >= judgement.min_timing_share:
        return EXCEEDS_MOTOR, f"the swing keeps {100 * timing:.0f} % of the nominal speed"
    if not measures.average_speed_m_per_s >= judgement.min_speed_m_per_s:
        return TOO_SLOW, f"{measures.average_speed_m_per_s:.3f} m/s"
    if not measures.distance_per_step_m >= judgement.min_step_share * measures.predicted_step_m:
        return TOO_SLOW, f"steps of {1000 * measures.distance_per_step_m:.0f} mm (slipping)"
    return WALKS, "" if measures.straight else f"turns {measures.heading_change_deg_per_m:.1f} deg/m"


COLUMNS = tuple(field.name for field in fields(WalkMeasures))
_TYPES = {field.name: field.type for field in fields(WalkMeasures)}


def _parse(name: str, text: str):
    kind = _TYPES[name]
    if kind in ("int", int):
        return int(text)
    if kind in ("bool", bool):
        return text == "True"
    if kind in ("str", str):
        return text
    return float(text)


class StudyTable:
    """The sweep's results in a CSV file, one row per grid point, rewritten atomically per run."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.rows: dict[tuple[float, float], WalkMeasures] = {}

    def load(self) -> "StudyTable":
        """Read what an earlier (maybe interrupted) sweep wrote; a file of other columns is refused."""
        if not self.path.exists():
            return self
        with self.path.open(newline="") as stream:
            reader = csv.DictReader(stream)
            if tuple(reader.fieldnames or ()) != COLUMNS:
                raise ValueError(f"{self.path} is not a gait study table (its columns differ): move it away or "
                                 "choose another output folder")
            for row in reader:
                measures = WalkMeasures(**{name: _parse(name, row[name]) for name in COLUMNS})
                self.rows[measures.key] = measures
        return self

    def add(self, measures: WalkMeasures) -> None:
        self.rows[measures.key] = measures
        self.save()

    def save(self) -> None:
        text = io.StringIO()
        writer = csv.writer(text, lineterminator="\n")
        writer.writerow(COLUMNS)
        for key in sorted(self.rows):
            values = asdict(self.rows[key])
            writer.writerow([f"{values[name]:.6g}" if isinstance(values[name], float) else values[name]
                             for name in COLUMNS])
        self.path.parent.mkdir(parents=True, exist_ok=True)
        write_text_atomically(self.path, text.getvalue())

    def missing(self, points: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
        """The grid points not measured yet, in order."""
        return [point for point in points if grid_key(*point) not in self.rows]


@dataclass(frozen=True)
class Trend:
    """One relation the thesis states (chapter 5) and whether the sweep shows it."""

    statement: str
    holds: Optional[bool]  # None: the grid has too few walking points to tell
    evidence: str


def _increasing(values: Sequence[float]) -> bool:
    return all(later > earlier for earlier, later in zip(values, values[1:]))


#: Thesis table 5.11 (ground sweep angle 45 deg, ground velocity 1 rad/s): how far its Adams
#: simulation and the real robot differ per step [%] (the MSE of its chapter 5).
THESIS_TABLE_5_11 = {"ground_angle_deg": 45.0, "ground_velocity_rad_per_s": 1.0, "distance_per_step_pct": 13.34041,
                     "apex_pct": 2.28899, "lambda_pct": 0.69027}


def table_5_11_comparison(rows: Iterable[WalkMeasures]) -> Optional[dict]:
    """The thesis' table 5.11 next to what this study can set against it at the same point: how far
    the MuJoCo step is from eq. 9.13's (the thesis' Adams-vs-robot gap is its only other
    reference). None when the grid lacks the point or the robot did not walk there."""
    key = grid_key(THESIS_TABLE_5_11["ground_angle_deg"], THESIS_TABLE_5_11["ground_velocity_rad_per_s"])
    row = next((row for row in rows if row.key == key and row.outcome == WALKS), None)
    if row is None:
        return None
    return {"thesis": dict(THESIS_TABLE_5_11),
            "mujoco_step_vs_eq_9_13_pct": 100.0 * (row.distance_per_step_m / row.predicted_step_m - 1.0),
            "distance_per_step_m": row.distance_per_step_m, "apex_m": row.apex_m, "lambda_m": row.lambda_m}


def thesis_trends(rows: Iterable[WalkMeasures]) -> list[Trend]:
    """The chapter-5 relations, checked on the walking runs: distance per step and Lambda grow with
    alpha_GSA at each omega_G; distance per time grows with omega_G at each alpha_GSA; the apex is
    about the same in every run (the thesis: within 2.3 %)."""
    walking = [row for row in rows if row.outcome == WALKS]
    by_velocity: dict[float, list[WalkMeasures]] = {}
    by_angle: dict[float, list[WalkMeasures]] = {}
    for row in walking:
        by_velocity.setdefault(row.ground_velocity_rad_per_s, []).append(row)
        by_angle.setdefault(row.ground_angle_deg, []).append(row)

    def along(groups: dict[float, list[WalkMeasures]], order: str, value: str, unit: str,
              scale: float) -> tuple[list[bool], str]:
        verdicts, evidence = [], []
        for group_key in sorted(groups):
            series = sorted(groups[group_key], key=lambda row: getattr(row, order))
            if len(series) < 2:
                continue
            values = [getattr(row, value) for row in series]
            verdicts.append(_increasing(values))
            evidence.append(f"{group_key:g}: " + ", ".join(f"{scale * v:.1f}" for v in values) + f" {unit}")
        return verdicts, "; ".join(evidence)

    trends = []  # evidence: the values in order of the swept quantity, per value of the other
    for statement, groups, order, value, unit, scale in (
            ("distance per step grows with the ground sweep angle", by_velocity, "ground_angle_deg",
             "distance_per_step_m", "mm", 1000.0),
            ("Lambda grows with the ground sweep angle", by_velocity, "ground_angle_deg", "lambda_m", "mm", 1000.0),
            ("distance per time grows with the ground velocity", by_angle, "ground_velocity_rad_per_s",
             "average_speed_m_per_s", "mm/s", 1000.0)):
        verdicts, evidence = along(groups, order, value, unit, scale)
        trends.append(Trend(statement, all(verdicts) if verdicts else None, evidence or "too few walking runs"))
    apexes = [row.apex_m for row in walking]
    if len(apexes) >= 2:
        mean = sum(apexes) / len(apexes)
        spread = max(abs(apex - mean) for apex in apexes) / mean
        trends.append(Trend("the apex is about the same in every run (thesis: within 2.3 %)", spread <= 0.05,
                            f"{1000 * min(apexes):.1f}-{1000 * max(apexes):.1f} mm, within {100 * spread:.1f} % "
                            "of their mean"))
    else:
        trends.append(Trend("the apex is about the same in every run", None, "too few walking runs"))
    return trends
