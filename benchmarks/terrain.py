"""The gaits on terrain in MuJoCo: slopes, steps, stairs, uneven ground, obstacles.

Each case is one world (clhero_sim_control/terrain.py) and one walking pattern through the whole
ROS 2 chain (the `sim` profile): stand up at the start, walk with the pattern's default args
until the chassis passes the world's goal (past its feature), tilts past 70 deg (fell), stands
still for 15 s (stuck) or runs out of time. Every case is a Dask task on a fresh stack
(clhero_harness.study_cluster: a local cluster, one worker per core, or --scheduler
tcp://HOST:PORT); terrain.json is rewritten as each case ends, so an interrupted run (Ctrl-C)
resumes from it when started again (--fresh starts over).
Prints a table and the figures (the steepest slope and the highest step each pattern crossed,
the walking speed, from 0.3 m on, on uneven ground, among obstacles and up the stairs against
flat ground), writes terrain.json and one rendered picture per world
(<world>.png, mid-feature) to the output folder; --pictures also copies the pictures there.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from typing import Optional

from clhero_core.atomic_files import write_json_atomically
from clhero_harness.study_cluster import (ClusterUnavailable, add_cluster_arguments, cluster_choice, run_tasks,
    study_client)
from clhero_sim_control.terrain import parse_world

TRIPOD, CLIMB = "alternating_tripod", "step_climb"
SLOPES_DEG = (10.0, 15.0, 20.0, 25.0, 30.0)
STEPS_M = (0.06, 0.08, 0.10, 0.12, 0.14, 0.16, 0.18, 0.20)
#: Sim time a case may take to reach its goal [s] (the slowest crossing, step_climb among the
#: obstacles, needs about 35 s), and how long it may stand still (less than 3 cm along x) [s].
CASE_SIM_TIMEOUT_S = 90.0
STALL_S = 15.0
#: The walking speed is measured from this far along x (the stand-up and positioning left out) [m].
SPEED_FROM_X_M = 0.3
MAX_TILT_RAD = math.radians(70.0)
#: Rendered frames of the pictured cases: one per this much sim time [s], at this size.
RENDER_PERIOD_S = 1.0
RENDER_SIZE = (480, 270)
#: From the robot's left side, low and a little ahead, so that the terrain's heights show.
RENDER_CAMERA = {"render_camera_distance": 1.7, "render_camera_elevation_deg": -18.0,
                 "render_camera_azimuth_deg": -110.0}


@dataclass(frozen=True)
class TerrainCase:
    group: str  # the world kind, or "flat"
    world: str  # the world's spec
    pattern: str
    figure: float  # the slope angle [deg] or step height [m] (0 where none)
    pictured: bool = False  # this case's run gives the world's picture

    @property
    def name(self) -> str:
        return f"{self.world} / {self.pattern}"


def cases() -> list[TerrainCase]:
    listed = [TerrainCase("flat", "flat", TRIPOD, 0.0, pictured=True), TerrainCase("flat", "flat", CLIMB, 0.0)]
    listed += [TerrainCase("slope", f"slope:angle_deg={angle:g}", TRIPOD, angle, pictured=angle == 20.0)
               for angle in SLOPES_DEG]
    listed += [TerrainCase("step", f"step:height_m={height:g}", pattern, height,
                           pictured=pattern == CLIMB and height == 0.14)
               for pattern in (TRIPOD, CLIMB) for height in STEPS_M]
    for kind in ("stairs", "uneven", "obstacles"):
        listed += [TerrainCase(kind, kind, TRIPOD, 0.0, pictured=True), TerrainCase(kind, kind, CLIMB, 0.0)]
    return listed


def run_case(case: TerrainCase, output: pathlib.Path, real_time_factor: float, record: bool = True) -> dict:
    """One case on a fresh stack, as a Dask task (in the worker's own ROS domain)."""
    from clhero_harness.gait_study_runner import RECORDED_TOPICS
    from clhero_harness.sim_session import SimulatedRobot

    world = parse_world(case.world)
    frames = output / "frames" / f"{case.group}_{case.pattern}"
    overrides = [f"sim_control_interface.world={case.world}"]
    if case.pictured:
        shutil.rmtree(frames, ignore_errors=True)
        overrides += [f"sim_control_interface.render_folder={frames}",
                      f"sim_control_interface.render_period_s={RENDER_PERIOD_S}",
                      f"sim_control_interface.render_width={RENDER_SIZE[0]}",
                      f"sim_control_interface.render_height={RENDER_SIZE[1]}",
                      *(f"sim_control_interface.{name}={value}" for name, value in RENDER_CAMERA.items())]
    started = time.monotonic()
    label = f"{case.group}_{case.pattern}_{case.figure:g}"
    recording = output / "recordings" / f"{label}.mcap" if record else None
    if recording is not None:
        recording.parent.mkdir(parents=True, exist_ok=True)
        recording.unlink(missing_ok=True)
    with SimulatedRobot(real_time_factor=real_time_factor, overrides=overrides, patterns=("stand_up", TRIPOD, CLIMB),
                        log_dir=output / "logs" / label, pin_cpus=False, recording=recording,
                        recorded_topics=RECORDED_TOPICS) as robot:
        robot.stand_up()
        crossing = robot.cross(case.pattern, world.goal_x_m, sim_timeout_s=CASE_SIM_TIMEOUT_S,
                               max_tilt_rad=MAX_TILT_RAD, stall_s=STALL_S)
        poses = [pose for pose in list(robot.observer.poses) if crossing.start.time <= pose.time <= crossing.end.time]
        feature_time = feature_moment(poses, getattr(world, "start_m", 0.5))
    result = {**asdict(case), "reached": crossing.reached, "fell": crossing.fell,
              "goal_x_m": crossing.goal_x_m, "end_x_m": crossing.end.x, "end_z_m": crossing.end.z,
              "max_tilt_deg": math.degrees(crossing.max_tilt_rad), "speed_m_per_s": walking_speed(poses),
              "crossing_sim_s": crossing.end.time - crossing.start.time, "wall_s": time.monotonic() - started}
    if case.pictured:
        result["picture"] = pick_frame(frames, feature_time, output / f"{case.group}.png")
    return result


def feature_moment(poses, feature_start_x: float) -> float:
    """Sim time when the chassis centre was nearest to just past the feature's start."""
    return min(poses, key=lambda pose: abs(pose.x - (feature_start_x + 0.1))).time


def walking_speed(poses) -> float:
    """Speed along x from SPEED_FROM_X_M on to the end of the crossing [m/s] (0 if never there)."""
    walking = [pose for pose in poses if pose.x >= SPEED_FROM_X_M]
    if len(walking) < 2 or walking[-1].time <= walking[0].time:
        return 0.0
    return (walking[-1].x - walking[0].x) / (walking[-1].time - walking[0].time)


def pick_frame(frames: pathlib.Path, sim_time: float, destination: pathlib.Path) -> Optional[str]:
    files = sorted(frames.glob("frame_*.png")) if frames.is_dir() else []
    if not files:
        return None
    shutil.copyfile(files[min(len(files) - 1, int(round(sim_time / RENDER_PERIOD_S)))], destination)
    return str(destination)


def verdict(result: dict) -> str:
    return "crossed" if result["reached"] else ("fell" if result["fell"] else "stuck")


def summary(results: list[dict]) -> dict:
    def best(group: str, pattern: str) -> Optional[float]:
        crossed = [r["figure"] for r in results if r["group"] == group and r["pattern"] == pattern and r["reached"]]
        return max(crossed) if crossed else None

    def speed(group: str, pattern: str) -> Optional[float]:
        found = [r for r in results if r["group"] == group and r["pattern"] == pattern and r["reached"]]
        return found[0]["speed_m_per_s"] if found else None

    figures = {}
    for pattern in (TRIPOD, CLIMB):
        flat = speed("flat", pattern)
        figures[pattern] = {
            "steepest_slope_deg": best("slope", pattern), "highest_step_m": best("step", pattern),
            "flat_speed_m_per_s": flat,
            **{f"{kind}_vs_flat_speed": (speed(kind, pattern) / flat if flat and speed(kind, pattern) else None)
               for kind in ("uneven", "obstacles", "stairs")},
        }
    return figures


def print_results(results: list[dict], figures: dict) -> None:
    print(f"\n{'world':<22} {'pattern':<19} {'result':<8} {'x reached':>9} {'max tilt':>8} {'speed':>10} "
          f"{'sim time':>8}")
    for result in sorted(results, key=lambda r: (r["group"], r["figure"], r["pattern"])):
        print(f"{result['world']:<22} {result['pattern']:<19} {verdict(result):<8} {result['end_x_m']:7.2f} m "
              f"{result['max_tilt_deg']:6.1f} d {result['speed_m_per_s']:6.3f} m/s {result['crossing_sim_s']:6.1f} s")
    for pattern, values in figures.items():
        slope, step, flat = values["steepest_slope_deg"], values["highest_step_m"], values["flat_speed_m_per_s"]
        ratios = ", ".join(f"{kind} {100 * values[f'{kind}_vs_flat_speed']:.0f} %" if values[f"{kind}_vs_flat_speed"]
                           else f"{kind} not crossed" for kind in ("uneven", "obstacles", "stairs"))
        ran = {result["group"] for result in results if result["pattern"] == pattern}
        slope_text = f"{slope:g} deg" if slope else ("none" if "slope" in ran else "not run")
        step_text = f"{100 * step:.0f} cm" if step else ("none" if "step" in ran else "not run")
        print(f"\n{pattern}: steepest slope climbed {slope_text}, highest step {step_text}; speed against flat ground "
              f"({f'{flat:.3f} m/s' if flat else 'not crossed'}): {ratios}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--real-time-factor", type=float, default=0.0,
                        help="simulation speed of each stack (default 0: as fast as it computes; in lockstep the "
                             "cases are the same at any speed)")
    parser.add_argument("--no-recording", action="store_true", help="do not record the cases (recordings/)")
    parser.add_argument("--output-dir", default="output")
    parser.add_argument("--pictures", type=pathlib.Path, help="also copy the world pictures into this folder")
    parser.add_argument("--fresh", action="store_true", help="start over instead of resuming terrain.json's cases")
    add_cluster_arguments(parser)
    options = parser.parse_args()
    cluster = cluster_choice(options, parser)
    output = pathlib.Path(options.output_dir).resolve() / "terrain"
    output.mkdir(parents=True, exist_ok=True)
    listed = cases()
    names = {case.name for case in listed}
    results = [] if options.fresh else [result for result in earlier_results(output / "terrain.json")
                                          if TerrainCase(**{field: result[field] for field in CASE_FIELDS}).name in names]
    done = {TerrainCase(**{field: result[field] for field in CASE_FIELDS}).name for result in results}
    todo = [case for case in listed if case.name not in done]
    print(f"terrain benchmark: {len(listed)} cases, {len(results)} already in {output / 'terrain.json'}, "
          f"{len(todo)} to run", flush=True)
    started = time.monotonic()

    def save(errors: list[str]) -> dict:
        figures = summary(results)
        write_json_atomically(output / "terrain.json", {"cases": results, "figures": figures, "errors": errors,
                                                        "real_time_factor": options.real_time_factor})
        return figures

    def take(case: TerrainCase, result: dict) -> str:
        results.append(result)
        save([])
        return f"{result['world']:<22} {result['pattern']:<19} {verdict(result)}"

    errors: list[str] = []
    if todo:
        try:
            with study_client(cluster) as client:
                errors = run_tasks(client, run_case, todo, (output, options.real_time_factor, not options.no_recording),
                                   take, len(todo), label_of=lambda case: f"{case.group}-{case.pattern}-{case.figure:g}",
                                   unit="case").failed
        except ClusterUnavailable as error:
            print(f"terrain benchmark: {error}", file=sys.stderr)
            return 1
    for error in errors:
        print(f"terrain benchmark: {error}", file=sys.stderr)
    results.sort(key=lambda result: [case.name for case in listed].index(
        TerrainCase(**{field: result[field] for field in CASE_FIELDS}).name))
    figures = save(errors)
    print_results(results, figures)
    pictures = sorted(pathlib.Path(result["picture"]) for result in results if result.get("picture"))
    if options.pictures:
        options.pictures.mkdir(parents=True, exist_ok=True)
        for picture in pictures:
            shutil.copyfile(picture, options.pictures / picture.name)
    print(f"\nWritten to {output}/: terrain.json, recordings/ (one per case), " + ", ".join(picture.name for picture in pictures)
          + f"; {time.monotonic() - started:.0f} s")
    return 1 if errors or len(results) < len(listed) else 0


#: The fields of a TerrainCase, which every result repeats (asdict).
CASE_FIELDS = ("group", "world", "pattern", "figure", "pictured")


def earlier_results(path: pathlib.Path) -> list[dict]:
    """The cases an earlier (maybe interrupted) run wrote to terrain.json; none where there is no file."""
    if not path.exists():
        return []
    try:
        return list(json.loads(path.read_text())["cases"])
    except (ValueError, KeyError, TypeError) as error:
        raise SystemExit(f"terrain benchmark: {path} is not a terrain benchmark's result ({error}); move it away or "
                         "run with --fresh") from None


if __name__ == "__main__":
    sys.exit(main())
