"""gait_study: the thesis' chapter-5 study of the alternating tripod, swept in MuJoCo.

One concept: the sweep as a command (its grid, tasks, table and figures, and its points measured
again from their recordings); the measuring itself is gait_study.py's.

    gait_study --angles 30,45,60,75,90,120 --velocities 0.5,1,2,3,5 --output output/gait_study

For every (ground sweep angle, ground velocity) of the grid the real alternating_tripod pattern
walks the simulated robot on flat ground through the whole ROS 2 chain (the `sim` profile,
headless, in lockstep), and gait_study.py measures its steps. Every grid point is one Dask task
on a fresh simulated stack (study_cluster.py: a local cluster, one worker per core, or
--scheduler tcp://HOST:PORT; each worker in a ROS domain of its own), so a point's figures do not
depend on which worker walked it or what it walked before. Every result is written at once to
gait_study.csv (atomically), so an interrupted sweep (Ctrl-C, a crash) resumes from what it wrote
when run again with the same output folder (--fresh starts over). At the end it writes figures.png (distance per step, apex,
Lambda and cost of transport against the sweep angle, a line per velocity: the thesis' Figs.
5.19-5.21), stability_region.png (Fig. 5.23: walks / too slow / exceeds the motor / falls),
summary.json and prints the thesis' trends with what the sweep shows.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional, Sequence

from clhero_core.atomic_files import write_figure_atomically, write_json_atomically
from clhero_core.recording.reader import read_recording
from clhero_core.robot_geometry import LEG_SHAPES, NUMBER_OF_LEGS
from clhero_gait_controller.pattern_args import split_args_text
from clhero_gait_controller.patterns.tripod import PHASE_STATES
from clhero_gait_controller.response_codes import ControlAnswer

from .gait_study import (EXCEEDS_MOTOR, FALLS, OUTCOMES, TOO_SLOW, WALKS, Judgement, StudyTable, WalkMeasures,
    grid_key, measure_walk, measured_until, refused_run, table_5_11_comparison, thesis_trends)
from .recorded_run import RecordedRun
from .study_cluster import (ClusterChoice, ClusterUnavailable, add_cluster_arguments, cluster_choice, run_tasks,
    study_client, run_study_command)

PATTERN = "alternating_tripod"
#: The tripod's phases (states 3 and 4): each entry is the boundary between two steps.
#: The thesis' sweep angles and more (the contact window allows up to 207 deg), and ground
#: velocities around its default 1 rad/s up to where the aerial speed passes the motor's.
DEFAULT_ANGLES_DEG = (30.0, 45.0, 60.0, 75.0, 90.0, 120.0)
DEFAULT_VELOCITIES = (0.5, 1.0, 2.0, 3.0, 5.0)
#: Simulation speed of each stack: as fast as it computes (in lockstep a run is the same at any
#: speed and load: docs/simulation.md "Lockstep").
DEFAULT_REAL_TIME_FACTOR = 0.0
#: Counted gait cycles per run (after one cycle of warm-up from standing).
DEFAULT_CYCLES = 3
#: Ground truth at this rate for the apex and Lambda [Hz of sim time] (the sim profile's 50 Hz
#: would put a sample every 20 ms, a few mm of the body's oscillation).
GROUND_TRUTH_RATE_HZ = 200.0
#: Settling after the robot is put back standing at the origin [s of sim time].
SETTLE_S = 0.3
#: A run ends without its cycles after this many times their nominal duration (plus the
#: positioning allowance) [s of sim time].
RUN_TIME_FACTOR = 3.0
POSITIONING_ALLOWANCE_S = 5.0
#: Rows measured again from a recording agree with the live ones to this: the table keeps 6
#: significant digits, so a value rounded there is up to 5e-6 off (and two roundings 1e-5).
AGREEMENT_REL = 1e-5
#: The points' recordings, in the output folder, of what the study measures from (a recorder of
#: every topic would cost each stack time).
RECORDINGS_FOLDER = "recordings"
RECORDED_TOPICS = ("legs_state", "ground_truth/odom", "pattern_state", "pattern_command", "gait_manager_status",
                   "/diagnostics")
#: Wall-time limit of one run [s].
RUN_WALL_TIMEOUT_S = 180.0
OUTCOME_COLOURS = {WALKS: "tab:green", TOO_SLOW: "tab:orange", EXCEEDS_MOTOR: "tab:red", FALLS: "black"}


@dataclass(frozen=True)
class StudySettings:
    cycles: int
    leg_shape: str
    output: Path
    real_time_factor: float = DEFAULT_REAL_TIME_FACTOR
    record: bool = True


def robot_mass_kg(leg_shape: str) -> float:
    """The whole model's mass [kg] (chassis, hubs, legs), for the cost of transport."""
    from clhero_sim_control.robot_model import RobotModelParameters, load_model

    return float(load_model(RobotModelParameters(leg_shape=leg_shape)).body_mass.sum())


