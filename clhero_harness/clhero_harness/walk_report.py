"""walk_report: the main job. The CLHeRo walks in MuJoCo through the full ROS 2 chain, with a report.

One concept: the main job (its run, its report, its plot and pictures, and its run measured again).

Brings the `sim` profile up headless (separate processes: MuJoCo, gait pattern interface,
command interface, the patterns), then: stand_up; alternating_tripod for 10 tripod cycles;
turn left by 90 deg; lay_down. Prints distance and speed against the cycloid prediction (thesis
eq. 9.13), lateral drift, yaw, the leg odometry's final error (both methods, clhero_odom) against
the ground truth, sim and wall time, and writes to the output folder: report.json,
walk_plot.png (trajectory, leg angles and height over time), snapshot.png and walk.gif (rendered
after the run from its recording, so that the pictures never hold the physics back) and
walk.mcap, the run's recording (MCAP; docs/recording.md). The sim profile runs in lockstep: the
same run, to the digit, at any --real-time-factor and on any load (docs/simulation.md). `--world` puts
the walk on a terrain (terrain.py) instead of flat floor. `--from walk.mcap` measures a recorded
run again: the same figures from the recorded messages (the report's measured parts are computed
by one function, measured_report, from the live observer's samples or from the recording's).
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional

import rclpy

from clhero_core.atomic_files import write_figure_atomically, write_json_atomically
from clhero_core.gait_params import GaitParams, load_gait_params
from clhero_gait_controller.pattern_args import split_args_text
from clhero_core.recording.reader import read_recording
from clhero_core.leg_geometry import cycloid_average_speed, cycloid_half_step, geometric_half_step
from clhero_core.robot_geometry import LEG_SHAPES
from clhero_core.ros.recorded import decoded_on
from clhero_sim_control.rendering import FrameRecorder, body_states, render_states
from clhero_sim_control.sim_control_interface import GROUND_TRUTH_TOPIC, JOINT_STATES_TOPIC
from clhero_sim_control.robot_model import RobotModelParameters
from clhero_sim_control.simulation import RobotSimulation
from clhero_sim_control.terrain import FlatWorld, World, parse_world, world_spec

from clhero_bringup.recorder import DEFAULT_TOPICS
from clhero_odom.accuracy import trajectory_error

from .sim_session import PoseSample, SimulatedRobot, WalkResult, unwrap_yaw_change
from .walk_record import EVENTS_TOPIC, EventLog, WalkRun, walk_run_from_recording

CYCLES = 10
TURN_ANGLE_RAD = math.radians(90.0)
GROUND_ANGLE = 1.047
GROUND_VELOCITY = 1.0
#: The leg odometry's estimates compared with the ground truth: method -> topic (clhero_odom).
ODOMETRY_TOPICS = {"arc": "legs_odom", "thesis": "legs_odom/thesis"}
#: The run's recording, in the output folder: the recorder's default topics and the task events.
RECORDING_NAME = "walk.mcap"
RECORDED_TOPICS = (*DEFAULT_TOPICS, EVENTS_TOPIC)


@dataclass
class WalkMetrics:
    cycles: int
    half_steps: int
    distance_m: float
    distance_per_half_step_m: float
    predicted_half_step_cycloid_m: float
    predicted_half_step_geometric_m: float
    half_step_vs_cycloid: float
    average_speed_m_per_s: float
    predicted_speed_cycloid_m_per_s: float
    speed_vs_cycloid: float
    lateral_drift_m: float
    lateral_drift_vs_distance: float
    world_lateral_drift_m: float
    yaw_change_deg: float
    walk_sim_time_s: float


def walk_metrics(walk: WalkResult, poses: list[PoseSample], leg_radius: float, leg_shape_name: str,
                 ground_angle: float = GROUND_ANGLE, ground_velocity: float = GROUND_VELOCITY) -> WalkMetrics:
    """Distance along the heading at the start of the walk, drift across it, and the predictions
    (eq. 9.13 for the walk's sweep and ground velocity, a stance centred under the hips)."""
    along, across = walk.distance_m, walk.drift_m
    half_steps = 2 * walk.cycles
    duration = walk.duration_s
    predicted_step = cycloid_half_step(leg_radius, ground_angle)
    predicted_speed = cycloid_average_speed(leg_radius, ground_velocity, 0.5 * ground_angle,
                                            2.0 * math.pi - 0.5 * ground_angle)
    speed = along / duration if duration > 0 else math.nan
    walked = [pose for pose in poses if walk.start.time <= pose.time <= walk.end.time]
    return WalkMetrics(
        walk.cycles, half_steps, along, along / half_steps, predicted_step,
        geometric_half_step(LEG_SHAPES[leg_shape_name], ground_angle), along / half_steps / predicted_step,
        speed, predicted_speed, speed / predicted_speed, across, abs(across) / along if along else math.nan,
        walk.end.y - walk.start.y, math.degrees(unwrap_yaw_change(walked)), duration)


def odometry_summary(run: WalkRun, begin: float, end: float) -> dict:
    """Each odometry method's error against the truth from `begin` (odometry reset there) to `end`."""
    return {method: trajectory_error(run.poses_between(begin, end),
                                     [sample for sample in run.estimates[topic] if begin <= sample.time <= end]).as_dict()
            for method, topic in ODOMETRY_TOPICS.items()}


def measured_report(run: WalkRun) -> tuple[dict, WalkMetrics]:
    """The report's measured figures, from a run's samples and events (live or recorded alike)."""
    settings, walked, turned = run.event("run"), run.event("walk"), run.event("turn")
    odometry_begin, final = run.event("odometry_reset")["time"], run.pose_at(run.event("final")["time"])
    walk = WalkResult(walked["cycles"], walked["begin"], run.pose_at(walked["start"]), run.pose_at(walked["end"]))
    start, end = run.pose_at(turned["begin"]), run.pose_at(turned["end"])
    yaw_turned = unwrap_yaw_change(run.poses_between(turned["begin"], end.time))
    # the walk's args (a recording made before they were in the walk event walked the defaults)
    args = split_args_text(walked.get("args", f"ground_angle: {GROUND_ANGLE}, ground_velocity: {GROUND_VELOCITY}"))
    metrics = walk_metrics(walk, run.poses, LEG_SHAPES[settings["leg_shape"]].outer_radius_m, settings["leg_shape"],
                           float(args["ground_angle"]), float(args["ground_velocity"]))
    report = {
        "walk_args": args,
        "profile": settings["profile"], "leg_shape": settings["leg_shape"], "world": settings["world"],
        "real_time_factor": settings["real_time_factor"],
        "walk": asdict(metrics),
        "turn": {"direction": turned["direction"], "yaw_turned_deg": math.degrees(yaw_turned),
                 "centre_moved_m": math.hypot(end.x - start.x, end.y - start.y)},
        "final": {"hip_height_m": final.z, "x_m": final.x, "y_m": final.y},
        "sim_time_s": final.time, "odometry": odometry_summary(run, odometry_begin, final.time),
    }
    return report, metrics


#: The report's parts measured from the run's samples (those walk_report --from recomputes).
MEASURED_KEYS = ("walk", "turn", "final", "sim_time_s", "odometry")


def plot(path: Path, poses: list[PoseSample], legs: list, phases: list[tuple[str, float, float]],
         odometry: Optional[dict[str, list[PoseSample]]] = None, world: World = FlatWorld()) -> None:
    """Trajectory, leg angles and hip height over time (matplotlib, headless); the terrain's
    height map under the trajectory and the ground under the chassis with the hip height."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    figure, (trajectory, angles, height) = plt.subplots(3, 1, figsize=(10, 11),
                                                        gridspec_kw={"height_ratios": [1.3, 1, 0.6]})
    colours = {"stand_up": "tab:gray", "alternating_tripod": "tab:blue", "turn": "tab:orange",
               "lay_down": "tab:green"}
    for name, start, end in phases:
        segment = [pose for pose in poses if start <= pose.time <= end]
        if segment:
            trajectory.plot([p.x for p in segment], [p.y for p in segment], color=colours.get(name, "k"), label=name)
        for axis in (angles, height):
            axis.axvspan(start, end, color=colours.get(name, "k"), alpha=0.08)
    if world.kind != FlatWorld.kind and poses:
        xs = np.linspace(min(p.x for p in poses) - 0.5, max(p.x for p in poses) + 0.5, 160)
        ys = np.linspace(min(p.y for p in poses) - 0.5, max(p.y for p in poses) + 0.5, 80)
        heights = np.array([[world.ground_height(x, y) for x in xs] for y in ys])
        terrain = trajectory.contourf(xs, ys, 1000.0 * heights, levels=12, cmap="copper", alpha=0.45)
        figure.colorbar(terrain, ax=trajectory, label="ground height [mm]", shrink=0.8)
        height.plot([p.time for p in poses], [1000.0 * world.ground_height(p.x, p.y) for p in poses],
                    color="tab:brown", linewidth=0.8, label="ground under the chassis centre")
    for (method, samples), style in zip((odometry or {}).items(), ("b--", "r:")):
        trajectory.plot([p.x for p in samples], [p.y for p in samples], style, linewidth=1.0,
                        label=f"leg odometry ({method})")
    trajectory.set_xlabel("x [m]")
    trajectory.set_ylabel("y [m]")
    trajectory.set_aspect("equal", adjustable="datalim")
    trajectory.grid(True, alpha=0.3)
    trajectory.legend(loc="best")
    trajectory.set_title("CLHeRo in MuJoCo: chassis ground truth and leg odometry (world frame)")
    times = [sample.time for sample in legs]
    for index in range(6):
        angles.plot(times, [math.degrees(sample.positions[index]) for sample in legs], ".", markersize=1,
                    label=f"leg {index + 1}")
    angles.set_ylabel("leg angle [deg], [0, 360)")
    angles.set_ylim(0, 360)
    angles.legend(loc="upper right", ncol=6, fontsize=8, markerscale=8)
    angles.grid(True, alpha=0.3)
    height.plot([p.time for p in poses], [1000.0 * p.z for p in poses], color="k", linewidth=0.8,
                label="hip height")
    height.set_ylabel("height [mm]")
    height.legend(loc="best", fontsize=8)
    height.set_xlabel("sim time [s]")
    height.grid(True, alpha=0.3)
    write_figure_atomically(figure, path, dpi=110)


#: The profiles the report runs on: MuJoCo behind legs_command (sim), or behind emulated EPOS drives
#: drives on CAN with the hardware interface (hil: wall time, so 1x real time).
PROFILE_STACKS = {"sim": "MuJoCo", "hil": "MuJoCo behind emulated MCD EPOS drives on CAN, hw_control_interface"}
#: Profiles on wall time are not rendered: their recordings' stamps are wall time, and the
#: frames would not line up with the simulation's own states.
UNRENDERED_PROFILES = ("hil",)
#: The pictures: a frame every FRAME_PERIOD_S of sim time, FRAME_SIZE pixels (width, height).
FRAME_PERIOD_S = 0.5
FRAME_SIZE = (480, 270)


def simulation_overrides(leg_shape: str, world_text: str) -> list[str]:
    """The simulation's parameters for the report: legs and world."""
    return [f"sim_control_interface.leg_shape={leg_shape}", f"sim_control_interface.world={world_text}"]


def gait_trial_figures(robot: SimulatedRobot, gait: GaitParams, begin: float, leg_shape: str) -> dict:
    """The gait file's walk measured as the gait search measured its trial, beside what the search
    stored (gait_trial: the same start, the same counted cycles)."""
    from .gait_trial import DEFAULT_TRIAL_CYCLES, measured_since

    cycles = int(gait.found.get("cycles", DEFAULT_TRIAL_CYCLES))
    speed, cost = measured_since(robot, gait.args, begin, cycles, leg_shape).objectives()
    return {"args": dict(gait.args), "cycles": cycles,
            "speed_m_per_s": speed, "cost_of_transport": cost,
            "search_speed_m_per_s": gait.found.get("speed_m_per_s"),
            "search_cost_of_transport": gait.found.get("cost_of_transport"), "study": gait.found.get("study"),
            "trial": gait.found.get("trial")}


def render_from_recording(recording: Path, output: Path, leg_shape: str, world: World) -> Optional[str]:
    """frames/ and walk.gif drawn from the run's recording (ground truth and joint_states) with the
    same model; None when drawn, else why not (no GL for offscreen rendering)."""
    poses, joints = [], []
    for record, message in decoded_on(read_recording(recording), f"/{GROUND_TRUTH_TOPIC}", f"/{JOINT_STATES_TOPIC}"):
        stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
        if record.topic == f"/{GROUND_TRUTH_TOPIC}":
            pose = message.pose.pose
            poses.append((stamp, (pose.position.x, pose.position.y, pose.position.z),
                          (pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z)))
        else:
            legs = len(message.position) // 2
            joints.append((stamp, tuple(message.position[:legs]), tuple(message.position[legs:])))
    simulation = RobotSimulation(RobotModelParameters(leg_shape=leg_shape), world=world)
    recorder = FrameRecorder(output / "frames", FRAME_PERIOD_S, FRAME_SIZE)
    try:
        render_states(simulation, body_states(sorted(poses), sorted(joints)), recorder)
        if recorder.frames:
            recorder.write_gif(output / "walk.gif")
    finally:
        recorder.close()
    return recorder.error


def run(output: Path, real_time_factor: float, leg_shape: str, profile: str = "sim", world_text: str = "flat",
        gait: Optional[GaitParams] = None) -> int:
    """The main job; with a gait file (gait: its pattern must be the alternating tripod) the walk
    has its args and the report measures it as the gait search did (gait_trial)."""
    world = parse_world(world_text)
    wall_start = time.monotonic()
    output.mkdir(parents=True, exist_ok=True)
    frames = output / "frames"
    shutil.rmtree(frames, ignore_errors=True)
    rendered = profile not in UNRENDERED_PROFILES
    overrides = simulation_overrides(leg_shape, world_text)
    recording = output / RECORDING_NAME
    recording.unlink(missing_ok=True)  # a recorder never overwrites: this run's recording is a new one
    rclpy.init(args=["walk_report", "--ros-args", "--log-level", "warn"])
    phases: list[tuple[str, float, float]] = []
    report: dict = {}
    try:
        with SimulatedRobot(real_time_factor=real_time_factor, profile=profile, overrides=overrides,
                            log_dir=output / "logs", odometry_topics=list(ODOMETRY_TOPICS.values()),
                            recording=recording, recorded_topics=RECORDED_TOPICS) as robot:
            print(f"Stack up in {robot.ready_after_s:.1f} s ({PROFILE_STACKS[profile]}, gait pattern interface, "
                  f"command interface, patterns: {', '.join(robot.patterns)}); profile {profile}, real-time factor "
                  f"{real_time_factor:g}; recording to {recording.name}")
            events = EventLog(robot.observer.node)
            events.add("run", profile=profile, leg_shape=leg_shape, world=world_spec(world),
                       real_time_factor=real_time_factor, wall_stamps=not robot.bringup.profile.use_sim_time)

            def done(name: str, begin: float, args: str = "") -> None:
                """One finished task: printed as it ends, recorded for the plot."""
                end = robot.sim_time()
                phases.append((name, begin, end))
                events.add("task", name=name, begin=begin, end=end)
                print(f"  {name:<19} t = {begin:6.2f} -> {end:6.2f} s" + (f"  ({args})" if args else ""), flush=True)

            done("stand_up", robot.stand_up())
            events.add("odometry_reset", time=robot.reset_odometry_to_truth())  # compared from here to the end
            walk_args = gait.args_text() if gait is not None else \
                f"ground_angle: {GROUND_ANGLE}, ground_velocity: {GROUND_VELOCITY}"
            walk = robot.walk(CYCLES, args=walk_args)
            events.add("walk", cycles=walk.cycles, begin=walk.begin_time, start=walk.start.time, end=walk.end.time,
                       args=walk_args)
            done("alternating_tripod", walk.begin_time, walk_args)
            if gait is not None:
                report_gait = gait_trial_figures(robot, gait, walk.begin_time, leg_shape)
            turn = robot.turn("left", TURN_ANGLE_RAD)
            events.add("turn", direction=turn.direction, begin=turn.begin_time, end=turn.end.time)
            done("turn", turn.begin_time, "direction: left")
            done("lay_down", robot.lay_down())
            events.add("final", time=robot.latest_pose().time)
            poses, legs, _ = robot.observer.snapshot()
            run = WalkRun(poses, legs, {topic: robot.estimates(topic)
                                        for topic in ODOMETRY_TOPICS.values()}, events.events)
            ready_after = robot.ready_after_s
        report, metrics = measured_report(run)
        if gait is not None:
            report["gait_params"] = report_gait
        wall = time.monotonic() - wall_start
        report.update(wall_time_s=wall, stack_up_s=ready_after, recording=recording.name,
                      measured_real_time_factor=report["sim_time_s"] / max(1e-9, wall - ready_after))
        if rendered:  # after the run, from its recording: the pictures cost the simulation nothing
            drawing_started = time.monotonic()
            render_problem = render_from_recording(recording, output, leg_shape, world)
            report.update(render_wall_s=time.monotonic() - drawing_started, render_problem=render_problem)
        write_outputs(output, run, phases, report)
    finally:
        if rclpy.ok():
            rclpy.shutdown()
    snapshot = pick_snapshot(frames, output, phases)
    print_report(report, output, snapshot, rendered)
    return 0


def write_outputs(output: Path, run: WalkRun, phases: list[tuple[str, float, float]], report: dict) -> None:
    """walk_plot.png and report.json (the odometry drawn from its reset on)."""
    begin = run.event("odometry_reset")["time"]
    estimates = {method: [sample for sample in run.estimates[topic] if sample.time >= begin]
                 for method, topic in ODOMETRY_TOPICS.items()}
    plot(output / "walk_plot.png", run.poses, run.legs, phases, estimates, parse_world(report["world"]))
    write_json_atomically(output / "report.json", report)


def report_from_recording(path: Path, output: Path) -> int:
    """walk_report --from: the report and its plot again from a run's recording."""
    try:
        run = walk_run_from_recording(read_recording(path), list(ODOMETRY_TOPICS.values()))
        report, _ = measured_report(run)
    except (OSError, LookupError, KeyError, ValueError) as error:
        print(f"walk_report --from {path}: {error}", file=sys.stderr)
        return 2
    settings = run.event("run")
    output.mkdir(parents=True, exist_ok=True)
    report.update(from_recording=str(path), real_time_factor=settings["real_time_factor"])
    write_outputs(output, run, run.tasks(), report)
    print_report(report, output, None, rendered=False)
    return 0


def pick_snapshot(frames: Path, output: Path, phases: list[tuple[str, float, float]]) -> Optional[Path]:
    """Copy a mid-walk frame to output/snapshot.png (frames are 0.5 s of sim time apart)."""
    files = sorted(frames.glob("frame_*.png")) if frames.is_dir() else []
    if not files:
        return None
    walk = next(((start, end) for name, start, end in phases if name == "alternating_tripod"), None)
    index = int(0.5 * (walk[0] + walk[1]) / 0.5) if walk else len(files) // 2
    snapshot = output / "snapshot.png"
    shutil.copyfile(files[min(index, len(files) - 1)], snapshot)
    return snapshot


def print_report(report: dict, output: Path, snapshot: Optional[Path], rendered: bool = True) -> None:
    walk, turn = report["walk"], report["turn"]
    print(f"\nWalk report ({report['leg_shape']} legs, world {report['world']}, "
          + ", ".join(f"{name} {value}" for name, value in report["walk_args"].items()) + ")")
    print(f"  tripod cycles          {walk['cycles']} ({walk['half_steps']} half-steps) in "
          f"{walk['walk_sim_time_s']:.2f} s of sim time")
    print(f"  distance walked        {walk['distance_m']:.3f} m along the start heading")
    print(f"  per half-step          {walk['distance_per_half_step_m'] * 1000:.1f} mm; cycloid prediction (eq. 9.13) "
          f"{walk['predicted_half_step_cycloid_m'] * 1000:.1f} mm -> {100 * walk['half_step_vs_cycloid']:.1f} %")
    print(f"  average speed          {walk['average_speed_m_per_s']:.3f} m/s; eq. 9.13 "
          f"{walk['predicted_speed_cycloid_m_per_s']:.3f} m/s -> {100 * walk['speed_vs_cycloid']:.1f} %")
    print(f"  lateral drift          {walk['lateral_drift_m'] * 1000:+.1f} mm across the start heading "
          f"({100 * walk['lateral_drift_vs_distance']:.2f} % of the distance); world y "
          f"{walk['world_lateral_drift_m'] * 1000:+.1f} mm")
    print(f"  yaw while walking      {walk['yaw_change_deg']:+.2f} deg")
    print(f"  turn left              {turn['yaw_turned_deg']:+.1f} deg (centre moved "
          f"{turn['centre_moved_m'] * 1000:.0f} mm)")
    print(f"  after lay_down         hip {report['final']['hip_height_m'] * 1000:.1f} mm above the floor "
          f"(chassis resting)")
    for method, error in report["odometry"].items():
        print(f"  leg odometry ({method:<6}) final error {1000 * error['final_position_error_m']:5.0f} mm = "
              f"{100 * error['final_error_share_of_path']:5.2f} % of the {error['path_length_m']:.2f} m path, yaw "
              f"{math.degrees(error['yaw_error_rad']):+5.1f} deg (from standing to lying; ground truth: MuJoCo)")
    if "gait_params" in report:
        gait = report["gait_params"]
        searched = gait["search_speed_m_per_s"] is not None
        print(f"  gait file's walk       {gait['speed_m_per_s']:.6g} m/s, cost of transport {gait['cost_of_transport']:.6g} "
              f"over cycles 2-{gait['cycles'] + 1}" + (f" (the search's trial {gait['trial']}: "
                                                        f"{gait['search_speed_m_per_s']:.6g} m/s, "
                                                        f"{gait['search_cost_of_transport']:.6g})" if searched else ""))
    if "from_recording" in report:
        print(f"  time                   {report['sim_time_s']:.1f} s sim (measured again from the recording "
              f"{report['from_recording']})")
        print(f"\nWritten to {output}/: report.json, walk_plot.png")
        return
    rtf = report.get("measured_real_time_factor")
    print(f"  time                   {report['sim_time_s']:.1f} s sim, {report['wall_time_s']:.1f} s wall "
          f"(including {report['stack_up_s']:.1f} s of start-up; the simulation ran at {rtf:.1f}x real time)"
          + (f"; pictures drawn from the recording afterwards in {report['render_wall_s']:.1f} s"
             if "render_wall_s" in report else ""))
    pictures = ", snapshot.png, walk.gif, frames/" if snapshot else \
        (f" (no rendering: {report.get('render_problem') or 'no frames'}; EGL/OSMesa, see README)" if rendered else
         " (not rendered on a wall-time profile: its recording's stamps are wall time)")
    print(f"\nWritten to {output}/: report.json, walk_plot.png{pictures}, {report['recording']} (the run's "
          "recording: recording_info shows it, walk_report --from measures it again), logs/")


def main(argv: Optional[list[str]] = None) -> None:
    parser = argparse.ArgumentParser(prog="walk_report", description=__doc__.split("\n")[0])
    parser.add_argument("--output", type=Path, default=Path("output") / "walk_report", help="output folder")
    parser.add_argument("--real-time-factor", type=float, default=0.0,
                        help="simulation speed against wall time (default 0: as fast as the stack computes; "
                             "in lockstep the run is the same at any speed)")
    parser.add_argument("--leg-shape", choices=sorted(LEG_SHAPES),
                        help="the legs (default: the gait file's, else c160)")
    parser.add_argument("--profile", choices=sorted(PROFILE_STACKS), default="sim",
                        help="sim (default) or hil: the hardware interface over CAN to emulated drives on MuJoCo "
                             "(wall time: the real-time factor is 1)")
    parser.add_argument("--world", metavar="SPEC",
                        help="terrain: flat (default; or the gait file's), slope, step, stairs, uneven or obstacles, "
                             "with parameters as kind:name=value,... (e.g. step:height_m=0.08)")
    parser.add_argument("--gait-params", type=Path, metavar="FILE",
                        help="walk the gait of a gait file (gait_search's best.yaml, docs/gait-search.md) on its legs "
                             "and world, and measure it as the search did")
    parser.add_argument("--from", dest="recording", type=Path, metavar="RUN.mcap",
                        help="measure a run again from its recording (the walk.mcap a run writes) instead of "
                             "running one; writes report.json and walk_plot.png to --output")
    options = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if options.recording is not None:
        sys.exit(report_from_recording(options.recording, options.output.resolve()))
    gait = None
    if options.gait_params is not None:
        try:
            gait = load_gait_params(options.gait_params)
        except ValueError as error:
            parser.error(f"--gait-params: {error}")
        if gait.pattern != "alternating_tripod":
            parser.error(f"--gait-params: the main job walks the alternating tripod; {options.gait_params} is a gait "
                         f"of {gait.pattern}")
    found = gait.found if gait is not None else {}
    options.leg_shape = options.leg_shape or found.get("leg_shape", "c160")
    options.world = options.world or found.get("world", "flat")
    if options.leg_shape not in LEG_SHAPES:
        parser.error(f"--gait-params: leg shape {options.leg_shape!r} is not one of {', '.join(sorted(LEG_SHAPES))}")
    try:
        parse_world(options.world)
    except ValueError as error:
        parser.error(f"--world: {error}")
    rate = 1.0 if options.profile == "hil" else options.real_time_factor
    try:
        sys.exit(run(options.output.resolve(), rate, options.leg_shape, options.profile, options.world, gait))
    except (RuntimeError, TimeoutError) as error:  # TaskFailed and LockstepFault included
        print(f"walk_report failed: {error} (logs in {options.output}/logs)", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
