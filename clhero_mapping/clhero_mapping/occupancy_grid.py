"""The occupancy grid a map is, built from scans at known poses, and the pgm + yaml pair that
Nav2's map_server loads (its map_saver's format: trinary, 0 = occupied black, 254 = free white,
205 = unknown; `occupied_thresh` 0.65, `free_thresh` 0.196; the origin is the lower-left cell's
corner, the image's first row the map's top).

Each scan's beam marks the cells it crosses free and the cell of its end occupied, as log-odds
(the standard inverse sensor model); a beam with no return within range marks free cells up to
the range it is trusted to. Files are written atomically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import gtsam
import numpy as np
import yaml

from clhero_core.atomic_files import write_bytes_atomically, write_text_atomically

#: OccupancyGrid's values.
UNKNOWN, FREE, OCCUPIED = -1, 0, 100
#: Log-odds added for a cell a beam ends in and one it crosses.
HIT_LOG_ODDS = 0.85
MISS_LOG_ODDS = -0.4
#: A cell is occupied above this probability, free below the other (map_saver's thresholds).
OCCUPIED_THRESHOLD = 0.65
FREE_THRESHOLD = 0.25
#: The pgm's grey levels (map_saver's trinary mode), and the file's free threshold: below the
#: unknown grey's occupancy ((255 - 205) / 255 = 0.196), so that map_server reads 205 as unknown.
PGM_OCCUPIED, PGM_FREE, PGM_UNKNOWN = 0, 254, 205
FILE_FREE_THRESHOLD = 0.196


@dataclass
class OccupancyMap:
    """A grid of occupancy values (rows along y from origin_y, columns along x)."""

    resolution_m: float
    origin_xy_m: tuple[float, float]
    cells: np.ndarray  # int8: UNKNOWN, FREE or OCCUPIED

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        """(row, column) of the cell holding (x, y)."""
        return (int(math.floor((y - self.origin_xy_m[1]) / self.resolution_m)),
                int(math.floor((x - self.origin_xy_m[0]) / self.resolution_m)))

    def centres(self, value: int) -> np.ndarray:
        """The centres (x, y) of the cells holding value (N x 2) [m]."""
        rows, columns = np.nonzero(self.cells == value)
        return np.column_stack((self.origin_xy_m[0] + (columns + 0.5) * self.resolution_m,
                                self.origin_xy_m[1] + (rows + 0.5) * self.resolution_m))


def build_map(scans: Iterable[tuple[gtsam.Pose2, np.ndarray, np.ndarray]], resolution_m: float,
              max_range_m: float, margin_m: float = 1.0) -> OccupancyMap:
    """The grid of scans given as (sensor pose in the map, beam angles [rad], ranges [m]: +inf
    for no return within max_range_m; readings beyond it or not finite otherwise are dropped).
    Each beam counts once in each cell it crosses (free) and once in the cell it ends in (occupied)."""
    beams = []
    for pose, angles, ranges in scans:
        ranges = np.asarray(ranges, dtype=np.float64)
        no_return = np.isposinf(ranges)
        usable = (np.isfinite(ranges) & (ranges <= max_range_m)) | no_return
        reach = np.where(no_return, max_range_m, ranges)[usable]
        directions = np.asarray(angles)[usable] + pose.theta()
        ends = np.column_stack((pose.x() + reach * np.cos(directions), pose.y() + reach * np.sin(directions)))
        beams.append((np.array([pose.x(), pose.y()]), ends, ~no_return[usable]))
    if not beams:
        raise ValueError("no scans to build a map from")
    every_end = np.vstack([ends for _, ends, _ in beams] + [origin[None, :] for origin, _, _ in beams])
    low, high = every_end.min(axis=0) - margin_m, every_end.max(axis=0) + margin_m
    shape = (int(math.ceil((high[1] - low[1]) / resolution_m)), int(math.ceil((high[0] - low[0]) / resolution_m)))
    log_odds, seen = np.zeros(shape), np.zeros(shape, dtype=bool)
    for origin, ends, hits in beams:
        _add_scan(log_odds, seen, origin, ends, hits, low, resolution_m)
    probability = 1.0 / (1.0 + np.exp(-np.clip(log_odds, -50.0, 50.0)))  # beyond: 0 or 1 to the float
    cells = np.full(shape, UNKNOWN, dtype=np.int8)
    cells[seen & (probability < FREE_THRESHOLD)] = FREE
    cells[seen & (probability > OCCUPIED_THRESHOLD)] = OCCUPIED
    return OccupancyMap(resolution_m, (float(low[0]), float(low[1])), cells)


def _add_scan(log_odds: np.ndarray, seen: np.ndarray, origin: np.ndarray, ends: np.ndarray, hits: np.ndarray,
              low: np.ndarray, resolution_m: float) -> None:
    """One scan's beams into the log-odds: samples along each beam half a cell apart; each beam
    counts once per cell, its own end cell (where it hit) excepted."""
    if len(ends) == 0:
        return
    columns = log_odds.shape[1]
    lengths = np.linalg.norm(ends - origin, axis=1)
    steps = np.maximum(1, np.ceil(lengths / (0.5 * resolution_m)).astype(int))
    beam = np.repeat(np.arange(len(ends)), steps)
    fraction = (np.arange(len(beam)) - np.repeat(np.cumsum(steps) - steps, steps)) / np.repeat(steps, steps)
    crossed = _cells(origin + (ends[beam] - origin) * fraction[:, None], low, resolution_m)
    end_cells = _cells(ends, low, resolution_m)
    keys = np.unique(beam * log_odds.size + crossed[:, 0] * columns + crossed[:, 1])
    owner, cell = keys // log_odds.size, keys % log_odds.size
    own_end = end_cells[owner, 0] * columns + end_cells[owner, 1]
    free = cell[~(hits[owner] & (cell == own_end))]
    np.add.at(log_odds.ravel(), free, MISS_LOG_ODDS)
    hit_cells = end_cells[hits, 0] * columns + end_cells[hits, 1]
    np.add.at(log_odds.ravel(), hit_cells, HIT_LOG_ODDS)
    seen.ravel()[free] = True
    seen.ravel()[hit_cells] = True


def _cells(points: np.ndarray, low: np.ndarray, resolution_m: float) -> np.ndarray:
    """(row, column) of each point."""
    return np.column_stack((np.floor((points[:, 1] - low[1]) / resolution_m),
                            np.floor((points[:, 0] - low[0]) / resolution_m))).astype(int)


def save_map(occupancy: OccupancyMap, stem: Path) -> tuple[Path, Path]:
    """Write stem.pgm and stem.yaml (map_server's pair), each atomically; returns their paths."""
    image = np.full(occupancy.cells.shape, PGM_UNKNOWN, dtype=np.uint8)
    image[occupancy.cells == FREE] = PGM_FREE
    image[occupancy.cells == OCCUPIED] = PGM_OCCUPIED
    image = image[::-1]  # the image's first row is the map's top
    rows, columns = image.shape
    pgm, description = stem.with_suffix(".pgm"), stem.with_suffix(".yaml")
    write_bytes_atomically(pgm, f"P5\n# CLHeRo map (clhero_mapping)\n{columns} {rows}\n255\n".encode() + image.tobytes())
    write_text_atomically(description, yaml.safe_dump({
        "image": pgm.name, "mode": "trinary", "resolution": float(occupancy.resolution_m),
        "origin": [float(occupancy.origin_xy_m[0]), float(occupancy.origin_xy_m[1]), 0.0], "negate": 0,
        "occupied_thresh": OCCUPIED_THRESHOLD, "free_thresh": FILE_FREE_THRESHOLD}, sort_keys=False))
    return pgm, description


def load_map(description: Path) -> OccupancyMap:
    """A map_server pair (trinary, as save_map writes it) read back."""
    settings = yaml.safe_load(Path(description).read_text())
    data = (Path(description).parent / settings["image"]).read_bytes()
    fields, position = [], 0
    while len(fields) < 4:  # magic, width, height, maxval, comments skipped
        line_end = data.index(b"\n", position)
        line = data[position:line_end]
        position = line_end + 1
        if not line.startswith(b"#"):
            fields += line.split()
    if fields[0] != b"P5":
        raise ValueError(f"{settings['image']}: not a binary pgm")
    columns, rows = int(fields[1]), int(fields[2])
    image = np.frombuffer(data[position:position + rows * columns], dtype=np.uint8).reshape(rows, columns)[::-1]
    occupancy = 1.0 - image / 255.0 if not settings.get("negate", 0) else image / 255.0
    cells = np.full(image.shape, UNKNOWN, dtype=np.int8)
    cells[occupancy > settings["occupied_thresh"]] = OCCUPIED
    cells[occupancy < settings["free_thresh"]] = FREE
    origin = settings["origin"]
    return OccupancyMap(float(settings["resolution"]), (float(origin[0]), float(origin[1])), cells)