def walk_one(robot, angle_deg: float, velocity: float, settings: StudySettings, mass_kg: float,
             judgement: Judgement = Judgement()) -> WalkMeasures:
    """One grid point: standing at the origin, the tripod started with these args, its phases
    watched until `cycles` counted cycles (or a fall, or too long), then stopped and measured."""
    radius = LEG_SHAPES[settings.leg_shape].outer_radius_m
    angle = math.radians(angle_deg)
    robot.observer.set_pose(0.0, 0.0, 0.0, [0.0] * NUMBER_OF_LEGS)
    robot.wait_sim_time(SETTLE_S)
    robot.observer.clear()
    begin = robot.sim_time()
    answer = robot.orders.start(PATTERN, f"ground_angle: {angle:.6f}, ground_velocity: {velocity:g}")
    if not answer.ok:
        outcome = EXCEEDS_MOTOR if answer.code == ControlAnswer.CONSTRAINT_VIOLATED else TOO_SLOW
        return refused_run(angle_deg, velocity, radius, f"refused ({answer.code}): {answer.message}", outcome)
    needed = 2 * (settings.cycles + 1) + 1  # phase entries: one warm-up cycle, the counted ones, the end
    deadline = begin + POSITIONING_ALLOWANCE_S + RUN_TIME_FACTOR * (settings.cycles + 1) * 2.0 * angle / velocity

    def phase_entries() -> list[float]:
        return [entry.time for entry in robot.entries(PATTERN, since=begin) if entry.state in PHASE_STATES]

    def tilted() -> bool:
        pose = robot.latest_pose()
        return pose is not None and pose.tilt > judgement.max_tilt_rad

    robot.wait_until(lambda: len(phase_entries()) >= needed or robot.sim_time() >= deadline or tilted(),
                     RUN_WALL_TIMEOUT_S)
    robot.orders.stop(PATTERN)
    # Every sample the measures read, up to a quarter step after the last boundary (and a ground
    # truth period more): taken at once, the latest poses would still be on their way.
    until = measured_until(phase_entries()[2:needed]) + 2.0 / GROUND_TRUTH_RATE_HZ
    robot.wait_until(lambda: robot.sim_time() >= until, RUN_WALL_TIMEOUT_S)
    poses, legs, _ = robot.observer.snapshot()
    return measured_run(angle_deg, velocity, poses, legs, phase_entries(), settings.cycles, robot.sim_time() - begin,
                        mass_kg, radius, judgement)


def measured_run(angle_deg: float, velocity: float, poses, legs, phase_entries: Sequence[float], cycles: int,
                 run_s: float, mass_kg: float, radius: float, judgement: Judgement = Judgement()) -> WalkMeasures:
    """One grid point's figures from its samples and its phase entries (live or recorded alike):
    the warm-up cycle left out, `cycles` cycles measured."""
    boundaries = list(phase_entries)[2:2 * (cycles + 1) + 1]
    if len(boundaries) < 2:
        fell = bool(poses) and max(pose.tilt for pose in poses) > judgement.max_tilt_rad
        return refused_run(angle_deg, velocity, radius, "fell before a whole step" if fell else
                           f"{len(boundaries)} whole steps in {run_s:.0f} s", FALLS if fell else TOO_SLOW)
    return measure_walk(angle_deg, velocity, poses, legs, boundaries, mass_kg, radius, judgement)


