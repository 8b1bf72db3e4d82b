"""Benchmark of the EPOS path (not a test: it prints figures). Four parts:

1. cycle: the SYNC + PDO cycle of a master in this process through an emulated CAN controller
   (emulated_can: a transmit queue of 10 frames as a SocketCAN netdev has by default, and of
   1000 as `txqueuelen 1000` gives; CAN-id arbitration, 1 Mbit/s frame timing) and the CAN hub
   (socketcand protocol on 127.0.0.1, a process of its own) to six emulated MCD EPOS drives
   (motor model, a process of their own), at 100, 200 and 500 Hz, with
   every leg's profile changing 5 times a second (the heaviest cycles: 26 frames): achieved cycle
   rate, share of complete cycles (all 12 TPDOs back before the next SYNC), frames per cycle,
   bus load against 1 Mbit/s (worst-case stuffing), full-queue retries, frames deferred to the
   next cycle, SYNCs not sent, the CPU of the master's process and of the emulator's.
4. pack: the hot path's cost per cycle of hand-packed PDO frames (struct) against canopen's PDO
   maps (6 set-point frames encoded, 12 TPDOs decoded).
2. command: the real path in separate processes (gait pattern interface, command interface, a
   pattern commanding at 20 Hz, hw_control_interface at 200 Hz, the hub, the emulator): latency
   from the pattern's send_commands to the RxPDO3 frame on the bus that carries the new velocity
   (a listener on the hub), and the CPU of each process.
3. hil: the hil profile walking (4 tripod cycles): the simulation's measured real-time factor
   (it runs on wall time, target 1) and the CPU of each process.

    ./scripts/bench.sh hw [--parts cycle,command,hil,pack]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import resource
import socket
import struct
import sys
import tempfile
import threading
import time

from clhero_core.ros_domains import run_domain

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
run_domain()
sys.path.insert(0, str(pathlib.Path(__file__).parent))

import can  # noqa: E402
import canopen  # noqa: E402
import rclpy  # noqa: E402
from gait_controller_chain import cpu_percent, percentile  # noqa: E402

from clhero_bringup.profiles import share_file
from clhero_gait_controller.commander import GaitCommander
from clhero_bringup.processes import NodeProcess
from clhero_core.leg_commands import LegCommandSet
from clhero_hw_control import epos_objects as obj
from clhero_hw_control.can_bus import BusSettings, open_network, quiet_socketcand_client
from clhero_hw_control.drive_profiles import MCD_EPOS_60W
from clhero_hw_control.emulated_can import EmulatedController
from clhero_hw_control.epos_master import EposMaster, MasterSettings
from clhero_hw_control.epos_units import RPM_PER_RAD_PER_S

SECONDS_PER_RATE = 5.0
COMMAND_RATE_HZ = 20.0
KEYS, KEY_STEP = 300, 0.01  # the pattern's velocities: 1 + key * 0.01 rad/s (3 rpm apart at the motor)


def cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def profile_changes(master: EposMaster, running: threading.Event, period_s: float = 0.2) -> None:
    """Every leg gets a new velocity and a new profile every `period_s` (26 frames in those cycles)."""
    step = 0
    while running.is_set():
        step += 1
        command = LegCommandSet()
        for index in range(6):
            command.set_leg(index, position_command=False, pos=0.0, vel=1.0 + 0.1 * (step % 5),
                            acel=50.0 + 10.0 * (step % 7), decel=50.0 + 10.0 * (step % 7), new_acel_profile=True)
        master.command(command)
        time.sleep(period_s)


def peers(port: int, work: pathlib.Path) -> list[NodeProcess]:
    """The CAN hub and six emulated MCD EPOS drives (motor model), each a process of its own."""
    on_hub = ["-p", f"port:={port}"]
    return [NodeProcess.executable("clhero_hw_control", "can_hub", on_hub, log_path=work / "hub.log"),
            NodeProcess.executable("clhero_hw_control", "epos_emulator",
                                   ["--params-file", str(share_file("clhero_hw_control/config/epos_emulator.yaml")),
                                    *on_hub], log_path=work / "emulator.log")]


def measure(rate: float, queue_length: int, port: int, emulator: NodeProcess) -> str:
    """The master in this process, behind an emulated controller, to the drives behind the hub."""
    bus = BusSettings("socketcand", "can0", host="127.0.0.1", port=port)
    controller = EmulatedController(can.Bus(**bus.bus_kwargs()), tx_queue_length=queue_length)
    network = open_network(bus, controller)
    # each run starts where the last one's stop left the drives: faulted by their heartbeat watch
    master = EposMaster(network, bus, MasterSettings(cycle_rate_hz=rate, reset_faults_at_start=True))
    running = threading.Event()
    changer = threading.Thread(target=profile_changes, args=(master, running), daemon=True)
    try:
        master.start()
        running.set()
        changer.start()
        time.sleep(0.5)
        master.take_statistics()
        cpu, emulator_cpu, wall = cpu_seconds(), emulator.cpu_seconds(), time.monotonic()
        time.sleep(SECONDS_PER_RATE)
        statistics = master.take_statistics()
        cpu, emulator_cpu = cpu_seconds() - cpu, emulator.cpu_seconds() - emulator_cpu
        wall = time.monotonic() - wall
    finally:
        running.clear()
        master.stop()
        network.disconnect()
    cycle, sending = statistics.cycle, statistics.sending
    cycles = max(1, cycle.cycles)
    frames = (sending.frames_sent + cycle.frames_received) / cycles
    load = statistics.bits / wall / 1e6
    return (f"{rate:5.0f} Hz, queue {queue_length:4d}: achieved {cycle.cycles / wall:6.1f} Hz, complete cycles "
            f"{100.0 * cycle.complete / cycles:5.1f} %, {frames:4.1f} frames/cycle, bus load "
            f"{100.0 * load:5.1f} %, full-queue retries {sending.full_queue_retries}, deferred "
            f"{sending.frames_deferred}, SYNCs not sent {cycle.syncs_skipped}, "
            f"lost {controller.frames_lost_at_bus_off}; "
            f"CPU master + controller {100.0 * cpu / wall:4.1f} %, emulator {100.0 * emulator_cpu / wall:4.1f} % "
            "of a core")


def measure_cycles() -> None:
    work = pathlib.Path(tempfile.mkdtemp(prefix="clhero_hw_cycle_"))
    port = free_port()
    processes = peers(port, work)
    try:
        time.sleep(3.0)  # the drives boot
        for rate in (100.0, 200.0, 500.0):
            for queue_length in (10, 1000):
                print("  " + measure(rate, queue_length, port, processes[1]), flush=True)
    finally:
        for process in reversed(processes):
            process.stop()


def measure_packing(cycles: int = 20000) -> None:
    """Hand-packed frames (struct) against canopen's PDO maps, for one cycle's 6 set-points and 12 TPDOs."""
    dictionary = MCD_EPOS_60W.dictionary
    command, state, motion = (layout.codec(dictionary) for layout in (obj.COMMAND_PDO, obj.STATE_PDO, obj.MOTION_PDO))
    state_frame, motion_frame = state.pack((0x0637, 123456, 250)), motion.pack((1500, 3, -12))
    started = time.perf_counter()
    for step in range(cycles):
        for node in range(6):
            command.pack((3, step + node, 0x000F))
        for node in range(6):
            state.unpack(state_frame)
            motion.unpack(motion_frame)
    hand = (time.perf_counter() - started) / cycles
    network = canopen.Network()  # not connected: the maps are only packed and unpacked
    node = canopen.RemoteNode(6, dictionary.canopen_dictionary(6))
    network.add_node(node)
    maps = {}
    for layout in (obj.COMMAND_PDO, obj.STATE_PDO, obj.MOTION_PDO):
        pdo = (node.rpdo if layout.direction == "rx" else node.tpdo)[layout.number]
        pdo.clear()
        for index, subindex in layout.entries:
            pdo.add_variable(index, subindex)
        maps[layout] = pdo
    rx, tx1, tx2 = maps[obj.COMMAND_PDO], maps[obj.STATE_PDO], maps[obj.MOTION_PDO]
    started = time.perf_counter()
    for step in range(cycles):
        for _ in range(6):
            rx[0x6060].raw, rx[0x60FF].raw, rx[0x6040].raw = 3, step, 0x000F
            bytes(rx.data)
        for _ in range(6):
            tx1.on_message(0x186, state_frame, 0.0)
            (tx1[0x6041].raw, tx1[0x6064].raw, tx1[0x2027].raw)
            tx2.on_message(0x286, motion_frame, 0.0)
            (tx2[0x606C].raw, tx2[0x6061].raw, tx2[0x20F4].raw)
    maps_cost = (time.perf_counter() - started) / cycles
    print(f"  per cycle: hand-packed {1e6 * hand:6.1f} us, canopen PDO maps {1e6 * maps_cost:6.1f} us "
          f"({maps_cost / hand:.1f}x; at 200 Hz {100 * 200 * hand:.2f} % against {100 * 200 * maps_cost:.2f} % "
          "of a core)")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def measure_command_path(seconds: float) -> None:
    work = pathlib.Path(tempfile.mkdtemp(prefix="clhero_hw_bench_"))
    port = free_port()
    on_hub = ["-p", f"port:={port}"]
    processes = [
        *peers(port, work),
        NodeProcess.executable("clhero_hw_control", "hw_control_interface",
                               ["--params-file", str(share_file("clhero_hw_control/config/hw_control.yaml")),
                                "-p", "interface:=socketcand", *on_hub, "-p", f"offsets_file:={work / 'offsets.json'}"],
                               log_path=work / "hw.log"),
        NodeProcess.executable("clhero_gait_controller", "gait_pattern_interface", log_path=work / "gpi.log"),
        NodeProcess.executable("clhero_gait_controller", "command_interface", log_path=work / "ci.log"),
        NodeProcess("pattern", [sys.executable, str(pathlib.Path(__file__).with_name("bench_patterns.py")),
                                "--output", str(work / "pattern.json"), "--patterns", "1", "--command-rate-hz",
                                str(COMMAND_RATE_HZ), "--keys", str(KEYS), "--key-step", str(KEY_STEP)],
                    log_path=work / "pattern.log"),
    ]
    changes: list[tuple[float, int]] = []  # (CLOCK_MONOTONIC, rpm) of leg 1's target velocity on the bus
    running = True

    def listen() -> None:
        quiet_socketcand_client()
        bus = can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel="can0", tcp_tune=True)
        cob, last = obj.COMMAND_PDO.cob_id(6), None  # leg 1's drive, node 6 (not mirrored)
        try:
            while running:
                message = bus.recv(0.1)
                if message is not None and message.arbitration_id == cob:
                    rpm = struct.unpack_from("<biH", bytes(message.data))[1]  # mode, target velocity, controlword
                    if rpm != last:
                        changes.append((time.monotonic(), rpm))
                        last = rpm
        finally:
            bus.shutdown()

    rclpy.init()
    commander = GaitCommander("hw_bench_commander")
    listener = threading.Thread(target=listen, daemon=True)
    try:
        if not commander.wait_for_patterns(["bench_1"], timeout=60.0):
            print(f"  the pattern did not register within 60 s (logs in {work})")
            return
        listener.start()
        time.sleep(2.0)
        idle = cpu_percent(processes, 3.0)
        if not commander.start("bench_1").ok:
            print("  the pattern's start was refused")
            return
        time.sleep(1.0)
        active = cpu_percent(processes, seconds)
        commander.stop("bench_1")
    finally:
        running = False
        commander.close()
        for process in reversed(processes):
            process.stop()
        rclpy.shutdown()
        listener.join(timeout=2.0)
    send_log = json.loads((work / "pattern.json").read_text())["send_log"]
    latencies = []
    position = 0
    for key, sent in send_log:
        while position < len(changes) and changes[position][0] < sent:
            position += 1
        for seen, rpm in changes[position:position + 5]:
            if round((rpm / RPM_PER_RAD_PER_S - 1.0) / KEY_STEP) == key:
                latencies.append(seen - sent)
                break
    latencies_ms = sorted(1000.0 * value for value in latencies)
    if latencies_ms:
        print(f"  send_commands -> RxPDO3 on the bus over {len(latencies_ms)} of {len(send_log)} commands: "
              f"p50 {percentile(latencies_ms, 0.5):.1f} ms, p99 {percentile(latencies_ms, 0.99):.1f} ms, "
              f"max {latencies_ms[-1]:.1f} ms")
    else:
        print(f"  no command seen on the bus (logs in {work})")
    print("  CPU per process [% of one core]    idle    active (200 Hz cycle, 20 Hz commands)")
    for name in idle:
        print(f"    {name:<28} {idle[name]:6.1f}  {active[name]:6.1f}")


def measure_hil(cycles: int = 4) -> None:
    from clhero_harness.sim_session import SimulatedRobot

    work = pathlib.Path(tempfile.mkdtemp(prefix="clhero_hil_bench_"))
    port = free_port()
    overrides = [f"can_hub.port={port}", f"sim_control_interface.port={port}", f"hw_control_interface.port={port}",
                 f"hw_control_interface.offsets_file={work / 'offsets.json'}"]
    factors: list[float] = []
    with SimulatedRobot(real_time_factor=1.0, profile="hil", overrides=overrides, log_dir=work) as robot:
        robot.stand_up()
        sampling = True

        def sample() -> None:
            seen = None
            while sampling:
                status = robot.observer.status
                if status is not None and status is not seen:
                    factors.append(status.real_time_factor)
                    seen = status
                time.sleep(0.02)

        sampler = threading.Thread(target=sample, daemon=True)
        processes = list(robot.bringup.processes.values())
        before = {process.name: process.cpu_seconds() for process in processes}
        started = time.monotonic()
        sampler.start()
        walk = robot.walk(cycles)
        sampling = False
        sampler.join()
        elapsed = time.monotonic() - started
        cpu = {process.name: 100.0 * (process.cpu_seconds() - before[process.name]) / elapsed
               for process in processes}
    factors = factors[2:]  # the first windows straddle the stand-up
    print(f"  {cycles} tripod cycles, {walk.distance_m:.3f} m in {walk.duration_s:.2f} s of sim time; the "
          f"simulation's real-time factor over {len(factors)} status windows (0.1 s): mean "
          f"{sum(factors) / len(factors):.3f}, min {min(factors):.3f} (target >= 0.98)")
    print("  CPU per process while walking [% of one core]")
    for name, value in cpu.items():
        print(f"    {name:<28} {value:6.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--parts", default="cycle,command,hil,pack", help="comma-separated: cycle, command, hil, pack")
    parser.add_argument("--duration-s", type=float, default=10.0, help="measuring window of the command part")
    options = parser.parse_args()
    parts = options.parts.split(",")
    if "cycle" in parts:
        print(f"1. The cycle through an emulated controller and the CAN hub to six emulated MCD EPOS drives, "
              f"{SECONDS_PER_RATE:g} s per rate, every profile changing 5 times a second")
        measure_cycles()
    if "command" in parts:
        print("2. The command path in separate processes", flush=True)
        measure_command_path(options.duration_s)
    if "hil" in parts:
        print("3. The hil profile walking", flush=True)
        measure_hil()
    if "pack" in parts:
        print("4. The hot path: PDO frames packed by hand or by canopen's PDO maps", flush=True)
        measure_packing()


if __name__ == "__main__":
    main()
