"""Terrain worlds as data: flat ground, a slope, a step or stairs, uneven ground, scattered obstacles,
the test bench's treadmill.

One concept: the ground a simulated run walks on, as parameters and pieces.

Each world is a small frozen dataclass of parameters (SI units, angles in degrees where the name
says so) whose `pieces()` are the terrain as data: boxes (TerrainBox: centre, half sizes, pitch,
yaw) and heightfields (TerrainField). robot_model puts them next to the floor plane with
mujoco.MjSpec, and `ground_height(x, y)` is computed from the same pieces, so the two cannot
disagree. The robot always starts at the origin facing +x, on flat floor: every
feature begins `start_m` ahead of the chassis' centre (far enough for the standing robot's front
legs), so the same start-up (stand up, position the tripods) works in every world.

A world is named by a spec: a kind (`flat`, `slope`, `step`, `stairs`, `uneven`, `obstacles`,
`treadmill`: the test bench's belt; `indoor` and `corridor`: the buildings chapter 10 maps),
optionally with parameters: `slope:angle_deg=20,friction=1.1`, `step:height_m=0.1`. `parse_world`
turns a spec into a world and refuses unknown kinds, unknown parameters and values out of range
with a message that lists what is allowed. Each kind with its default parameters is
shipped as a model file (models/worlds/).

Terrain geoms collide with the legs and the chassis like the floor does (conaffinity 3), and the
whole leg arc collides in a terrain world (an edge can meet any part of the C, not only the part
that reaches flat floor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import cached_property
from typing import ClassVar, Optional, Union

import numpy as np

#: The nearest a feature may begin ahead of the robot's start [m]: past the standing robot's front
#: leg tips (hips 0.235 m ahead, the C reaching 0.16 m further), so it starts on flat floor.
MIN_FEATURE_START_M = 0.45
#: Width of the terrain features across the walking direction [m] (the robot is 0.68 m wide).
FEATURE_WIDTH_M = 2.0
#: Length of the flat top after a slope or the last step [m].
PLATEAU_LENGTH_M = 1.5
#: Thickness of the slope's box below its surface [m].
SLOPE_THICKNESS_M = 0.05
#: A walk is across a feature when the chassis centre is this far onto its top (or this far
#: before the end of a rough field) [m]; on flat floor, at FLAT_GOAL_X_M.
ACROSS_M = 0.5
FLAT_GOAL_X_M = 1.5
#: Thickness of a heightfield's base below its lowest point [m] (MuJoCo's hfield size[3]).
FIELD_BASE_M = 0.02


@dataclass(frozen=True)
class TerrainBox:
    """A box of terrain: centre and half sizes [m], turned by pitch about y, then yaw about z [rad]."""

    name: str
    centre: tuple[float, float, float]
    half_size: tuple[float, float, float]
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0
    #: Sliding friction of its surface (None: the floor's).
    friction: Optional[float] = None

    def rotation(self) -> np.ndarray:
        """World-from-box rotation matrix (yaw after pitch)."""
        cp, sp, cy, sy = math.cos(self.pitch_rad), math.sin(self.pitch_rad), math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        pitch = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        yaw = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        return yaw @ pitch

    def quaternion(self) -> tuple[float, float, float, float]:
        """(w, x, y, z) of rotation(): the yaw quaternion times the pitch quaternion."""
        cp, sp = math.cos(0.5 * self.pitch_rad), math.sin(0.5 * self.pitch_rad)
        cy, sy = math.cos(0.5 * self.yaw_rad), math.sin(0.5 * self.yaw_rad)
        return cy * cp, -sy * sp, cy * sp, sy * cp

    @cached_property
    def _box_from_world(self) -> tuple[tuple[float, float, float], ...]:
        """rotation().T as plain floats, computed once: ground_height asks every box at every point."""
        return tuple(tuple(float(value) for value in row) for row in self.rotation().T)

    def top_height(self, x: float, y: float) -> Optional[float]:
        """Height of the box's top face above (x, y), or None where the face is not above it."""
        half_x, half_y, half_z = self.half_size
        dx, dy, dz = x - self.centre[0], y - self.centre[1], -self.centre[2]
        (ax, ay, az), (bx, by, bz), (cx, cy, cz) = self._box_from_world
        offset = (ax * dx + ay * dy + az * dz, bx * dx + by * dy + bz * dz, cx * dx + cy * dy + cz * dz)
        up = (az, bz, cz)  # the world's z in the box frame
        height = (half_z - offset[2]) / up[2]
        local_x, local_y = offset[0] + height * up[0], offset[1] + height * up[1]
        if abs(local_x) <= half_x + 1e-12 and abs(local_y) <= half_y + 1e-12:
            return height
        return None