def measures_from_recording(path: Path, cycles: int, judgement: Judgement = Judgement()) -> list[WalkMeasures]:
    """Every tripod run of a point's recording, measured as the live study measured it: its START
    order (with its args) to the next one, the recorded phase entries, ground truth and leg states."""
    recording = read_recording(path)
    run = RecordedRun(recording)
    leg_shape = recording.metadata.get("clhero.parameters/sim_control_interface", {}).get("leg_shape", "c160")
    radius, mass = LEG_SHAPES[leg_shape].outer_radius_m, robot_mass_kg(leg_shape)
    entries, legs = run.state_entries(), run.legs()
    starts = [order for order in run.orders() if order.pattern == PATTERN and order.order == "start"]
    results = []
    for index, start in enumerate(starts):
        until = starts[index + 1].time if index + 1 < len(starts) else math.inf
        values = split_args_text(start.args)
        angle_deg = round(math.degrees(float(values["ground_angle"])), 3)
        poses = [pose for pose in run.poses if start.time <= pose.time < until]
        phases = [entry.time for entry in entries
                  if entry.pattern == PATTERN and entry.state in PHASE_STATES and start.time <= entry.time < until]
        results.append(measured_run(angle_deg, float(values["ground_velocity"]), poses,
                                    [sample for sample in legs if start.time <= sample.time < until], phases, cycles,
                                    (poses[-1].time - start.time) if poses else 0.0, mass, radius, judgement))
    return results


def recording_path(settings: "StudySettings", point: tuple[float, float]) -> Path:
    """A grid point's recording: <output>/recordings/point_<angle>deg_<velocity>radps.mcap (a point
    walked again replaces its recording)."""
    folder = settings.output / RECORDINGS_FOLDER
    folder.mkdir(parents=True, exist_ok=True)
    angle_deg, velocity = grid_key(*point)
    return folder / f"point_{angle_deg:g}deg_{velocity:g}radps.mcap"


def study_from_recordings(output: Path, cycles: int) -> int:
    """gait_study --from-recordings: every recorded grid point measured again, into
    gait_study_from_recordings.csv; how many rows equal the live table's."""
    paths = sorted((output / RECORDINGS_FOLDER).glob("point_*.mcap"))
    if not paths:
        print(f"gait_study: no recordings in {output / RECORDINGS_FOLDER}", file=sys.stderr)
        return 2
    again = StudyTable(output / "gait_study_from_recordings.csv")
    for path in paths:
        for measures in measures_from_recording(path, cycles):
            again.rows[measures.key] = measures
    again.save()
    live = StudyTable(output / "gait_study.csv").load()
    differences = {key: largest_difference(measures, live.rows[key]) for key, measures in again.rows.items()
                   if key in live.rows}
    same = [key for key, difference in differences.items() if difference <= AGREEMENT_REL]
    largest = max(differences.values(), default=0.0)
    print(f"gait_study: {len(again.rows)} grid points measured again from {len(paths)} recordings into "
          f"{again.path}; {len(same)} agree with {live.path.name}'s rows (to {AGREEMENT_REL:g} relative; largest "
          f"difference {largest:.2g})" + (f"; differ: {sorted(set(again.rows) - set(same))}"
                                          if len(same) != len(again.rows) else ""))
    return 0


