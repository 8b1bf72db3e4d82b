"""The legs' homing offsets on disk: written whole or not at all, read back at start-up, per drive.

The drives' encoders are incremental: at power-up a drive counts from 0 wherever its leg is.
The offset mode (thesis 7.5) declares each leg's angle once; the resulting offsets are kept in a
JSON file so that a restart of the interface (or of the PC) keeps the homing while the drives
stay powered. Each offset belongs to the drive it was measured with, named by its serial number
(0x1018:4): an offset is never applied to another drive (a swapped drive, another robot). A
drive that reboots mid-run loses its homing whatever the file says (its encoder restarted).

    {"format": 2, "offsets_rad": {"1": 0.25, ...}, "serial_numbers": {"1": 1610623384, ...},
     "leg_nodes": [6, 5, 4, 3, 2, 1], "mirrored_nodes": [1, 3, 5], "written": "2026-12-15T10:00:00Z"}

Offsets saved for another wiring, or in the format before serial numbers (1), are refused.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

from clhero_core.atomic_files import write_json_atomically
from clhero_core.robot_geometry import LEG_IDS

from .drive_commands import DriveWiring

FORMAT_VERSION = 2


class OffsetFileError(ValueError):
    """An offsets file that cannot be used (the message says why and where)."""


@dataclass(frozen=True)
class SavedOffsets:
    """The offsets of a file, by leg, with the serial number of the drive each was measured with."""

    offsets_rad: dict[int, float]
    serial_numbers: dict[int, int]

    def offset_for(self, leg: int, serial_number: int) -> tuple[Optional[float], str]:
        """(offset, '') when the file has one for this leg's drive; (None, why) otherwise."""
        if leg not in self.offsets_rad:
            return None, "no saved offset"
        saved = self.serial_numbers.get(leg)
        if saved != serial_number:
            return None, (f"the saved offset was measured with drive serial 0x{saved:08X}, this drive is "
                          f"0x{serial_number:08X}")
        return self.offsets_rad[leg], ""


def default_offsets_path() -> Path:
    """$XDG_STATE_HOME/clhero/leg_offsets.json (~/.local/state/clhero/leg_offsets.json)."""
    state_home = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(state_home) / "clhero" / "leg_offsets.json"


def load_offsets(path: Optional[Path], wiring: DriveWiring) -> Optional[SavedOffsets]:
    """The saved offsets; None when there is no file (or no path)."""
    if path is None or not Path(path).exists():
        return None
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as error:
        raise OffsetFileError(f"{path}: unreadable ({error})") from error
    if not isinstance(data, dict) or data.get("format") != FORMAT_VERSION:
        raise OffsetFileError(f"{path}: not a format-{FORMAT_VERSION} offsets file (format 1 did not name the "
                              "drives' serial numbers): home the legs again")
    if list(data.get("leg_nodes", [])) != list(wiring.leg_nodes) or \
            sorted(data.get("mirrored_nodes", [])) != sorted(wiring.mirrored_nodes):
        raise OffsetFileError(f"{path}: written for leg_nodes {data.get('leg_nodes')} / mirrored "
                              f"{data.get('mirrored_nodes')}, not this wiring ({list(wiring.leg_nodes)} / "
                              f"{list(wiring.mirrored_nodes)}): home the legs again")
    offsets, serials = data.get("offsets_rad"), data.get("serial_numbers")
    if not isinstance(offsets, dict) or not isinstance(serials, dict):
        raise OffsetFileError(f"{path}: offsets_rad or serial_numbers missing")
    values: dict[int, float] = {}
    numbers: dict[int, int] = {}
    for leg in LEG_IDS:
        if str(leg) not in offsets:
            continue
        value, serial = offsets[str(leg)], serials.get(str(leg))
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise OffsetFileError(f"{path}: offset of leg {leg} is not a finite number: {value!r}")
        if not isinstance(serial, int) or isinstance(serial, bool):
            raise OffsetFileError(f"{path}: leg {leg} has no drive serial number")
        values[leg], numbers[leg] = float(value), serial
    return SavedOffsets(values, numbers)


def save_offsets(path: Path, offsets: Sequence[Optional[float]], serial_numbers: Sequence[int],
                 wiring: DriveWiring) -> None:
    """Write the homed legs' offsets (None: not homed, left out) with their drives' serial numbers
    atomically (a crash mid-write leaves the previous file)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    homed = [leg for leg in LEG_IDS if offsets[leg - 1] is not None]
    write_json_atomically(Path(path), {
        "format": FORMAT_VERSION,
        "offsets_rad": {str(leg): offsets[leg - 1] for leg in homed},
        "serial_numbers": {str(leg): int(serial_numbers[leg - 1]) for leg in homed},
        "leg_nodes": list(wiring.leg_nodes),
        "mirrored_nodes": sorted(wiring.mirrored_nodes),
        "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    })