@dataclass(frozen=True, eq=False)
class TerrainField:
    """A heightfield: heights in [0, 1] times `amplitude_m`, rows along y (from -y), columns along x,
    spanning 2 half_length_m x 2 half_width_m around (centre_x_m, 0) on the floor."""

    name: str
    centre_x_m: float
    half_length_m: float
    half_width_m: float
    amplitude_m: float
    heights: np.ndarray

    def top_height(self, x: float, y: float) -> Optional[float]:
        """Bilinear height of the field (MuJoCo's own triangulation differs by < 1 cell's slope)."""
        rows, columns = self.heights.shape
        u = (x - self.centre_x_m + self.half_length_m) / (2.0 * self.half_length_m) * (columns - 1)
        v = (y + self.half_width_m) / (2.0 * self.half_width_m) * (rows - 1)
        if not (0.0 <= u <= columns - 1 and 0.0 <= v <= rows - 1):
            return None
        column, row = min(int(u), columns - 2), min(int(v), rows - 2)
        du, dv = u - column, v - row
        patch = self.heights[row:row + 2, column:column + 2]
        value = (patch[0, 0] * (1 - du) * (1 - dv) + patch[0, 1] * du * (1 - dv)
                 + patch[1, 0] * (1 - du) * dv + patch[1, 1] * du * dv)
        return float(value) * self.amplitude_m


TerrainPiece = Union[TerrainBox, TerrainField]


@dataclass(frozen=True)
class FlatWorld:
    """The floor plane alone."""

    kind: ClassVar[str] = "flat"
    #: The parameters' ranges, inclusive (check() refuses a world outside them).
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {}

    def pieces(self) -> list[TerrainPiece]:
        """The terrain on the floor (none: the floor alone)."""
        return list(self._pieces)

    @cached_property
    def _pieces(self) -> tuple[TerrainPiece, ...]:
        """Built once per world: ground_height asks for them at every point it is given."""
        return tuple(self.build_pieces())

    def build_pieces(self) -> list[TerrainPiece]:
        return []

    def ground_height(self, x: float, y: float) -> float:
        """Height of the ground surface at (x, y) [m]: the highest piece above it, else the floor (0)."""
        heights = [height for piece in self._pieces if (height := piece.top_height(x, y)) is not None]
        return max(heights + [0.0])

    def check(self) -> None:
        """Raise ValueError when a parameter is out of its range."""
        for name, (low, high) in self.RANGES.items():
            _in_range(name, getattr(self, name), low, high)

    @property
    def goal_x_m(self) -> float:
        """Where a walk across this world is done (past its feature) [m of world x]."""
        return FLAT_GOAL_X_M


