"""A map measured against the world it was made in (docs/mapping.md "Measured").

The truth is the world's own geometry: every box of terrain (terrain.py's pieces) that crosses
the laser's plane, rasterised at the map's resolution. What a perfect mapper could have mapped are
the wall cells the laser saw: the first obstacle cell along each beam, cast through the rasterised
world from the laser's true poses over the scan's angles and range (occlusion counts: a wall
behind another, or never in the field of view, is not expected). Precision: the share of the map's
occupied cells within one cell (the eight around) of an obstacle's outline. Recall: the share of
the seen wall cells with an occupied map cell within one cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import gtsam
import numpy as np

from .occupancy_grid import OCCUPIED, OccupancyMap


@dataclass(frozen=True)
class Footprint:
    """A box's outline in the plane: centre (x, y), half sizes, yaw [rad]."""

    centre: tuple[float, float]
    half_size: tuple[float, float]
    yaw_rad: float


@dataclass(frozen=True)
class MapAccuracy:
    precision: float
    recall: float
    occupied_cells: int
    wall_cells: int


def _cell_centres(occupancy: OccupancyMap) -> tuple[np.ndarray, np.ndarray]:
    rows, columns = occupancy.cells.shape
    xs = occupancy.origin_xy_m[0] + (np.arange(columns) + 0.5) * occupancy.resolution_m
    ys = occupancy.origin_xy_m[1] + (np.arange(rows) + 0.5) * occupancy.resolution_m
    return np.meshgrid(xs, ys)


def rasterise(footprints: Sequence[Footprint], like: OccupancyMap) -> np.ndarray:
    """The cells (of a grid like `like`) whose centre lies in any footprint (bool)."""
    x, y = _cell_centres(like)
    inside = np.zeros(like.cells.shape, dtype=bool)
    for footprint in footprints:
        dx, dy = x - footprint.centre[0], y - footprint.centre[1]
        cos, sin = math.cos(footprint.yaw_rad), math.sin(footprint.yaw_rad)
        along, across = cos * dx + sin * dy, -sin * dx + cos * dy
        inside |= (np.abs(along) <= footprint.half_size[0]) & (np.abs(across) <= footprint.half_size[1])
    return inside


def _neighbourhood(cells: np.ndarray, reach: int = 1) -> np.ndarray:
    """The cells within `reach` cells (the eight around, and further) of a True cell."""
    grown = cells.copy()
    rows, columns = cells.shape
    for d_row in range(-reach, reach + 1):
        for d_column in range(-reach, reach + 1):
            shifted = np.zeros_like(cells)
            shifted[max(0, d_row):rows + min(0, d_row), max(0, d_column):columns + min(0, d_column)] = \
                cells[max(0, -d_row):rows + min(0, -d_row), max(0, -d_column):columns + min(0, -d_column)]
            grown |= shifted
    return grown


def outline(obstacles: np.ndarray) -> np.ndarray:
    """The obstacle cells next to a free one: the faces a laser can hit."""
    return obstacles & _neighbourhood(~obstacles)


def seen_walls(obstacles: np.ndarray, like: OccupancyMap, laser_poses: Sequence[gtsam.Pose2],
               beam_angles_rad: np.ndarray, max_range_m: float) -> np.ndarray:
    """The obstacle cells a perfect laser at these poses hits first along its beams (bool)."""
    resolution = like.resolution_m
    rows, columns = obstacles.shape
    distances = np.arange(0.5 * resolution, max_range_m, 0.5 * resolution)
    seen = np.zeros_like(obstacles)
    for pose in laser_poses:
        directions = beam_angles_rad + pose.theta()
        xs = pose.x() + np.outer(np.cos(directions), distances)
        ys = pose.y() + np.outer(np.sin(directions), distances)
        row = np.floor((ys - like.origin_xy_m[1]) / resolution).astype(int)
        column = np.floor((xs - like.origin_xy_m[0]) / resolution).astype(int)
        inside = (row >= 0) & (row < rows) & (column >= 0) & (column < columns)
        blocked = np.zeros(row.shape, dtype=bool)
        blocked[inside] = obstacles[row[inside], column[inside]]
        hits = blocked.any(axis=1)
        first = np.argmax(blocked, axis=1)[hits]
        beams = np.nonzero(hits)[0]
        seen[row[beams, first], column[beams, first]] = True
    return seen


def map_accuracy(occupancy: OccupancyMap, footprints: Sequence[Footprint], laser_poses: Sequence[gtsam.Pose2],
                 beam_angles_rad: np.ndarray, max_range_m: float) -> MapAccuracy:
    """Precision and recall of the map's walls against the world's (see the module docstring):
    laser_poses, the laser's true poses (a sample of the scans'), with the scan's beam angles."""
    obstacles = rasterise(footprints, occupancy)
    walls = seen_walls(obstacles, occupancy, laser_poses, np.asarray(beam_angles_rad, dtype=np.float64), max_range_m)
    occupied = occupancy.cells == OCCUPIED
    near_faces = _neighbourhood(outline(obstacles))
    near_occupied = _neighbourhood(occupied)
    occupied_count, wall_count = int(occupied.sum()), int(walls.sum())
    return MapAccuracy(precision=float((occupied & near_faces).sum() / max(1, occupied_count)),
                       recall=float((walls & near_occupied).sum() / max(1, wall_count)),
                       occupied_cells=occupied_count, wall_cells=wall_count)
