"""Benchmark of the EPOS2 path: the SYNC + PDO cycle through the CAN hub (socketcand protocol on
127.0.0.1) to six emulated drives (motor model), at 100, 200 and 500 Hz.

Prints, per rate: achieved cycle rate, share of complete cycles (all 12 TPDOs back before the
next SYNC), frames per cycle, bus load against 1 Mbit/s (worst-case stuffing), and the CPU of this
process (master, hub and emulator together: an upper bound for hw_control_interface alone).
"""

from __future__ import annotations

import os
import resource
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

from clhero_hw_control.can_hub import CanHub  # noqa: E402
from clhero_hw_control.epos2_emulator import Epos2Emulator, MotorModel  # noqa: E402
from clhero_hw_control.epos2_master import BusSettings, Epos2Master, MasterSettings, open_network  # noqa: E402

SECONDS_PER_RATE = 5.0


def cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def measure(rate: float) -> str:
    hub = CanHub(port=0).start()
    bus = BusSettings("socketcand", "can0", host="127.0.0.1", port=hub.port)
    network = open_network(bus)
    model = MotorModel(initial_angles=[0.0] * 6)
    emulator = Epos2Emulator(network, model)
    emulator.start_ticker(0.001, model.advance)
    master = Epos2Master(bus, MasterSettings(cycle_rate_hz=rate))
    try:
        master.start()
        time.sleep(0.5)
        master.take_statistics()
        cpu, wall = cpu_seconds(), time.monotonic()
        time.sleep(SECONDS_PER_RATE)
        statistics = master.take_statistics()
        cpu, wall = cpu_seconds() - cpu, time.monotonic() - wall
    finally:
        master.stop()
        emulator.stop()
        network.disconnect()
        hub.stop()
    cycles = max(1, statistics.cycles)
    frames = (statistics.frames_sent + statistics.frames_received) / cycles
    load = statistics.bits / wall / 1e6
    return (f"{rate:5.0f} Hz: achieved {statistics.cycles / wall:6.1f} Hz, complete cycles "
            f"{100.0 * statistics.complete / cycles:5.1f} %, {frames:4.1f} frames/cycle, bus load "
            f"{100.0 * load:4.1f} % of 1 Mbit/s, CPU (master + hub + emulator) {100.0 * cpu / wall:4.1f} % of a core")


def main() -> None:
    print(f"EPOS2 cycle through the CAN hub to six emulated drives, {SECONDS_PER_RATE:g} s per rate")
    for rate in (100.0, 200.0, 500.0):
        print(measure(rate), flush=True)


if __name__ == "__main__":
    main()
