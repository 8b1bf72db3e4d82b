"""A drive's object dictionary as data: the table of every object a drive type has (no I/O but reading it).

Each drive type ships its table in `data/` (one row per object and sub-index: index, subindex,
name, data type, access, PDO-mappable, default, limits); `mcd_epos_60w_objects.csv` is maxon's
EDS of the MCD EPOS 60 W, the robot's drive (docs/design-notes.md §8). Both sides read the
table, independently of each other's code:

* the master (`EposMaster`) encodes and decodes SDO and PDO values with the types it finds
  there, and writes only objects the drive's table has;
* the emulated drive builds its canopen LocalNode from it, so an SDO to an object the drive
  lacks is aborted with 0x06020000, a wrong size with 0x06070010, a read-only object with
  0x06010002 and a value outside the table's limits with 0x06090031 / 0x06090032, as a real
  drive answers.
"""

from __future__ import annotations

import csv
import struct
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Iterator, Optional

from canopen import objectdictionary as od
from canopen.objectdictionary import ObjectDictionary, ODRecord, ODVariable

DATA_DIRECTORY = Path(__file__).with_name("data")

#: CANopen data type names (and the EDS codes some rows use) -> canopen's type codes.
DATA_TYPES = {"BOOLEAN": od.BOOLEAN, "INTEGER8": od.INTEGER8, "INTEGER16": od.INTEGER16,
              "INTEGER32": od.INTEGER32, "UNSIGNED8": od.UNSIGNED8, "UNSIGNED16": od.UNSIGNED16,
              "UNSIGNED32": od.UNSIGNED32, "VISIBLE_STRING": od.VISIBLE_STRING, "0x0F": od.DOMAIN,
              "0x1B": od.UNSIGNED64, "DOMAIN": od.DOMAIN, "UNSIGNED64": od.UNSIGNED64}
#: struct codes of the numeric types.
STRUCT_CODES = {od.BOOLEAN: "?", od.INTEGER8: "b", od.INTEGER16: "h", od.INTEGER32: "i", od.UNSIGNED8: "B",
                od.UNSIGNED16: "H", od.UNSIGNED32: "I", od.UNSIGNED64: "Q"}
#: The table's access words -> canopen's (rww / rwr are rw and PDO-mappable, received / sent).
ACCESS = {"ro": "ro", "rw": "rw", "wo": "wo", "const": "const", "rww": "rw", "rwr": "rw"}
#: Placeholder of the node id in defaults (EDS convention: "$NODEID+0x180").
NODE_ID_PLACEHOLDER = "$NODEID"


@dataclass(frozen=True)
class DriveObject:
    """One object (or sub-index) of a drive's dictionary."""

    index: int
    subindex: int
    name: str
    data_type: int  # canopen type code
    access: str  # ro, rw, wo, const
    mappable: bool
    default: str  # as written in the table ('' = none; may hold $NODEID)
    low_limit: Optional[int] = None
    high_limit: Optional[int] = None

    @property
    def numeric(self) -> bool:
        return self.data_type in STRUCT_CODES

    @property
    def bits(self) -> int:
        return 8 * struct.calcsize("<" + STRUCT_CODES[self.data_type])

    def default_value(self, node_id: int) -> object:
        """The default for a node: $NODEID resolved; 0 for a number the table leaves open (what a
        drive's memory holds there); None for a string or domain without one."""
        text = self.default.strip()
        if not text:
            return 0 if self.numeric else None
        if not self.numeric:
            return text
        return _parse_number(text.replace(NODE_ID_PLACEHOLDER, str(node_id)))


def _parse_number(text: str) -> int:
    """'0x80', '1000', '$NODEID+0x180' with the id already put in ('6+0x180')."""
    return sum(int(part, 0) for part in text.replace(" ", "").split("+"))


