"""Benchmark of the whole simulated stack (not a test: it prints figures).

The `sim` bring-up profile (MuJoCo at 1 ms physics, legs_state at 200 Hz, the gait pattern
interface, the command interface, five patterns in one process) in separate processes:

1. time from starting the bring-up to the robot walking (real time; alternating_tripod started
   as soon as the patterns have registered; "walking" = the gait's first phase, state 3);
2. with the tripod gait running as fast as the machine allows (real_time_factor 0): the
   simulation's real-time factor, the legs_state_com rate a pattern sees (sim and wall), and the
   CPU of every process;
3. at real time, with a benchmark pattern (this process) commanding the lying robot's legs:
   the latency from send_commands to the command reaching the simulation node and to it acting
   in the MuJoCo drives (the simulation reports both, on CLOCK_MONOTONIC, for each command
   that changes a drive).

Targets: at least 10x real time with the whole stack; walking within 10 s of the bring-up.
Writes output/sim_benchmark.json.  ./scripts/bench.sh sim
"""

from __future__ import annotations

import argparse
import os
import pathlib
import statistics
import sys
import tempfile
import threading
import time

import rclpy

from clhero_gait_controller import ros_common as rc
from clhero_gait_controller.atomic_files import write_json_atomically
from clhero_gait_controller.clhero_robot import ClheroRobot
from clhero_gait_controller.robot_geometry import ALL_LEGS
from clhero_msgs.msg import LegState
from clhero_sim_control.sim_session import SimulatedRobot

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from gait_controller_chain import percentile, prepare_run  # noqa: E402


#: Length of the legs_state_com counting window [s of wall time].
RATE_WINDOW_S = 4.0
#: Commands sent before this long after the pattern started are not measured [s].
WARM_UP_S = 3.0


def time_to_walking(log_dir: pathlib.Path) -> dict:
    started = time.monotonic()
    with SimulatedRobot(real_time_factor=1.0, log_dir=log_dir / "walk") as robot:
        registered = time.monotonic() - started
        robot.orders.start("alternating_tripod")
        robot.wait_for_state_entries("alternating_tripod", 3, 1, timeout=60.0)
        walking = time.monotonic() - started
    return {"patterns_registered_s": registered, "walking_s": walking}


def throughput(log_dir: pathlib.Path, seconds: float, control_period: float, extra: list[str]) -> dict:
    overrides = [f"sim_control_interface.control_period={control_period}", *extra]
    with SimulatedRobot(real_time_factor=0.0, log_dir=log_dir / "max", record_legs=False, record_poses=False,
                        overrides=overrides) as robot:
        robot.orders.start("alternating_tripod")
        robot.wait_for_state_entries("alternating_tripod", 3, 1, timeout=60.0)
        processes = robot.bringup.processes
        cpu_before = {name: process.cpu_seconds() for name, process in processes.items()}
        own_before = time.process_time()
        sim_before, wall_before = robot.sim_time(), time.monotonic()
        time.sleep(seconds)
        wall = time.monotonic() - wall_before
        sim = robot.sim_time() - sim_before
        cpu = {name: 100.0 * (process.cpu_seconds() - cpu_before[name]) / wall for name, process in processes.items()}
        cpu["benchmark observer (this process)"] = 100.0 * (time.process_time() - own_before) / wall
        cycles = len(robot.entries("alternating_tripod", 3))
        # The relay rate in a window of its own: counting it here costs the stack CPU.
        counter = {"count": 0}
        robot.observer.node.create_subscription(
            LegState, rc.LEGS_STATE_COM, lambda _: counter.__setitem__("count", counter["count"] + 1), rc.STATE_QOS)
        time.sleep(1.0)
        sim_start, count_start, wall_start = robot.sim_time(), counter["count"], time.monotonic()
        time.sleep(RATE_WINDOW_S)
        states = counter["count"] - count_start
        state_sim, state_wall = robot.sim_time() - sim_start, time.monotonic() - wall_start
    return {"real_time_factor": sim / wall, "sim_seconds": sim, "wall_seconds": wall,
            "legs_state_com_per_sim_second": states / state_sim if state_sim else 0.0,
            "legs_state_com_per_wall_second": states / state_wall, "cpu_percent_of_one_core": cpu,
            "tripod_cycles_walked": cycles}


