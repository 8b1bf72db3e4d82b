"""Terrain worlds as data: flat ground, a slope, a step or stairs, uneven ground, scattered obstacles.

Each world is a small frozen dataclass of parameters (SI units, angles in degrees where the name
says so) whose `geoms()` and `assets()` give the MJCF elements that robot_model.build_mjcf puts
next to the floor plane. The robot always starts at the origin facing +x, on flat floor: every
feature begins `start_m` ahead of the chassis' centre (far enough for the standing robot's front
legs), so the same start-up (stand up, position the tripods) works in every world.

A world is named by a spec: a kind (`flat`, `slope`, `step`, `stairs`, `uneven`, `obstacles`),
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
from typing import ClassVar, Union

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
#: Attributes shared by every terrain geom: collides with legs (bit 1) and chassis (bit 2).
TERRAIN_COLLISION = 'contype="0" conaffinity="3" condim="3"'


def _vector(values) -> str:
    return " ".join(f"{value:.6g}" for value in values)


@dataclass(frozen=True)
class FlatWorld:
    """The floor plane alone."""

    kind: ClassVar[str] = "flat"
    #: The parameters' ranges, inclusive (check() refuses a world outside them).
    RANGES: ClassVar[dict[str, tuple[float, float]]] = {}

    def geoms(self) -> list[str]:
        return []

    def assets(self) -> list[str]:
        return []

    def ground_height(self, x: float, y: float) -> float:
        """Height of the ground surface at (x, y) [m] (the floor is at 0)."""
        return 0.0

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

    def geoms(self) -> list[str]:
        angle = math.radians(self.angle_deg)
        normal = (-math.sin(angle), math.cos(angle))
        mid_surface = (self.start_m + 0.5 * self.length_m * math.cos(angle), 0.5 * self.top_height_m)
        centre = (mid_surface[0] - 0.5 * SLOPE_THICKNESS_M * normal[0], 0.0,
                  mid_surface[1] - 0.5 * SLOPE_THICKNESS_M * normal[1])
        friction = f'friction="{self.friction:g} 0.005 0.0001"'
        top = self.top_height_m
        ramp_size = _vector((0.5 * self.length_m, 0.5 * FEATURE_WIDTH_M, 0.5 * SLOPE_THICKNESS_M))
        top_size = _vector((0.5 * PLATEAU_LENGTH_M, 0.5 * FEATURE_WIDTH_M, 0.5 * top))
        return [
            f'<geom name="slope" type="box" size="{ramp_size}" pos="{_vector(centre)}" euler="0 {-angle:.6g} 0" '
            f'{TERRAIN_COLLISION} {friction} material="terrain"/>',
            f'<geom name="slope_top" type="box" size="{top_size}" '
            f'pos="{_vector((self.top_start_m + 0.5 * PLATEAU_LENGTH_M, 0.0, 0.5 * top))}" {TERRAIN_COLLISION} '
            f'{friction} material="terrain"/>',
        ]

    def ground_height(self, x: float, y: float) -> float:
        if abs(y) > 0.5 * FEATURE_WIDTH_M or x < self.start_m or x > self.top_start_m + PLATEAU_LENGTH_M:
            return 0.0
        if x >= self.top_start_m:
            return self.top_height_m
        return (x - self.start_m) * math.tan(math.radians(self.angle_deg))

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

    def geoms(self) -> list[str]:
        # Each tread is a box from the floor up (solid stairs: no gap under a tread to catch a leg).
        return [f'<geom name="step_{index}" type="box" '
                f'size="{_vector((0.5 * (end - begin), 0.5 * FEATURE_WIDTH_M, 0.5 * top))}" '
                f'pos="{_vector((0.5 * (begin + end), 0.0, 0.5 * top))}" {TERRAIN_COLLISION} material="terrain"/>'
                for index, (begin, end, top) in enumerate(self._treads())]

    def ground_height(self, x: float, y: float) -> float:
        if abs(y) > 0.5 * FEATURE_WIDTH_M:
            return 0.0
        return max([top for begin, end, top in self._treads() if begin <= x <= end], default=0.0)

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

    @cached_property
    def _heights(self) -> np.ndarray:
        return self.elevation()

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

    def assets(self) -> list[str]:
        rows, columns = self.grid_shape
        # MJCF elevation rows run from +y to -y (as an image's); this world's rows from -y.
        values = " ".join(f"{value:.4f}" for value in self._heights[::-1].ravel())
        return [f'<hfield name="uneven" nrow="{rows}" ncol="{columns}" '
                f'size="{_vector((0.5 * self.length_m, 0.5 * FEATURE_WIDTH_M, self.amplitude_m, 0.02))}" '
                f'elevation="{values}"/>']

    def geoms(self) -> list[str]:
        return [f'<geom name="uneven" type="hfield" hfield="uneven" '
                f'pos="{_vector((self.start_m + 0.5 * self.length_m, 0.0, 0.0))}" {TERRAIN_COLLISION} '
                f'material="terrain"/>']

    def ground_height(self, x: float, y: float) -> float:
        """Bilinear height of the heightfield (MuJoCo's own triangulation differs by < 1 cell's slope)."""
        u = (x - self.start_m) / self.cell_m
        v = (y + 0.5 * FEATURE_WIDTH_M) / self.cell_m
        rows, columns = self.grid_shape
        if not (0.0 <= u <= columns - 1 and 0.0 <= v <= rows - 1):
            return 0.0
        heights = self._heights
        column, row = min(int(u), columns - 2), min(int(v), rows - 2)
        du, dv = u - column, v - row
        patch = heights[row:row + 2, column:column + 2]
        value = (patch[0, 0] * (1 - du) * (1 - dv) + patch[0, 1] * du * (1 - dv)
                 + patch[1, 0] * (1 - du) * dv + patch[1, 1] * du * dv)
        return float(value) * self.amplitude_m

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

    def boxes(self) -> list[tuple[float, float, float, float, float]]:
        """(x, y, yaw [rad], half size, height) of each box."""
        return list(self._boxes)

    @cached_property
    def _boxes(self) -> tuple[tuple[float, float, float, float, float], ...]:
        """Drawn once per world: ground_height asks for them at every point it is given."""
        generator = np.random.default_rng(self.seed)
        half_width = 0.5 * FEATURE_WIDTH_M * 0.5  # within the robot's lane and its neighbours
        boxes = []
        for _ in range(self.count):
            x = self.start_m + generator.uniform(0.0, self.length_m)
            y = generator.uniform(-half_width, half_width)
            yaw = generator.uniform(0.0, math.pi)
            half = 0.5 * self.size_m * generator.uniform(0.5, 1.0)
            height = self.max_height_m * generator.uniform(0.4, 1.0)
            boxes.append((x, y, yaw, half, height))
        return tuple(boxes)

    def geoms(self) -> list[str]:
        return [f'<geom name="obstacle_{index}" type="box" size="{_vector((half, half, 0.5 * height))}" '
                f'pos="{_vector((x, y, 0.5 * height))}" euler="0 0 {yaw:.6g}" {TERRAIN_COLLISION} material="terrain"/>'
                for index, (x, y, yaw, half, height) in enumerate(self.boxes())]

    def ground_height(self, x: float, y: float) -> float:
        height = 0.0
        for box_x, box_y, yaw, half, box_height in self._boxes:
            dx, dy = x - box_x, y - box_y
            along, across = dx * math.cos(yaw) + dy * math.sin(yaw), -dx * math.sin(yaw) + dy * math.cos(yaw)
            if abs(along) <= half and abs(across) <= half:
                height = max(height, box_height)
        return height

    @property
    def goal_x_m(self) -> float:
        return self.start_m + self.length_m


World = Union[FlatWorld, SlopeWorld, StepWorld, StairsWorld, UnevenWorld, ObstaclesWorld]
WORLD_KINDS: dict[str, type] = {kind.kind: kind for kind in
                                (FlatWorld, SlopeWorld, StepWorld, StairsWorld, UnevenWorld, ObstaclesWorld)}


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