def largest_difference(measures: WalkMeasures, other: WalkMeasures) -> float:
    """The largest relative difference of two rows' numbers (inf where a text or a NaN differs)."""
    largest = 0.0
    for name, value in asdict(measures).items():
        theirs = getattr(other, name)
        if isinstance(value, float) and isinstance(theirs, float):
            if math.isnan(value) or math.isnan(theirs):
                largest = max(largest, 0.0 if math.isnan(value) and math.isnan(theirs) else math.inf)
            elif value != theirs:
                largest = max(largest, abs(value - theirs) / max(abs(value), abs(theirs)))
        elif value != theirs and name != "note":
            return math.inf
    return largest



def walk_grid_point(point: tuple[float, float], settings: StudySettings) -> dict:
    """One grid point as a Dask task (study_cluster.py): a fresh stack in the worker's ROS domain
    walks it; its WalkMeasures as a dict."""
    from .sim_session import SimulatedRobot

    angle_deg, velocity = point
    recording = recording_path(settings, point) if settings.record else None
    if recording is not None:
        recording.unlink(missing_ok=True)  # a recorder never overwrites: the point's new run replaces the old
    overrides = ["sim_control_interface.initial_pose=standing",
                 f"sim_control_interface.leg_shape={settings.leg_shape}",
                 f"sim_control_interface.ground_truth_rate_hz={GROUND_TRUTH_RATE_HZ}"]
    label = f"{angle_deg:g}deg_{velocity:g}radps"
    with SimulatedRobot(real_time_factor=settings.real_time_factor, overrides=overrides,
                        patterns=("stand_up", PATTERN), log_dir=settings.output / "logs" / label, pin_cpus=False,
                        recording=recording, recorded_topics=RECORDED_TOPICS) as robot:
        return asdict(walk_one(robot, angle_deg, velocity, settings, robot_mass_kg(settings.leg_shape)))


def describe(measures: WalkMeasures) -> str:
    if math.isnan(measures.distance_per_step_m):
        return f"{measures.outcome} ({measures.note})"
    return (f"{measures.outcome:<17} step {1000 * measures.distance_per_step_m:5.1f} mm "
            f"({100 * measures.distance_per_step_m / measures.predicted_step_m:5.1f} % of eq. 9.13), apex "
            f"{1000 * measures.apex_m:5.1f} mm, Lambda {1000 * measures.lambda_m:4.1f} mm, "
            f"{measures.average_speed_m_per_s:.3f} m/s, CoT {measures.cost_of_transport:.2f}, torque peak "
            f"{measures.peak_torque_nm:.1f} / RMS {measures.rms_torque_nm:.2f} N m"
            + (f" ({measures.note})" if measures.note else ""))


def run_sweep(points: Sequence[tuple[float, float]], settings: StudySettings, cluster: ClusterChoice,
              table: StudyTable) -> list[str]:
    """Walk the grid points as Dask tasks, adding each result to the table (and a line under the
    progress bar) as it comes; the points that failed, with why."""
    def take(point: tuple[float, float], payload: dict) -> str:
        measures = WalkMeasures(**payload)
        table.add(measures)
        return f"{measures.ground_angle_deg:5.1f} deg {measures.ground_velocity_rad_per_s:4.2f} rad/s: " \
               f"{describe(measures)}"

    with study_client(cluster) as client:
        report = run_tasks(client, walk_grid_point, points, (settings,), take, len(points),
                           label_of=lambda point: f"{point[0]:g}deg-{point[1]:g}radps", unit="point")
    for failure in report.failed:
        print(f"gait_study: {failure}", file=sys.stderr, flush=True)
    return report.failed


