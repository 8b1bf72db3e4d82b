"""Benchmark of the whole simulated stack (not a test: it prints figures).

The `sim` bring-up profile (MuJoCo at 1 ms physics, legs_state at 200 Hz, the gait pattern
interface, the command interface, five patterns in one process) in separate processes:

1. time from starting the bring-up to the robot walking (real time; alternating_tripod started
   as soon as the patterns have registered; "walking" = the gait's first phase, state 3);
2. with the tripod gait running as fast as the machine allows (real_time_factor 0, in lockstep:
   docs/simulation.md): the simulation's real-time factor, the legs_state_com rate a pattern sees
   (sim and wall), and the CPU of every process; beside it, in the same run, the physical limit:
   raw `mj_step` of the same model and world with the same drive law (RobotSimulation, no ROS),
   the ratio of the two, and where a tick's wall time goes (physics, the wait for the answer);
3. at real time, with a benchmark pattern (this process) commanding the lying robot's legs:
   the latency from send_commands to the command reaching the simulation node and to it acting
   in the MuJoCo drives (the simulation reports both, on CLOCK_MONOTONIC, for each command
   that changes a drive).

Targets: at least 10x real time with the whole stack in lockstep and at least 0.4 of raw physics;
walking within 10 s of the bring-up.
Writes output/sim_benchmark.json.  ./scripts/bench.sh sim
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import statistics
import sys
import tempfile
import threading
import time
from typing import Optional

import rclpy

from clhero_core.atomic_files import write_json_atomically
from clhero_core.leg_geometry import cycloid_half_step
from clhero_core.robot_geometry import ALL_LEGS, DEFAULT_LEG_SHAPE, LEG_SHAPES
from clhero_core.ros.qos import STATE_QOS
from clhero_core.ros.spinning import SpinThread
from clhero_core.ros.topics import LEGS_STATE_COM
from clhero_gait_controller.clhero_robot import ClheroRobot
from clhero_gait_controller.patterns.tripod import PHASE_STATES, TRIPOD_ARGS, TripodState
from clhero_core.leg_commands import LegCommandSet
from clhero_harness.sim_session import PoseSample, SimulatedRobot
from clhero_msgs.msg import LegState
from clhero_sim_control.simulation import RobotSimulation

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from gait_controller_chain import percentile, prepare_run  # noqa: E402


#: Length of the legs_state_com counting window [s of wall time].
RATE_WINDOW_S = 4.0
#: The command interface's relay rate where the profile does not set one (its config default) [Hz].
DEFAULT_RELAY_RATE_HZ = 200.0
#: A stack whose patterns get at least this share of the relay's rate per sim second kept up with the
#: simulation (the counting window's ends cost a state or two).
KEPT_UP_FRACTION = 0.97
#: Whole tripod cycles of the real-time reference walk (distance per half-step at 1x).
REFERENCE_CYCLES = 4
#: The reference may differ from eq. 9.13 by this share at most; past it the benchmark fails, as a
#: reference off by a quarter would misstate every comparison with it.
REFERENCE_TOLERANCE = 0.05
#: The alternating tripod's default ground sweep angle [rad] (the walk the reference is).
DEFAULT_GROUND_ANGLE_RAD = next(spec.default for spec in TRIPOD_ARGS if spec.name == "ground_angle")
#: The first commands after the benchmark pattern starts, reported apart (first-request costs).
WARM_UP_COMMANDS = 10
#: Sim time of the raw-physics measurement [s], and the leg speed it turns the legs at [rad/s].
RAW_PHYSICS_SIM_S = 20.0
RAW_PHYSICS_LEG_VELOCITY = 1.0
#: The targets the throughput is printed against.
TARGET_REAL_TIME_FACTOR = 10.0
TARGET_RAW_RATIO = 0.4
#: The tick's four DDS hops, by layout (separate_processes).
HOPS = {False: "4 DDS hops within one process", True: "4 DDS hops, each across a process boundary"}


def raw_physics(control_period: float, sim_seconds: float = RAW_PHYSICS_SIM_S) -> dict:
    """The physical limit: the same model, world and drive law (RobotSimulation) stepped alone, the
    legs turning (contacts, the drives' law every control period), as fast as this process can."""
    simulation = RobotSimulation(initial_pose="standing", control_period=control_period)
    command = LegCommandSet.halt(default_profile=True)
    command.vel = [RAW_PHYSICS_LEG_VELOCITY] * len(command.vel)
    periods = int(round(sim_seconds / (simulation.control_steps * simulation.timestep)))
    started = time.perf_counter()
    for _ in range(periods):
        simulation.take_command(command)  # a re-send each period, as the stack's keep-alive
        simulation.step(simulation.control_steps)
    wall = time.perf_counter() - started
    return {"real_time_factor": simulation.time / wall, "sim_seconds": simulation.time, "wall_seconds": wall,
            "physics_ms_per_control_period": 1000.0 * wall / periods}


def time_to_walking(log_dir: pathlib.Path) -> dict:
    """Bring-up -> walking at real time; then, in the same walk, the reference: distance per
    half-step at 1x over whole cycles of the running gait (the first cycle, from standing, left out).

    The reference is never a walk restarted after a stop: a restart begins from wherever the halted
    tripods left the legs, and one such reference came out a quarter short of the other (123.7
    against 162.8 mm). It is checked against eq. 9.13 instead (REFERENCE_TOLERANCE)."""
    started = time.monotonic()
    with SimulatedRobot(real_time_factor=1.0, log_dir=log_dir / "walk") as robot:
        registered = time.monotonic() - started
        begin = robot.start_pattern("alternating_tripod")
        robot.wait_for_state_entries("alternating_tripod", TripodState.FIRST_PHASE, 1, since=begin, timeout=60.0)
        walking = time.monotonic() - started
        start, end, _ = robot.whole_cycles("alternating_tripod", REFERENCE_CYCLES, since=begin)
        robot.orders.stop("alternating_tripod")
    half_step = start.moved_to(end)[0] / (2 * REFERENCE_CYCLES)
    predicted = cycloid_half_step(LEG_SHAPES[DEFAULT_LEG_SHAPE].outer_radius_m, DEFAULT_GROUND_ANGLE_RAD)
    return {"patterns_registered_s": registered, "walking_s": walking,
            "distance_per_half_step_at_1x_m": half_step, "eq_9_13_half_step_m": predicted,
            "reference_within_tolerance": abs(half_step / predicted - 1.0) <= REFERENCE_TOLERANCE}


def distance_per_half_step(robot: SimulatedRobot, start: PoseSample, end: PoseSample) -> float:
    """Along-heading distance between two poses over the half-steps walked between them (fractional:
    the elapsed sim time over the mean phase duration of the gait meanwhile)."""
    phases = [entry.time for entry in robot.entries("alternating_tripod") if entry.state in PHASE_STATES
              and start.time <= entry.time <= end.time]
    if len(phases) < 3:
        return math.nan
    mean_phase = (phases[-1] - phases[0]) / (len(phases) - 1)
    return start.moved_to(end)[0] / ((end.time - start.time) / mean_phase)


def throughput(log_dir: pathlib.Path, seconds: float, control_period: float, extra: list[str],
               separate_processes: bool = False) -> dict:
    """The tripod gait as fast as the machine allows: real-time factor, CPU, and what it costs the
    controller (leg states the patterns get per sim second, distance per half-step). The profile as
    shipped (the loop's nodes in one process), or with every node in a process of its own."""
    overrides = [f"sim_control_interface.control_period={control_period}", *extra]
    folder = log_dir / ("max_separate" if separate_processes else "max")
    with SimulatedRobot(real_time_factor=0.0, log_dir=folder, record_legs=False, record_poses=False,
                        overrides=overrides, separate_processes=separate_processes) as robot:
        command_interface = next(spec for spec in robot.bringup.profile.processes if spec.name == "command_interface")
        relay_rate = command_interface.parameters.get("state_relay_rate_hz", DEFAULT_RELAY_RATE_HZ)
        robot.orders.start("alternating_tripod")
        robot.wait_for_state_entries("alternating_tripod", TripodState.FIRST_PHASE, 1, timeout=60.0)
        robot.let_go()  # the stack on its own over a wall-time window (in step within itself)
        processes = robot.bringup.processes
        first_pose = robot.observer.sample_pose()
        waited_before = robot.observer.status.relay_wait_wall_s
        lockstep_before = (robot.observer.status.lockstep_wait_wall_s, robot.observer.status.lockstep_ticks)
        cpu_before = {name: process.cpu_seconds() for name, process in processes.items()}
        own_before = time.process_time()
        sim_before, wall_before = robot.sim_time(), time.monotonic()
        time.sleep(seconds)
        wall = time.monotonic() - wall_before
        sim = robot.sim_time() - sim_before
        cpu = {robot.bringup.label(name): 100.0 * (process.cpu_seconds() - cpu_before[name]) / wall
               for name, process in processes.items()}
        cpu["benchmark observer (this process)"] = 100.0 * (time.process_time() - own_before) / wall
        waited = robot.observer.status.relay_wait_wall_s - waited_before
        status = robot.observer.status
        lockstep_wait, ticks = (status.lockstep_wait_wall_s - lockstep_before[0], status.lockstep_ticks - lockstep_before[1])
        last_pose = robot.observer.sample_pose()
        cycles = len(robot.entries("alternating_tripod", TripodState.FIRST_PHASE))
        half_step = distance_per_half_step(robot, first_pose, last_pose)
        # The relay rate in a window of its own: counting it here costs the stack CPU.
        counter = {"count": 0}
        robot.observer.node.create_subscription(
            LegState, LEGS_STATE_COM, lambda _: counter.__setitem__("count", counter["count"] + 1), STATE_QOS)
        time.sleep(1.0)
        sim_start, count_start, wall_start = robot.sim_time(), counter["count"], time.monotonic()
        time.sleep(RATE_WINDOW_S)
        states = counter["count"] - count_start
        state_sim, state_wall = robot.sim_time() - sim_start, time.monotonic() - wall_start
    return {"separate_processes": separate_processes, "real_time_factor": sim / wall, "sim_seconds": sim,
            "wall_seconds": wall,
            "relay_rate_hz": relay_rate,
            "legs_state_com_per_sim_second": states / state_sim if state_sim else 0.0,
            "legs_state_com_per_wall_second": states / state_wall, "cpu_percent_of_one_core": cpu,
            "held_back_for_the_relay_fraction": waited / wall, "lockstep": status.lockstep,
            "lockstep_ticks": ticks, "lockstep_wait_fraction": lockstep_wait / wall,
            "lockstep_wait_ms_per_tick": 1000.0 * lockstep_wait / ticks if ticks else math.nan,
            "distance_per_half_step_m": half_step, "tripod_cycles_walked": cycles}


def summary(values: list[float]) -> dict:
    if not values:
        return {"samples": 0}
    return {"samples": len(values), "p50_ms": percentile(values, 0.5), "p90_ms": percentile(values, 0.9),
            "p99_ms": percentile(values, 0.99), "max_ms": max(values), "mean_ms": statistics.fmean(values)}


def match_sends(sends: list[float], applied: dict[int, tuple[float, float]]) -> list[Optional[tuple[float, float]]]:
    """For each send time, the (received, applied) times of its command, or None where no status showed it.

    Every command sent changes the drives, so consecutive sends have consecutive counts of the
    simulation's commands_applied: the first send is the count received first after it (and
    before the second send); the others follow by count, so a status that missed a command leaves
    a gap instead of pairing a send with its successor's times.
    """
    after_first = [count for count, (received, _) in applied.items()
                   if received >= sends[0] and (len(sends) == 1 or received < sends[1])]
    if not after_first:
        return [None] * len(sends)
    base = min(after_first)
    return [applied.get(base + index) for index in range(len(sends))]


def command_latency(log_dir: pathlib.Path, samples: int, rate_hz: float) -> dict:
    """send_commands -> the simulation node and -> the drives, at real time, free running, for every
    command sent.

    The simulation's status runs at 100 Hz here so that it shows each command (sent at rate_hz)."""
    overrides = ["sim_control_interface.status_rate_hz=100.0"]
    # Free running: a command reaches the drives as soon as the stack carries it (in lockstep it
    # would wait for the tick it answers).
    with SimulatedRobot(real_time_factor=1.0, log_dir=log_dir / "latency", record_legs=False,
                        overrides=overrides, free_running=True) as robot:
        bench = ClheroRobot("latency_bench", context=robot.context)
        sends: list[float] = []  # monotonic times of the accepted requests, in order
        round_trips: list[float] = []
        refused: list[float] = []
        done = threading.Event()

        def state_1(pattern: ClheroRobot) -> None:
            for _ in pattern.state_loop(rate_hz=rate_hz):
                if len(sends) >= samples + WARM_UP_COMMANDS:
                    done.set()
                    continue
                # alternating senses: every command changes the drives (a re-send would not count)
                pattern.set_leg_velocity(ALL_LEGS, 0.5 if len(sends) % 2 else -0.5)
                started = time.monotonic()
                if pattern.send_commands():
                    sends.append(started)
                    round_trips.append(1000.0 * (time.monotonic() - started))
                else:  # refused or unanswered within command_answer_timeout_s: counted, not timed
                    refused.append(started)
                    pattern.clear_commands()

        bench.attach_state(1, state_1, initial=True)
        bench.buffer_commands(True)
        bench.start()
        spinner = SpinThread([bench.node], name="latency_bench")
        try:
            robot.patterns.append("latency_bench")
            robot.orders.wait_for_patterns(["latency_bench"], timeout=30.0)
            robot.orders.start("latency_bench")
            deadline = time.monotonic() + 30.0 + 3.0 * samples / rate_hz
            while not done.is_set() and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.3)  # the last command's status
            applied = dict(robot.observer.applied_commands)
            robot.orders.stop("latency_bench")
        finally:
            spinner.stop()
            bench.shutdown()
            bench.node.destroy_node()
    matched = match_sends(sends, applied) if sends else []
    to_node = [None if m is None else 1000.0 * (m[0] - send) for send, m in zip(sends, matched)]
    to_drive = [None if m is None else 1000.0 * (m[1] - send) for send, m in zip(sends, matched)]
    measured = slice(WARM_UP_COMMANDS, None)
    return {"rate_hz": rate_hz, "warm_up_commands": WARM_UP_COMMANDS,
            "first_command": {"to_simulation_node_ms": to_node[0] if to_node else None,
                              "to_drive_ms": to_drive[0] if to_drive else None,
                              "round_trip_ms": round_trips[0] if round_trips else None},
            "warm_up_to_simulation_node": summary([v for v in to_node[:WARM_UP_COMMANDS] if v is not None]),
            "to_simulation_node": summary([v for v in to_node[measured] if v is not None]),
            "to_drive": summary([v for v in to_drive[measured] if v is not None]),
            "request_round_trip": summary(round_trips[measured]),
            "not_shown_by_a_status": sum(1 for m in matched[measured] if m is None),
            "requests_refused_or_unanswered": len(refused)}


