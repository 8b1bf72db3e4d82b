"""cmd_vel tracking in MuJoCo through the full chain: commanded against measured velocity.

The `sim` profile runs with its clhero_vel_interface; a cmd_vel stream (50 Hz) commands each
case until the gait has walked whole cycles, and MuJoCo's ground truth over those cycles (the
first, from standing, left out) gives the measured speed, yaw rate and curvature. Cases: forward
speeds 0.03-0.20 m/s, backward 0.10, 0.30 (beyond reach: against the clamped speed the interface
announces), yaw rates +-0.15..0.6 rad/s in place, arcs. Prints a table,
writes vel_tracking.json and vel_tracking.png (commanded against measured) and the run's
recording vel_tracking.mcap; `--from vel_tracking.mcap` measures the cases again from it (the same
figures: the cases are found from the recorded cmd_vel, the cycles from the recorded pattern
states, the motion from the recorded ground truth). Targets: forward speed within 5 %, yaw rate
within 10 %.
"""

from __future__ import annotations

import math
import pathlib
import sys

import rclpy

from clhero_core.atomic_files import write_figure_atomically, write_json_atomically
from clhero_core.recording.reader import read_recording
from clhero_gait_controller.patterns.tripod import PHASE_STATES, TripodState
from clhero_harness.recorded_run import RecordedRun
from clhero_harness.sim_records import uninterrupted_cycles
from clhero_harness.sim_session import CmdVelStream, SimulatedRobot, unwrap_yaw_change
from clhero_teleop.velocity_mapping import MappingSettings, plan

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from gait_controller_chain import start_simulation_benchmark  # noqa: E402

SPEEDS = (0.03, 0.05, 0.10, 0.15, 0.20, -0.10, 0.30)  # 0.30 is beyond reach: clamped
YAW_RATES = (0.15, 0.3, 0.6, -0.3)
ARCS = ((0.10, 0.10), (0.10, -0.15), (0.15, 0.10))
SPEED_TARGET, YAW_TARGET = 0.05, 0.10


def driven_pattern(linear: float) -> str:
    """The pattern the cmd_vel interface walks a command with."""
    return "turn" if abs(linear) < 0.01 else "alternating_tripod"


def measure(robot: SimulatedRobot, stream: CmdVelStream, linear: float, angular: float, cycles: int) -> dict:
    since = robot.sim_time()
    stream.drive(linear, angular)
    begin, end, poses = robot.whole_cycles(driven_pattern(linear), cycles, since, timeout=180.0)
    stream.drive(0.0, 0.0)
    robot.orders.wait_for_status(lambda status: status.active_pattern == "stand_up", 20.0)
    robot.wait_until(lambda: robot.legs_near(0.0, math.radians(5.0)), 60.0)
    stream.silence()
    return tracking(linear, angular, cycles, begin, end, poses)


def tracking(linear: float, angular: float, cycles: int, begin, end, poses) -> dict:
    """A case's figures from the ground truth over its whole cycles (live or recorded alike)."""
    duration = end.time - begin.time
    along = begin.moved_to(end)[0]
    yaw = unwrap_yaw_change(poses)
    sampled = poses[::25] + [poses[-1]]
    path = sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(sampled, sampled[1:]))
    expected = plan(MappingSettings(), linear, angular)
    return {"linear": linear, "angular": angular, "expected_speed": expected.expected_speed,
            "expected_yaw_rate": expected.expected_yaw_rate, "clamped": expected.clamped,
            "speed": along / duration, "yaw_rate": yaw / duration,
            "curvature": yaw / path if path > 0.05 else math.nan, "duration_s": duration, "cycles": cycles}


def print_row(kind: str, row: dict) -> None:
    if kind == "forward":
        error = row["speed"] / row["expected_speed"] - 1.0
        clamped = f" (clamped to {row['expected_speed']:+.3f})" if row["clamped"] else ""
        print(f"  speed  {row['linear']:+.3f} m/s{clamped} -> {row['speed']:+.4f} m/s  ({100 * error:+5.1f} %)",
              flush=True)
    elif kind == "turn":
        error = row["yaw_rate"] / row["angular"] - 1.0
        print(f"  yaw    {row['angular']:+.3f} rad/s -> {row['yaw_rate']:+.4f} rad/s  ({100 * error:+5.1f} %)",
              flush=True)
    else:
        wanted = row["angular"] / row["linear"]
        print(f"  arc    {row['linear']:+.2f} m/s, {row['angular']:+.2f} rad/s: speed {row['speed']:+.4f} m/s, "
              f"yaw rate {row['yaw_rate']:+.4f} rad/s, curvature {row['curvature']:+.3f} 1/m (commanded "
              f"{wanted:+.3f}, {100 * (row['curvature'] / wanted - 1):+5.1f} %)", flush=True)


