"""hw_check: what a lab engineer runs before the robot's first bring-up (plain python-can + canopen, no ROS graph).

    ros2 run clhero_hw_control hw_check [--interface socketcan --channel can0] [--nodes 1-6]
    ros2 run clhero_hw_control hw_check --interface socketcand --host 127.0.0.1 --port 29536 --channel can0

SDO reads only: it never writes an object, never starts a node, never enables a drive. One row
per drive: node and leg, product and firmware, serial number, NMT state (from its heartbeat, if
it sends one), CiA 402 state, error register and last errors, encoder lines (0x2210:1), velocity
units (0x608B/0x608C), current limits (0x6410:1/2) and whether the offsets file holds a homing
for that drive. Exit status 0 when every drive matches the robot's configuration (drive_check),
1 naming each mismatch ("node 3: encoder pulses 500, the robot has 1000"), 2 when the bus
cannot be opened. `hw_control_interface` runs the same checks before it enables anything.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path
from typing import Optional, Sequence

import canopen
from canopen.objectdictionary import ObjectDictionary

from . import epos_objects as obj
from .can_bus import CAN_INTERFACES, DEFAULT_SOCKETCAND_PORT, BusSettings, CanBusUnavailable, open_network
from .drive_check import (ROBOT_SETTINGS, DriveReport, check_report, describe_heartbeat, format_version,
    read_drive_report)
from .drive_commands import DriveWiring
from .drive_profiles import DRIVE_TYPES
from .offset_store import OffsetFileError, SavedOffsets, default_offsets_path, load_offsets

#: How long hw_check listens for heartbeats before it reads (a drive sends one every 0x1017 ms) [s].
DEFAULT_LISTEN_S = 0.5


def parse_nodes(text: str) -> list[int]:
    """'1-6', '1,3,5', '2-4,6' -> node ids (1..127)."""
    nodes: list[int] = []
    try:
        for part in text.split(","):
            first, _, last = part.strip().partition("-")
            nodes.extend(range(int(first), int(last or first) + 1))
    except ValueError:
        raise argparse.ArgumentTypeError(f"node ids are numbers and ranges like 1-6 or 1,3,5; got {text!r}") from None
    if not nodes or any(not 1 <= node <= 127 for node in nodes):
        raise argparse.ArgumentTypeError(f"node ids are 1..127; got {text!r}")
    return sorted(set(nodes))


def offset_status(report: DriveReport, leg: Optional[int], saved: Optional[SavedOffsets], problem: str) -> str:
    if problem:
        return problem
    if leg is None:
        return "drives no leg"
    if saved is None:
        return "no offsets file: home the legs"
    offset, why = saved.offset_for(leg, report.serial_number)
    return f"leg {leg} homed ({offset:.4f} rad)" if offset is not None else f"leg {leg}: {why}"


def render(report: DriveReport, leg: Optional[int], nmt_state: Optional[int], offsets: str) -> list[str]:
    """One drive's lines of the table."""
    head = f"node {report.node_id}" + (f" (leg {leg})" if leg else "")
    if report.problem and not report.vendor_id:
        return [f"{head}: {report.problem}"]
    product = report.profile.product_name if report.profile else f"unknown product 0x{report.product_code:08X}"
    lines = [f"{head}: {product} '{report.device_name}', firmware {format_version(report.software_version)}, "
             f"serial 0x{report.serial_number:08X}"]
    heard = "unknown (no heartbeat heard)" if nmt_state is None else obj.NMT_STATE_NAMES.get(nmt_state, str(nmt_state))
    state = report.state.value if report.state else "?"
    status = "?" if report.statusword is None else f"0x{report.statusword:04X}"
    lines.append(f"    NMT {heard}, heartbeat {describe_heartbeat(report.heartbeat_period_ms)}; {state} "
                 f"(statusword {status})")
    register = report.error_register
    errors = ", ".join(f"0x{code:04X} {obj.describe_emcy(code)}" for code in report.errors) or "none"
    classes = ", ".join(obj.describe_error_register(register)) if register else "none"
    lines.append(f"    error register {'?' if register is None else f'0x{register:02X}'} ({classes}); "
                 f"last errors: {errors}")
    settings = ", ".join(f"{setting.name} {setting.describe(report.settings[setting.name])}"
                         for setting in ROBOT_SETTINGS if setting.name in report.settings)
    if settings:
        lines.append(f"    {settings}")
    lines.append(f"    offsets: {offsets}")
    return lines