def print_throughput(result: dict, control_period: float, reference_half_step: Optional[float],
                     raw: Optional[dict] = None) -> None:
    mode = "lockstep" if result["lockstep"] else "free running"
    layout = "every node in a process of its own" if result["separate_processes"] else "the loop in one process"
    print(f"real-time factor, whole stack walking ({mode}, {layout}), 1 ms physics, drives every "
          f"{1000 * control_period:g} ms, 200 Hz legs_state: "
          f"{result['real_time_factor']:.1f}x (target >= {TARGET_REAL_TIME_FACTOR:g}x); "
          f"{result['tripod_cycles_walked']} cycles")
    if raw is not None:
        ratio = result["real_time_factor"] / raw["real_time_factor"]
        print(f"raw physics, the same model and drive law without ROS: {raw['real_time_factor']:.1f}x; "
              f"stack / raw {ratio:.2f} (target >= {TARGET_RAW_RATIO:g})")
        wall_per_sim = 1.0 / result["real_time_factor"]
        physics_share = (1.0 / raw["real_time_factor"]) / wall_per_sim
        if result["lockstep"] and result["lockstep_ticks"]:
            tick_ms = 1000.0 * result["wall_seconds"] / result["lockstep_ticks"]
            print(f"  a tick ({result['lockstep_ticks']} in the window): {tick_ms:.2f} ms of wall time; physics "
                  f"{100 * physics_share:.0f} %, waiting for the answer {100 * result['lockstep_wait_fraction']:.0f} % "
                  f"({result['lockstep_wait_ms_per_tick']:.2f} ms: legs_state -> command interface -> patterns -> "
                  f"acknowledgement -> legs_command, {HOPS[result['separate_processes']]} and each node's work), "
                  f"the rest the simulation's publishing")
    per_sim_second = result["legs_state_com_per_sim_second"]
    kept_up = per_sim_second >= KEPT_UP_FRACTION * result["relay_rate_hz"]
    print(f"legs_state_com seen by a pattern: {per_sim_second:.0f} per sim second (the relay's "
          f"{result['relay_rate_hz']:g} Hz: {'kept up' if kept_up else 'NOT kept up'}), "
          f"{result['legs_state_com_per_wall_second']:.0f} per wall second; held back for the relay "
          f"{100 * result['held_back_for_the_relay_fraction']:.1f} % of the time")
    half_step = result["distance_per_half_step_m"]
    versus = f" ({100 * half_step / reference_half_step:.1f} % of the 1x walk's {1000 * reference_half_step:.1f} mm)" \
        if reference_half_step else ""
    print(f"distance per half-step at this speed: {1000 * half_step:.1f} mm{versus}")
    for name, percent in result["cpu_percent_of_one_core"].items():
        print(f"  CPU {name:<36} {percent:5.1f} % of one core")


