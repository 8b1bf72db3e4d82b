"""The CANopen master of the six EPOS2 drives: start-up, the SYNC + PDO cycle, faults (no ROS).

Built on the `canopen` library (SDO client, NMT, the network's frame dispatch) over any
python-can bus; the CiA 402 layer is cia402, the units epos2_units, the set-points
drive_commands. docs/design-notes.md §8 has the frame plan; in short, every cycle:

1. the state the drives sent after the previous SYNC (TxPDO1: statusword, position, averaged
   current; TxPDO2: velocity, mode display, following error) becomes one leg state sample;
2. the watchdogs run: a drive whose heartbeat is silent for `drive_heartbeat_timeout_s` is
   reported and the robot halted; a fault (EMCY or statusword) is reported and halts the robot
   until the faults are reset;
3. per drive: RxPDO3/4 when the profile changed, RxPDO2 (controlword + target) for a new
   profile-position set-point, RxPDO1 (controlword, mode, target velocity) always;
4. SYNC, and every `pc_heartbeat_period_s` the PC's heartbeat, which the drives consume: when
   the cycle (the PC, the bus) stops, they fault and quick-stop by themselves.

Start-up (`start`): every drive answers its identity (0x1018) by SDO or the start fails naming
the legs that did not; PDOs, heartbeats and profiles are written once in pre-operational; then
NMT operational and the cycle, which clears faults and enables every drive through CiA 402; the
start waits for all six to be enabled.

SDO is used only at start-up and by `read_errors` (one caller at a time: canopen's SDO client is
not thread-safe); the cycle uses PDOs only.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import can
import canopen

from clhero_gait_controller.leg_commands import LegCommandSet
from clhero_gait_controller.robot_geometry import LEG_IDS, NUMBER_OF_LEGS

from . import cia402
from . import epos2_objects as obj
from .cia402 import DriveState, Goal, SetPointHandshake
from .drive_commands import DriveWiring, LegFrame, LegReading, ProfileDefaults, SetPoint, leg_reading, plan_set_point
from .epos2_units import PositionUnwrapper, rad_per_s2_to_rpm_per_s, rad_to_counts

SYNC_COB_ID = 0x80
HEARTBEAT_COB_BASE = 0x700
EMCY_COB_BASE = 0x80
NMT_STATE_NAMES = {0: "boot-up", 4: "stopped", 5: "operational", 127: "pre-operational"}


def frame_bits(size: int) -> int:
    """Bits of one CAN 2.0A frame with `size` data bytes: worst-case stuffing, 3-bit interframe space."""
    return 8 * size + 47 + (34 + 8 * size - 1) // 4


def open_network(bus: "BusSettings") -> canopen.Network:
    """A canopen network on the bus. python-can's socketcand client warns of every TCP read that
    ends mid-frame (normal on a stream): its logger is turned down to errors."""
    logging.getLogger("can.interfaces.socketcand.socketcand").setLevel(logging.ERROR)
    network = canopen.Network()
    network.connect(**bus.bus_kwargs())
    return network


class DriveNotFound(RuntimeError):
    """Some drives did not answer at start-up (the message names them)."""


class DriveStartError(RuntimeError):
    """The drives answered but could not be configured or enabled (the message says which, why)."""


#: python-can interfaces that reach a CAN adapter, or stay in this machine (virtual; socketcand, on
#: the loopback hub by default). Any other is refused before a bus is opened: some of python-can's
#: interfaces carry frames as IP datagrams to the whole network.
CAN_INTERFACES = ("socketcan", "socketcand", "virtual", "pcan", "kvaser", "slcan", "ixxat", "vector", "neovi",
                  "nican", "nixnet", "iscan", "systec", "usb2can", "canalystii", "cantact", "gs_usb",
                  "seeedstudio", "serial", "robotell", "etas")


@dataclass(frozen=True)
class BusSettings:
    """Which CAN bus: a python-can interface of CAN_INTERFACES (socketcan, pcan, kvaser, slcan,
    socketcand, virtual, ...)."""

    interface: str = "socketcan"
    channel: str = "can0"
    bitrate: int = 1_000_000
    host: str = ""  # socketcand
    port: int = 0  # socketcand

    def bus_kwargs(self) -> dict:
        if self.interface not in CAN_INTERFACES:  # refused first: nothing is opened
            raise ValueError(f"CAN interface {self.interface!r} is not one of {', '.join(CAN_INTERFACES)} "
                             "(for separate processes on this machine: socketcand on 127.0.0.1)")
        kwargs: dict = {"interface": self.interface, "channel": self.channel}
        if self.interface == "socketcand":
            kwargs.update(host=self.host or "127.0.0.1", port=self.port or 29536, tcp_tune=True)
        elif self.interface == "virtual":
            kwargs.update(receive_own_messages=False)
        elif self.interface != "socketcan":  # socketcan's bitrate is the link's (ip link set ... bitrate)
            kwargs.update(bitrate=self.bitrate)
        return kwargs

    def describe(self) -> str:
        where = f"{self.host or '127.0.0.1'}:{self.port or 29536} " if self.interface == "socketcand" else ""
        return f"{self.interface} {where}{self.channel}"


@dataclass(frozen=True)
class MasterSettings:
    cycle_rate_hz: float = 200.0
    pc_node_id: int = 100  # node id of the PC's heartbeat
    pc_heartbeat_period_s: float = 0.05
    drive_heartbeat_period_s: float = 0.1
    #: A drive whose heartbeat is silent this long is lost (2.5 of its periods: found within 3).
    drive_heartbeat_timeout_s: float = 0.25
    #: The drives fault (and quick-stop) when the PC's heartbeat is silent this long.
    pc_heartbeat_timeout_s: float = 0.25
    sdo_timeout_s: float = 0.3
    discovery_timeout_s: float = 10.0  # how long start-up waits for every drive to answer
    enable_timeout_s: float = 2.0
    max_following_error: float = 0.35  # [rad] at the leg; the drive faults beyond it
    quick_stop_deceleration: float = 200.0  # [rad/s^2]
    max_profile_velocity_rpm: int = 12000
    profile: ProfileDefaults = field(default_factory=ProfileDefaults)


@dataclass
class DriveIdentity:
    vendor_id: int = 0
    product_code: int = 0
    revision: int = 0
    serial_number: int = 0
    name: str = ""

    def describe(self) -> str:
        return (f"{self.name or 'drive'} vendor 0x{self.vendor_id:08X} product 0x{self.product_code:08X} "
                f"revision 0x{self.revision:08X} serial 0x{self.serial_number:08X}")


@dataclass
class DriveErrors:
    leg: int
    node_id: int
    error_register: int
    register_texts: list[str]
    history: list[int]
    history_texts: list[str]
    problem: str = ""  # why the drive could not be read ('' when it answered)


class DriveLink:
    """The master's view of one drive, fed by its TPDOs, heartbeat and EMCY."""

    def __init__(self, leg: int, node_id: int, frame: LegFrame) -> None:
        self.leg, self.node_id, self.frame = leg, node_id, frame
        self.unwrapper = PositionUnwrapper()
        self.identity = DriveIdentity()
        self.statusword = 0
        self.counts = 0
        self.velocity_rpm = 0
        self.current_ma = 0
        self.mode_display = 0
        self.following_error = 0
        self.state_sync = -1  # the SYNC after which TxPDO1 / TxPDO2 last came
        self.motion_sync = -1
        self.heartbeat_seen: Optional[float] = None
        self.nmt_state = -1
        self.emergencies: deque = deque(maxlen=20)
        self.lost = False
        # What the master sends.
        self.goal = Goal.ENABLED
        self.reset_fault = True
        self.last_controlword = 0
        self.handshake = SetPointHandshake()
        self.set_point = SetPoint(cia402.PROFILE_VELOCITY_MODE)
        self.sent_profile: Optional[tuple[int, int, int]] = None
        self.profile = (1, 0, 0)  # (profile velocity rpm, acceleration rpm/s, deceleration rpm/s)
        self.was_enabled = False

    @property
    def state(self) -> DriveState:
        return cia402.decode_state(self.statusword)

    def take_state(self, values: tuple, sync: int) -> None:
        """TxPDO1 (statusword, position, averaged current) after SYNC number `sync`."""
        self.statusword, raw, self.current_ma = values
        self.counts = self.unwrapper.update(raw)
        self.state_sync = sync

    def take_motion(self, values: tuple, sync: int) -> None:
        """TxPDO2 (velocity, mode display, following error) after SYNC number `sync`."""
        self.velocity_rpm, self.mode_display, self.following_error = values
        self.motion_sync = sync

    def describe(self) -> str:
        return f"leg {self.leg} (node {self.node_id})"

    def reading(self) -> LegReading:
        return leg_reading(self.frame, self.counts, self.velocity_rpm, self.current_ma)