class HeartbeatListener:
    """The NMT state each node last announced on its heartbeat COB-ID (heartbeat or boot-up)."""

    def __init__(self, network: canopen.Network, nodes: Sequence[int]) -> None:
        self.states: dict[int, int] = {}
        self._lock = threading.Lock()
        for node in nodes:
            network.subscribe(obj.HEARTBEAT_COB_BASE + node, self._on_heartbeat)

    def _on_heartbeat(self, can_id: int, data: bytes, timestamp: float) -> None:
        if data:
            with self._lock:
                self.states[can_id - obj.HEARTBEAT_COB_BASE] = data[0] & 0x7F

    def state(self, node: int) -> Optional[int]:
        with self._lock:
            return self.states.get(node)


def check_drives(network: canopen.Network, nodes: Sequence[int], wiring: DriveWiring, drive_type: str,
                 saved: Optional[SavedOffsets], offsets_problem: str, listen_s: float = DEFAULT_LISTEN_S,
                 sdo_timeout_s: float = 0.3) -> tuple[list[str], list[str]]:
    """(the table's lines, the mismatches) of every node; reads only."""
    listener = HeartbeatListener(network, nodes)
    time.sleep(listen_s)
    lines, problems = [], []
    for node_id in nodes:
        node = canopen.RemoteNode(node_id, ObjectDictionary())
        node.sdo.RESPONSE_TIMEOUT = sdo_timeout_s
        network.add_node(node)
        report = read_drive_report(node_id, lambda index, subindex: node.sdo.upload(index, subindex), drive_type)
        leg = wiring.leg_of(node_id) if node_id in wiring.leg_nodes else None
        lines += render(report, leg, listener.state(node_id), offset_status(report, leg, saved, offsets_problem))
        problems += check_report(report)
    return lines, problems


def main(args: Optional[list[str]] = None) -> None:
    parser = argparse.ArgumentParser(prog="hw_check", description=__doc__.split("\n")[0],
                                     epilog="Exit status: 0 every drive matches, 1 mismatches (listed), "
                                            "2 the bus cannot be opened.")
    defaults, wiring = BusSettings(), DriveWiring()
    parser.add_argument("--interface", default=defaults.interface, choices=CAN_INTERFACES)
    parser.add_argument("--channel", default=defaults.channel)
    parser.add_argument("--bitrate", type=int, default=defaults.bitrate,
                        help="bit/s (socketcan: set on the link with ip link instead)")
    parser.add_argument("--host", default="127.0.0.1", help="socketcand server")
    parser.add_argument("--port", type=int, default=DEFAULT_SOCKETCAND_PORT, help="socketcand port")
    parser.add_argument("--nodes", type=parse_nodes, default=sorted(wiring.leg_nodes), help="node ids (default 1-6)")
    parser.add_argument("--drive-type", default="mcd_epos_60w", choices=DRIVE_TYPES,
                        help="the robot's drives (auto: any type this software knows)")
    parser.add_argument("--offsets-file", type=Path, default=default_offsets_path())
    parser.add_argument("--listen-s", type=float, default=DEFAULT_LISTEN_S,
                        help="how long to listen for heartbeats first [s]")
    options = parser.parse_args(args)
    bus = BusSettings(options.interface, options.channel, options.bitrate, options.host, options.port)
    try:
        saved, offsets_problem = load_offsets(options.offsets_file, wiring), ""
    except OffsetFileError as error:
        saved, offsets_problem = None, str(error)
    try:
        network = open_network(bus)
    except (CanBusUnavailable, ValueError) as error:
        print(f"hw_check: {error}", file=sys.stderr)
        sys.exit(2)
    try:
        lines, problems = check_drives(network, options.nodes, wiring, options.drive_type, saved, offsets_problem,
                                       options.listen_s)
    finally:
        network.disconnect()
    count = len(options.nodes)
    print(f"hw_check on {bus.describe()}: {count} node{'s' if count > 1 else ''}, SDO reads only")
    print("\n".join(lines))
    if problems:
        print(f"\n{len(problems)} mismatch{'es' if len(problems) > 1 else ''} with the robot's configuration:")
        print("\n".join(f"  {problem}" for problem in problems))
        sys.exit(1)
    print("\nevery drive matches the robot's configuration; next: bring the robot up, then home the legs")


if __name__ == "__main__":
    main()