class DriveDictionary:
    """Every object of one drive type (from its table), with the codecs of their types."""

    def __init__(self, name: str, objects: list[DriveObject]) -> None:
        self.name = name
        self.objects = {(entry.index, entry.subindex): entry for entry in objects}
        self.indices = sorted({entry.index for entry in objects})

    @classmethod
    def from_csv(cls, path: Path) -> "DriveDictionary":
        objects = []
        with open(path, newline="") as table:
            for row in csv.DictReader(table):
                data_type = DATA_TYPES.get(row["data_type"].strip())
                if data_type is None:
                    raise ValueError(f"{path}: object {row['index']}:{row['subindex']} has an unknown data type "
                                     f"{row['data_type']!r}")
                objects.append(DriveObject(
                    int(row["index"], 16), int(row["subindex"]), row["name"].strip(), data_type,
                    ACCESS[row["access"].strip().lower()], row["pdo_mappable"].strip() == "1", row["default"],
                    _parse_number(row["low_limit"]) if row["low_limit"].strip() else None,
                    _parse_number(row["high_limit"]) if row["high_limit"].strip() else None))
        return cls(path.stem, objects)

    def __contains__(self, key: tuple[int, int]) -> bool:
        return key in self.objects

    def __iter__(self) -> Iterator[DriveObject]:
        return iter(self.objects.values())

    def object(self, index: int, subindex: int = 0) -> DriveObject:
        try:
            return self.objects[(index, subindex)]
        except KeyError:
            raise KeyError(f"the {self.name} dictionary has no object 0x{index:04X}:{subindex}") from None

    def has(self, index: int, subindex: int = 0) -> bool:
        return (index, subindex) in self.objects

    def struct_code(self, index: int, subindex: int = 0) -> str:
        return STRUCT_CODES[self.object(index, subindex).data_type]

    def encode(self, index: int, subindex: int, value: int) -> bytes:
        """The little-endian bytes of a value of the object's type (an SDO download)."""
        return struct.pack("<" + self.struct_code(index, subindex), int(value))

    def decode(self, index: int, subindex: int, data: bytes) -> int:
        return struct.unpack_from("<" + self.struct_code(index, subindex), data)[0]

    def mapping_entry(self, index: int, subindex: int = 0) -> int:
        """The PDO mapping value of an object (index << 16 | sub << 8 | bits); it must be mappable."""
        entry = self.object(index, subindex)
        if not entry.mappable:
            raise ValueError(f"object 0x{index:04X}:{subindex} ({entry.name}) is not PDO-mappable on {self.name}")
        return (index << 16) | (subindex << 8) | entry.bits

    def canopen_dictionary(self, node_id: int, values: Optional[dict[tuple[int, int], object]] = None
                           ) -> ObjectDictionary:
        """A canopen ObjectDictionary of every object (for a RemoteNode or a LocalNode); `values`
        overrides defaults (a drive's identity, its serial number)."""
        values = values or {}
        dictionary = ObjectDictionary()
        dictionary.node_id = node_id
        for index in self.indices:
            members = sorted((entry for entry in self.objects.values() if entry.index == index),
                             key=lambda entry: entry.subindex)
            if len(members) == 1 and members[0].subindex == 0:
                dictionary.add_object(self._variable(members[0], node_id, values))
                continue
            group = ODRecord(members[-1].name, index)  # a record: only the sub-indices the table lists exist
            for entry in members:
                group.add_member(self._variable(entry, node_id, values))
            dictionary.add_object(group)
        return dictionary

    @staticmethod
    def _variable(entry: DriveObject, node_id: int, values: dict) -> ODVariable:
        variable = ODVariable(entry.name, entry.index, entry.subindex)
        variable.data_type = entry.data_type
        variable.access_type = entry.access
        variable.pdo_mappable = entry.mappable
        variable.default = values.get((entry.index, entry.subindex), entry.default_value(node_id))
        if entry.low_limit is not None:
            variable.min = entry.low_limit
        if entry.high_limit is not None:
            variable.max = entry.high_limit
        return variable


@lru_cache(maxsize=None)
def load_dictionary(file_name: str) -> DriveDictionary:
    """A drive table of `data/` (read once per process)."""
    return DriveDictionary.from_csv(DATA_DIRECTORY / file_name)
