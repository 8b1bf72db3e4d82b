"""bench_trials: chapter 8's odometry trials on the test bench, in MuJoCo (docs/test-bench.md).

Scenario 1 (thesis ch. 8, indoor scenario 1, Tables 8.5-8.6): the robot on the treadmill
(`--world treadmill --bench`: motion capture, bench_control keeping it centred, bench_log),
10 scripted forward trials of 8 steps (4 tripod cycles) with the parameters of Table 8.5 (c160
legs, ground sweep 60 deg, ground 1 rad/s, flight 5 rad/s), orders at fixed sim times (the
stack in lockstep: the same trials on any machine). Per trial, for both odometry methods: the
travel by capture (the robot's captured displacement plus the belt's run), the odometry's, the
MSE, maximum and final errors (clhero_test_bench.trials), their means beside the thesis' figures.

Scenario 2 (indoor scenario 2: an 8 x 6 m capture area): a circuit on flat ground, four straights
and four left turns, the odometry against capture (final and largest position errors, path
lengths, heading).

Writes report.json, fig_bench_velocities.png (like Fig. 11.16: the robot's velocity over the belt
and the belt's, from bench_log's file), fig_trial_odometry.png (like Fig. 8.16: the odometry
against capture over one trial) and the bench log into the output folder.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional

import rclpy
from geometry_msgs.msg import PoseStamped

from clhero_core.angles import yaw_from_quaternion
from clhero_core.atomic_files import write_figure_atomically, write_json_atomically
from clhero_core.robot_geometry import NUMBER_OF_LEGS
from clhero_core.ros.messages import stamp_seconds
from clhero_core.ros.spinning import SpinThread
from clhero_core.ros.topics import BELT_STATE, mocap_pose_topic
from clhero_msgs.msg import BeltSpeed
from clhero_odom.estimator import OdometryParameters
from clhero_test_bench.trials import PathErrors, Sample, TrialErrors, TravelTrack, path_errors, trial_errors

from .sim_session import SimulatedRobot

#: Table 8.5: the trials' gait.
GROUND_ANGLE_RAD = math.radians(60.0)
GROUND_VELOCITY = 1.0
CYCLES_PER_TRIAL = 4  # 8 steps: a step is a tripod's half-cycle (8 x 60 deg sweeps, 1.259 m)
TRIALS = 10
#: Between trials the robot stands this long [s of sim time]: the belt comes to rest.
PAUSE_S = 2.0
#: The long walk before the trials: a minute of the tripod (29 cycles of 2.09 s).
CENTRING_CYCLES = 29
#: Table 8.6's means: the thesis' figures, printed beside ours.
THESIS = {"mean_capture_distance_m": 1.244, "mean_odometry_distance_m": 1.269, "distance_error_percent": 1.97,
          "mean_mse_m2": 0.0055, "mean_max_error_m": 0.1096, "final_error_m": 0.025}
ODOMETRY_TOPICS = {"arc": "legs_odom", "thesis": "legs_odom/thesis"}
#: Scenario 2's circuit: (cycles of the tripod, then a left turn of this angle) four times.
CIRCUIT = ((4, math.radians(90.0)), (3, math.radians(90.0)), (4, math.radians(90.0)), (3, math.radians(90.0)))
ROBOT_TRACKER = "clhero"
#: A trial (4 cycles of 2.09 s and the pause) taking longer than this [s of sim time] was held up:
#: its figures include the wait.
TRIAL_SIM_LIMIT_S = 1.5 * (CYCLES_PER_TRIAL * 2.0 * GROUND_ANGLE_RAD / GROUND_VELOCITY + PAUSE_S)
#: The simulation's capture rate (its mocap_rate_hz default) [Hz of sim time].
CAPTURE_RATE_HZ = 120.0
#: How long to wait for the captures and belt states of a trial's end to arrive [s of wall time],
#: once the simulation has run this far past it [s of sim time]: past the captures' latency (5 ms)
#: and a belt state's period (20 ms).
ARRIVAL_TIMEOUT_S = 10.0
ARRIVAL_MARGIN_S = 0.05


#: A gap in a stream longer than this many of its periods is a message lost: captures come at the
#: first control period (5 ms) at or after their 120 Hz schedule, 5 or 10 ms apart, so one lost
#: leaves 15 ms or more; the odometry's estimates come every 20 ms exactly.
LOST_GAP_PERIODS = 1.5
#: The leg odometry's estimates (its publish_rate_hz) [Hz of sim time].
ESTIMATE_RATE_HZ = OdometryParameters.publish_rate_hz


def gaps_in(times: list[float], period_s: float) -> int:
    """How many gaps between consecutive times are longer than LOST_GAP_PERIODS periods."""
    return sum(1 for a, b in zip(times, times[1:]) if b - a > LOST_GAP_PERIODS * period_s)


class CaptureProbe:
    """The robot's captured poses and the belt's states, heard in this process."""

    def __init__(self, context) -> None:
        self.node = rclpy.create_node("bench_trials_probe", context=context)
        self.captures: list[Sample] = []
        self.belt: list[tuple[float, float]] = []  # (time, how far the belt had run) from belt/state
        self.node.create_subscription(PoseStamped, mocap_pose_topic(ROBOT_TRACKER), self._on_pose, 1000)
        self.node.create_subscription(BeltSpeed, BELT_STATE, self._on_belt, 1000)
        self._spinner = SpinThread([self.node], name="bench_trials_probe")

    def _on_pose(self, message: PoseStamped) -> None:
        q = message.pose.orientation
        self.captures.append(Sample(stamp_seconds(message.header.stamp), message.pose.position.x,
                                    message.pose.position.y, yaw_from_quaternion(q.w, q.x, q.y, q.z)))

    def _on_belt(self, message: BeltSpeed) -> None:
        self.belt.append((stamp_seconds(message.header.stamp), message.travel))

    def lost_captures(self) -> int:
        """Gaps in the captures heard (a run whose figures would not be the same on another run)."""
        return gaps_in([capture.time for capture in self.captures], 1.0 / CAPTURE_RATE_HZ)

    def wait_until_heard(self, robot: SimulatedRobot, sim_time: float, belt: bool) -> None:
        """Wait until the captures (and belt states) up to sim_time are here. The simulation is let
        on by ARRIVAL_MARGIN_S first: a capture goes out its latency after its time, and a script
        in lockstep holding the tick at sim_time would wait for it for ever."""
        robot.wait_sim_time(ARRIVAL_MARGIN_S)
        deadline = time.monotonic() + ARRIVAL_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.captures and self.captures[-1].time >= sim_time and (not belt or (self.belt and
                                                                                      self.belt[-1][0] >= sim_time)):
                return
            time.sleep(0.01)
        raise RuntimeError(f"no capture{' or belt state' if belt else ''} up to {sim_time:.3f} s within "
                           f"{ARRIVAL_TIMEOUT_S:g} s")

    def close(self) -> None:
        self._spinner.stop()
        self.node.destroy_node()


@dataclass(frozen=True)
class Centring:
    """A long walk on the bench: how far from the centre the robot went, and the belt's speed
    against the robot's walking speed (its travel over the belt) once settled."""

    walked_s: float
    largest_distance_ahead_m: float  # the robot's largest |x| on the bench after the settling time
    largest_distance_aside_m: float  # ... and |y|
    belt_speed_mps: float  # the belt's mean speed over the settled window
    walking_speed_mps: float  # the robot's travel over the belt / time, over the same window

    @property
    def belt_to_walking(self) -> float:
        return self.belt_speed_mps / self.walking_speed_mps