@dataclass
class CycleStatistics:
    """What the cycle achieved since the last `take` (for /diagnostics and the benchmark)."""

    cycles: int = 0
    complete: int = 0
    frames_sent: int = 0
    frames_received: int = 0
    bits: int = 0
    started: float = field(default_factory=time.monotonic)
    late_cycles: int = 0


class _FrameCounter(can.Listener):
    def __init__(self, statistics: Callable[[], CycleStatistics]) -> None:
        self._statistics = statistics

    def on_message_received(self, message: can.Message) -> None:
        statistics = self._statistics()
        statistics.frames_received += 1
        statistics.bits += frame_bits(message.dlc)


class Epos2Master:
    """Six EPOS2 drives behind leg commands and leg states (module docstring)."""

    def __init__(self, bus: BusSettings, settings: MasterSettings = MasterSettings(),
                 wiring: DriveWiring = DriveWiring(), offsets: Sequence[float] = (0.0,) * NUMBER_OF_LEGS,
                 on_state: Optional[Callable[[float, list[LegReading]], None]] = None,
                 on_event: Optional[Callable[[str, str], None]] = None) -> None:
        self.bus_settings, self.settings, self.wiring = bus, settings, wiring
        self.on_state = on_state or (lambda stamp, readings: None)
        #: (severity 'info' | 'warning' | 'error', text): what an operator must hear about.
        self.on_event = on_event or (lambda severity, text: None)
        self.links = [DriveLink(leg, wiring.node_of(leg), LegFrame(wiring.sense(wiring.node_of(leg)),
                                                                   offsets[leg - 1])) for leg in LEG_IDS]
        self._by_node = {link.node_id: link for link in self.links}
        self.network: Optional[canopen.Network] = None
        self._nodes: dict[int, canopen.RemoteNode] = {}
        self._lock = threading.Lock()  # commands and goals (ROS thread) vs the cycle
        self._sdo_lock = threading.Lock()
        self._pending_command: Optional[LegCommandSet] = None
        self._identities: list[Optional[tuple]] = [None] * NUMBER_OF_LEGS
        self._sync = 0
        self._sync_time = 0.0
        self._running = False
        self._thread: Optional[threading.Thread] = None
        self.statistics = CycleStatistics()
        self.quick_stop_active = False
        #: Why the robot is halted and deaf to commands until the faults are reset ('' = it is not).
        self.halt_reason = ""
        self._last_pc_heartbeat = -math.inf
        self.cycle_period = 1.0 / settings.cycle_rate_hz

    # ================================================================= start / stop
    def connect(self) -> None:
        self.network = open_network(self.bus_settings)
        self.network.notifier.add_listener(_FrameCounter(lambda: self.statistics))

    def start(self) -> None:
        """Find, configure and enable the drives, then run the cycle (raises DriveNotFound /
        DriveStartError; the bus is closed again on failure)."""
        if self.network is None:
            self.connect()
        try:
            self._find_drives()
            self._configure()
            self._subscribe()
            self.network.nmt.state = "OPERATIONAL"
            self._running = True
            self._thread = threading.Thread(target=self._run, name="epos2-cycle", daemon=True)
            self._thread.start()
            self._wait_enabled()
        except Exception:
            self.stop()
            raise

    def _find_drives(self) -> None:
        """Read every drive's identity; retry the silent ones until `discovery_timeout_s` (drives
        that are still booting), then fail naming those that never answered."""
        for link in self.links:
            node = canopen.RemoteNode(link.node_id, obj.build_object_dictionary(link.node_id))
            node.sdo.RESPONSE_TIMEOUT = self.settings.sdo_timeout_s
            self.network.add_node(node)
            self._nodes[link.node_id] = node
        deadline = time.monotonic() + self.settings.discovery_timeout_s
        silent = {link.leg: "" for link in self.links}
        while True:
            for link in [link for link in self.links if link.leg in silent]:
                try:
                    identity = DriveIdentity(*(self._upload(link.node_id, obj.IDENTITY, sub) for sub in (1, 2, 3, 4)))
                    identity.name = self._nodes[link.node_id].sdo.upload(obj.DEVICE_NAME, 0).decode(
                        "ascii", "replace").strip("\0 ")
                except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as error:
                    silent[link.leg] = str(error)
                    continue
                link.identity = identity
                del silent[link.leg]
                self.on_event("info", f"{self.wiring.describe(link.leg)}: {identity.describe()}")
            if not silent or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        if silent:
            raise DriveNotFound(f"{len(silent)} of {NUMBER_OF_LEGS} drives did not answer on "
                                f"{self.bus_settings.describe()} within {self.settings.discovery_timeout_s:g} s: "
                                + "; ".join(f"{self.wiring.describe(leg)}: {why}" for leg, why in silent.items())
                                + " (check power, wiring, node ids, bitrate and the 120 ohm terminations)")

    def _upload(self, node_id: int, index: int, subindex: int = 0) -> int:
        return obj.decode(index, subindex, self._nodes[node_id].sdo.upload(index, subindex))

    def _download(self, node_id: int, index: int, subindex: int, value: int | bytes) -> None:
        data = value if isinstance(value, bytes) else obj.encode(index, subindex, value)
        self._nodes[node_id].sdo.download(index, subindex, data)

    def _configure(self) -> None:
        settings = self.settings
        self.network.nmt.state = "PRE-OPERATIONAL"
        used = {(layout.direction, layout.number) for layout in obj.CYCLIC_PDOS}
        for link in self.links:
            node_id = link.node_id
            try:
                for layout in obj.CYCLIC_PDOS:
                    for index, subindex, data in layout.configuration(node_id):
                        self._download(node_id, index, subindex, data)
                for direction in ("rx", "tx"):
                    for number in range(1, 5):
                        if (direction, number) not in used:
                            for index, subindex, data in obj.disabled_pdo(direction, number):
                                self._download(node_id, index, subindex, data)
                self._download(node_id, obj.PRODUCER_HEARTBEAT_TIME, 0,
                               int(round(settings.drive_heartbeat_period_s * 1e3)))
                self._download(node_id, obj.CONSUMER_HEARTBEAT_TIME, 1,
                               (settings.pc_node_id << 16) | int(round(settings.pc_heartbeat_timeout_s * 1e3)))
                self._download(node_id, obj.MAX_FOLLOWING_ERROR, 0, rad_to_counts(settings.max_following_error))
                self._download(node_id, obj.QUICK_STOP_DECELERATION, 0,
                               rad_per_s2_to_rpm_per_s(settings.quick_stop_deceleration))
                self._download(node_id, obj.MAX_PROFILE_VELOCITY, 0, settings.max_profile_velocity_rpm)
                self._download(node_id, obj.MOTION_PROFILE_TYPE, 0, 0)
                self._set_quick_stop_option(link)
                self._download(node_id, obj.MODES_OF_OPERATION, 0, cia402.PROFILE_VELOCITY_MODE)
                self._download(node_id, obj.TARGET_VELOCITY, 0, 0)
                link.statusword = self._upload(node_id, obj.STATUSWORD)
                link.unwrapper.update(self._upload(node_id, obj.POSITION_ACTUAL))
                link.counts = link.unwrapper.counts
            except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as error:
                raise DriveStartError(f"configuring {self.wiring.describe(link.leg)} failed: {error}") from error
            acceleration = rad_per_s2_to_rpm_per_s(settings.profile.acceleration)
            link.profile = (1, acceleration, acceleration)

    def _set_quick_stop_option(self, link: DriveLink) -> None:
        """Quick stop option 6: stop on the quick-stop ramp and hold there (option 2, the default,
        switches the power stage off once stopped and a standing robot would fall). A drive that
        refuses it keeps its own option, which is reported."""
        try:
            self._download(link.node_id, obj.QUICK_STOP_OPTION_CODE, 0, 6)
        except canopen.SdoAbortedError as error:
            self.on_event("warning", f"{link.describe()}: quick stop option 6 refused ({error}); after an "
                                     f"emergency stop its motor is unpowered")

    def _subscribe(self) -> None:
        for link in self.links:
            link.heartbeat_seen = time.monotonic()  # watched from now: one that never comes is silence too
            self.network.subscribe(obj.STATE_PDO.cob_id(link.node_id),
                                   self._pdo_handler(obj.STATE_PDO, link.take_state))
            self.network.subscribe(obj.MOTION_PDO.cob_id(link.node_id),
                                   self._pdo_handler(obj.MOTION_PDO, link.take_motion))
            self.network.subscribe(EMCY_COB_BASE + link.node_id, self._emcy_handler(link))
            self.network.subscribe(HEARTBEAT_COB_BASE + link.node_id, self._heartbeat_handler(link))

    def _wait_enabled(self) -> None:
        deadline = time.monotonic() + self.settings.enable_timeout_s
        while time.monotonic() < deadline:
            if all(link.was_enabled for link in self.links):
                for link in self.links:
                    link.reset_fault = False
                self.on_event("info", f"{NUMBER_OF_LEGS} drives enabled on {self.bus_settings.describe()} "
                                      f"at {self.settings.cycle_rate_hz:g} Hz")
                return
            time.sleep(0.01)
        stuck = [f"{link.describe()}: {link.state.value} (statusword 0x{link.statusword:04X}"
                 + (f", last EMCY 0x{link.emergencies[-1].code:04X} {link.emergencies[-1].text}"
                    if link.emergencies else "") + ")"
                 for link in self.links if link.state is not DriveState.OPERATION_ENABLED]
        raise DriveStartError(f"drives not enabled within {self.settings.enable_timeout_s:g} s: " + "; ".join(stuck))

    def stop(self) -> None:
        """Stop the cycle (the drives' heartbeat consumers then quick-stop them: disable first)."""
        if self._running and self._thread is not None:
            with self._lock:
                for link in self.links:
                    link.goal = Goal.DISABLED
            time.sleep(3 * self.cycle_period)
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self.network is not None:
            try:
                self.network.nmt.state = "PRE-OPERATIONAL"
            except (can.CanError, OSError):  # the bus is gone already: the drives' heartbeat watch acts
                pass
            self.network.disconnect()
            self.network = None

    # ================================================================= inputs (ROS thread)
    def command(self, command: LegCommandSet) -> bool:
        """A six-leg command; False (ignored) while halted by a fault or the quick stop."""
        with self._lock:
            if self.halt_reason or self.quick_stop_active:
                return False
            self._pending_command = command
        return True

    def halt(self) -> None:
        """Every leg to velocity 0 with the default profile (the command watchdog's halt)."""
        with self._lock:
            self._pending_command = LegCommandSet.halt(default_profile=True)
            self._identities = [None] * NUMBER_OF_LEGS

    def set_quick_stop(self, active: bool) -> None:
        """Quick stop every drive (the command interface's emergency stop); released: re-enable, hold."""
        with self._lock:
            self.quick_stop_active = active
            for link in self.links:
                link.goal = Goal.QUICK_STOP if active else Goal.ENABLED
            self._pending_command = None

    def reset_faults(self) -> None:
        """Clear every drive's fault (controlword bit 7 edge) and re-enable; the robot holds."""
        with self._lock:
            for link in self.links:
                link.reset_fault = True
                link.emergencies.clear()
            self.halt_reason = ""
            self._identities = [None] * NUMBER_OF_LEGS

    def declare_angle(self, leg: int, angle: float) -> list[float]:
        """Homing: the leg is at `angle` now; returns the six offsets [rad] to keep."""
        link = self.links[leg - 1]
        link.frame.offset = link.frame.offset_for(link.counts, angle)
        return [each.frame.offset for each in self.links]

    def read_errors(self) -> list[DriveErrors]:
        """Each drive's error register (0x1001) and history (0x1003), by SDO, decoded."""
        results = []
        with self._sdo_lock:
            for link in self.links:
                try:
                    register = self._upload(link.node_id, obj.ERROR_REGISTER)
                    count = self._upload(link.node_id, obj.ERROR_HISTORY, 0)
                    history = [self._upload(link.node_id, obj.ERROR_HISTORY, sub) & 0xFFFF
                               for sub in range(1, min(count, 5) + 1)]
                    results.append(DriveErrors(link.leg, link.node_id, register, obj.describe_error_register(register),
                                               history, [obj.describe_emcy(code) for code in history]))
                except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as error:
                    results.append(DriveErrors(link.leg, link.node_id, 0, [], [], [], f"no answer: {error}"))
        return results

    # ================================================================= frames in (notifier thread)
    def _pdo_handler(self, layout: obj.PdoLayout, take: Callable[[tuple, int], None]) -> Callable:
        """A TxPDO subscription: unpack the frame, hand its values and the current SYNC to `take`."""
        def on_pdo(can_id: int, data: bytes, timestamp: float) -> None:
            if len(data) >= layout.size:
                take(layout.unpack(data), self._sync)

        return on_pdo

    def _emcy_handler(self, link: DriveLink) -> Callable:
        def on_emcy(can_id: int, data: bytes, timestamp: float) -> None:
            message = obj.EmergencyMessage.from_frame(data)
            if message is None:
                return
            if message.code == 0:
                self.on_event("info", f"{link.describe()}: error reset")
                return
            link.emergencies.append(message)
            classes = ", ".join(obj.describe_error_register(message.register))
            self.on_event("error", f"{link.describe()}: EMCY 0x{message.code:04X} {message.text} (error register "
                                   f"0x{message.register:02X}: {classes})")
            self._halt_for(f"{link.describe()} reported 0x{message.code:04X} {message.text}")

        return on_emcy

    def _heartbeat_handler(self, link: DriveLink) -> Callable:
        def on_heartbeat(can_id: int, data: bytes, timestamp: float) -> None:
            link.heartbeat_seen = time.monotonic()
            link.nmt_state = data[0] & 0x7F if data else -1
            if link.lost:
                link.lost = False
                self.on_event("warning", f"{link.describe()}: heartbeat back "
                                         f"({NMT_STATE_NAMES.get(link.nmt_state, link.nmt_state)})")

        return on_heartbeat

    def _halt_for(self, reason: str) -> None:
        with self._lock:
            if not self.halt_reason:
                self.halt_reason = reason
                self.on_event("error", f"robot halted: {reason}; reset the faults to go on")
            self._pending_command = LegCommandSet.halt(default_profile=True)
            self._identities = [None] * NUMBER_OF_LEGS

    # ================================================================= the cycle
    def _run(self) -> None:
        next_time = time.monotonic()
        bus_failing = False
        while self._running:
            try:
                self._cycle(next_time)
                if bus_failing:
                    bus_failing = False
                    self.on_event("warning", "CAN bus back: the cycle runs again")
            except (can.CanError, OSError) as error:  # a bus error: say it once, keep cycling (the drives watch us)
                if not bus_failing:
                    bus_failing = True
                    self.on_event("error", f"CAN error in the cycle: {error} (said once until the bus is back)")
            next_time += self.cycle_period
            delay = next_time - time.monotonic()
            if delay > 0.0:
                time.sleep(delay)
            else:
                self.statistics.late_cycles += 1
                if delay < -0.1:
                    next_time = time.monotonic()

    def _cycle(self, now: float) -> None:
        statistics = self.statistics
        if self._sync > 0:
            statistics.cycles += 1
            if all(link.state_sync == self._sync and link.motion_sync == self._sync for link in self.links):
                statistics.complete += 1
            self.on_state(self._sync_time, [link.reading() for link in self.links])
        self._watch(now)
        with self._lock:
            for link in self.links:
                self._note_enabling(link)
            command, self._pending_command = self._pending_command, None
            if command is not None:
                self._plan(command)
            frames = [frame for link in self.links for frame in self._frames_of(link)]
        send = self.network.send_message
        for cob_id, data in frames:
            send(cob_id, data)
        self._sync += 1
        self._sync_time = time.monotonic()
        send(SYNC_COB_ID, b"")
        sent_bits = sum(frame_bits(len(data)) for _, data in frames) + frame_bits(0)
        if now - self._last_pc_heartbeat >= self.settings.pc_heartbeat_period_s:
            self._last_pc_heartbeat = now
            send(HEARTBEAT_COB_BASE + self.settings.pc_node_id, b"\x05")
            sent_bits += frame_bits(1)
            statistics.frames_sent += 1
        statistics.frames_sent += len(frames) + 1
        statistics.bits += sent_bits

    def _watch(self, now: float) -> None:
        timeout = self.settings.drive_heartbeat_timeout_s
        for link in self.links:
            if link.heartbeat_seen is not None and not link.lost and now - link.heartbeat_seen > timeout:
                link.lost = True
                self.on_event("error", f"{link.describe()}: no heartbeat for {now - link.heartbeat_seen:.2f} s "
                                       f"(expected every {self.settings.drive_heartbeat_period_s:g} s)")
                self._halt_for(f"{link.describe()} fell silent")
            if link.state in (DriveState.FAULT, DriveState.FAULT_REACTION_ACTIVE) and not link.reset_fault \
                    and not self.halt_reason:
                self._halt_for(f"{link.describe()} is in {link.state.value}")

    def _plan(self, command: LegCommandSet) -> None:
        """Set-points for the legs whose command changed (a re-send changes nothing)."""
        for index, link in enumerate(self.links):
            identity = command.leg_identity(index)
            if identity == self._identities[index]:
                continue
            self._identities[index] = identity
            link.set_point = plan_set_point(link.frame, link.counts, command.position_command[index],
                                            command.pos[index], command.vel[index], command.acel[index],
                                            command.decel[index], command.new_acel_profile[index],
                                            self.settings.profile)
            velocity, acceleration, deceleration = link.profile
            set_point = link.set_point
            link.profile = (set_point.profile_velocity_rpm or velocity,
                            set_point.acceleration_rpm_per_s or acceleration,
                            set_point.deceleration_rpm_per_s or deceleration)
            if set_point.mode == cia402.PROFILE_POSITION_MODE:
                link.handshake.request()
            else:
                link.handshake.reset()

    def _note_enabling(self, link: DriveLink) -> None:
        """A drive that has just been (re-)enabled holds until a new command comes: no command
        from before its fault or quick stop resumes by itself."""
        enabled = link.state is DriveState.OPERATION_ENABLED
        if enabled and not link.was_enabled:
            link.set_point = SetPoint(cia402.PROFILE_VELOCITY_MODE)
            link.handshake.reset()
            self._identities[link.leg - 1] = None
        link.was_enabled = enabled

    def _frames_of(self, link: DriveLink) -> list[tuple[int, bytes]]:
        state = link.state
        enabled = link.was_enabled
        set_point = link.set_point
        position_mode = set_point.mode == cia402.PROFILE_POSITION_MODE
        bits = 0
        if enabled and position_mode and link.mode_display == cia402.PROFILE_POSITION_MODE:
            bits = link.handshake.bits(link.statusword)
        controlword = cia402.controlword_towards(state, link.goal, link.last_controlword, bits, link.reset_fault)
        if link.reset_fault and enabled:
            link.reset_fault = False
        frames = []
        node_id = link.node_id
        if enabled and link.profile != link.sent_profile:
            velocity, acceleration, deceleration = link.profile
            frames.append((obj.PROFILE_PDO.cob_id(node_id), obj.PROFILE_PDO.pack((velocity, acceleration))))
            frames.append((obj.DECELERATION_PDO.cob_id(node_id), obj.DECELERATION_PDO.pack((deceleration,))))
            link.sent_profile = link.profile
        rising = bool(bits) and not link.last_controlword & cia402.CW_NEW_SET_POINT
        if rising:  # the target first, with the edge; RxPDO1 then repeats the same word
            frames.append((obj.SET_POINT_PDO.cob_id(node_id),
                           obj.SET_POINT_PDO.pack((controlword, set_point.target_position))))
        frames.append((obj.COMMAND_PDO.cob_id(node_id),
                       obj.COMMAND_PDO.pack((controlword, set_point.mode,
                                             0 if position_mode else set_point.target_velocity_rpm))))
        link.last_controlword = controlword
        return frames

    def take_statistics(self) -> CycleStatistics:
        """The statistics since the previous call (and a fresh window)."""
        taken, self.statistics = self.statistics, CycleStatistics()
        return taken