@dataclass(frozen=True)
class SlopeWorld(FlatWorld):
    """A ramp rising at angle_deg over length_m (along its surface), then a flat top."""

    kind: ClassVar[str] = "slope"
    angle_deg: float = 15.0
    length_m: float = 1.2
    friction: float = 0.9
    start_m: float = 0.6
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "angle_deg": (0.5, 60.0),
        "length_m": (0.1, 10.0),
        "friction": (0.05, 5.0),
        "start_m": (MIN_FEATURE_START_M, 10.0),
    }

    @property
    def top_height_m(self) -> float:
        return self.length_m * math.sin(math.radians(self.angle_deg))

    @property
    def top_start_m(self) -> float:
        return self.start_m + self.length_m * math.cos(math.radians(self.angle_deg))

    def build_pieces(self) -> list[TerrainPiece]:
        angle = math.radians(self.angle_deg)
        normal = (-math.sin(angle), math.cos(angle))
        mid_surface = (self.start_m + 0.5 * self.length_m * math.cos(angle), 0.5 * self.top_height_m)
        centre = (mid_surface[0] - 0.5 * SLOPE_THICKNESS_M * normal[0], 0.0,
                  mid_surface[1] - 0.5 * SLOPE_THICKNESS_M * normal[1])
        top = self.top_height_m
        return [
            TerrainBox("slope", centre, (0.5 * self.length_m, 0.5 * FEATURE_WIDTH_M, 0.5 * SLOPE_THICKNESS_M),
                       pitch_rad=-angle, friction=self.friction),
            TerrainBox("slope_top", (self.top_start_m + 0.5 * PLATEAU_LENGTH_M, 0.0, 0.5 * top),
                       (0.5 * PLATEAU_LENGTH_M, 0.5 * FEATURE_WIDTH_M, 0.5 * top), friction=self.friction),
        ]

    @property
    def goal_x_m(self) -> float:
        return self.top_start_m + ACROSS_M


@dataclass(frozen=True)
class StepWorld(FlatWorld):
    """A single step up of height_m (its top depth_m long), or `count` such steps (stairs)."""

    kind: ClassVar[str] = "step"
    height_m: float = 0.10
    depth_m: float = PLATEAU_LENGTH_M
    count: int = 1
    start_m: float = 0.5
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "height_m": (0.005, 0.5),
        "depth_m": (0.05, 10.0),
        "count": (1, 20),
        "start_m": (MIN_FEATURE_START_M, 10.0),
    }

    def _treads(self) -> list[tuple[float, float, float]]:
        """(begin x, end x, top height) of each tread; the last is a landing PLATEAU_LENGTH_M deep."""
        treads = []
        for index in range(self.count):
            begin = self.start_m + index * self.depth_m
            end = begin + (self.depth_m if index < self.count - 1 else max(self.depth_m, PLATEAU_LENGTH_M))
            treads.append((begin, end, (index + 1) * self.height_m))
        return treads

    def build_pieces(self) -> list[TerrainPiece]:
        # Each tread is a box from the floor up (solid stairs: no gap under a tread to catch a leg).
        return [TerrainBox(f"step_{index}", (0.5 * (begin + end), 0.0, 0.5 * top),
                           (0.5 * (end - begin), 0.5 * FEATURE_WIDTH_M, 0.5 * top))
                for index, (begin, end, top) in enumerate(self._treads())]

    @property
    def top_height_m(self) -> float:
        return self.count * self.height_m

    @property
    def goal_x_m(self) -> float:
        begin, _, _ = self._treads()[-1]
        return begin + ACROSS_M


@dataclass(frozen=True)
class StairsWorld(StepWorld):
    """Stairs: StepWorld with several steps (defaults: three 6 cm steps, 0.4 m deep)."""

    kind: ClassVar[str] = "stairs"
    height_m: float = 0.06
    depth_m: float = 0.4
    count: int = 3


