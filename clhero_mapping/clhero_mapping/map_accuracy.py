"""A map measured against the world it was made in (docs/mapping.md "Measured").

The truth is the world's own geometry: every box of terrain (terrain.py's pieces) that crosses
the laser's plane, rasterised at the map's resolution; its wall cells are those of its outline
that face the free space the robot was in (the connected free cells around the start) within the
laser's reach of the trajectory. Precision: the share of the map's occupied cells within one cell
(the eight around) of a wall cell. Recall: the share of the wall cells with an occupied map cell
within one cell. The trajectory's error is the SLAM's keyframe poses against the ground truth at
the same stamps.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Sequence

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


def free_space_around(obstacles: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The free cells connected (4-neighbours) to the start cell."""
    free = np.zeros_like(obstacles)
    rows, columns = obstacles.shape
    queue = deque([start])
    free[start] = True
    while queue:
        row, column = queue.popleft()
        for next_row, next_column in ((row + 1, column), (row - 1, column), (row, column + 1), (row, column - 1)):
            if 0 <= next_row < rows and 0 <= next_column < columns and not obstacles[next_row, next_column] \
                    and not free[next_row, next_column]:
                free[next_row, next_column] = True
                queue.append((next_row, next_column))
    return free


def map_accuracy(occupancy: OccupancyMap, footprints: Sequence[Footprint], trajectory_xy: np.ndarray,
                 reach_m: float) -> MapAccuracy:
    """Precision and recall of the map's walls against the world's (see the module docstring)."""
    obstacles = rasterise(footprints, occupancy)
    start = occupancy.cell_of(float(trajectory_xy[0][0]), float(trajectory_xy[0][1]))
    free = free_space_around(obstacles, start)
    x, y = _cell_centres(occupancy)
    reached = np.zeros(obstacles.shape, dtype=bool)
    for px, py in trajectory_xy[::max(1, len(trajectory_xy) // 400)]:
        reached |= (x - px) ** 2 + (y - py) ** 2 <= reach_m ** 2
    walls = obstacles & _neighbourhood(free) & reached
    occupied = occupancy.cells == OCCUPIED
    near_walls = _neighbourhood(walls)
    near_occupied = _neighbourhood(occupied)
    occupied_count, wall_count = int(occupied.sum()), int(walls.sum())
    return MapAccuracy(precision=float((occupied & near_walls).sum() / max(1, occupied_count)),
                       recall=float((walls & near_occupied).sum() / max(1, wall_count)),
                       occupied_cells=occupied_count, wall_cells=wall_count)
