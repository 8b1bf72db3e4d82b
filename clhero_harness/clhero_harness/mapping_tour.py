"""The mapping worlds as the map's truth (docs/mapping.md "Measured"): the world's boxes that
cross the laser's plane as the footprints clhero_mapping.map_accuracy compares a map with."""

from __future__ import annotations

from clhero_core.robot_geometry import LASER_MOUNT_POSITION_M, LEG_SHAPES, DEFAULT_LEG_SHAPE
from clhero_mapping.map_accuracy import Footprint
from clhero_sim_control.terrain import TerrainBox, World

#: The laser's plane above the floor with the robot standing [m]: the hips two leg radii up.
LASER_HEIGHT_M = 2.0 * LEG_SHAPES[DEFAULT_LEG_SHAPE].outer_radius_m + LASER_MOUNT_POSITION_M[2]


def world_footprints(world: World, height_m: float = LASER_HEIGHT_M) -> list[Footprint]:
    """The outlines of the world's upright boxes that reach from below the plane at height_m to above it."""
    return [Footprint((piece.centre[0], piece.centre[1]), (piece.half_size[0], piece.half_size[1]), piece.yaw_rad)
            for piece in world.pieces()
            if isinstance(piece, TerrainBox) and piece.pitch_rad == 0.0
            and piece.centre[2] - piece.half_size[2] < height_m < piece.centre[2] + piece.half_size[2]]