#: A long walk's first seconds are the belt's start-up: its figures count from this much later [s].
SETTLING_S = 10.0


def centring_run(robot: SimulatedRobot, probe: "CaptureProbe", cycles: int) -> Centring:
    """Walk `cycles` tripod cycles on the bench (Table 8.5's gait) and measure the centring."""
    from clhero_test_bench.trials import Track, TravelTrack

    walk = robot.walk(cycles, GROUND_ANGLE_RAD, GROUND_VELOCITY)
    begin, end = walk.start.time, walk.end.time
    probe.wait_until_heard(robot, end, belt=True)
    settled = [capture for capture in probe.captures if begin + SETTLING_S <= capture.time <= end]
    track, ran = Track(probe.captures), TravelTrack(probe.belt)
    start, finish = track.at(begin + SETTLING_S), track.at(end)
    window = end - begin - SETTLING_S
    belt = ran(end) - ran(begin + SETTLING_S)
    return Centring(end - begin, max(abs(capture.x) for capture in settled), max(abs(capture.y) for capture in settled),
                    belt / window, (finish.x - start.x + belt) / window)


def estimates_of(robot: SimulatedRobot, topic: str) -> list[Sample]:
    return [Sample(sample.time, sample.x, sample.y, sample.yaw) for sample in robot.estimates(topic)]