@dataclass(frozen=True)
class UnevenWorld(FlatWorld):
    """Rough ground: a MuJoCo heightfield of smoothed, seeded noise up to amplitude_m high.

    It begins start_m ahead and rises from 0 over its first ramp_m, so the robot walks onto it."""

    kind: ClassVar[str] = "uneven"
    amplitude_m: float = 0.05
    seed: int = 1
    length_m: float = 3.0
    cell_m: float = 0.04
    smoothing_cells: int = 3
    ramp_m: float = 0.3
    start_m: float = 0.5
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "amplitude_m": (0.001, 0.3),
        "seed": (0, 2 ** 31 - 1),
        "length_m": (0.5, 20.0),
        "cell_m": (0.01, 0.5),
        "smoothing_cells": (0, 20),
        "start_m": (MIN_FEATURE_START_M, 10.0),
    }

    def check(self) -> None:
        super().check()
        _in_range("ramp_m", self.ramp_m, 0.0, self.length_m / 2)

    @property
    def grid_shape(self) -> tuple[int, int]:
        """(rows along y, columns along x) of the heightfield."""
        return (int(round(FEATURE_WIDTH_M / self.cell_m)) + 1, int(round(self.length_m / self.cell_m)) + 1)

    def elevation(self) -> np.ndarray:
        """Heights in [0, 1] (times amplitude_m), rows along y, columns along x; 0 at the entry."""
        rows, columns = self.grid_shape
        noise = np.random.default_rng(self.seed).uniform(0.0, 1.0, size=(rows, columns))
        width = 2 * self.smoothing_cells + 1
        if self.smoothing_cells:
            kernel = np.ones(width) / width
            padded = np.pad(noise, self.smoothing_cells, mode="edge")
            padded = np.apply_along_axis(lambda row: np.convolve(row, kernel, mode="same"), 1, padded)
            padded = np.apply_along_axis(lambda column: np.convolve(column, kernel, mode="same"), 0, padded)
            noise = padded[self.smoothing_cells:-self.smoothing_cells, self.smoothing_cells:-self.smoothing_cells]
        noise = (noise - noise.min()) / max(noise.max() - noise.min(), 1e-12)
        x = np.arange(columns) * self.cell_m
        ramp = np.clip(x / self.ramp_m, 0.0, 1.0) if self.ramp_m > 0.0 else np.ones(columns)
        heights = noise * ramp[np.newaxis, :]
        heights[:, 0] = 0.0  # the entry edge is flush with the floor; 0 and 1 fix MuJoCo's normalisation
        heights.flat[np.argmax(heights)] = 1.0
        return heights

    def build_pieces(self) -> list[TerrainPiece]:
        return [TerrainField("uneven", self.start_m + 0.5 * self.length_m, 0.5 * self.length_m,
                             0.5 * FEATURE_WIDTH_M, self.amplitude_m, self.elevation())]

    @property
    def goal_x_m(self) -> float:
        return self.start_m + self.length_m - ACROSS_M


@dataclass(frozen=True)
class ObstaclesWorld(FlatWorld):
    """Boxes scattered (seeded) over a field: each up to max_height_m high, size_m wide, any yaw."""

    kind: ClassVar[str] = "obstacles"
    count: int = 14
    max_height_m: float = 0.06
    size_m: float = 0.12
    seed: int = 1
    length_m: float = 2.5
    start_m: float = 0.6
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "count": (0, 500),
        "max_height_m": (0.002, 0.3),
        "size_m": (0.01, 1.0),
        "seed": (0, 2 ** 31 - 1),
        "length_m": (0.2, 20.0),
        "start_m": (MIN_FEATURE_START_M, 10.0),
    }

    def build_pieces(self) -> list[TerrainPiece]:
        generator = np.random.default_rng(self.seed)
        half_width = 0.5 * FEATURE_WIDTH_M * 0.5  # within the robot's lane and its neighbours
        boxes = []
        for index in range(self.count):
            x = self.start_m + generator.uniform(0.0, self.length_m)
            y = generator.uniform(-half_width, half_width)
            yaw = generator.uniform(0.0, math.pi)
            half = 0.5 * self.size_m * generator.uniform(0.5, 1.0)
            height = self.max_height_m * generator.uniform(0.4, 1.0)
            boxes.append(TerrainBox(f"obstacle_{index}", (x, y, 0.5 * height), (half, half, 0.5 * height),
                                    yaw_rad=yaw))
        return boxes

    @property
    def goal_x_m(self) -> float:
        return self.start_m + self.length_m


