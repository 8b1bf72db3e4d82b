"""The drives' CANopen objects, the cyclic PDO layouts and the error codes, as data (no I/O).

Object indices by name (the types are each drive's own: drive_dictionary); the PDO layouts of
the cyclic exchange (docs/design-notes.md §8), bound to a drive's dictionary for packing; and
the decoders of the EMCY codes and of the error register.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Iterable, Optional

from .drive_dictionary import DriveDictionary

# Object indices (CiA 301, CiA 402 and maxon's).
DEVICE_TYPE = 0x1000
ERROR_REGISTER = 0x1001
ERROR_HISTORY = 0x1003
COB_ID_SYNC = 0x1005
DEVICE_NAME = 0x1008
CONSUMER_HEARTBEAT_TIME = 0x1016
PRODUCER_HEARTBEAT_TIME = 0x1017
IDENTITY = 0x1018
VERSION = 0x2003  # maxon: 1 software, 2 hardware version
CURRENT_ACTUAL_AVERAGED = 0x2027
FOLLOWING_ERROR_ACTUAL = 0x20F4
ENCODER_PULSE_NUMBER = 0x2210  # maxon: 1 encoder lines per motor turn
CONTROLWORD = 0x6040
STATUSWORD = 0x6041
QUICK_STOP_OPTION_CODE = 0x605A  # EPOS2 only
MODES_OF_OPERATION = 0x6060
MODES_OF_OPERATION_DISPLAY = 0x6061
POSITION_DEMAND = 0x6062
POSITION_ACTUAL = 0x6064
MAX_FOLLOWING_ERROR = 0x6065
VELOCITY_ACTUAL = 0x606C
CURRENT_ACTUAL = 0x6078
TARGET_POSITION = 0x607A
MAX_PROFILE_VELOCITY = 0x607F
PROFILE_VELOCITY = 0x6081
PROFILE_ACCELERATION = 0x6083
PROFILE_DECELERATION = 0x6084
QUICK_STOP_DECELERATION = 0x6085
MOTION_PROFILE_TYPE = 0x6086
VELOCITY_NOTATION_INDEX = 0x608B
VELOCITY_DIMENSION_INDEX = 0x608C
TARGET_VELOCITY = 0x60FF
MOTOR_DATA = 0x6410  # 1 continuous, 2 output current limit [mA]
SUPPORTED_DRIVE_MODES = 0x6502

#: COB-IDs and NMT states of CiA 301.
SYNC_COB_ID = 0x80
EMCY_COB_BASE = 0x80
HEARTBEAT_COB_BASE = 0x700
NMT_BOOT_UP, NMT_STOPPED, NMT_OPERATIONAL, NMT_PRE_OPERATIONAL = 0, 4, 5, 127
NMT_STATE_NAMES = {NMT_BOOT_UP: "boot-up", NMT_STOPPED: "stopped", NMT_OPERATIONAL: "operational",
                   NMT_PRE_OPERATIONAL: "pre-operational"}
RX_COB_BASES = (0x200, 0x300, 0x400, 0x500)
TX_COB_BASES = (0x180, 0x280, 0x380, 0x480)
#: COB-ID bits of a PDO's communication parameter (CiA 301).
PDO_NOT_VALID = 0x80000000
PDO_RTR_NOT_ALLOWED = 0x40000000


# ================================================================= PDOs
@dataclass(frozen=True)
class PdoCodec:
    """A PDO layout bound to one drive type's dictionary: its frame's struct."""

    layout: "PdoLayout"
    packer: struct.Struct

    @property
    def size(self) -> int:
        return self.packer.size

    def pack(self, values: Iterable[int]) -> bytes:
        return self.packer.pack(*values)

    def unpack(self, data: bytes) -> tuple[int, ...]:
        return self.packer.unpack_from(data)


@dataclass(frozen=True)
class PdoLayout:
    """One PDO: its number (1..4), direction, mapped objects (in frame order) and transmission type.

    The controlword, where mapped, is the last entry: a drive that applies a PDO's objects in
    mapping order takes the mode and the target before the controlword that acts on them.
    """

    direction: str  # "rx" (master -> drive) or "tx" (drive -> master)
    number: int
    entries: tuple[tuple[int, int], ...]  # (index, subindex)
    transmission_type: int = 255

    def __post_init__(self) -> None:
        if self.direction not in ("rx", "tx") or not 1 <= self.number <= 4:
            raise ValueError("a PDO is rx or tx, numbered 1..4")

    def codec(self, dictionary: DriveDictionary) -> PdoCodec:
        """The layout's frame with the drive's types; refuses unmappable objects and > 8 bytes."""
        for index, subindex in self.entries:
            dictionary.mapping_entry(index, subindex)  # raises for an object that cannot be mapped
        packer = struct.Struct("<" + "".join(dictionary.struct_code(*entry) for entry in self.entries))
        if packer.size > 8:
            raise ValueError(f"{self.direction} PDO {self.number} maps {packer.size} bytes, more than 8")
        return PdoCodec(self, packer)

    def cob_id(self, node_id: int) -> int:
        return (RX_COB_BASES if self.direction == "rx" else TX_COB_BASES)[self.number - 1] + node_id


def parse_mapping(value: int) -> tuple[int, int, int]:
    """(index, subindex, bits) of a PDO mapping entry."""
    return value >> 16, (value >> 8) & 0xFF, value & 0xFF


#: The cyclic exchange (docs/design-notes.md §8). RxPDO1/2 carry a drive's profile (velocity and
#: acceleration, deceleration), in an earlier cycle than the set-point that needs it; per drive and
#: cycle one set-point frame, RxPDO3 in profile velocity mode, RxPDO4 in profile position mode,
#: each carrying its mode, its target and the controlword (so no set-point ever depends on the
#: order of two set-point frames). The profiles have the lower COB-IDs (0x200/0x300 + node against
#: 0x400/0x500 + node): queued earlier and winning every arbitration, a profile leaves before the
#: set-point that needs it whether the adapter sends its queue in order or by CAN-id.
#: TxPDO1-2 on every SYNC.
PROFILE_PDO = PdoLayout("rx", 1, ((PROFILE_VELOCITY, 0), (PROFILE_ACCELERATION, 0)))
DECELERATION_PDO = PdoLayout("rx", 2, ((PROFILE_DECELERATION, 0),))
COMMAND_PDO = PdoLayout("rx", 3, ((MODES_OF_OPERATION, 0), (TARGET_VELOCITY, 0), (CONTROLWORD, 0)))
SET_POINT_PDO = PdoLayout("rx", 4, ((MODES_OF_OPERATION, 0), (TARGET_POSITION, 0), (CONTROLWORD, 0)))
STATE_PDO = PdoLayout("tx", 1, ((STATUSWORD, 0), (POSITION_ACTUAL, 0), (CURRENT_ACTUAL_AVERAGED, 0)), 1)
MOTION_PDO = PdoLayout("tx", 2, ((VELOCITY_ACTUAL, 0), (MODES_OF_OPERATION_DISPLAY, 0),
                                 (FOLLOWING_ERROR_ACTUAL, 0)), 1)
CYCLIC_PDOS = (COMMAND_PDO, SET_POINT_PDO, PROFILE_PDO, DECELERATION_PDO, STATE_PDO, MOTION_PDO)


# ================================================================= errors
#: EPOS emergency / device error codes (maxon's EPOS and EPOS2 firmware specifications, error code tables).
EMCY_CODES: dict[int, str] = {
    0x0000: "no error / error reset",
    0x1000: "generic error",
    0x2310: "over current",
    0x3210: "over voltage",
    0x3220: "under voltage",
    0x4210: "over temperature",
    0x5113: "supply voltage (+5 V) too low",
    0x6100: "internal software error",
    0x6320: "software parameter error",
    0x7320: "position sensor error",
    0x8110: "CAN overrun (objects lost)",
    0x8111: "CAN overrun",
    0x8120: "CAN passive mode",
    0x8130: "CAN life guard / heartbeat error",
    0x8150: "CAN transmit COB-ID collision",
    0x81FD: "CAN bus off",
    0x81FE: "CAN Rx queue overrun",
    0x81FF: "CAN Tx queue overrun",
    0x8210: "CAN PDO length error",
    0x8611: "following error",
    0x9000: "external error",
    0xFF01: "hall sensor error",
    0xFF02: "index processing error",
    0xFF03: "encoder resolution error",
    0xFF04: "hall sensor not found",
    0xFF06: "negative limit switch error",
    0xFF07: "positive limit switch error",
    0xFF08: "hall angle detection error",
    0xFF09: "software position limit error",
    0xFF0A: "position sensor breach",
    0xFF0B: "system overloaded",
    0xFF0C: "interpolated position mode error",
    0xFF0D: "auto-tuning identification error",
}
_EMCY_CLASSES = {0x1: "generic", 0x2: "current", 0x3: "voltage", 0x4: "temperature", 0x5: "device hardware",
                 0x6: "device software", 0x7: "additional modules", 0x8: "monitoring / communication",
                 0x9: "external", 0xF: "device specific"}
ERROR_REGISTER_BITS = ("generic error", "current error", "voltage error", "temperature error",
                       "communication error", "device profile error", "reserved", "motion error (maxon)")


def describe_emcy(code: int) -> str:
    """Text of an EMCY / error history code (the class of an unknown one)."""
    if code in EMCY_CODES:
        return EMCY_CODES[code]
    return f"unknown {_EMCY_CLASSES.get(code >> 12, 'unclassified')} error 0x{code:04X}"


def describe_error_register(register: int) -> list[str]:
    """The error classes set in an error register (0x1001) value."""
    return [text for bit, text in enumerate(ERROR_REGISTER_BITS) if register & (1 << bit)]


def error_register_for(code: int) -> int:
    """The error register bits a drive sets with a fault code (generic bit always)."""
    register = 0x01
    register |= {0x2: 0x02, 0x3: 0x04, 0x4: 0x08}.get(code >> 12, 0)
    if code >> 8 in (0x81, 0x82):  # CAN and protocol errors
        register |= 0x10
    if code == 0x8611 or code >> 8 == 0xFF:
        register |= 0x80
    return register


@dataclass(frozen=True)
class EmergencyMessage:
    code: int
    register: int
    manufacturer_data: bytes

    @classmethod
    def from_frame(cls, data: bytes) -> Optional["EmergencyMessage"]:
        if len(data) < 3:
            return None
        code, register = struct.unpack_from("<HB", data)
        return cls(code, register, bytes(data[3:8]))

    def to_frame(self) -> bytes:
        return struct.pack("<HB", self.code, self.register) + self.manufacturer_data[:5].ljust(5, b"\0")

    @property
    def text(self) -> str:
        return describe_emcy(self.code)