def plot_figures(path: Path, rows: Sequence[WalkMeasures]) -> None:
    """Distance per step (with eq. 9.13), apex, Lambda and cost of transport against the sweep angle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 2, figsize=(12, 8.5))
    panels = (("distance_per_step_m", "distance per step [mm]", 1000.0), ("apex_m", "apex per step [mm]", 1000.0),
              ("lambda_m", "Lambda per step [mm]", 1000.0), ("cost_of_transport", "cost of transport", 1.0))
    walking = [row for row in rows if row.outcome == WALKS]
    velocities = sorted({row.ground_velocity_rad_per_s for row in walking})
    for axis, (field, label, scale) in zip(axes.flat, panels):
        for velocity in velocities:
            series = sorted((row for row in walking if row.ground_velocity_rad_per_s == velocity),
                            key=lambda row: row.ground_angle_deg)
            axis.plot([row.ground_angle_deg for row in series], [scale * getattr(row, field) for row in series],
                      "o-", label=f"{velocity:g} rad/s")
        if field == "distance_per_step_m":
            angles = sorted({row.ground_angle_deg for row in rows})
            predictions = {row.ground_angle_deg: row.predicted_step_m for row in rows}
            axis.plot(angles, [1000.0 * predictions[a] for a in angles], "k--", linewidth=1, label="eq. 9.13")
        axis.set_xlabel("ground sweep angle [deg]")
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=8)
    figure.suptitle("Alternating tripod in MuJoCo on flat ground (the thesis' Figs. 5.19-5.21), walking runs only")
    write_figure_atomically(figure, path, dpi=100)


def plot_stability_region(path: Path, rows: Sequence[WalkMeasures]) -> None:
    """Fig. 5.23: each grid point's outcome over sweep angle and ground velocity."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(9.5, 5.5))
    for outcome in OUTCOMES:
        chosen = [row for row in rows if row.outcome == outcome]
        if chosen:
            axis.scatter([row.ground_angle_deg for row in chosen], [row.ground_velocity_rad_per_s for row in chosen],
                         s=160, marker="s", color=OUTCOME_COLOURS[outcome], label=outcome)
    axis.set_xlabel("ground sweep angle [deg]")
    axis.set_ylabel("ground velocity [rad/s]")
    axis.grid(True, alpha=0.3)
    axis.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)
    axis.set_title("Stability region of the alternating tripod in MuJoCo (thesis Fig. 5.23)")
    write_figure_atomically(figure, path, dpi=100)


def summarise(rows: Sequence[WalkMeasures], output: Path) -> dict:
    trends = thesis_trends(rows)
    walking = [row for row in rows if row.outcome == WALKS]
    shares = [row.distance_per_step_m / row.predicted_step_m for row in walking]
    summary = {
        "runs": len(rows),
        "outcomes": {outcome: sum(1 for row in rows if row.outcome == outcome) for outcome in OUTCOMES},
        "step_vs_eq_9_13": {"min": min(shares), "max": max(shares)} if shares else None,
        "trends": [asdict(trend) for trend in trends],
        "thesis_table_5_11": table_5_11_comparison(rows),
    }
    write_json_atomically(output / "summary.json", summary)
    return summary