@dataclass(frozen=True)
class TreadmillWorld(FlatWorld):
    """The thesis' test bench (ch. 11): a belt the robot walks on, centred on the origin, moving
    towards -x at the speed its motor is set to (clhero_sim_control.treadmill), between the bench's
    side barriers. walking_length_m and width_m are the span between the drum and the roller and
    the belt's width (11.1.2: 2 m and 1 m); the moving strip is strip_length_m long, so a run may
    carry the robot back by about half of it before the strip's front end arrives."""

    kind: ClassVar[str] = "treadmill"
    walking_length_m: float = 2.0
    width_m: float = 1.0
    strip_length_m: float = 60.0
    friction: float = 1.0  # rubber (11.1.2)
    max_speed_mps: float = 2.0  # the bench's top speed (eq. 11.13)
    acceleration_mps2: float = 2.0  # its motor's design acceleration (11.1.3)
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "walking_length_m": (1.0, 10.0),
        "width_m": (0.8, 3.0),
        "strip_length_m": (10.0, 400.0),
        "friction": (0.05, 5.0),
        "max_speed_mps": (0.1, 5.0),
        "acceleration_mps2": (0.1, 20.0),
    }

    def ground_height(self, x: float, y: float) -> float:
        on_strip = abs(x) <= 0.5 * self.strip_length_m and abs(y) <= 0.5 * self.width_m
        return BELT_TOP_M if on_strip else 0.0

    @property
    def goal_x_m(self) -> float:
        return 0.0  # the robot is kept at the bench's centre


#: Height of the belt's top surface above the floor [m] (the strip's thickness).
BELT_TOP_M = 0.01

#: The mapping worlds' walls (thesis 10.3): thickness and height [m] (far above the laser's plane).
WALL_THICKNESS_M = 0.1
WALL_HEIGHT_M = 1.0


def wall(name: str, start: tuple[float, float], end: tuple[float, float], height_m: float = WALL_HEIGHT_M,
         thickness_m: float = WALL_THICKNESS_M, base_m: float = 0.0, pitch_rad: float = 0.0) -> TerrainBox:
    """A straight wall from start to end (x, y) [m] on the floor (or standing on base_m), its ends
    reaching half a thickness past both points so that walls meeting at a corner close it."""
    (x0, y0), (x1, y1) = start, end
    length = math.hypot(x1 - x0, y1 - y0)
    return TerrainBox(name, (0.5 * (x0 + x1), 0.5 * (y0 + y1), base_m + 0.5 * height_m),
                      (0.5 * (length + thickness_m), 0.5 * thickness_m, 0.5 * height_m),
                      pitch_rad=pitch_rad, yaw_rad=math.atan2(y1 - y0, x1 - x0))


def walls_along(name: str, points: list[tuple[float, float]], gaps: list[tuple[float, float]] = ()) -> list[TerrainBox]:
    """The walls of a polyline through points, with the openings `gaps` ((begin, end) distances
    along the whole polyline [m]: doorways) left out."""
    pieces, travelled = [], 0.0
    for index, (start, end) in enumerate(zip(points, points[1:])):
        length = math.hypot(end[0] - start[0], end[1] - start[1])
        cuts = sorted((max(0.0, begin - travelled), min(length, stop - travelled)) for begin, stop in gaps
                      if stop > travelled and begin < travelled + length)
        solid, position = [], 0.0
        for begin, stop in cuts:
            if begin > position:
                solid.append((position, begin))
            position = max(position, stop)
        if position < length:
            solid.append((position, length))
        for part, (begin, stop) in enumerate(solid):
            along = ((end[0] - start[0]) / length, (end[1] - start[1]) / length)
            pieces.append(wall(f"{name}_{index}_{part}", (start[0] + begin * along[0], start[1] + begin * along[1]),
                               (start[0] + stop * along[0], start[1] + stop * along[1])))
        travelled += length
    return pieces


