"""The EPOS2's CANopen objects, PDO layouts and error codes, as data (no I/O).

One table of the object dictionary subset the suite uses (`OBJECTS`), built into a canopen
ObjectDictionary for both sides (the master's RemoteNode and the emulator's LocalNode); the
PDO layouts of the cyclic exchange with their packing and the SDO writes that configure them;
and the decoders of the EMCY codes and the error register (docs/design-notes.md §8).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Iterable, Optional

from canopen import objectdictionary as od
from canopen.objectdictionary import ObjectDictionary, ODArray, ODRecord, ODVariable

# Object indices.
DEVICE_TYPE = 0x1000
ERROR_REGISTER = 0x1001
DEVICE_NAME = 0x1008
ERROR_HISTORY = 0x1003
COB_ID_SYNC = 0x1005
CONSUMER_HEARTBEAT_TIME = 0x1016
PRODUCER_HEARTBEAT_TIME = 0x1017
IDENTITY = 0x1018
CURRENT_ACTUAL_AVERAGED = 0x2027
CONTROLWORD = 0x6040
STATUSWORD = 0x6041
QUICK_STOP_OPTION_CODE = 0x605A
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
FOLLOWING_ERROR_ACTUAL = 0x20F4
TARGET_VELOCITY = 0x60FF
MOTOR_DATA = 0x6410

MAXON_VENDOR_ID = 0x000000FB
EPOS2_DEVICE_TYPE = 0x00020192  # CiA 402 servo drive

_TYPES = {"u8": od.UNSIGNED8, "u16": od.UNSIGNED16, "u32": od.UNSIGNED32,
          "i8": od.INTEGER8, "i16": od.INTEGER16, "i32": od.INTEGER32, "str": od.VISIBLE_STRING}
#: struct codes of the PDO-mappable types.
STRUCT_CODES = {"u8": "B", "u16": "H", "u32": "I", "i8": "b", "i16": "h", "i32": "i"}
TYPE_BITS = {"u8": 8, "u16": 16, "u32": 32, "i8": 8, "i16": 16, "i32": 32}


@dataclass(frozen=True)
class ObjectSpec:
    index: int
    subindex: int
    name: str
    type: str  # a key of _TYPES
    access: str = "rw"  # ro, rw, const
    default: object = 0
    mappable: bool = False


def _variables() -> list[ObjectSpec]:
    spec = ObjectSpec
    objects = [
        spec(DEVICE_TYPE, 0, "Device type", "u32", "ro", EPOS2_DEVICE_TYPE),
        spec(ERROR_REGISTER, 0, "Error register", "u8", "ro", 0),
        spec(DEVICE_NAME, 0, "Manufacturer device name", "str", "const", "EPOS2"),
        spec(COB_ID_SYNC, 0, "COB-ID SYNC", "u32", "rw", 0x80),
        spec(PRODUCER_HEARTBEAT_TIME, 0, "Producer heartbeat time", "u16", "rw", 0),
        spec(CURRENT_ACTUAL_AVERAGED, 0, "Current actual value averaged", "i16", "ro", 0, True),
        spec(FOLLOWING_ERROR_ACTUAL, 0, "Following error actual value", "i16", "ro", 0, True),
        spec(CONTROLWORD, 0, "Controlword", "u16", "rw", 0, True),
        spec(STATUSWORD, 0, "Statusword", "u16", "ro", 0, True),
        spec(QUICK_STOP_OPTION_CODE, 0, "Quick stop option code", "i16", "rw", 2),
        spec(MODES_OF_OPERATION, 0, "Modes of operation", "i8", "rw", 0, True),
        spec(MODES_OF_OPERATION_DISPLAY, 0, "Modes of operation display", "i8", "ro", 0, True),
        spec(POSITION_DEMAND, 0, "Position demand value", "i32", "ro", 0, True),
        spec(POSITION_ACTUAL, 0, "Position actual value", "i32", "ro", 0, True),
        spec(MAX_FOLLOWING_ERROR, 0, "Max following error", "u32", "rw", 2000),
        spec(VELOCITY_ACTUAL, 0, "Velocity actual value", "i32", "ro", 0, True),
        spec(CURRENT_ACTUAL, 0, "Current actual value", "i16", "ro", 0, True),
        spec(TARGET_POSITION, 0, "Target position", "i32", "rw", 0, True),
        spec(MAX_PROFILE_VELOCITY, 0, "Max profile velocity", "u32", "rw", 12000),
        spec(PROFILE_VELOCITY, 0, "Profile velocity", "u32", "rw", 1000, True),
        spec(PROFILE_ACCELERATION, 0, "Profile acceleration", "u32", "rw", 10000, True),
        spec(PROFILE_DECELERATION, 0, "Profile deceleration", "u32", "rw", 10000, True),
        spec(QUICK_STOP_DECELERATION, 0, "Quick stop deceleration", "u32", "rw", 10000, True),
        spec(MOTION_PROFILE_TYPE, 0, "Motion profile type", "i16", "rw", 0, True),
        spec(TARGET_VELOCITY, 0, "Target velocity", "i32", "rw", 0, True),
    ]
    return objects


#: Records and arrays: index -> (name, [(subindex, name, type, access, default)]).
def _groups() -> dict[int, tuple[str, list[tuple[int, str, str, str, object]]]]:
    groups: dict[int, tuple[str, list[tuple[int, str, str, str, object]]]] = {
        ERROR_HISTORY: ("Pre-defined error field", [(0, "Number of errors", "u8", "rw", 0)]
                        + [(sub, f"Standard error field {sub}", "u32", "ro", 0) for sub in range(1, 6)]),
        CONSUMER_HEARTBEAT_TIME: ("Consumer heartbeat time", [(0, "Number of entries", "u8", "ro", 2),
                                                              (1, "Consumer heartbeat time 1", "u32", "rw", 0),
                                                              (2, "Consumer heartbeat time 2", "u32", "rw", 0)]),
        IDENTITY: ("Identity object", [(0, "Number of entries", "u8", "ro", 4),
                                       (1, "Vendor-ID", "u32", "ro", MAXON_VENDOR_ID),
                                       (2, "Product code", "u32", "ro", 0x63500000),
                                       (3, "Revision number", "u32", "ro", 0x21210000),
                                       (4, "Serial number", "u32", "ro", 0)]),
        MOTOR_DATA: ("Motor data", [(0, "Number of entries", "u8", "ro", 5),
                                    (1, "Continuous current limit", "u16", "rw", 2600),
                                    (2, "Output current limit", "u16", "rw", 9000),
                                    (3, "Pole pair number", "u8", "rw", 1),
                                    (4, "Maximal speed in current mode", "u32", "rw", 12000),
                                    (5, "Thermal time constant winding", "u16", "rw", 27)]),
    }
    for number in range(4):
        for base, cob_base, kind in ((0x1400, RX_COB_BASES[number], "Receive"),
                                     (0x1800, TX_COB_BASES[number], "Transmit")):
            communication = [(0, "Highest sub-index supported", "u8", "ro", 2 if base == 0x1400 else 3),
                             (1, "COB-ID", "u32", "rw", cob_base), (2, "Transmission type", "u8", "rw", 255)]
            if base == 0x1800:
                communication.append((3, "Inhibit time", "u16", "rw", 0))
            groups[base + number] = (f"{kind} PDO {number + 1} parameter", communication)
            groups[base + 0x200 + number] = (f"{kind} PDO {number + 1} mapping",
                                             [(0, "Number of mapped objects", "u8", "rw", 0)]
                                             + [(sub, f"Mapped object {sub}", "u32", "rw", 0) for sub in range(1, 9)])
    return groups


RX_COB_BASES = (0x200, 0x300, 0x400, 0x500)
TX_COB_BASES = (0x180, 0x280, 0x380, 0x480)
OBJECTS = _variables()
GROUPS = _groups()
#: (index, subindex) -> type key, for every object.
OBJECT_TYPES: dict[tuple[int, int], str] = {(spec.index, spec.subindex): spec.type for spec in OBJECTS}
OBJECT_TYPES.update({(index, sub): kind for index, (_, members) in GROUPS.items() for sub, _, kind, _, _ in members})
MAPPABLE = {(spec.index, spec.subindex) for spec in OBJECTS if spec.mappable}


def _variable(index: int, subindex: int, name: str, kind: str, access: str, default: object) -> ODVariable:
    variable = ODVariable(name, index, subindex)
    variable.data_type = _TYPES[kind]
    variable.access_type = access
    variable.default = default
    return variable


def build_object_dictionary(node_id: int, serial_number: int = 0) -> ObjectDictionary:
    """The EPOS2 object dictionary subset, for a canopen RemoteNode (master) or LocalNode (drive)."""
    dictionary = ObjectDictionary()
    dictionary.node_id = node_id
    for spec in OBJECTS:
        variable = _variable(spec.index, spec.subindex, spec.name, spec.type, spec.access, spec.default)
        variable.pdo_mappable = spec.mappable
        dictionary.add_object(variable)
    for index, (name, members) in GROUPS.items():
        group = ODArray(name, index) if index == ERROR_HISTORY else ODRecord(name, index)
        for subindex, member_name, kind, access, default in members:
            if index == IDENTITY and subindex == 4:
                default = serial_number
            if index in (0x1400, 0x1401, 0x1402, 0x1403, 0x1800, 0x1801, 0x1802, 0x1803) and subindex == 1:
                default = int(default) + node_id
            group.add_member(_variable(index, subindex, member_name, kind, access, default))
        dictionary.add_object(group)
    return dictionary


def encode(index: int, subindex: int, value: int) -> bytes:
    """The little-endian bytes of a value of the object's type (for SDO downloads)."""
    return struct.pack("<" + STRUCT_CODES[OBJECT_TYPES[(index, subindex)]], int(value))