def scenario_1(output: Path, real_time_factor: float, trials: int) -> dict:
    """The trials on the treadmill; per trial and method, the errors (computed once the stack has
    stopped: a script in lockstep holds the simulation while it works)."""
    windows = []
    with SimulatedRobot(real_time_factor=real_time_factor, overrides=["sim_control_interface.world=treadmill"],
                        bench=True, bench_log_folder=output, log_dir=output / "logs_scenario_1",
                        odometry_topics=list(ODOMETRY_TOPICS.values())) as robot:
        probe = CaptureProbe(robot.context)
        try:
            robot.stand_up()
            robot.wait_sim_time(PAUSE_S)
            centring = centring_run(robot, probe, CENTRING_CYCLES)
            print(f"  a minute on the bench: {centring.walked_s:.1f} s walked, the robot within "
                  f"{centring.largest_distance_ahead_m * 1000:.1f} mm of the centre along the belt "
                  f"({centring.largest_distance_aside_m * 1000:.1f} mm across) after {SETTLING_S:g} s; belt "
                  f"{centring.belt_speed_mps:.4f} m/s against the robot's {centring.walking_speed_mps:.4f} m/s",
                  flush=True)
            for trial in range(trials):
                # as in the lab: the robot put back on the bench's centre, facing along the belt
                robot.observer.set_pose(0.0, 0.0, 0.0, [0.0] * NUMBER_OF_LEGS)
                robot.wait_sim_time(PAUSE_S)
                begin = robot.reset_odometry_to_truth()
                robot.walk(CYCLES_PER_TRIAL, GROUND_ANGLE_RAD, GROUND_VELOCITY)
                robot.wait_sim_time(PAUSE_S)
                windows.append((begin, robot.sim_time()))
                print(f"  trial {trial + 1:2d}: t = {windows[-1][0]:6.2f} -> {windows[-1][1]:6.2f} s", flush=True)
            slow = [f"trial {number} took {end - begin:.1f} s of sim time" for number, (begin, end)
                    in enumerate(windows, 1) if end - begin > TRIAL_SIM_LIMIT_S]
            probe.wait_until_heard(robot, windows[-1][1], belt=True)
            estimates = {method: estimates_of(robot, topic) for method, topic in ODOMETRY_TOPICS.items()}
        finally:
            probe.close()
    lost = probe.lost_captures()
    unheard = {method: gaps_in([sample.time for sample in estimates[method] if windows[0][0] <= sample.time],
                               1.0 / ESTIMATE_RATE_HZ) for method in ODOMETRY_TOPICS}
    ran = TravelTrack(probe.belt)
    results = {method: [trial_errors(estimates[method], probe.captures, ran, begin, end)
                        for begin, end in windows] for method in ODOMETRY_TOPICS}
    for number, (arc, thesis) in enumerate(zip(results["arc"], results["thesis"]), 1):
        print(f"  trial {number:2d}: capture {arc.capture_distance_m:.3f} m, odometry arc {arc.odometry_distance_m:.3f} m"
              f" / thesis {thesis.odometry_distance_m:.3f} m")
    summary = {}
    for method, errors in results.items():
        capture = sum(error.capture_distance_m for error in errors) / len(errors)
        odometry = sum(error.odometry_distance_m for error in errors) / len(errors)
        summary[method] = {
            "mean_capture_distance_m": capture, "mean_odometry_distance_m": odometry,
            "distance_error_percent": 100.0 * abs(odometry - capture) / capture,
            "mean_mse_m2": sum(error.mse_m2 for error in errors) / len(errors),
            "mean_max_error_m": sum(error.max_error_m for error in errors) / len(errors),
            "final_error_m": sum(error.final_error_m for error in errors) / len(errors),
            "trials": [asdict(error) for error in errors]}
    summary["centring"] = {**asdict(centring), "belt_to_walking": centring.belt_to_walking}
    summary["captures_lost"] = lost
    summary["estimates_lost"] = unheard
    summary["slow_trials"] = slow
    plot_trial(output / "fig_trial_odometry.png", estimates, probe, windows[0])
    plot_velocities(output / "fig_bench_velocities.png", output / "bench.txt", windows[-1][1])
    return summary


