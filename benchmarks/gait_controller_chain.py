"""Benchmark of the gait controller chain in separate processes (not a test: it prints figures).

Processes: gait_pattern_interface, command_interface (state relay at --relay-rate-hz), the ideal
actuator interface streaming legs_state at --state-rate-hz, and six patterns in one process.
Measures the latency from a pattern's send_commands to the command's arrival on legs_command
(p50/p99/max), the legs_state_com rate the patterns see, and the CPU of each process, idle (six
patterns registered, none active) and with one pattern commanding at --command-rate-hz.
Targets: p99 <= 2 ms, 500 Hz state relay sustained, the chain under 50 % of one core.

    ./scripts/bench.sh            # or: python benchmarks/gait_controller_chain.py
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import sys
import tempfile
import time

import rclpy

from clhero_bringup.processes import NodeProcess
from clhero_core.atomic_files import write_json_atomically
from clhero_core.ros_domains import run_domain
from clhero_gait_controller.commander import GaitCommander


def percentile(values: list[float], fraction: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(fraction * (len(ordered) - 1))))]


def cpu_percent(processes: list[NodeProcess], seconds: float) -> dict[str, float]:
    before = {p.name: p.cpu_seconds() for p in processes}
    time.sleep(seconds)
    return {p.name: 100.0 * (p.cpu_seconds() - before[p.name]) / seconds for p in processes}


def prepare_run(output_dir: str) -> pathlib.Path:
    """Localhost-only DDS on a domain of the run's own; the output folder, created."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    run_domain()
    path = pathlib.Path(output_dir)
    path.mkdir(parents=True, exist_ok=True)
    return path


def start_simulation_benchmark(description: str, name: str, real_time_factor: float, output_dir: str,
                               measures_recordings: bool = False) -> tuple[argparse.Namespace, pathlib.Path]:
    """A benchmark on the simulated stack: its options (--real-time-factor, --output-dir, and
    --no-recording; --from where it measures recordings), prepare_run, and rclpy initialised
    (warnings only) unless it measures a recording; (options, output folder). options.record_to:
    where the run's recording goes (None: not recorded)."""
    parser = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--real-time-factor", type=float, default=real_time_factor)
    parser.add_argument("--output-dir", default=output_dir)
    parser.add_argument("--no-recording", action="store_true",
                        help=f"do not record the run (default: {name}.mcap in the output folder)")
    if measures_recordings:
        parser.add_argument("--from", dest="recording", type=pathlib.Path, metavar="RUN.mcap",
                            help="measure a recorded run again instead of running one")
    options = parser.parse_args()
    options.recording = getattr(options, "recording", None)
    output = prepare_run(options.output_dir)
    options.record_to = None if options.no_recording or options.recording else fresh_recording(output, name)
    if options.recording is None:
        rclpy.init(args=[name, "--ros-args", "--log-level", "warn"])
    return options, output


def fresh_recording(output: pathlib.Path, name: str) -> pathlib.Path:
    """<output>/<name>.mcap for this run's recording (a recorder never overwrites: the last run's goes)."""
    path = (output / f"{name}.mcap").resolve()
    path.unlink(missing_ok=True)
    return path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--duration-s", type=float, default=10.0)
    parser.add_argument("--relay-rate-hz", type=float, default=500.0)
    parser.add_argument("--state-rate-hz", type=float, default=1000.0)
    parser.add_argument("--command-rate-hz", type=float, default=100.0)
    parser.add_argument("--output-dir", default="output")
    options = parser.parse_args()
    output_dir = prepare_run(options.output_dir)
    work = pathlib.Path(tempfile.mkdtemp(prefix="clhero_bench_"))
    results_path = work / "patterns.json"

    processes = [
        NodeProcess.executable("clhero_gait_controller", "gait_pattern_interface", log_path=work / "gpi.log"),
        NodeProcess.executable("clhero_gait_controller", "command_interface",
                    ["-p", f"state_relay_rate_hz:={options.relay_rate_hz}"], log_path=work / "ci.log"),
        NodeProcess.executable("clhero_sim_control", "ideal_actuator_interface",
                    ["-p", f"state_rate_hz:={options.state_rate_hz}"], log_path=work / "actuator.log"),
        NodeProcess("six_patterns", [sys.executable, str(pathlib.Path(__file__).with_name(
            "bench_patterns.py")), "--output", str(results_path), "--command-rate-hz",
            str(options.command_rate_hz)], log_path=work / "patterns.log"),
    ]
    rclpy.init()
    commander = GaitCommander("bench_commander")
    try:
        names = [f"bench_{i}" for i in range(1, 7)]
        if not commander.wait_for_patterns(names, timeout=60.0):
            print("the six patterns did not register within 60 s", file=sys.stderr)
            return 1
        time.sleep(1.0)
        idle_cpu = cpu_percent(processes, 5.0)
        answer = commander.start("bench_1")
        if not answer.ok:
            print(f"start refused: {answer.message}", file=sys.stderr)
            return 1
        time.sleep(1.0)  # warm-up
        window_start = time.monotonic()
        active_cpu = cpu_percent(processes, options.duration_s)
        window_end = time.monotonic()
        commander.stop("bench_1")
    finally:
        commander.close()
        for process in reversed(processes):
            process.stop()
        rclpy.shutdown()

    data = json.loads(results_path.read_text())
    latencies_ms = [1000.0 * value for value in data["latencies_s"]]
    arrivals = [t for t in data["state_arrivals_s"] if window_start <= t <= window_end]
    state_rate = len(arrivals) / (window_end - window_start)
    chain = ("gait_pattern_interface", "command_interface", "six_patterns")
    report = {
        "commands_sent": data["commands_sent"],
        "latency_samples": len(latencies_ms),
        "latency_ms": {"p50": statistics.median(latencies_ms), "p99": percentile(latencies_ms, 0.99),
                       "max": max(latencies_ms)},
        "legs_state_com_rate_hz": state_rate,
        "cpu_percent_idle": idle_cpu,
        "cpu_percent_active": active_cpu,
        "chain_cpu_percent_active": sum(active_cpu[name] for name in chain),
        "settings": vars(options),
    }
    print(f"send_commands -> legs_command latency over {len(latencies_ms)} commands: "
          f"p50 {report['latency_ms']['p50']:.2f} ms, p99 {report['latency_ms']['p99']:.2f} ms, "
          f"max {report['latency_ms']['max']:.2f} ms   (target p99 <= 2 ms)")
    print(f"legs_state_com rate seen by the patterns: {state_rate:.1f} Hz "
          f"(relay limit {options.relay_rate_hz:g} Hz, actuator at {options.state_rate_hz:g} Hz; target 500 Hz)")
    print("CPU per process [% of one core]    idle    active")
    for name in idle_cpu:
        print(f"  {name:<30} {idle_cpu[name]:6.1f}  {active_cpu[name]:6.1f}")
    print(f"chain (manager + command interface + six patterns), active: "
          f"{report['chain_cpu_percent_active']:.1f} % of one core   (target < 50 %)")
    report_path = output_dir / "gait_controller_benchmark.json"
    write_json_atomically(report_path, report)
    print(f"report written to {report_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
