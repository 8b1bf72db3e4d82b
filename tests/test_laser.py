"""The simulated Hokuyo URG-04LX (clhero_sim_control/laser.py, thesis 10.1): its scan geometry,
walls read at their distance within the datasheet's accuracy, REP 117's range limits on both
sides, the scan turning with the robot, the mount where the robot description puts it."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from clhero_core.robot_geometry import LASER_MOUNT_POSITION_M, LEG_SHAPES
from clhero_sim_control.laser import (LASER_SITE, LaserSettings, SimulatedLaser, accuracy_bound_m, beam_angles,
                                      noisy, unseen_bodies, within_limits)
from clhero_sim_control.robot_model import RobotModelParameters, build_spec
from clhero_sim_control.terrain import IndoorWorld

URG_STEP_RAD = 2.0 * math.pi / 1024


def test_the_scan_has_the_urg_04lx_geometry():
    settings = LaserSettings()
    angles = beam_angles(settings)
    assert settings.beam_count == len(angles) == 683
    assert settings.angle_increment_rad == pytest.approx(URG_STEP_RAD)
    assert settings.angle_min_rad == pytest.approx(-340 * URG_STEP_RAD) == angles[0]
    assert settings.angle_max_rad == pytest.approx(342 * URG_STEP_RAD) == angles[-1]
    assert math.degrees(settings.angle_max_rad - settings.angle_min_rad) == pytest.approx(239.77, abs=0.01)
    assert angles[340] == 0.0  # step 384 looks forward
    assert np.all(np.diff(angles) > 0.0)  # counter-clockwise from the right (REP 103)
    assert settings.time_increment_s == pytest.approx(0.1 / 1024)


@pytest.mark.parametrize("settings", [dict(first_step=400), dict(last_step=1024), dict(range_min_m=6.0),
                                      dict(range_min_m=0.0)])
def test_an_impossible_scan_is_refused(settings):
    with pytest.raises(ValueError):
        LaserSettings(**settings)


def test_the_range_limits_follow_rep_117_on_both_sides_of_each():
    settings = LaserSettings()
    readings = within_limits(np.array([-1.0, 0.0, 0.0199, 0.02, 3.0, 5.6, 5.6001]), settings)
    assert readings.tolist() == [math.inf, -math.inf, -math.inf, 0.02, 3.0, 5.6, math.inf]


def test_the_accuracy_bound_is_30_mm_to_1_m_then_3_percent():
    bound = accuracy_bound_m(np.array([0.02, 1.0, 1.0001, 2.0, 5.0]), LaserSettings())
    assert bound == pytest.approx([0.03, 0.03, 0.030003, 0.06, 0.15])


def robot_before_a_wall(distance_m: float, yaw_rad: float = 0.0, wall_x_m: float | None = None):
    """The robot standing at the origin, facing yaw, with a wall across +x: its face distance_m
    ahead of the laser (or at wall_x_m)."""
    spec = build_spec()
    face = LASER_MOUNT_POSITION_M[0] + distance_m if wall_x_m is None else wall_x_m
    spec.worldbody.add_geom(name="wall", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 20.0, 1.0],
                            pos=[face + 0.05, 0.0, 1.0])
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[3:7] = [math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad)]
    data.qpos[7:] = 0.0  # every leg at 0 (standing), out of the scan plane
    mujoco.mj_forward(model, data)
    return model, data


@pytest.mark.parametrize("distance", [0.5, 2.0])
def test_a_wall_ahead_is_read_at_its_distance_along_every_beam(distance):
    model, data = robot_before_a_wall(distance)
    laser = SimulatedLaser(model, LaserSettings(noise=False))
    ranges = laser.scan(data, 0)
    angles = beam_angles(laser.settings)
    facing = np.abs(angles) < math.acos(distance / laser.settings.range_max_m) - 0.01
    assert ranges[340] == pytest.approx(distance, abs=1e-5)
    assert ranges[facing] == pytest.approx(distance / np.cos(angles[facing]), abs=1e-5)
    assert np.all(np.isinf(ranges[np.abs(angles) > math.pi / 2]))  # behind the wall's plane: nothing


@pytest.mark.parametrize("distance", [0.5, 3.0])
def test_the_noise_stays_within_the_datasheets_accuracy_and_uses_it(distance):
    model, data = robot_before_a_wall(distance)
    exact = SimulatedLaser(model, LaserSettings(noise=False)).scan(data, 0)
    seen = exact < 5.0  # well inside range_max, which a noisy reading of it may cross
    errors = []
    laser = SimulatedLaser(model, LaserSettings())
    for scan_time_ns in range(0, 10 * 100_000_000, 100_000_000):
        errors.append(laser.scan(data, scan_time_ns)[seen] - exact[seen])
    errors = np.concatenate(errors)
    bound = accuracy_bound_m(exact[seen].astype(np.float64), laser.settings)
    assert np.all(np.abs(errors) <= np.tile(bound, 10) + 1e-6)
    # a third of the bound as one standard deviation: at 3 m that is 30 mm, more than the near bound
    assert np.std(errors) == pytest.approx(math.sqrt(np.mean(bound ** 2)) / 3.0, rel=0.05)
    assert abs(np.mean(errors)) < 0.1 * np.mean(bound)


def test_the_noise_is_the_same_for_the_same_scan_time_and_seed_only():
    ranges = np.full(683, 2.0)
    settings = LaserSettings()
    first = noisy(ranges, settings, 100_000_000)
    assert np.array_equal(first, noisy(ranges, settings, 100_000_000))
    assert not np.array_equal(first, noisy(ranges, settings, 200_000_000))
    assert not np.array_equal(first, noisy(ranges, LaserSettings(seed=2), 100_000_000))
    assert np.array_equal(noisy(np.array([-1.0]), settings, 0), [-1.0])  # no return stays no return


@pytest.mark.parametrize("distance, seen", [(5.55, True), (5.65, False)])
def test_a_wall_is_seen_up_to_range_max_and_not_beyond(distance, seen):
    model, data = robot_before_a_wall(distance)
    front = SimulatedLaser(model, LaserSettings(noise=False)).scan(data, 0)[340]
    assert (front == pytest.approx(distance, abs=1e-5)) if seen else front == math.inf


def test_the_scan_turns_with_the_robot_counter_clockwise():
    """Facing +y (yaw +90 deg), a wall across +x is on the robot's right: the beam at -90 deg."""
    model, data = robot_before_a_wall(0.0, yaw_rad=math.pi / 2, wall_x_m=2.0)
    laser = SimulatedLaser(model, LaserSettings(noise=False))
    ranges = laser.scan(data, 0)
    angles = beam_angles(laser.settings)
    right = int(np.argmin(np.abs(angles + math.pi / 2)))
    left = int(np.argmin(np.abs(angles - math.pi / 2)))
    # the laser sits 0.25 m ahead of the base (now at y = +0.25): the wall is 2.0 m to its right
    assert ranges[right] == pytest.approx(2.0 / math.cos(angles[right] + math.pi / 2), abs=1e-4)
    assert ranges[left] == math.inf and ranges[340] == math.inf