def scenario_2(output: Path, real_time_factor: float) -> dict:
    """The circuit on flat ground under motion capture; per method, the errors."""
    with SimulatedRobot(real_time_factor=real_time_factor, overrides=["sim_control_interface.mocap=true"],
                        log_dir=output / "logs_scenario_2", odometry_topics=list(ODOMETRY_TOPICS.values())) as robot:
        probe = CaptureProbe(robot.context)
        try:
            robot.stand_up()
            begin = robot.reset_odometry_to_truth()
            for cycles, angle in CIRCUIT:
                robot.walk(cycles, GROUND_ANGLE_RAD, GROUND_VELOCITY)
                robot.turn("left", angle)
            robot.wait_sim_time(PAUSE_S)
            end = robot.sim_time()
            probe.wait_until_heard(robot, end, belt=False)
            estimates = {method: estimates_of(robot, topic) for method, topic in ODOMETRY_TOPICS.items()}
        finally:
            probe.close()
    errors: dict[str, PathErrors] = {method: path_errors(estimates[method], probe.captures, begin, end)
                                     for method in ODOMETRY_TOPICS}
    inside = all(abs(capture.x) <= 4.0 and abs(capture.y) <= 3.0 for capture in probe.captures)
    return {method: {**asdict(error), "final_error_percent": error.final_error_percent}
            for method, error in errors.items()} | {"inside_8_by_6_m": inside, "captures_lost": probe.lost_captures(),
                                                    "estimates_lost": {method: gaps_in(
                                                        [sample.time for sample in estimates[method]
                                                         if begin <= sample.time], 1.0 / ESTIMATE_RATE_HZ)
                                                        for method in ODOMETRY_TOPICS},
                                                    "circuit": [
                {"cycles": cycles, "turn_deg": math.degrees(angle)} for cycles, angle in CIRCUIT]}


def plot_velocities(path: Path, log: Path, until: float) -> None:
    """Like the thesis' Fig. 11.16: the robot's velocity over the belt and the belt's, up to the
    trials' end (sim time `until`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [row for line in log.read_text().splitlines() if line and not line.startswith(("#", "time_s"))
            for row in (line.split(),) if float(row[0]) <= until]
    times = [float(row[0]) for row in rows]
    figure, axis = plt.subplots(figsize=(10, 4))
    axis.plot(times, [float(row[3]) for row in rows], color="tab:orange", linewidth=0.8, label="robot over the belt")
    axis.plot(times, [float(row[4]) for row in rows], color="tab:blue", label="belt")
    axis.set_xlabel("sim time [s]")
    axis.set_ylabel("velocity [m/s]")
    axis.set_title("Test bench (thesis Fig. 11.16): the belt follows the robot's walking speed")
    axis.legend()
    axis.grid(alpha=0.3)
    write_figure_atomically(figure, path)


def plot_trial(path: Path, estimates: dict[str, list[Sample]], probe: CaptureProbe, window: tuple[float, float]) -> None:
    """Like the thesis' Fig. 8.16: the travel by capture and by each odometry over one trial."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from clhero_test_bench.trials import Track, TravelTrack, along, interpolated

    begin, end = window
    figure, axis = plt.subplots(figsize=(10, 4))
    start, ran = Track(probe.captures).at(begin), TravelTrack(probe.belt)
    captured = [capture for capture in probe.captures if begin <= capture.time <= end]
    axis.plot([c.time - begin for c in captured], [along(start, c, start.yaw) + ran(c.time) - ran(begin) for c in captured],
              color="k", label="motion capture + belt")
    for method, colour in zip(ODOMETRY_TOPICS, ("tab:blue", "tab:red")):
        trial = [sample for sample in estimates[method] if begin <= sample.time <= end]
        first = interpolated(trial, begin)
        axis.plot([e.time - begin for e in trial], [along(first, e, first.yaw) for e in trial], color=colour,
                  linestyle="--", label=f"odometry ({method})")
    axis.set_xlabel("time in the trial [s]")
    axis.set_ylabel("travel [m]")
    axis.set_title("Trial 1 (thesis Fig. 8.16): odometry against motion capture on the bench")
    axis.legend()
    axis.grid(alpha=0.3)
    write_figure_atomically(figure, path)


def print_table(first: Optional[dict], second: Optional[dict]) -> None:
    if first is not None:
        print_first(first)
    if second is not None:
        print_second(second)


def print_first(first: dict) -> None:
    print("\nScenario 1, the bench (10 trials x 8 steps; Table 8.6)   arc      thesis method   thesis (ch. 8)")
    rows = (("mean travel by capture [m]", "mean_capture_distance_m", ".3f"),
            ("mean travel by odometry [m]", "mean_odometry_distance_m", ".3f"),
            ("distance error [%]", "distance_error_percent", ".2f"),
            ("mean MSE [m^2]", "mean_mse_m2", ".4f"),
            ("mean maximum error [m]", "mean_max_error_m", ".3f"),
            ("mean final error [m]", "final_error_m", ".3f"))
    for label, key, form in rows:
        print(f"  {label:<46} {first['arc'][key]:>8{form}} {first['thesis'][key]:>12{form}} "
              f"{THESIS[key]:>14{form}}")