def print_latency(latency: dict) -> None:
    first = latency["first_command"]
    print(f"first command after the pattern started: -> simulation node {first['to_simulation_node_ms']:.2f} ms, "
          f"request round trip {first['round_trip_ms']:.2f} ms; the first {latency['warm_up_commands']} commands: "
          f"max {latency['warm_up_to_simulation_node'].get('max_ms', float('nan')):.2f} ms")
    print(f"requests refused or unanswered: {latency['requests_refused_or_unanswered']}; commands no status showed: "
          f"{latency['not_shown_by_a_status']}")
    for label, key in (("the simulation node", "to_simulation_node"), ("the MuJoCo drive", "to_drive"),
                       ("its answer (round trip)", "request_round_trip")):
        figures = latency[key]
        if not figures["samples"]:
            print(f"command latency send_commands -> {label}: no samples")
            continue
        print(f"command latency send_commands -> {label} ({figures['samples']} samples, {latency['rate_hz']:g} Hz, "
              f"real time): p50 {figures['p50_ms']:.2f} ms, p90 {figures['p90_ms']:.2f} ms, "
              f"p99 {figures['p99_ms']:.2f} ms, max {figures['max_ms']:.2f} ms")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration-s", type=float, default=15.0, help="throughput window [s of wall time]")
    parser.add_argument("--latency-samples", type=int, default=300, help="commands timed after the warm-up")
    parser.add_argument("--latency-rate", type=float, default=20.0, help="commands per second in the latency run")
    parser.add_argument("--control-period", type=float, default=0.005,
                        help="the drives' law period in the throughput run [s] (default 200 Hz)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="PROCESS.PARAM=VALUE",
                        help="bring-up override for the throughput run (repeatable)")
    parser.add_argument("--layouts", default="shared,separate",
                        help="throughput with the loop's nodes in one process (shared, the profile as shipped) "
                             "and/or every node in a process of its own (separate); comma-separated")
    parser.add_argument("--parts", default="startup,throughput,latency",
                        help="which measurements, comma-separated (default: all)")
    parser.add_argument("--output-dir", default="output")
    options = parser.parse_args()
    output_dir = prepare_run(options.output_dir)
    log_dir = pathlib.Path(tempfile.mkdtemp(prefix="clhero_sim_bench_"))
    rclpy.init(args=["sim_benchmark", "--ros-args", "--log-level", "warn"])
    startup = latency = None
    results: dict[str, dict] = {}
    try:
        if "startup" in options.parts:
            startup = time_to_walking(log_dir)
            print(f"bring-up -> patterns registered {startup['patterns_registered_s']:.1f} s, "
                  f"-> walking {startup['walking_s']:.1f} s (target <= 10 s); distance per half-step at 1x "
                  f"{1000 * startup['distance_per_half_step_at_1x_m']:.1f} mm "
                  f"({100 * startup['distance_per_half_step_at_1x_m'] / startup['eq_9_13_half_step_m']:.1f} % of "
                  f"eq. 9.13's {1000 * startup['eq_9_13_half_step_m']:.1f} mm)")
            if not startup["reference_within_tolerance"]:
                print(f"the 1x reference walk is more than {100 * REFERENCE_TOLERANCE:g} % off eq. 9.13: "
                      "no comparison with it holds", file=sys.stderr)
        if "throughput" in options.parts:
            layouts = [name.strip() for name in options.layouts.split(",") if name.strip()]
            for name in layouts:
                if name not in ("shared", "separate"):
                    parser.error(f"--layouts: {name!r} is neither shared nor separate")
                results[name] = throughput(log_dir, options.duration_s, options.control_period, options.overrides,
                                           separate_processes=name == "separate")
            raw = raw_physics(options.control_period)  # once, after the stacks: the machine as they had it
            for result in results.values():
                result["raw_physics"] = raw
                print_throughput(result, options.control_period,
                                 startup["distance_per_half_step_at_1x_m"] if startup else None, raw)
        if "latency" in options.parts:
            latency = command_latency(log_dir, options.latency_samples, options.latency_rate)
            print_latency(latency)
    finally:
        rclpy.shutdown()
    report = {"control_period_s": options.control_period, "overrides": options.overrides, "startup": startup,
              "throughput": results.get("shared"), "throughput_separate_processes": results.get("separate"),
              "command_latency": latency, "cores": os.cpu_count(),
              "python": sys.version.split()[0], "logs": str(log_dir)}
    path = output_dir / "sim_benchmark.json"
    write_json_atomically(path, report)
    print(f"written to {path}")
    return 0 if startup is None or startup["reference_within_tolerance"] else 1


if __name__ == "__main__":
    sys.exit(main())