def parse_values(text: str, name: str) -> list[float]:
    try:
        values = [float(item) for item in text.split(",") if item.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name} must be comma-separated numbers, got {text!r}") from None
    if not values or not all(math.isfinite(value) and value > 0.0 for value in values):
        raise argparse.ArgumentTypeError(f"{name} must be positive numbers, got {text!r}")
    return values


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="gait_study", description=__doc__.split("\n")[0])
    parser.add_argument("--angles", type=lambda text: parse_values(text, "--angles"), default=list(DEFAULT_ANGLES_DEG),
                        help="ground sweep angles [deg], comma-separated (default 30,45,60,75,90,120)")
    parser.add_argument("--velocities", type=lambda text: parse_values(text, "--velocities"),
                        default=list(DEFAULT_VELOCITIES), help="ground velocities [rad/s] (default 0.5,1,2,3,5)")
    parser.add_argument("--cycles", type=int, default=DEFAULT_CYCLES, help="counted gait cycles per run (default 3)")
    parser.add_argument("--leg-shape", choices=sorted(LEG_SHAPES), default="c160")
    parser.add_argument("--real-time-factor", type=float, default=DEFAULT_REAL_TIME_FACTOR,
                        help="simulation speed of each stack (default 0: as fast as it computes; in lockstep the "
                             "figures are the same at any speed)")
    parser.add_argument("--output", type=Path, default=Path("output") / "gait_study", help="output folder")
    parser.add_argument("--fresh", action="store_true", help="start over instead of resuming the folder's sweep")
    parser.add_argument("--no-recording", action="store_true",
                        help=f"do not record the points' runs (default: {RECORDINGS_FOLDER}/ in the output folder)")
    parser.add_argument("--from-recordings", action="store_true",
                        help="measure every recorded grid point of the output folder again (same --cycles) into "
                             "gait_study_from_recordings.csv, and compare with gait_study.csv")
    add_cluster_arguments(parser)
    options = parser.parse_args(sys.argv[1:] if argv is None else argv)
    cluster = cluster_choice(options, parser)
    if options.cycles < 1:
        parser.error("--cycles must be at least 1")
    output = options.output.resolve()
    if options.from_recordings:
        return study_from_recordings(output, options.cycles)
    table_path = output / "gait_study.csv"
    try:
        table = StudyTable(table_path).load()  # a file that is not a study table is never overwritten
    except ValueError as error:
        parser.error(str(error))
    if options.fresh:
        table = StudyTable(table_path)
    grid = [(angle, velocity) for angle in options.angles for velocity in options.velocities]
    todo = table.missing(grid)
    print(f"gait_study: {len(grid)} grid points ({len(options.angles)} sweep angles x {len(options.velocities)} "
          f"velocities), {len(grid) - len(todo)} already in {table_path}, {len(todo)} to walk", flush=True)
    settings = StudySettings(options.cycles, options.leg_shape, output, options.real_time_factor,
                             not options.no_recording)
    try:
        errors = run_sweep(todo, settings, cluster, table) if todo else []
    except ClusterUnavailable as error:
        print(f"gait_study: {error}", file=sys.stderr)
        return 1
    in_grid = {grid_key(*point) for point in grid}
    rows = [row for key, row in sorted(table.rows.items()) if key in in_grid]
    if rows:
        plot_figures(output / "figures.png", rows)
        plot_stability_region(output / "stability_region.png", rows)
        summary = summarise(rows, output)
        print("\nOutcomes: " + ", ".join(f"{count} {outcome}" for outcome, count in summary["outcomes"].items()))
        if summary["step_vs_eq_9_13"]:
            print(f"Distance per step against eq. 9.13 (walking runs): {100 * summary['step_vs_eq_9_13']['min']:.1f}"
                  f"-{100 * summary['step_vs_eq_9_13']['max']:.1f} %")
        comparison = summary["thesis_table_5_11"]
        if comparison:
            thesis = comparison["thesis"]
            print(f"At 45 deg, 1 rad/s the step is {1000 * comparison['distance_per_step_m']:.1f} mm, "
                  f"{comparison['mujoco_step_vs_eq_9_13_pct']:+.1f} % from eq. 9.13 (apex "
                  f"{1000 * comparison['apex_m']:.1f} mm, Lambda {1000 * comparison['lambda_m']:.1f} mm); the thesis' "
                  f"Adams model and its robot differed there by {thesis['distance_per_step_pct']:.1f} % in the step, "
                  f"{thesis['apex_pct']:.1f} % in the apex and {thesis['lambda_pct']:.1f} % in Lambda (table 5.11)")
        print("The thesis' relations (chapter 5):")
        for trend in summary["trends"]:
            verdict = {True: "holds", False: "does NOT hold", None: "cannot tell"}[trend["holds"]]
            print(f"  {trend['statement']}: {verdict} ({trend['evidence']})")
        print(f"\nWritten to {output}/: gait_study.csv, figures.png, stability_region.png, summary.json, logs/")
    missing = table.missing(grid)
    if missing:
        print(f"gait_study: {len(missing)} grid points not measured; run again to resume", file=sys.stderr)
        return 1
    return 1 if errors else 0


def console_main() -> None:
    run_study_command(main, "gait_study")


if __name__ == "__main__":
    console_main()