def print_second(second: dict) -> None:
    print("\nScenario 2, a circuit in the 8 x 6 m area                 arc      thesis method")
    for label, key, form in (("path by capture [m]", "capture_length_m", ".3f"),
                             ("path by odometry [m]", "odometry_length_m", ".3f"),
                             ("final position error [m]", "final_position_error_m", ".3f"),
                             ("final error / path [%]", "final_error_percent", ".2f"),
                             ("largest position error [m]", "max_position_error_m", ".3f"),
                             ("final heading error [deg]", "final_yaw_error_rad", "deg")):
        values = [second[method][key] for method in ODOMETRY_TOPICS]
        if form == "deg":
            print(f"  {label:<46} {math.degrees(values[0]):>8.2f} {math.degrees(values[1]):>12.2f}")
        else:
            print(f"  {label:<46} {values[0]:>8{form}} {values[1]:>12{form}}")
    print(f"  the circuit stayed in the 8 x 6 m capture area: {'yes' if second['inside_8_by_6_m'] else 'NO'}")


#: What the simulation logs when it stops waiting for a participant (the run is no longer in step).
LOCKSTEP_BREAKS = ("did not answer tick", "has not answered the capture")


def lockstep_breaks(output: Path) -> list[str]:
    """The simulation's log lines of this run where it left lockstep (none: the run is the same on
    any machine)."""
    return [line.strip() for log in sorted(output.glob("logs_scenario_*/sim_control_interface.log"))
            for line in log.read_text(errors="replace").splitlines() if any(mark in line for mark in LOCKSTEP_BREAKS)]


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="bench_trials", description=__doc__.split("\n")[0])
    parser.add_argument("--output", type=Path, default=Path("output/bench_trials"), help="the output folder")
    parser.add_argument("--real-time-factor", type=float, default=0.0, help="0: as fast as possible (the same "
                                                                             "results at any factor)")
    parser.add_argument("--trials", type=int, default=TRIALS, help="scenario 1's trials (the thesis: 10)")
    parser.add_argument("--scenario", choices=("1", "2", "both"), default="both")
    options = parser.parse_args(argv)
    if options.trials < 1:
        parser.error("--trials: 1 or more")
    options.output.mkdir(parents=True, exist_ok=True)
    for old_log in options.output.glob("logs_scenario_*/*.log"):
        old_log.unlink()  # this run's lines only
    wall = time.monotonic()
    rclpy.init(args=["bench_trials", "--ros-args", "--log-level", "warn"])
    try:
        first = scenario_1(options.output, options.real_time_factor, options.trials) \
            if options.scenario in ("1", "both") else None
        second = scenario_2(options.output, options.real_time_factor) if options.scenario in ("2", "both") else None
    finally:
        if rclpy.ok():
            rclpy.shutdown()
    broken = lockstep_breaks(options.output) + [f"{scenario}: {result['captures_lost']} captures not heard"
                                                for scenario, result in (("scenario 1", first), ("scenario 2", second))
                                                if result is not None and result["captures_lost"]]
    broken += [f"{scenario}: {count} gaps in the {method} odometry's estimates heard"
               for scenario, result in (("scenario 1", first), ("scenario 2", second)) if result is not None
               for method, count in result["estimates_lost"].items() if count]
    broken += [f"scenario 1: {line} (a walk and a pause take {TRIAL_SIM_LIMIT_S / 1.5:.1f} s)"
               for line in (first or {}).get("slow_trials", [])]
    for line in broken:
        print(f"bench_trials: the run was not in step throughout, its figures may differ on another run: {line}",
              file=sys.stderr)
    report = {"scenario_1": first, "scenario_2": second, "thesis": THESIS, "wall_time_s": time.monotonic() - wall,
              "lockstep_kept": not broken,
              "gait": {"ground_angle_deg": 60.0, "ground_velocity_rad_s": GROUND_VELOCITY, "cycles": CYCLES_PER_TRIAL}}
    write_json_atomically(options.output / "report.json", report)
    print_table(first, second)
    print(f"\nreport: {options.output / 'report.json'}; wall time {report['wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