def command_latency(log_dir: pathlib.Path, samples: int) -> dict:
    with SimulatedRobot(real_time_factor=1.0, log_dir=log_dir / "latency", record_legs=False) as robot:
        bench = ClheroRobot("latency_bench", context=robot.context)
        sent: list[float] = []
        unanswered: list[float] = []
        done = threading.Event()

        def state_1(pattern: ClheroRobot) -> None:
            for _ in pattern.state_loop(rate_hz=5.0):  # a new command every 0.2 s
                if len(sent) == samples:
                    done.set()
                    continue
                pattern.set_leg_velocity(ALL_LEGS, 0.5 if (len(sent) + len(unanswered)) % 2 else -0.5)
                started = time.monotonic()
                if pattern.send_commands():
                    sent.append(started)
                else:  # refused or unanswered within command_timeout_s: counted, not timed
                    unanswered.append(started)
                    pattern.clear_commands()

        bench.attach_state(1, state_1, initial=True)
        bench.buffer_commands(True)
        bench.start()
        spinner = rc.SpinThread([bench.node], name="latency_bench")
        try:
            robot.patterns.append("latency_bench")
            robot.orders.wait_for_patterns(["latency_bench"], timeout=30.0)
            robot.orders.start("latency_bench")
            time.sleep(WARM_UP_S)  # past the start-up
            sent.clear()
            unanswered.clear()
            deadline = time.monotonic() + 30.0 + samples * 0.3
            while not done.is_set() and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.3)  # the last command's status
            applied = dict(robot.observer.applied_commands)  # applied -> received (CLOCK_MONOTONIC)
            robot.orders.stop("latency_bench")
        finally:
            spinner.stop()
            bench.shutdown()
            bench.node.destroy_node()
    to_node, to_drive = [], []
    for send in sent:
        first = min((time for time in applied if time >= send), default=None)
        if first is not None and applied[first] >= send:
            to_node.append(1000.0 * (applied[first] - send))
            to_drive.append(1000.0 * (first - send))

    def summary(values: list[float]) -> dict:
        return {"samples": len(values), "p50_ms": percentile(values, 0.5), "p90_ms": percentile(values, 0.9),
                "p99_ms": percentile(values, 0.99), "max_ms": max(values), "mean_ms": statistics.fmean(values)}

    return {"to_simulation_node": summary(to_node), "to_drive": summary(to_drive),
            "requests_unanswered": len(unanswered)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration-s", type=float, default=15.0, help="throughput window [s of wall time]")
    parser.add_argument("--latency-samples", type=int, default=30)
    parser.add_argument("--control-period", type=float, default=0.005,
                        help="the drives' law period in the throughput run [s] (default 200 Hz)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="PROCESS.PARAM=VALUE",
                        help="bring-up override for the throughput run (repeatable)")
    parser.add_argument("--output-dir", default="output")
    options = parser.parse_args()
    output_dir = prepare_run(options.output_dir)
    log_dir = pathlib.Path(tempfile.mkdtemp(prefix="clhero_sim_bench_"))
    rclpy.init(args=["sim_benchmark", "--ros-args", "--log-level", "warn"])
    try:
        startup = time_to_walking(log_dir)
        print(f"bring-up -> patterns registered {startup['patterns_registered_s']:.1f} s, "
              f"-> walking {startup['walking_s']:.1f} s (target <= 10 s)")
        result = throughput(log_dir, options.duration_s, options.control_period, options.overrides)
        print(f"real-time factor, whole stack walking, 1 ms physics, drives every "
              f"{1000 * options.control_period:g} ms, 200 Hz legs_state: "
              f"{result['real_time_factor']:.1f}x (target >= 10x); {result['tripod_cycles_walked']} cycles")
        print(f"legs_state_com seen by a pattern: {result['legs_state_com_per_sim_second']:.0f} per sim second, "
              f"{result['legs_state_com_per_wall_second']:.0f} per wall second")
        for name, percent in result["cpu_percent_of_one_core"].items():
            print(f"  CPU {name:<36} {percent:5.1f} % of one core")
        latency = command_latency(log_dir, options.latency_samples)
        print(f"requests the command interface did not answer within 1 s: {latency['requests_unanswered']}")
        for label, key in (("the simulation node", "to_simulation_node"), ("the MuJoCo drive", "to_drive")):
            figures = latency[key]
            print(f"command latency send_commands -> {label} ({figures['samples']} samples, real time): "
                  f"p50 {figures['p50_ms']:.2f} ms, p90 {figures['p90_ms']:.2f} ms, max {figures['max_ms']:.2f} ms")
    finally:
        rclpy.shutdown()
    report = {"control_period_s": options.control_period, "overrides": options.overrides, "startup": startup,
              "throughput": result, "command_latency": latency, "cores": os.cpu_count(),
              "python": sys.version.split()[0], "logs": str(log_dir)}
    path = output_dir / "sim_benchmark.json"
    write_json_atomically(path, report)
    print(f"written to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
