"""Start-up and configuration of the drives by SDO (no ROS): find them, know them, check them, configure them.

1. **Find**: every drive answers its identity (0x1018) or the start fails naming the legs that
   did not ("did not answer") or that refused ("answered with SDO abort ...": a drive that
   aborts is there, and something else is wrong).
2. **Know**: the identity picks the drive's profile (drive_profiles) or refuses a drive this
   software does not know; the drive's node then gets its type's dictionary.
3. **Check** (drive_check, the same checks as `hw_check`): encoder lines, velocity units,
   current limits. A mismatch refuses the start: nothing is enabled.
4. **Configure** (in pre-operational, also again after a drive rebooted): the cyclic PDOs
   through canopen's PDO maps, the unused ones disabled, heartbeats both ways, the following
   error limit, the quick-stop ramp (and the quick-stop option code where the drive has one),
   profile velocity mode at 0. Only objects of the drive's own table are written.

SDO is used only here and for the error history, one caller at a time (canopen's SDO client is
not thread-safe): every call holds `sdo_lock`.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional

import canopen
from canopen.objectdictionary import ObjectDictionary

from . import cia402
from . import epos_objects as obj
from .drive_check import DriveReport, check_report, describe_sdo_failure, read_drive_report, read_error_state
from .drive_commands import DriveWiring
from .drive_cycle import DriveLink
from .epos_units import rad_per_s2_to_rpm_per_s, rad_to_counts


#: Tries of an SDO request that got no answer (a drive answers in about a millisecond; a loaded
#: PC or a busy bus can lose a response, and an SDO read or write can be sent again unharmed).
SDO_RETRIES = 3


class DriveNotFound(RuntimeError):
    """Some drives did not answer at start-up (the message names them)."""


class DriveStartError(RuntimeError):
    """The drives answered but could not be used (unknown, mismatched, not configurable; the message says which)."""


@dataclass(frozen=True)
class DriveConfiguration:
    """What start-up writes to every drive (SI at the leg where it has a unit)."""

    drive_type: str = "mcd_epos_60w"  # drive_profiles.DRIVE_TYPES (the robot's drives)
    pc_node_id: int = 100
    pc_heartbeat_timeout_s: float = 0.25
    drive_heartbeat_period_s: float = 0.1
    max_following_error: float = 0.35  # [rad]
    quick_stop_deceleration: float = 200.0  # [rad/s^2]
    max_profile_velocity_rpm: int = 12000
    sdo_timeout_s: float = 0.3
    discovery_timeout_s: float = 10.0


@dataclass
class DriveErrors:
    leg: int
    node_id: int
    error_register: int
    register_texts: list[str]
    history: list[int]
    history_texts: list[str]
    problem: str = ""  # why the drive could not be read ('' when it answered)


class DriveStartup:
    """The SDO side of the master: its RemoteNodes, the start-up steps, the error history."""

    def __init__(self, network: canopen.Network, links: list[DriveLink], wiring: DriveWiring,
                 configuration: DriveConfiguration, on_event: Callable[[str, str], None],
                 bus_description: str) -> None:
        self.network, self.links, self.wiring = network, links, wiring
        self.configuration, self.on_event, self.bus_description = configuration, on_event, bus_description
        self.sdo_lock = threading.Lock()
        self.nodes: dict[int, canopen.RemoteNode] = {}

    # ================================================================= 1-3: find, know, check
    def _add_node(self, node_id: int, dictionary: ObjectDictionary) -> canopen.RemoteNode:
        if node_id in self.network:
            del self.network[node_id]
        node = canopen.RemoteNode(node_id, dictionary)
        node.sdo.RESPONSE_TIMEOUT = self.configuration.sdo_timeout_s
        node.sdo.MAX_RETRIES = SDO_RETRIES
        self.network.add_node(node)
        self.nodes[node_id] = node
        return node

    def find_and_check(self) -> None:
        """Steps 1-3 for every drive (module docstring); raises DriveNotFound / DriveStartError."""
        deadline = time.monotonic() + self.configuration.discovery_timeout_s
        waiting = {link.leg: "" for link in self.links}
        for link in self.links:  # a node without a dictionary: raw SDO until the drive's type is known
            self._add_node(link.node_id, ObjectDictionary())
        while True:
            for link in [link for link in self.links if link.leg in waiting]:
                report = self.read_report(link.node_id)
                if not report.answered:
                    waiting[link.leg] = report.problem
                    continue
                del waiting[link.leg]
                link.identity = report
            if not waiting or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        if waiting:
            raise DriveNotFound(f"{len(waiting)} of {len(self.links)} drives did not answer on "
                                f"{self.bus_description} within {self.configuration.discovery_timeout_s:g} s: "
                                + "; ".join(f"{self.wiring.describe(leg)}: {why}" for leg, why in waiting.items())
                                + " (check power, wiring, node ids, bitrate and the 120 ohm terminations)")
        problems = [problem for link in self.links
                    for problem in check_report(link.identity, fault_is_a_mismatch=False)]
        if problems:
            raise DriveStartError("the drives differ from the robot's configuration, nothing was enabled: "
                                  + "; ".join(problems) + " (hw_check lists every drive)")
        for link in self.links:
            link.bind(link.identity.profile)
            self._add_node(link.node_id, link.profile.dictionary.canopen_dictionary(link.node_id))
            self.on_event("info", f"{self.wiring.describe(link.leg)}: {link.identity.describe_identity()}")

    def read_report(self, node_id: int) -> DriveReport:
        with self.sdo_lock:
            sdo = self.nodes[node_id].sdo
            return read_drive_report(node_id, lambda index, subindex: sdo.upload(index, subindex),
                                     self.configuration.drive_type)

    # ================================================================= 4: configure
    def configure(self, link: DriveLink) -> None:
        """Step 4 for one drive in pre-operational; raises DriveStartError naming the write that failed."""
        configuration = self.configuration
        dictionary = link.profile.dictionary
        node = self.nodes[link.node_id]
        writes: list[tuple[int, int, int]] = [
            (obj.PRODUCER_HEARTBEAT_TIME, 0, int(round(configuration.drive_heartbeat_period_s * 1e3))),
            (obj.CONSUMER_HEARTBEAT_TIME, 1,
             (configuration.pc_node_id << 16) | int(round(configuration.pc_heartbeat_timeout_s * 1e3))),
            (obj.MAX_FOLLOWING_ERROR, 0, rad_to_counts(configuration.max_following_error)),
            (obj.QUICK_STOP_DECELERATION, 0, rad_per_s2_to_rpm_per_s(configuration.quick_stop_deceleration)),
            (obj.MAX_PROFILE_VELOCITY, 0, configuration.max_profile_velocity_rpm),
            (obj.MOTION_PROFILE_TYPE, 0, 0),
            (obj.MODES_OF_OPERATION, 0, cia402.PROFILE_VELOCITY_MODE),
            (obj.TARGET_VELOCITY, 0, 0)]
        if link.profile.quick_stop_option_code is not None:
            writes.append((obj.QUICK_STOP_OPTION_CODE, 0, link.profile.quick_stop_option_code))
        step = "the PDOs"
        with self.sdo_lock:
            try:
                self._configure_pdos(node)
                for index, subindex, value in writes:
                    step = f"0x{index:04X}:{subindex} ({dictionary.object(index, subindex).name}) = {value}"
                    node.sdo.download(index, subindex, dictionary.encode(index, subindex, value))
                step = "reading its state back"
                link.statusword = dictionary.decode(obj.STATUSWORD, 0, node.sdo.upload(obj.STATUSWORD, 0))
                link.counts = link.unwrapper.update(
                    dictionary.decode(obj.POSITION_ACTUAL, 0, node.sdo.upload(obj.POSITION_ACTUAL, 0)))
            except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as error:
                raise DriveStartError(f"configuring {self.wiring.describe(link.leg)} failed at {step}: "
                                      f"{describe_sdo_failure(error)}") from error

    def _configure_pdos(self, node: canopen.RemoteNode) -> None:
        """The cyclic PDOs through canopen's PDO maps (CiA 301 order: invalidate, map, count,
        transmission type, validate); the other PDOs invalidated. The master reads the TPDOs with
        its own struct (docs/design-notes.md §8 has the cost), so canopen's decoding of them is
        unsubscribed again."""
        used = set()
        for layout in obj.CYCLIC_PDOS:
            pdo = (node.rpdo if layout.direction == "rx" else node.tpdo)[layout.number]
            pdo.clear()
            for index, subindex in layout.entries:
                pdo.add_variable(index, subindex)
            pdo.cob_id = layout.cob_id(node.id)
            pdo.trans_type = layout.transmission_type
            pdo.rtr_allowed = False
            pdo.enabled = True
            pdo.save()
            self.network.unsubscribe(pdo.cob_id, pdo.on_message)
            used.add((layout.direction, layout.number))
        for direction, maps, bases in (("rx", node.rpdo, obj.RX_COB_BASES), ("tx", node.tpdo, obj.TX_COB_BASES)):
            for number in range(1, 5):
                if (direction, number) not in used:
                    maps[number].com_record[1].raw = obj.PDO_NOT_VALID | (bases[number - 1] + node.id)

    def start_node(self, link: DriveLink) -> None:
        """NMT start of one drive (after a reboot; at start-up all are started together)."""
        self.nodes[link.node_id].nmt.send_command(0x01)

    # ================================================================= errors
    def read_errors(self) -> list[DriveErrors]:
        """Each drive's error register (0x1001) and history (0x1003), by SDO, decoded."""
        results = []
        for link in self.links:
            if link.profile is None:
                results.append(DriveErrors(link.leg, link.node_id, 0, [], [], [], "not identified"))
                continue
            dictionary = link.profile.dictionary
            try:
                with self.sdo_lock:
                    sdo = self.nodes[link.node_id].sdo

                    def read(index: int, subindex: int) -> int:
                        return dictionary.decode(index, subindex, sdo.upload(index, subindex))

                    register, history = read_error_state(read)
                results.append(DriveErrors(link.leg, link.node_id, register, obj.describe_error_register(register),
                                           history, [obj.describe_emcy(code) for code in history]))
            except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as error:
                results.append(DriveErrors(link.leg, link.node_id, 0, [], [], [], describe_sdo_failure(error)))
        return results

    def serial_number(self, link: DriveLink) -> Optional[int]:
        """The drive's serial number now (after a reboot: is it still the same drive?); None without an answer."""
        try:
            with self.sdo_lock:
                return int.from_bytes(self.nodes[link.node_id].sdo.upload(obj.IDENTITY, 4)[:4], "little")
        except (canopen.SdoCommunicationError, canopen.SdoAbortedError):
            return None