def test_the_chassis_carrying_the_laser_is_not_seen_and_the_legs_are():
    model, data = robot_before_a_wall(50.0)  # nothing within range
    laser = SimulatedLaser(model, LaserSettings(noise=False))
    assert np.all(np.isinf(laser.scan(data, 0)))  # legs at 0: below the scan plane; chassis not seen
    data.qpos[7:] = 0.0
    hips = [model.joint(f"leg_{leg}").qposadr[0] for leg in range(1, 7)]
    data.qpos[hips] = math.pi  # legs up, through the scan plane beside the chassis
    mujoco.mj_forward(model, data)
    ranges = laser.scan(data, 0)
    assert np.any(np.isfinite(ranges)) and np.nanmin(ranges[np.isfinite(ranges)]) > 0.2


@pytest.mark.parametrize("leg_shape", sorted(LEG_SHAPES))
def test_only_the_rear_legs_are_left_out_of_the_casting(leg_shape):
    model = build_spec(RobotModelParameters(leg_shape=leg_shape)).compile()
    names = sorted(model.body(body).name for body in unseen_bodies(model, LaserSettings()))
    assert names == ["leg_1", "leg_1_hub", "leg_2", "leg_2_hub"]
    narrow = sorted(model.body(body).name for body in unseen_bodies(model, LaserSettings(first_step=300, last_step=468)))
    assert "leg_3" in narrow and "leg_5" not in narrow  # 60 deg: the middle legs are behind it too, the front ones not


