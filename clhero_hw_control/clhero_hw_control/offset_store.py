"""The legs' homing offsets on disk: written whole or not at all, read back at start-up.

The EPOS2's encoders are incremental: at power-up a drive counts from 0 wherever its leg is.
The offset mode (thesis 7.5) declares each leg's angle once; the resulting offsets are kept in a
JSON file so that a restart of the interface (or of the PC) keeps the homing while the drives
stay powered. A power cycle of the drives makes them stale: home again.

    {"format": 1, "offsets_rad": {"1": 0.25, ...}, "leg_nodes": [6, 5, 4, 3, 2, 1],
     "mirrored_nodes": [1, 3, 5], "written": "2026-12-15T10:00:00Z"}

Offsets saved for another wiring are refused (they belong to other drives).
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Optional

from clhero_gait_controller.atomic_files import write_json_atomically
from clhero_gait_controller.robot_geometry import LEG_IDS, NUMBER_OF_LEGS

from .drive_commands import DriveWiring

FORMAT_VERSION = 1


class OffsetFileError(ValueError):
    """An offsets file that cannot be used (the message says why and where)."""


def default_offsets_path() -> Path:
    """$XDG_STATE_HOME/clhero/leg_offsets.json (~/.local/state/clhero/leg_offsets.json)."""
    state_home = os.environ.get("XDG_STATE_HOME") or str(Path.home() / ".local" / "state")
    return Path(state_home) / "clhero" / "leg_offsets.json"


def load_offsets(path: Optional[Path], wiring: DriveWiring) -> list[float]:
    """The six offsets [rad] (index = leg - 1); zeros when there is no file (or no path)."""
    if path is None or not Path(path).exists():
        return [0.0] * NUMBER_OF_LEGS
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as error:
        raise OffsetFileError(f"{path}: unreadable ({error})") from error
    if not isinstance(data, dict) or data.get("format") != FORMAT_VERSION:
        raise OffsetFileError(f"{path}: not a format-{FORMAT_VERSION} offsets file")
    if list(data.get("leg_nodes", [])) != list(wiring.leg_nodes) or \
            sorted(data.get("mirrored_nodes", [])) != sorted(wiring.mirrored_nodes):
        raise OffsetFileError(f"{path}: written for leg_nodes {data.get('leg_nodes')} / mirrored "
                              f"{data.get('mirrored_nodes')}, not this wiring ({list(wiring.leg_nodes)} / "
                              f"{list(wiring.mirrored_nodes)}): home the legs again")
    offsets = data.get("offsets_rad")
    if not isinstance(offsets, dict):
        raise OffsetFileError(f"{path}: offsets_rad missing")
    values = []
    for leg in LEG_IDS:
        value = offsets.get(str(leg), 0.0)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise OffsetFileError(f"{path}: offset of leg {leg} is not a finite number: {value!r}")
        values.append(float(value))
    return values


def save_offsets(path: Path, offsets: list[float], wiring: DriveWiring) -> None:
    """Write the six offsets atomically (a crash mid-write leaves the previous file)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_json_atomically(Path(path), {
        "format": FORMAT_VERSION,
        "offsets_rad": {str(leg): offsets[leg - 1] for leg in LEG_IDS},
        "leg_nodes": list(wiring.leg_nodes),
        "mirrored_nodes": sorted(wiring.mirrored_nodes),
        "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    })
