"""The recorder's cost and completeness: CPU of its process and bytes per second while the robot
walks, at the sim profile's rates and at the hil profile's (the hardware interface's rates: the
robot's PC), and every message of a 200 Hz legs_state publisher counted in the file.

    ./scripts/bench.sh rec [--output-dir output] [--walk-s 20]

1. sim: the sim profile (MuJoCo at 1x, ground truth, IMU, joint states at 50 Hz, legs_state at
   200 Hz of sim time) with the recorder on its default topics, standing up and walking with the
   alternating tripod for --walk-s; CPU of the recorder's process (user + system) per second of
   wall time, file bytes per second, messages per second; the recorded legs_state stamps are
   5 ms apart throughout (none lost between the first and the last).
2. hil: the same walk on the hil profile (hw_control_interface over CAN to emulated drives),
   recording every default topic, and then only those the hardware profile has (without the
   simulation's clock, ground truth, IMU and joint states): the robot's PC.
3. 200 Hz: a publisher of LegState at 200 Hz for --count messages, reliable like the stack's;
   the file holds exactly as many, in order.

Writes recording.json. The target: under 10 % of one core at the hardware profile's rates.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import tempfile
import time

import rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from clhero_bringup.processes import NodeProcess
from clhero_bringup.recorder import DEFAULT_TOPICS
from clhero_core.atomic_files import write_json_atomically
from clhero_core.recording.reader import read_recording
from clhero_core.ros.messages import stamp_seconds
from clhero_core.ros.recorded import decoded_on
from clhero_msgs.msg import LegState

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from gait_controller_chain import prepare_run  # noqa: E402
from hw_bus import free_port  # noqa: E402

#: The target of the recorder on the robot's PC [% of one core].
CPU_TARGET_PERCENT = 10.0
LEGS_STATE_PERIOD_S = 0.005
#: What the hardware profile publishes of the recorder's default set: the hil profile without the
#: simulation's own topics (its clock, ground truth, IMU and joint states), i.e. the robot's PC.
SIMULATION_ONLY_TOPICS = ("/clock", "ground_truth/odom", "imu", "joint_states")
ROBOT_PC_TOPICS = tuple(topic for topic in DEFAULT_TOPICS if topic not in SIMULATION_ONLY_TOPICS)


def walk_recorded(profile: str, work: pathlib.Path, walk_s: float, topics: tuple[str, ...] = (),
                  label: str = "") -> dict:
    """Stand up, walk for walk_s of wall time with the recorder running (on `topics`, default its
    own set); its cost and the file."""
    from clhero_harness.sim_session import SimulatedRobot

    path = work / f"{label or profile}.mcap"
    overrides = []
    if profile == "hil":
        port = free_port()
        overrides = [f"can_hub.port={port}", f"sim_control_interface.port={port}", f"hw_control_interface.port={port}",
                     f"hw_control_interface.offsets_file={work / 'offsets.json'}"]
    with SimulatedRobot(real_time_factor=1.0, profile=profile, overrides=overrides, log_dir=work / f"logs_{profile}",
                        recording=path, recorded_topics=topics) as robot:
        recorder = robot.bringup.processes["recorder"]
        robot.stand_up()
        robot.start_pattern("alternating_tripod")
        cpu_before, size_before, started = recorder.cpu_seconds(), path.stat().st_size, time.monotonic()
        time.sleep(walk_s)
        elapsed = time.monotonic() - started
        cpu = 100.0 * (recorder.cpu_seconds() - cpu_before) / elapsed
        size = path.stat().st_size - size_before
        robot.orders.stop("alternating_tripod")
    recording = read_recording(path)
    stamps = [stamp_seconds(message.header.stamp) for _, message in decoded_on(recording, "/legs_state")]
    steps = [after - before for before, after in zip(stamps, stamps[1:])]
    return {"profile": profile, "recorder_cpu_percent_of_one_core": cpu, "bytes_per_s": size / elapsed,
            "messages_per_s": len(recording.messages) / max(1e-9, recording.duration_s),
            "topics": {name: round(info.rate_hz, 1) for name, info in sorted(recording.topics.items())},
            "legs_state_messages": len(stamps), "legs_state_largest_step_s": max(steps) if steps else None,
            "file_bytes": path.stat().st_size, "duration_s": recording.duration_s, "complete": recording.complete}


def count_at_200_hz(work: pathlib.Path, count: int) -> dict:
    """A LegState publisher at 200 Hz against the recorder: published, recorded, in order."""
    path = work / "burst.mcap"
    recorder = NodeProcess.executable("clhero_bringup", "record", ["-p", f"output:={path}", "-p", "topics:=[/burst]"],
                                      log_path=work / "burst_recorder.log")
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("burst_publisher", context=context)
    publisher = node.create_publisher(LegState, "/burst", QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE,
                                                                     history=HistoryPolicy.KEEP_LAST))
    try:
        deadline = time.monotonic() + 30.0
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        message = LegState(pos=[0.0] * 6, vel=[0.0] * 6, torq=[0.0] * 6, current=[0.0] * 6, homed=[True] * 6)
        started = time.monotonic()
        cpu_before = recorder.cpu_seconds()
        for index in range(count):
            message.header.stamp.sec, message.header.stamp.nanosec = index // 200, (index % 200) * 5_000_000
            publisher.publish(message)
            time.sleep(max(0.0, started + (index + 1) * LEGS_STATE_PERIOD_S - time.monotonic()))
        elapsed = time.monotonic() - started
        cpu = 100.0 * (recorder.cpu_seconds() - cpu_before) / elapsed
        time.sleep(1.0)
    finally:
        recorder.stop(timeout=15.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
    recorded = [round(stamp_seconds(message.header.stamp) / LEGS_STATE_PERIOD_S)
                for _, message in decoded_on(read_recording(path), "/burst")]
    return {"published": count, "recorded": len(recorded), "in_order_and_whole": recorded == list(range(count)),
            "rate_hz": count / elapsed, "recorder_cpu_percent_of_one_core": cpu}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--output-dir", default="output")
    parser.add_argument("--walk-s", type=float, default=20.0, help="wall time walked per profile [s]")
    parser.add_argument("--count", type=int, default=6000, help="LegState messages at 200 Hz")
    options = parser.parse_args()
    output = prepare_run(options.output_dir)
    work = pathlib.Path(tempfile.mkdtemp(prefix="clhero_recording_bench_"))
    results = {}
    for profile, label, topics, what in (
            ("sim", "sim", (), "every default topic"), ("hil", "hil", (), "every default topic"),
            ("hil", "robot_pc", ROBOT_PC_TOPICS, "the default topics the hardware profile has (no simulation's)")):
        print(f"{label}: the {profile} profile walking {options.walk_s:g} s, recording {what} ...", flush=True)
        row = results[label] = walk_recorded(profile, work, options.walk_s, topics, label)
        print(f"  recorder {row['recorder_cpu_percent_of_one_core']:.1f} % of one core, "
              f"{row['bytes_per_s'] / 1000:.1f} kB/s, {row['messages_per_s']:.0f} messages/s; legs_state "
              f"{row['legs_state_messages']} messages, largest step {1000 * (row['legs_state_largest_step_s'] or 0):.1f} ms"
              f"; topics [Hz]: {', '.join(f'{name} {rate:g}' for name, rate in row['topics'].items())}", flush=True)
    print(f"200 Hz legs_state publisher, {options.count} messages ...", flush=True)
    burst = results["burst_200_hz"] = count_at_200_hz(work, options.count)
    print(f"  published {burst['published']}, recorded {burst['recorded']} "
          f"({'all, in order' if burst['in_order_and_whole'] else 'NOT all in order'}) at {burst['rate_hz']:.1f} Hz; "
          f"recorder {burst['recorder_cpu_percent_of_one_core']:.1f} % of one core")
    robot_cpu = results["robot_pc"]["recorder_cpu_percent_of_one_core"]
    print(f"\nrecorder at the hardware profile's rates (hil, the robot PC's topics): {robot_cpu:.1f} % of one core "
          f"(target < {CPU_TARGET_PERCENT:g} %): {'met' if robot_cpu < CPU_TARGET_PERCENT else 'NOT met'}")
    write_json_atomically(output / "recording.json", results)
    print(f"written to {output / 'recording.json'} (recordings in {work})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