@pytest.mark.parametrize("leg_shape", sorted(LEG_SHAPES))
def test_leaving_the_unseen_legs_out_changes_no_reading(leg_shape):
    """Every leg at every angle (in 10 deg steps), fully compressed or stretched, the chassis
    pitched and rolled: the scan cast with the rear legs left out is the scan cast with all."""
    model = build_spec(RobotModelParameters(leg_shape=leg_shape), IndoorWorld()).compile()
    data = mujoco.MjData(model)
    laser = SimulatedLaser(model, LaserSettings(noise=False))
    assert sum(model.geom_group == 1) > 0
    everything = np.empty(laser.settings.beam_count)
    geoms = np.empty(laser.settings.beam_count, dtype=np.int32)
    hips = [model.joint(f"leg_{leg}").qposadr[0] for leg in range(1, 7)]
    slides = [model.joint(f"leg_{leg}_compliance").qposadr[0] for leg in range(1, 7)]
    random = np.random.default_rng(3)
    legs_seen = set()
    for angle in np.radians(np.arange(0.0, 360.0, 10.0)):
        for compression in model.jnt_range[model.joint("leg_1_compliance").id]:
            data.qpos[2] = 0.16
            roll, pitch = random.uniform(-0.1, 0.1, 2)
            data.qpos[3:7] = [math.cos(0.5 * roll) * math.cos(0.5 * pitch), math.sin(0.5 * roll) * math.cos(0.5 * pitch),
                              math.cos(0.5 * roll) * math.sin(0.5 * pitch), -math.sin(0.5 * roll) * math.sin(0.5 * pitch)]
            data.qpos[hips], data.qpos[slides] = angle, compression
            mujoco.mj_forward(model, data)
            culled = laser.true_ranges(data)
            origin = data.site_xpos[model.site(LASER_SITE).id].copy()
            mujoco.mj_multiRay(model, data, origin, laser._world_directions.ravel(), None, True, model.body("base_link").id,
                               geoms, everything, None, laser.settings.beam_count, laser.settings.range_max_m)
            assert np.array_equal(culled, everything), (math.degrees(angle), compression)
            legs_seen |= {model.body(model.geom_bodyid[geom]).name for geom in geoms if geom >= 0} - {"world"}
    assert {"leg_3", "leg_4", "leg_5", "leg_6"} <= legs_seen  # the sweep does bring the other legs into view


def test_the_laser_is_mounted_where_the_robot_geometry_puts_it():
    model = build_spec().compile()
    site = model.site(LASER_SITE)
    assert model.body(site.bodyid[0]).name == "base_link"
    assert site.pos.tolist() == pytest.approx(list(LASER_MOUNT_POSITION_M))
    assert site.quat.tolist() == pytest.approx([1.0, 0.0, 0.0, 0.0])  # looking along the base's +x


def test_the_robots_driver_settings_give_the_simulated_scan():
    """On the robot urg_node2 publishes the scan (config/urg_node2.yaml): the same frame and
    angles as the simulated one, so a map or a SLAM configuration serves both."""
    path = Path(__file__).resolve().parents[1] / "clhero_hw_control" / "config" / "urg_node2.yaml"
    driver = yaml.safe_load(path.read_text())["urg_node2"]["ros__parameters"]
    settings = LaserSettings()
    assert driver["frame_id"] == "laser"
    assert driver["angle_min"] == pytest.approx(settings.angle_min_rad, abs=1e-6)
    assert driver["angle_max"] == pytest.approx(settings.angle_max_rad, abs=1e-6)
    assert (driver["skip"], driver["cluster"]) == (0, 1)  # every beam, one step each
