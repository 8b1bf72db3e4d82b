"""Terrain worlds (terrain.py): specs, and heights and placement proved on the compiled model."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from clhero_core.robot_geometry import LEG_SHAPES
from clhero_sim_control.robot_model import RobotModelParameters, load_model
from clhero_sim_control.simulation import RobotSimulation
from clhero_sim_control.terrain import (MIN_FEATURE_START_M, WORLD_KINDS, FlatWorld, ObstaclesWorld, SlopeWorld,
    StairsWorld, StepWorld, TerrainBox, UnevenWorld, parse_world, world_spec)

RAY_START_Z = 2.0


def surface_height(model: mujoco.MjModel, data: mujoco.MjData, x: float, y: float) -> float:
    """Height of the highest static geom under (x, y), by a ray cast down in MuJoCo (robot excluded)."""
    geom = np.zeros(1, dtype=np.int32)
    robot = model.body("base_link").id
    distance = mujoco.mj_ray(model, data, np.array([x, y, RAY_START_Z]), np.array([0.0, 0.0, -1.0]), None, 1,
                             robot, geom)
    assert distance >= 0.0, f"nothing under ({x}, {y})"
    return RAY_START_Z - distance


def compiled(world):
    model = load_model(RobotModelParameters(), world)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_specs_parse_and_print_back():
    assert parse_world("flat") == FlatWorld() and parse_world("") == FlatWorld()
    assert parse_world("slope:angle_deg=20, friction=1.1") == SlopeWorld(angle_deg=20.0, friction=1.1)
    assert parse_world("step:height_m=0.12") == StepWorld(height_m=0.12)
    assert parse_world("stairs") == StairsWorld() and StairsWorld().count == 3
    assert parse_world("uneven:amplitude_m=0.02,seed=7") == UnevenWorld(amplitude_m=0.02, seed=7)
    assert world_spec(SlopeWorld(angle_deg=20.0)) == "slope:angle_deg=20"
    for kind, world_type in WORLD_KINDS.items():
        assert parse_world(world_spec(world_type())) == world_type() and world_type().kind == kind


@pytest.mark.parametrize("spec, message", [
    ("moon", "unknown world 'moon'; worlds: flat, slope, step, stairs, uneven, obstacles"),
    ("slope:steepness=3", "world 'slope' has no parameter 'steepness'"),
    ("slope:angle_deg", "has no parameter 'angle_deg' (write name=value)"),
    ("slope:angle_deg=steep", "angle_deg needs a float, got 'steep'"),
    ("slope:angle_deg=75", "angle_deg must be within [0.5, 60], got 75"),
    ("step:height_m=nan", "height_m must be within"),
    ("step:count=1.5", "count needs a int, got '1.5'"),
    ("step:start_m=0.1", "start_m must be within"),  # under the standing robot's front legs
    ("flat:size=3", "world 'flat' has no parameter 'size' (write name=value); parameters: none"),
])
def test_bad_specs_are_refused_with_what_is_allowed(spec, message):
    with pytest.raises(ValueError) as refused:
        parse_world(spec)
    assert message in str(refused.value)


def test_the_slope_surface_is_where_the_world_says_on_the_model():
    world = SlopeWorld(angle_deg=20.0, length_m=1.0)
    model, data = compiled(world)
    top = math.sin(math.radians(20.0))
    assert world.top_height_m == pytest.approx(top)
    for x in (world.start_m + 0.05, world.start_m + 0.4, world.top_start_m - 0.05, world.top_start_m + 0.5):
        assert surface_height(model, data, x, 0.3) == pytest.approx(world.ground_height(x, 0.3), abs=1e-4)
    assert surface_height(model, data, world.top_start_m + 0.5, 0.0) == pytest.approx(top, abs=1e-4)
    assert surface_height(model, data, world.start_m - 0.05, 0.0) == pytest.approx(0.0, abs=1e-6)
    assert model.geom("slope").friction[0] == pytest.approx(0.9)
    assert parse_world("slope:friction=0.4") != world
    slippery, _ = compiled(parse_world("slope:friction=0.4"))
    assert slippery.geom("slope").friction[0] == pytest.approx(0.4)


def test_steps_and_stairs_rise_at_their_edges_on_the_model():
    for world in (StepWorld(height_m=0.1), StairsWorld(height_m=0.05, depth_m=0.3, count=3)):
        model, data = compiled(world)
        for index in range(world.count):
            edge = world.start_m + index * world.depth_m
            assert surface_height(model, data, edge - 0.01, 0.2) == pytest.approx(index * world.height_m, abs=1e-6)
            assert surface_height(model, data, edge + 0.01, -0.2) == pytest.approx((index + 1) * world.height_m,
                                                                                   abs=1e-6)
            assert world.ground_height(edge + 0.01, -0.2) == pytest.approx((index + 1) * world.height_m)


def test_uneven_ground_follows_its_heightfield_and_starts_flush_with_the_floor():
    world = UnevenWorld(amplitude_m=0.03, seed=3)
    model, data = compiled(world)
    heights = world.elevation()
    assert heights.min() == 0.0 and heights.max() == 1.0 and np.all(heights[:, 0] == 0.0)
    assert np.array_equal(heights, UnevenWorld(amplitude_m=0.03, seed=3).elevation())  # seeded
    assert not np.array_equal(heights, UnevenWorld(amplitude_m=0.03, seed=4).elevation())
    rng = np.random.default_rng(0)
    errors = []
    for x, y in zip(rng.uniform(world.start_m, world.start_m + world.length_m, 40), rng.uniform(-0.8, 0.8, 40)):
        errors.append(surface_height(model, data, x, y) - world.ground_height(x, y))
    # MuJoCo triangulates each cell; the bilinear estimate differs by a fraction of one cell's rise
    assert max(abs(error) for error in errors) < 0.1 * world.amplitude_m
    assert float(np.mean(np.abs(errors))) < 0.03 * world.amplitude_m
    stored = model.hfield_data.reshape(model.hfield_nrow[0], model.hfield_ncol[0])
    assert np.allclose(stored, heights, atol=1e-4)  # row 0 at -y in both
    assert surface_height(model, data, world.start_m + 0.005, 0.0) == pytest.approx(0.0, abs=0.002)
    assert max(surface_height(model, data, x, 0.0) for x in np.linspace(1.0, 3.0, 60)) > 0.5 * world.amplitude_m


def test_obstacles_stand_where_the_world_lists_them():
    world = ObstaclesWorld(count=6, seed=2)
    model, data = compiled(world)
    for box in world.pieces():
        x, y, half_height = box.centre
        assert surface_height(model, data, x, y) == pytest.approx(2 * half_height, abs=1e-6)
        assert world.ground_height(x, y) == pytest.approx(2 * half_height)
    assert world.pieces() == ObstaclesWorld(count=6, seed=2).pieces()
    assert world.pieces() != ObstaclesWorld(count=6, seed=3).pieces()


@pytest.mark.parametrize("world", [SlopeWorld(), SlopeWorld(angle_deg=35.0, length_m=0.8), StepWorld(),
                                   StairsWorld(), ObstaclesWorld(count=30, size_m=0.3, seed=5)],
                         ids=lambda world: world_spec(world))
def test_the_ground_height_is_the_compiled_model_s_surface_everywhere(world):
    """ground_height and the geoms come from the same pieces: on a grid over the feature, the two
    agree to the micrometre, at the edges and corners too (a pitch or yaw turned the wrong way, a
    half size taken for a size, would move the surface by centimetres)."""
    model, data = compiled(world)
    for x in np.linspace(MIN_FEATURE_START_M - 0.1, world.goal_x_m + 1.0, 61) + 0.0013:  # off the edges:
        for y in np.linspace(-1.2, 1.2, 25) + 0.0017:  # a ray exactly on one may miss the face
            assert surface_height(model, data, x, y) == pytest.approx(world.ground_height(x, y), abs=2e-6), (x, y)


def test_a_box_s_top_height_follows_its_pitch_and_yaw_in_both_senses():
    flat = TerrainBox("b", (1.0, 0.0, 0.05), (0.5, 0.2, 0.05))
    assert flat.top_height(1.2, 0.1) == pytest.approx(0.1) and flat.top_height(1.6, 0.0) is None
    rising = TerrainBox("r", (1.0, 0.0, 0.0), (0.5, 0.2, 0.05), pitch_rad=-math.radians(10.0))
    falling = TerrainBox("f", (1.0, 0.0, 0.0), (0.5, 0.2, 0.05), pitch_rad=math.radians(10.0))
    assert rising.top_height(1.3, 0.0) > rising.top_height(0.7, 0.0)  # a negative pitch rises along +x
    assert falling.top_height(1.3, 0.0) < falling.top_height(0.7, 0.0)
    turned = TerrainBox("t", (0.0, 0.0, 0.05), (0.5, 0.05, 0.05), yaw_rad=math.radians(90.0))
    assert turned.top_height(0.0, 0.4) == pytest.approx(0.1) and turned.top_height(0.4, 0.0) is None
    for box in (rising, falling, turned):  # the quaternion is the rotation matrix's
        quaternion = np.array(box.quaternion())
        matrix = np.zeros(9)
        mujoco.mju_quat2Mat(matrix, quaternion)
        assert np.allclose(matrix.reshape(3, 3), box.rotation())


def test_the_whole_leg_arc_collides_in_a_terrain_world_and_only_the_lower_part_on_flat_floor():
    def colliding_chords(world) -> int:
        model = load_model(RobotModelParameters(), world)
        return sum(1 for index in range(model.ngeom)
                   if model.geom(index).name.startswith("leg_1_c") and model.geom_contype[index])

    assert colliding_chords(FlatWorld()) < colliding_chords(StepWorld()) == RobotModelParameters().leg_segments
    flat = load_model(RobotModelParameters())
    assert not any(flat.geom_matid[index] == flat.material("terrain").id for index in range(flat.ngeom))


@pytest.mark.parametrize("kind", sorted(WORLD_KINDS))
def test_the_robot_starts_standing_on_flat_floor_in_every_world(kind):
    simulation = RobotSimulation(initial_pose="standing", world=WORLD_KINDS[kind]())
    simulation.step(600)
    state = simulation.base_state()
    ground = simulation.world.ground_height(0.0, 0.0)  # the treadmill's belt is a strip above the floor
    assert state.position[2] == pytest.approx(2 * LEG_SHAPES["c160"].outer_radius_m + ground, abs=0.006)
    assert abs(state.position[0]) < 0.01 and abs(state.position[1]) < 0.01
    floor = simulation.model.geom("floor").id
    touching = {int(g) for contact in simulation.data.contact[:simulation.data.ncon] for g in (contact.geom1,
                                                                                            contact.geom2)}
    statics = {index for index in range(simulation.model.ngeom) if simulation.model.geom_bodyid[index] == 0}
    underfoot = {simulation.model.geom("belt").id} if simulation.has_belt else {floor}
    belt = underfoot - {floor}
    assert touching & (statics | belt) == underfoot  # the legs stand on the floor (or the belt), touching no terrain


def test_a_pose_set_over_a_step_rests_on_its_top():
    world = StepWorld(height_m=0.1)
    simulation = RobotSimulation(initial_pose="standing", world=world)
    simulation.set_pose(world.start_m + 0.6, 0.0, 0.0, [0.0] * 6)
    simulation.step(600)
    assert simulation.base_state().position[2] == pytest.approx(0.1 + 0.16, abs=0.006)