@dataclass(frozen=True)
class IndoorWorld(FlatWorld):
    """A building's ground floor like the one chapter 10 maps (10.3, the CAR building): a hall the
    robot starts in, a long corridor leaving it ahead (+x) with doors in its walls, a short one
    leaving it to the left (+y) into a room, furniture in the hall and the room. Walls 1 m high,
    0.1 m thick; the doors are niches 0.9 m wide and 0.2 m deep (closed doors in their frames, as a laser
    sees them), which keep a long corridor from looking the same all along it."""

    kind: ClassVar[str] = "indoor"
    hall_length_m: float = 8.0
    hall_width_m: float = 6.0
    long_corridor_m: float = 20.0
    short_corridor_m: float = 8.0
    corridor_width_m: float = 2.0
    room_length_m: float = 6.0
    room_depth_m: float = 5.0
    door_spacing_m: float = 3.0
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "hall_length_m": (4.0, 30.0),
        "hall_width_m": (4.0, 30.0),
        "long_corridor_m": (2.0, 100.0),
        "short_corridor_m": (2.0, 100.0),
        "corridor_width_m": (1.2, 5.0),
        "room_length_m": (3.0, 30.0),
        "room_depth_m": (3.0, 30.0),
        "door_spacing_m": (1.5, 50.0),
    }
    #: Where the hall begins behind the start [m], and the short corridor's offset from the hall's west end.
    HALL_BEHIND_M: ClassVar[float] = 2.0
    SHORT_CORRIDOR_OFFSET_M: ClassVar[float] = 3.0
    DOOR_WIDTH_M: ClassVar[float] = 0.9
    #: How far a door stands back from its wall's centre line [m] (a door in its frame).
    DOOR_DEPTH_M: ClassVar[float] = 0.2

    def check(self) -> None:
        super().check()
        _in_range("corridor_width_m", self.corridor_width_m, 1.2, min(self.hall_width_m, self.hall_length_m) - 1.0)

    @property
    def hall_east_m(self) -> float:
        return self.hall_length_m - self.HALL_BEHIND_M

    @property
    def short_corridor_x_m(self) -> tuple[float, float]:
        west = -self.HALL_BEHIND_M + min(self.SHORT_CORRIDOR_OFFSET_M, self.hall_length_m - self.corridor_width_m - 0.5)
        return west, west + self.corridor_width_m

    def build_pieces(self) -> list[TerrainPiece]:
        half_hall, half_corridor = 0.5 * self.hall_width_m, 0.5 * self.corridor_width_m
        west, east = -self.HALL_BEHIND_M, self.hall_east_m
        corridor_end = east + self.long_corridor_m
        short_west, short_east = self.short_corridor_x_m
        room_south = half_hall + self.short_corridor_m
        room_west = 0.5 * (short_west + short_east) - 0.5 * self.room_length_m
        room_east = room_west + self.room_length_m
        door = 0.5 * self.DOOR_WIDTH_M
        pieces: list[TerrainPiece] = []
        # the hall's outline, from the long corridor's right wall round to its left one
        pieces += walls_along("hall", [(east, -half_corridor), (east, -half_hall), (west, -half_hall),
                                       (west, half_hall), (short_west, half_hall)])
        pieces += walls_along("hall_north", [(short_east, half_hall), (east, half_hall), (east, half_corridor)])
        # the long corridor, its doors alternating sides, and its end
        doors = [self.door_spacing_m * (index + 1) for index in range(int(self.long_corridor_m // self.door_spacing_m))
                 if self.door_spacing_m * (index + 1) + door < self.long_corridor_m]
        for side, sign, offset in (("right", -1.0, 0), ("left", 1.0, 1)):
            y = sign * half_corridor
            gaps = [(along - door, along + door) for number, along in enumerate(doors) if number % 2 == offset]
            pieces += walls_along(f"corridor_{side}", [(east, y), (corridor_end, y)], gaps)
            for number, (begin, stop) in enumerate(gaps):
                recess = y + sign * self.DOOR_DEPTH_M
                pieces.append(wall(f"door_{side}_{number}", (east + begin, recess), (east + stop, recess)))
                for edge in (begin, stop):  # the door frame's sides
                    pieces.append(wall(f"door_{side}_{number}_{int(edge == stop)}", (east + edge, y),
                                       (east + edge, recess)))
        pieces.append(wall("corridor_end", (corridor_end, -half_corridor), (corridor_end, half_corridor)))
        # the short corridor and the room at its end, its doorway in the middle of the room's south wall
        pieces += walls_along("short_corridor_west", [(short_west, half_hall), (short_west, room_south)])
        pieces += walls_along("short_corridor_east", [(short_east, half_hall), (short_east, room_south)])
        doorway = 0.5 * (short_west + short_east)
        pieces += walls_along("room", [(room_west, room_south), (room_west, room_south + self.room_depth_m),
                                       (room_east, room_south + self.room_depth_m), (room_east, room_south),
                                       (room_west, room_south)],
                              gaps=[(2.0 * self.room_depth_m + self.room_length_m + (room_east - doorway) - door,
                                     2.0 * self.room_depth_m + self.room_length_m + (room_east - doorway) + door)])
        # furniture: benches and cabinets in the hall (clear of the start and the doorways), a table
        # and shelves in the room, each a solid box
        furniture = [("hall_bench", (west + 1.0, -half_hall + 0.5), (0.8, 0.25, 0.25)),
                     ("hall_cabinet", (east - 1.2, -half_hall + 0.4), (0.5, 0.3, 0.6)),
                     ("hall_counter", (west + 0.6, half_hall - 1.6), (0.3, 0.8, 0.5)),
                     ("room_table", (0.5 * (room_west + room_east) + 1.0, room_south + 0.5 * self.room_depth_m),
                      (0.8, 0.5, 0.38)),
                     ("room_shelf", (room_west + 0.35, room_south + self.room_depth_m - 1.5), (0.25, 1.0, 0.9))]
        pieces += [TerrainBox(name, (x, y, height), (half_x, half_y, height)) for name, (x, y), (half_x, half_y, height)
                   in furniture]
        return pieces

    @property
    def goal_x_m(self) -> float:
        return self.hall_east_m + ACROSS_M  # into the long corridor


@dataclass(frozen=True)
class CorridorWorld(FlatWorld):
    """An outdoor corridor (10.3's second map): a path between two building walls that rises at a
    light slope (angle_deg) after start_m, with pillars along its walls; open at its far end."""

    kind: ClassVar[str] = "corridor"
    length_m: float = 24.0
    width_m: float = 3.0
    angle_deg: float = 2.0
    start_m: float = 2.0
    pillar_spacing_m: float = 3.0
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {
        "length_m": (4.0, 100.0),
        "width_m": (1.5, 10.0),
        "angle_deg": (0.0, 10.0),
        "start_m": (MIN_FEATURE_START_M, 10.0),
        "pillar_spacing_m": (1.0, 20.0),
    }
    #: How far the path reaches behind the start [m], and a pillar's side [m].
    BEHIND_M: ClassVar[float] = 2.0
    PILLAR_SIDE_M: ClassVar[float] = 0.3

    def surface_height(self, x: float) -> float:
        """The path's height at x [m]: flat to start_m, then rising at angle_deg."""
        return max(0.0, x - self.start_m) * math.tan(math.radians(self.angle_deg))

    def build_pieces(self) -> list[TerrainPiece]:
        half = 0.5 * self.width_m
        end = self.start_m + self.length_m
        angle = math.radians(self.angle_deg)
        pieces: list[TerrainPiece] = []
        if self.angle_deg > 0.0:
            rise = self.length_m * math.tan(angle)
            slope_length = self.length_m / math.cos(angle)
            normal = (-math.sin(angle), math.cos(angle))
            middle = (self.start_m + 0.5 * self.length_m, 0.5 * rise)
            pieces.append(TerrainBox("path", (middle[0] - 0.5 * SLOPE_THICKNESS_M * normal[0], 0.0,
                                              middle[1] - 0.5 * SLOPE_THICKNESS_M * normal[1]),
                                     (0.5 * slope_length, half + WALL_THICKNESS_M, 0.5 * SLOPE_THICKNESS_M),
                                     pitch_rad=-angle))
        for side, sign in (("right", -1.0), ("left", 1.0)):
            y = sign * (half + 0.5 * WALL_THICKNESS_M)
            pieces.append(wall(f"wall_{side}_flat", (-self.BEHIND_M, y), (self.start_m, y)))
            rise = self.length_m * math.tan(angle)
            pieces.append(wall(f"wall_{side}_slope", (self.start_m, y), (end, y),
                               height_m=WALL_HEIGHT_M + rise, base_m=0.0))
            count = int(self.length_m // self.pillar_spacing_m)
            for number in range(count):
                x = self.start_m + (number + 0.5) * self.pillar_spacing_m
                inner = sign * (half - 0.5 * self.PILLAR_SIDE_M)
                pieces.append(TerrainBox(f"pillar_{side}_{number}", (x, inner, 0.5 * (WALL_HEIGHT_M + rise)),
                                         (0.5 * self.PILLAR_SIDE_M, 0.5 * self.PILLAR_SIDE_M,
                                          0.5 * (WALL_HEIGHT_M + rise))))
        pieces.append(wall("wall_behind", (-self.BEHIND_M, -half), (-self.BEHIND_M, half)))
        return pieces

    @property
    def goal_x_m(self) -> float:
        return self.start_m + ACROSS_M

World = Union[FlatWorld, SlopeWorld, StepWorld, StairsWorld, UnevenWorld, ObstaclesWorld, TreadmillWorld,
              IndoorWorld, CorridorWorld]
WORLD_KINDS: dict[str, type] = {kind.kind: kind for kind in
                                (FlatWorld, SlopeWorld, StepWorld, StairsWorld, UnevenWorld, ObstaclesWorld,
                                 TreadmillWorld, IndoorWorld, CorridorWorld)}


def _in_range(name: str, value: float, low: float, high: float) -> None:
    if not (math.isfinite(value) and low <= value <= high):
        raise ValueError(f"{name} must be within [{low:g}, {high:g}], got {value:g}")


def parse_world(spec: str) -> World:
    """A world from its spec: `kind` or `kind:name=value,name=value` (see the module docstring)."""
    kind, _, settings = spec.strip().partition(":")
    kind = kind.strip() or "flat"
    if kind not in WORLD_KINDS:
        raise ValueError(f"unknown world {kind!r}; worlds: {', '.join(WORLD_KINDS)}")
    world_type = WORLD_KINDS[kind]
    allowed = {field.name: field.type for field in fields(world_type)}
    values: dict[str, float | int] = {}
    for item in filter(None, (part.strip() for part in settings.split(","))):
        name, equals, text = item.partition("=")
        name = name.strip()
        if not equals or name not in allowed:
            known = ", ".join(allowed) or "none"
            raise ValueError(f"world {kind!r} has no parameter {name!r} (write name=value); parameters: {known}")
        default = getattr(world_type(), name)
        try:
            values[name] = int(text) if isinstance(default, int) else float(text)
        except ValueError:
            raise ValueError(f"world parameter {name} needs a {type(default).__name__}, got {text.strip()!r}") \
                from None
    world = replace(world_type(), **values)
    world.check()
    return world


def world_spec(world: World) -> str:
    """The spec that parse_world turns back into this world (only the parameters off their default)."""
    default = type(world)()
    changed = [f"{field.name}={getattr(world, field.name):g}" for field in fields(world)
               if getattr(world, field.name) != getattr(default, field.name)]
    return world.kind + (":" + ",".join(changed) if changed else "")