def decode(index: int, subindex: int, data: bytes) -> int:
    code = STRUCT_CODES[OBJECT_TYPES[(index, subindex)]]
    return struct.unpack_from("<" + code, data)[0]


# ================================================================= PDOs
@dataclass(frozen=True)
class PdoLayout:
    """One PDO: its number (1..4), direction, mapped objects and transmission type."""

    direction: str  # "rx" (master -> drive) or "tx" (drive -> master)
    number: int
    entries: tuple[tuple[int, int], ...]  # (index, subindex)
    transmission_type: int = 255

    def __post_init__(self) -> None:
        if self.direction not in ("rx", "tx") or not 1 <= self.number <= 4:
            raise ValueError("a PDO is rx or tx, numbered 1..4")
        for entry in self.entries:
            if entry not in MAPPABLE:
                raise ValueError(f"object 0x{entry[0]:04X}:{entry[1]} is not PDO-mappable")
        if struct.calcsize(self.format) > 8:
            raise ValueError(f"{self.direction} PDO {self.number} maps more than 8 bytes")

    @property
    def format(self) -> str:
        return "<" + "".join(STRUCT_CODES[OBJECT_TYPES[entry]] for entry in self.entries)

    @property
    def size(self) -> int:
        return struct.calcsize(self.format)

    def cob_id(self, node_id: int) -> int:
        return (RX_COB_BASES if self.direction == "rx" else TX_COB_BASES)[self.number - 1] + node_id

    @property
    def communication_index(self) -> int:
        return (0x1400 if self.direction == "rx" else 0x1800) + self.number - 1

    @property
    def mapping_index(self) -> int:
        return self.communication_index + 0x200

    def pack(self, values: Iterable[int]) -> bytes:
        return struct.pack(self.format, *values)

    def unpack(self, data: bytes) -> tuple[int, ...]:
        return struct.unpack_from(self.format, data)

    def configuration(self, node_id: int) -> list[tuple[int, int, bytes]]:
        """The SDO writes that configure this PDO (CiA 301 order: invalidate, clear the map,
        map, count, transmission type, validate)."""
        cob = self.cob_id(node_id)
        writes = [(self.communication_index, 1, encode(self.communication_index, 1, cob | 0x80000000)),
                  (self.mapping_index, 0, bytes([0]))]
        for sub, (index, subindex) in enumerate(self.entries, start=1):
            mapping = (index << 16) | (subindex << 8) | TYPE_BITS[OBJECT_TYPES[(index, subindex)]]
            writes.append((self.mapping_index, sub, struct.pack("<I", mapping)))
        writes += [(self.mapping_index, 0, bytes([len(self.entries)])),
                   (self.communication_index, 2, bytes([self.transmission_type])),
                   (self.communication_index, 1, encode(self.communication_index, 1, cob))]
        return writes


