"""Leg odometry accuracy in MuJoCo through the full chain: both methods on the same runs.

The `sim` profile runs (its legs_odometry publishes the arc method on legs_odom and the thesis'
on legs_odom/thesis from the same leg states). Before each run the odometry is put at the true
pose; after it, each estimate is compared with MuJoCo's ground truth (clhero_odom.accuracy):
final position error (m, % of the path), yaw error, RMS and maximum error along the path.
Runs: forward about 3 m at 60 deg sweep / 1 rad/s (the thesis' case, ch. 8), at 45 and at
30 deg; turning in place 360 deg left and right; a 2 m x 1 m rectangle (walk, turn left
90 deg, four times). Prints a table, writes odom_accuracy.json and odom_accuracy.png (XY of
the truth and both estimates per run) to the output folder.
"""

from __future__ import annotations

import math
import pathlib
import sys
import time

import rclpy

from clhero_core.atomic_files import write_figure_atomically, write_json_atomically
from clhero_core.leg_geometry import geometric_half_step
from clhero_core.robot_geometry import LEG_SHAPES
from clhero_harness.sim_session import SimulatedRobot

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from gait_controller_chain import start_simulation_benchmark  # noqa: E402

TOPICS = {"arc": "legs_odom", "thesis": "legs_odom/thesis"}
GROUND_VELOCITY = 1.0
SWEEPS_DEG = (60.0, 45.0, 30.0)
FORWARD_DISTANCE_M = 3.0
RECTANGLE_M = (2.0, 1.0)
SETTLE_S = 0.5
#: Targets (README): forward walking, turning in place, rectangle closure.
FORWARD_TARGET, TURN_TARGET, CLOSURE_TARGET = 0.01, 0.03, 0.03


def cycles_for(distance_m: float, sweep_rad: float) -> int:
    """Whole tripod cycles (two half-steps) that walk about distance_m."""
    return max(1, round(distance_m / (2.0 * geometric_half_step(LEG_SHAPES["c160"], sweep_rad))))


def run_all(robot: SimulatedRobot) -> list[dict]:
    runs = []

    def measured(name: str, kind: str, task) -> None:
        begin = robot.reset_odometry_to_truth()
        task()
        robot.wait_sim_time(SETTLE_S)
        end = robot.sim_time()
        poses, _, _ = robot.observer.snapshot()
        result = {"run": name, "kind": kind, "begin_s": begin, "end_s": end,
                  "truth": [(p.x, p.y) for p in poses if begin <= p.time <= end][::5]}
        for method, topic in TOPICS.items():
            result[method] = {**robot.odometry_error(topic, begin, end).as_dict(),
                              "xy": [(p.x, p.y) for p in robot.observer.odometry_samples(topic)
                                     if begin <= p.time <= end][::5]}
        runs.append(result)
        print_run(result)

    robot.stand_up()
    for sweep_deg in SWEEPS_DEG:
        sweep = math.radians(sweep_deg)
        measured(f"forward {sweep_deg:.0f} deg", "forward",
                 lambda sweep=sweep: robot.walk(cycles_for(FORWARD_DISTANCE_M, sweep), sweep, GROUND_VELOCITY))
    for direction in ("left", "right"):
        measured(f"turn {direction} 360 deg", "turn", lambda direction=direction: robot.turn(direction, 2.0 * math.pi))

    def rectangle() -> None:
        sweep = math.radians(SWEEPS_DEG[0])
        for side in RECTANGLE_M * 2:
            robot.walk(cycles_for(side, sweep), sweep, GROUND_VELOCITY)
            robot.turn("left", math.radians(90.0))

    measured(f"rectangle {RECTANGLE_M[0]:g} x {RECTANGLE_M[1]:g} m", "rectangle", rectangle)
    return runs


def print_run(result: dict) -> None:
    print(f"{result['run']}  (sim t = {result['begin_s']:.1f} -> {result['end_s']:.1f} s)")
    for method in TOPICS:
        error = result[method]
        turn = f" ({100 * error['yaw_error_share']:+5.2f} %)" if result["kind"] == "turn" else ""
        print(f"  {method:<7} path {error['path_length_m']:6.3f} m  final "
              f"{1000 * error['final_position_error_m']:6.1f} mm = {100 * error['final_error_share_of_path']:5.2f} %  "
              f"yaw {math.degrees(error['true_yaw_change_rad']):+7.1f} deg, error "
              f"{math.degrees(error['yaw_error_rad']):+6.2f} deg{turn}  RMS "
              f"{1000 * error['rms_position_error_m']:5.1f} mm  max {1000 * error['max_position_error_m']:5.1f} mm",
              flush=True)


def verdicts(runs: list[dict]) -> list[str]:
    """Each run against its target, for the arc method (the thesis' method printed beside it)."""
    lines = []
    for result in runs:
        arc, thesis = result["arc"], result["thesis"]
        if result["kind"] == "turn":
            value, other, target, what = abs(arc["yaw_error_share"]), abs(thesis["yaw_error_share"]), TURN_TARGET, "yaw"
        else:
            value, other, target = arc["final_error_share_of_path"], thesis["final_error_share_of_path"], \
                FORWARD_TARGET if result["kind"] == "forward" else CLOSURE_TARGET
            what = "final position"
        lines.append(f"  {result['run']:<22} {what} error {100 * value:5.2f} % (thesis method {100 * other:5.2f} %), "
                     f"target <= {100 * target:.0f} %: {'met' if value <= target else 'NOT met'}")
    return lines


def plot(path: pathlib.Path, runs: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 3, figsize=(15, 9))
    for axis, result in zip(axes.flat, runs):
        for label, points, style in (("ground truth", result["truth"], "k-"), ("arc", result["arc"]["xy"], "b--"),
                                     ("thesis", result["thesis"]["xy"], "r:")):
            if points:
                axis.plot([p[0] for p in points], [p[1] for p in points], style, label=label)
        axis.set_title(result["run"])
        axis.set_aspect("equal", adjustable="datalim")
        axis.grid(True, alpha=0.3)
        axis.set_xlabel("x [m]")
        axis.set_ylabel("y [m]")
        axis.legend(loc="best", fontsize=8)
    write_figure_atomically(figure, path)


def main() -> int:
    options, output = start_simulation_benchmark(__doc__, "odom_accuracy", 3.0, "output/odom_accuracy")
    started = time.monotonic()
    try:
        with SimulatedRobot(real_time_factor=options.real_time_factor, log_dir=output / "logs",
                            recording=options.record_to,
                            odometry_topics=list(TOPICS.values())) as robot:
            runs = run_all(robot)
    finally:
        if rclpy.ok():
            rclpy.shutdown()
    print("\nArc method against the targets:")
    for line in verdicts(runs):
        print(line)
    write_json_atomically(output / "odom_accuracy.json", {"runs": runs, "wall_time_s": time.monotonic() - started})
    plot(output / "odom_accuracy.png", runs)
    print(f"\nWritten to {output}/: odom_accuracy.json, odom_accuracy.png ({time.monotonic() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
