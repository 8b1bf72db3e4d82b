"""One gait trial: the walk the gait search measures, which walk_report repeats to the digit.

A trial is the start of the main job (walk_report): the robot lying at the origin of the world
stands up, the leg odometry is put on the truth, and the alternating tripod starts with the
trial's args; one cycle of warm-up, then `cycles` counted cycles measured as the chapter-5 study
measures a walk (gait_study.measure_walk: speed, cost of transport from the simulated joint
torques and velocities, tilt, torque saturation) plus the lowest hip height and the fastest leg.
Because the sim profile runs in lockstep, the same args on the same world give the same figures
on any machine; walk_report --gait-params walks the same start with more cycles and measures the
same window (trial_measures), so it reproduces the search's figures (docs/gait-search.md).

`trial_feasibility` turns the figures into the search's constraints (no fall, tilt and hip-height
limits, the drives' speed and torque) and `TrialResult.objectives` into its two objectives.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

from clhero_core.gait_params import args_text
from clhero_core.robot_geometry import LEG_SHAPES, MAX_LEG_VELOCITY

from .gait_study import FALLS, TOO_SLOW, WALKS, Judgement, WalkMeasures, measure_walk, refused_run

PATTERN = "alternating_tripod"
#: Cycles walked before the counted ones (the start from standing is not the gait).
WARM_UP_CYCLES = 1
DEFAULT_TRIAL_CYCLES = 3
#: A trial ends without its cycles after this many times their nominal duration plus the
#: positioning allowance [s of sim time], or once the chassis tilts past the study's fall limit.
RUN_TIME_FACTOR = 3.0
POSITIONING_ALLOWANCE_S = 5.0
#: Wall-time limit of one trial's walk [s].
TRIAL_WALL_TIMEOUT_S = 300.0
#: The cost of transport a trial that did not walk is given (an objective must be a number; the
#: constraints mark it infeasible, so it never reaches the front).
NOT_WALKED_COST_OF_TRANSPORT = 100.0


@dataclass(frozen=True)
class TrialLimits:
    """What a usable gait keeps to (the search's constraints)."""

    #: Roll or pitch of the chassis at most [deg] (the study's 45 deg is a fall).
    max_tilt_deg: float = 20.0
    #: The hips at least this high over the ground at every instant [m] (standing: about 0.15).
    min_hip_height_m: float = 0.10
    #: Share of leg samples at the drives' peak torque at most (the study's "exceeds the motor").
    max_saturated_share: float = Judgement().max_saturated_share
    #: Fastest leg at most [rad/s]: the drives' top speed.
    max_leg_speed_rad_per_s: float = MAX_LEG_VELOCITY


@dataclass(frozen=True)
class TrialResult:
    """A trial's figures: the study's measures and what the constraints need besides."""

    measures: WalkMeasures
    lowest_hip_m: float
    fastest_leg_rad_per_s: float

    @property
    def walked(self) -> bool:
        return self.measures.outcome == WALKS and math.isfinite(self.measures.average_speed_m_per_s)

    def objectives(self) -> tuple[float, float]:
        """(speed [m/s], maximised; cost of transport, minimised); a trial that did not walk: 0 and
        NOT_WALKED_COST_OF_TRANSPORT."""
        if not self.walked or not math.isfinite(self.measures.cost_of_transport):
            return 0.0, NOT_WALKED_COST_OF_TRANSPORT
        return self.measures.average_speed_m_per_s, self.measures.cost_of_transport

    def as_dict(self) -> dict:
        return {"measures": asdict(self.measures), "lowest_hip_m": self.lowest_hip_m,
                "fastest_leg_rad_per_s": self.fastest_leg_rad_per_s}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "TrialResult":
        return cls(WalkMeasures(**data["measures"]), float(data["lowest_hip_m"]), float(data["fastest_leg_rad_per_s"]))


def trial_feasibility(result: TrialResult, limits: TrialLimits = TrialLimits()) -> dict[str, float]:
    """The search's constraints by name, each met at or below 0 (Optuna's convention): walked (the
    study's judgement: no fall, not too slow, the drives keep the gait's pace), tilt, lowest hip
    height, torque saturation, fastest leg; a figure that was not measured does not meet its."""
    measures = result.measures

    def finite(value: float) -> float:
        return value if math.isfinite(value) else 1.0

    return {"walked": 0.0 if result.walked else 1.0,
            "tilt_deg": finite(measures.max_tilt_deg - limits.max_tilt_deg),
            "hip_height_m": finite(limits.min_hip_height_m - result.lowest_hip_m),
            "torque_saturation": finite(measures.saturated_share - limits.max_saturated_share),
            "leg_speed_rad_per_s": finite(result.fastest_leg_rad_per_s - limits.max_leg_speed_rad_per_s)}


def counted_boundaries(phase_entries: Sequence[float], cycles: int) -> list[float]:
    """The phase entries that bound the counted steps: after the warm-up's, 2 per cycle."""
    first = 2 * WARM_UP_CYCLES
    return list(phase_entries)[first:first + 2 * cycles + 1]


def trial_measures(args: Mapping[str, Any], poses, legs, phase_entries: Sequence[float], cycles: int, mass_kg: float,
                   leg_shape: str, run_s: float) -> TrialResult:
    """A trial's figures from its samples (live or recorded alike) and its phase entries."""
    radius = LEG_SHAPES[leg_shape].outer_radius_m
    angle_deg, velocity = math.degrees(float(args["ground_angle"])), float(args["ground_velocity"])
    boundaries = counted_boundaries(phase_entries, cycles)
    if len(boundaries) < 2 * cycles + 1:
        fell = bool(poses) and max(pose.tilt for pose in poses) > Judgement().max_tilt_rad
        measures = refused_run(angle_deg, velocity, radius, "fell" if fell else
                               f"{max(0, len(boundaries) - 1)} of {2 * cycles} counted steps in {run_s:.0f} s",
                               FALLS if fell else TOO_SLOW)
        return TrialResult(measures, math.nan, math.nan)
    measures = measure_walk(angle_deg, velocity, poses, legs, boundaries, mass_kg, radius)
    begin, end = boundaries[0], boundaries[-1]
    window = [pose.z for pose in poses if begin <= pose.time <= end]
    speeds = [abs(speed) for sample in legs if begin <= sample.time <= end for speed in sample.velocities]
    return TrialResult(measures, min(window), max(speeds) if speeds else math.nan)


@dataclass(frozen=True)
class TrialSettings:
    """Where and how a trial walks."""

    leg_shape: str = "c160"
    world: str = "flat"
    cycles: int = DEFAULT_TRIAL_CYCLES
    real_time_factor: float = 0.0
    log_folder: Optional[Path] = None


def simulation_overrides(settings: TrialSettings) -> list[str]:
    """The stack's parameters of a trial (walk_report's for the same legs and world)."""
    return [f"sim_control_interface.leg_shape={settings.leg_shape}", f"sim_control_interface.world={settings.world}"]


def trial_deadline(args: Mapping[str, Any], cycles: int) -> float:
    """How much sim time a trial's walk may take [s]."""
    half_period = float(args["ground_angle"]) / float(args["ground_velocity"])
    return POSITIONING_ALLOWANCE_S + RUN_TIME_FACTOR * (cycles + WARM_UP_CYCLES) * 2.0 * half_period


def walk_trial(args: Mapping[str, Any], settings: TrialSettings, label: Optional[str] = None) -> dict:
    """One trial as a Dask task (study_cluster.py): a fresh stack in the worker's ROS domain stands
    up, starts the tripod with args and walks until its counted cycles are measured (or it falls,
    or runs out of time); TrialResult.as_dict(). label: its logs' folder in settings.log_folder
    (default: one of this process and instant's own)."""
    label = label or f"trial_{os.getpid()}_{time.time_ns()}"
    log_dir = settings.log_folder / label if settings.log_folder is not None else None
    try:
        return _walk_trial(args, settings, log_dir)
    except (RuntimeError, TimeoutError) as error:  # TaskFailed and a stack that would not start: where to look
        raise RuntimeError(f"{type(error).__name__}: {error}" + (f" (logs in {log_dir})" if log_dir else "")) \
            from error


def _walk_trial(args: Mapping[str, Any], settings: TrialSettings, log_dir: Optional[Path]) -> dict:
    from .sim_session import SimulatedRobot, TaskFailed

    with SimulatedRobot(real_time_factor=settings.real_time_factor, overrides=simulation_overrides(settings),
                        patterns=("stand_up", PATTERN), log_dir=log_dir, pin_cpus=False) as robot:
        robot.stand_up()
        robot.reset_odometry_to_truth()
        try:
            begin = robot.start_pattern(PATTERN, args_text(args))
        except TaskFailed as refused:
            radius = LEG_SHAPES[settings.leg_shape].outer_radius_m
            measures = refused_run(math.degrees(float(args["ground_angle"])), float(args["ground_velocity"]), radius,
                                   str(refused))
            return TrialResult(measures, math.nan, math.nan).as_dict()
        needed = 2 * (WARM_UP_CYCLES + settings.cycles) + 1
        deadline = begin + trial_deadline(args, settings.cycles)

        def phase_entries() -> list[float]:
            return phase_entry_times(robot.entries(PATTERN, since=begin))

        def fallen() -> bool:
            pose = robot.latest_pose()
            return pose is not None and pose.tilt > Judgement().max_tilt_rad

        robot.wait_until(lambda: len(phase_entries()) >= needed or robot.sim_time() >= deadline or fallen(),
                         TRIAL_WALL_TIMEOUT_S)
        robot.orders.stop(PATTERN)
        result = measured_since(robot, args, begin, settings.cycles, settings.leg_shape)
    return result.as_dict()


def phase_entry_times(entries) -> list[float]:
    """The sim times the tripod entered a phase (its states 3 and 4), in order."""
    from clhero_gait_controller.patterns.tripod import PHASE_STATES

    return [entry.time for entry in entries if entry.state in PHASE_STATES]



def measured_since(robot, args: Mapping[str, Any], begin: float, cycles: int, leg_shape: str) -> TrialResult:
    """A walk started at `begin` measured as a trial is, from the robot's samples so far: the
    trial itself, or a longer walk of the same start (walk_report --gait-params)."""
    from .gait_study_runner import robot_mass_kg

    poses, legs, _ = robot.observer.snapshot()
    return trial_measures(args, [pose for pose in poses if pose.time >= begin],
                          [sample for sample in legs if sample.time >= begin],
                          phase_entry_times(robot.entries(PATTERN, since=begin)), cycles, robot_mass_kg(leg_shape),
                          leg_shape, robot.sim_time() - begin)