def plot(path: pathlib.Path, results: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, (speeds, yaws) = plt.subplots(1, 2, figsize=(11, 5))
    for axis, rows, commanded, measured, unit in ((speeds, results["forward"], "linear", "speed", "m/s"),
                                                  (yaws, results["turn"], "angular", "yaw_rate", "rad/s")):
        values = [row[commanded] for row in rows]
        axis.plot(values, [row[measured] for row in rows], "o", label="measured (MuJoCo)")
        span = [min(values + [0.0]), max(values)]
        axis.plot(span, span, "k--", linewidth=0.8, label="commanded")
        axis.set_xlabel(f"commanded [{unit}]")
        axis.set_ylabel(f"measured [{unit}]")
        axis.grid(True, alpha=0.3)
        axis.legend()
    speeds.set_title("forward / backward speed")
    yaws.set_title("yaw rate, turning in place")
    write_figure_atomically(figure, path)


def cases_from_recording(path: pathlib.Path, cycles=None) -> dict:
    """The cases again from a run's recording: each held non-zero cmd_vel (the sim time of its
    first message as `since`), measured over the whole cycles after it as the live run did
    (cycles(kind, linear, angular): how many per case, default case_cycles)."""
    cycles = cycles or case_cycles
    run = RecordedRun(read_recording(path))
    entries, twists = run.state_entries(), run.twists()
    results: dict = {"forward": [], "turn": [], "arc": []}
    held = None
    stopped_at = -math.inf  # the previous case's stop: the robot stood up after it
    for twist in twists:
        command = (twist.linear, twist.angular)
        if command == held:
            continue
        held = command
        if command == (0.0, 0.0):
            stopped_at = twist.time
            continue
        linear, angular = command
        kind = "turn" if linear == 0.0 else "forward" if angular == 0.0 else "arc"
        counted = cycles(kind, linear, angular)
        # From the previous stop, not from this twist: a twist's sim time comes from the recorder's
        # reception on wall time, which may lag the gait's start, and a first cycle left out that
        # way would shift every cycle counted. The stand-up between cases breaks the earlier run.
        found = uninterrupted_cycles([entry for entry in entries if entry.time >= stopped_at], driven_pattern(linear),
                                     TripodState.FIRST_PHASE, PHASE_STATES, counted)
        if found is None:
            print(f"  {kind} {linear:+.3f} m/s, {angular:+.3f} rad/s: no whole cycles in the recording")
            continue
        begin, end = run.pose_at(found[0].time), run.pose_at(found[1].time)
        poses = [pose for pose in run.poses if begin.time <= pose.time <= end.time]
        results[kind].append(tracking(linear, angular, counted, begin, end, poses))
        print_row(kind, results[kind][-1])
    return results


def case_cycles(kind: str, linear: float, angular: float) -> int:
    """Whole cycles measured per case: one for the slowest (long cycles), two otherwise."""
    if kind == "forward":
        return 1 if abs(linear) < 0.06 else 2
    if kind == "turn":
        return 1 if abs(angular) < 0.2 else 2
    return 2


def main() -> int:
    options, output = start_simulation_benchmark(__doc__, "vel_tracking", 2.0, "output/vel_tracking",
                                                 measures_recordings=True)
    if options.recording is not None:
        results = cases_from_recording(options.recording)
        write_json_atomically(output / "vel_tracking_from_recording.json", results)
        print(f"Written to {output}/vel_tracking_from_recording.json (from {options.recording})")
        return 0
    results: dict = {"forward": [], "turn": [], "arc": []}
    try:
        # The twists come on wall time, as a navigation stack's: this process stays out of the
        # lockstep barrier (the stack is in step within itself).
        with SimulatedRobot(real_time_factor=options.real_time_factor, log_dir=output / "logs",
                            recording=options.record_to, in_step=False) as robot:
            stream = CmdVelStream(robot.context)
            try:
                robot.stand_up()
                cases = [("forward", speed, 0.0) for speed in SPEEDS] + [("turn", 0.0, rate) for rate in YAW_RATES] \
                    + [("arc", linear, angular) for linear, angular in ARCS]
                for kind, linear, angular in cases:
                    results[kind].append(measure(robot, stream, linear, angular, case_cycles(kind, linear, angular)))
                    print_row(kind, results[kind][-1])
            finally:
                stream.close()
    finally:
        if rclpy.ok():
            rclpy.shutdown()
    speed_errors = [abs(row["speed"] / row["expected_speed"] - 1.0) for row in results["forward"]]
    yaw_errors = [abs(row["yaw_rate"] / row["angular"] - 1.0) for row in results["turn"]]
    print(f"\nforward speed: worst {100 * max(speed_errors):.1f} % (target <= {100 * SPEED_TARGET:.0f} %): "
          f"{'met' if max(speed_errors) <= SPEED_TARGET else 'NOT met'}")
    print(f"yaw rate:      worst {100 * max(yaw_errors):.1f} % (target <= {100 * YAW_TARGET:.0f} %): "
          f"{'met' if max(yaw_errors) <= YAW_TARGET else 'NOT met'}")
    write_json_atomically(output / "vel_tracking.json", results)
    plot(output / "vel_tracking.png", results)
    print(f"Written to {output}/: vel_tracking.json, vel_tracking.png"
          + (f", {options.record_to.name} (--from {options.record_to.name} measures it again)" if options.record_to else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