def disabled_pdo(direction: str, number: int) -> list[tuple[int, int, bytes]]:
    """The SDO write that invalidates an unused PDO (COB-ID bit 31)."""
    base = RX_COB_BASES if direction == "rx" else TX_COB_BASES
    index = (0x1400 if direction == "rx" else 0x1800) + number - 1
    return [(index, 1, struct.pack("<I", 0x80000000 | base[number - 1]))]


def parse_mapping(value: int) -> tuple[int, int, int]:
    """(index, subindex, bits) of a PDO mapping entry."""
    return value >> 16, (value >> 8) & 0xFF, value & 0xFF


#: The cyclic exchange (docs/design-notes.md §8): RxPDO1 every cycle; RxPDO2-4 with a new
#: profile-position set-point or profile; TxPDO1-2 on every SYNC.
COMMAND_PDO = PdoLayout("rx", 1, ((CONTROLWORD, 0), (MODES_OF_OPERATION, 0), (TARGET_VELOCITY, 0)))
SET_POINT_PDO = PdoLayout("rx", 2, ((CONTROLWORD, 0), (TARGET_POSITION, 0)))
PROFILE_PDO = PdoLayout("rx", 3, ((PROFILE_VELOCITY, 0), (PROFILE_ACCELERATION, 0)))
DECELERATION_PDO = PdoLayout("rx", 4, ((PROFILE_DECELERATION, 0),))
STATE_PDO = PdoLayout("tx", 1, ((STATUSWORD, 0), (POSITION_ACTUAL, 0), (CURRENT_ACTUAL_AVERAGED, 0)), 1)
MOTION_PDO = PdoLayout("tx", 2, ((VELOCITY_ACTUAL, 0), (MODES_OF_OPERATION_DISPLAY, 0),
                                 (FOLLOWING_ERROR_ACTUAL, 0)), 1)
CYCLIC_PDOS = (COMMAND_PDO, SET_POINT_PDO, PROFILE_PDO, DECELERATION_PDO, STATE_PDO, MOTION_PDO)


# ================================================================= errors
#: EPOS2 emergency / device error codes (EPOS2 firmware specification, error code table).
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
    register |= {0x2: 0x02, 0x3: 0x04, 0x4: 0x08, 0x8: 0x10}.get(code >> 12, 0)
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
