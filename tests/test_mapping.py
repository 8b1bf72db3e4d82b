"""Mapping's parts (clhero_mapping, docs/mapping.md): scans as points, their registration with
small_gicp, the occupancy grid and map_server's pgm + yaml pair, the map measured against the
world, and the SLAM correcting the odometry on a short tour of the indoor world's hall."""

from __future__ import annotations

import math

import gtsam
import mujoco
import numpy as np
import pytest
import yaml

from clhero_core.robot_geometry import LASER_MOUNT_POSITION_M
from clhero_mapping.map_accuracy import Footprint, map_accuracy
from clhero_mapping.occupancy_grid import FREE, OCCUPIED, UNKNOWN, OccupancyMap, build_map, load_map, save_map
from clhero_mapping.scan_registration import RegistrationSettings, register, scan_points
from clhero_mapping.scan_registration import beam_angles as scan_beam_angles
from clhero_mapping.slam import ScanMatchingSlam, SlamSettings
from clhero_sim_control.laser import LaserSettings, SimulatedLaser, beam_angles
from clhero_sim_control.robot_model import load_model
from clhero_sim_control.terrain import IndoorWorld

SENSOR = gtsam.Pose2(LASER_MOUNT_POSITION_M[0], LASER_MOUNT_POSITION_M[1], 0.0)
SETTINGS = RegistrationSettings()


class IndoorScans:
    """The laser's scans anywhere in the indoor world (the robot placed, not walked)."""

    def __init__(self, noise: bool = True) -> None:
        self.model = load_model(world=IndoorWorld())
        self.data = mujoco.MjData(self.model)
        self.laser = SimulatedLaser(self.model, LaserSettings(noise=noise))

    def at(self, x: float, y: float, yaw: float, scan_time_ns: int = 0) -> np.ndarray:
        self.data.qpos[:7] = [x, y, 0.16, math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw)]
        self.data.qpos[7:] = 0.0  # every leg at 0: below the scan plane
        mujoco.mj_kinematics(self.model, self.data)
        return self.laser.scan(self.data, scan_time_ns)

    def points(self, x: float, y: float, yaw: float) -> np.ndarray:
        settings = self.laser.settings
        return scan_points(self.at(x, y, yaw), beam_angles(settings), SENSOR, SETTINGS)


@pytest.fixture(scope="module")
def indoor():
    return IndoorScans()


def test_a_scans_points_leave_out_the_legs_and_what_is_out_of_range():
    angles_min, increment = -0.5, 0.5
    ranges = [0.3, 0.35, 2.0, 5.5, 5.51, math.inf]
    points = scan_points(ranges, scan_beam_angles(angles_min, increment, len(ranges)), gtsam.Pose2(0.25, 0.0, 0.0),
                         SETTINGS)
    expected = [(0.25 + r * math.cos(a), r * math.sin(a)) for r, a in
                ((0.35, 0.0), (2.0, 0.5), (5.5, 1.0))]
    assert points.ravel().tolist() == pytest.approx(np.ravel(expected).tolist())


@pytest.mark.parametrize("where", [(1.0, 0.5, 0.2), (12.0, 0.0, 0.0), (1.5, 13.0, 0.5)])
def test_registration_finds_how_far_the_robot_moved_between_two_scans(indoor, where):
    """Hall, long corridor (its doors' frames pin it along), room: 0.3 m and 0.1 m and 5 deg
    apart, found from a guess 0.2 m and 3 deg off, within 2 cm and 0.3 deg."""
    x, y, yaw = where
    moved = gtsam.Pose2(0.3, 0.1, math.radians(5.0))
    second = gtsam.Pose2(x, y, yaw).compose(moved)
    target = indoor.points(x, y, yaw)
    source = indoor.points(second.x(), second.y(), second.theta())
    found = register(target, source, gtsam.Pose2(0.5, 0.0, math.radians(2.0)), SETTINGS)
    assert found.converged and found.inlier_fraction > 0.9
    assert (found.pose.x(), found.pose.y()) == pytest.approx((moved.x(), moved.y()), abs=0.02)
    assert math.degrees(found.pose.theta()) == pytest.approx(5.0, abs=0.3)
    information = np.linalg.eigvalsh(found.information)
    assert information.min() > 0.0


def test_the_long_corridor_pins_the_pose_across_it_far_better_than_along_it(indoor):
    found = register(indoor.points(14.0, 0.0, 0.0), indoor.points(14.2, 0.0, 0.0), gtsam.Pose2(0.2, 0.0, 0.0),
                     SETTINGS)
    along, across = found.information[0, 0], found.information[1, 1]
    assert across > 20.0 * along > 0.0


def test_registration_with_too_few_points_does_not_claim_to_converge():
    few = np.array([[1.0, 0.0], [1.0, 0.1]])
    assert not register(few, few, gtsam.Pose2(), SETTINGS).converged


def wall_scan(distance_m: float, count: int = 181):
    """A scan from the origin, facing a straight wall across +x at distance_m, over +-45 deg."""
    angles = np.linspace(-math.pi / 4, math.pi / 4, count)
    return gtsam.Pose2(), angles, distance_m / np.cos(angles)


def test_the_grid_marks_the_wall_occupied_the_way_there_free_and_beyond_unknown():
    occupancy = build_map([wall_scan(2.0)], resolution_m=0.05, max_range_m=5.5)
    row, column = occupancy.cell_of(2.0 + 0.01, 0.0)
    assert occupancy.cells[row, column] == OCCUPIED
    assert occupancy.cells[occupancy.cell_of(1.0, 0.0)] == FREE
    assert occupancy.cells[occupancy.cell_of(1.95 - 0.01, 0.0)] == FREE
    assert occupancy.cells[occupancy.cell_of(2.5, 0.0)] == UNKNOWN
    assert occupancy.cells[occupancy.cell_of(-0.5, 0.0)] == UNKNOWN  # behind the laser


def test_one_beam_once_is_enough_to_mark_where_it_ended():
    """Its end cell is not also counted as one it crossed."""
    occupancy = build_map([(gtsam.Pose2(), np.array([0.0]), np.array([1.04]))], resolution_m=0.05, max_range_m=5.5)
    assert occupancy.cells[occupancy.cell_of(1.04, 0.0)] == OCCUPIED  # its samples reach into that cell
    assert np.count_nonzero(occupancy.cells == OCCUPIED) == 1


def test_no_return_marks_free_up_to_the_trusted_range_and_nothing_occupied():
    """Seen three times (a cell is free once three beams crossed it and none ended in it)."""
    pose, angles, _ = wall_scan(2.0)
    occupancy = build_map([(pose, angles, np.full(len(angles), math.inf))] * 3, resolution_m=0.05, max_range_m=3.0)
    assert not np.any(occupancy.cells == OCCUPIED)
    assert occupancy.cells[occupancy.cell_of(2.9, 0.0)] == FREE
    assert occupancy.cells[occupancy.cell_of(3.2, 0.0)] == UNKNOWN


def test_the_map_files_are_map_servers_pair_and_load_back(tmp_path):
    occupancy = build_map([wall_scan(2.0), wall_scan(1.5)], resolution_m=0.05, max_range_m=5.5)
    pgm, description = save_map(occupancy, tmp_path / "hall")
    settings = yaml.safe_load(description.read_text())
    assert settings == {"image": "hall.pgm", "mode": "trinary", "resolution": 0.05,
                        "origin": [occupancy.origin_xy_m[0], occupancy.origin_xy_m[1], 0.0], "negate": 0,
                        "occupied_thresh": 0.65, "free_thresh": 0.196}
    rows, columns = occupancy.cells.shape
    assert pgm.read_bytes().startswith(b"P5\n") and f"\n{columns} {rows}\n255\n".encode() in pgm.read_bytes()[:80]
    loaded = load_map(description)
    assert np.array_equal(loaded.cells, occupancy.cells)
    assert (loaded.resolution_m, loaded.origin_xy_m) == (occupancy.resolution_m, occupancy.origin_xy_m)
    assert sorted(path.name for path in tmp_path.iterdir()) == ["hall.pgm", "hall.yaml"]  # no temporary left


def test_map_accuracy_is_whole_for_the_true_walls_and_falls_when_they_are_shifted():
    wall = Footprint((2.05, 0.0), (0.05, 2.0), 0.0)
    cells = np.full((80, 80), FREE, dtype=np.int8)
    truth = OccupancyMap(0.05, (-1.0, -2.0), cells)
    row, column = truth.cell_of(2.02, 0.0)
    cells[:, column:] = UNKNOWN
    cells[:, column] = OCCUPIED
    laser = [gtsam.Pose2(0.0, 0.0, 0.0)]
    angles = np.radians(np.arange(-60.0, 60.01, 0.25))
    exact = map_accuracy(truth, [wall], laser, angles, max_range_m=5.5)
    assert exact.precision == 1.0 and exact.recall == 1.0
    shifted = OccupancyMap(0.05, (-1.0, -2.0), np.roll(cells, 3, axis=1))
    off = map_accuracy(shifted, [wall], laser, angles, max_range_m=5.5)
    assert off.precision < 0.1 and off.recall < 0.1
    nearby = OccupancyMap(0.05, (-1.0, -2.0), np.roll(cells, 1, axis=1))  # one cell off: still the wall
    assert map_accuracy(nearby, [wall], laser, angles, max_range_m=5.5).precision == 1.0


def test_only_the_walls_the_laser_saw_are_expected():
    """A wall behind another, one out of the field of view and one out of range are not counted:
    a map of the near wall alone is complete."""
    near, behind = Footprint((2.05, 0.0), (0.05, 1.0), 0.0), Footprint((3.05, 0.0), (0.05, 0.5), 0.0)
    side, far = Footprint((0.0, 1.55), (0.3, 0.05), 0.0), Footprint((-1.0, -1.95), (0.05, 0.05), 0.0)
    cells = np.full((80, 120), FREE, dtype=np.int8)
    grid = OccupancyMap(0.05, (-2.0, -2.0), cells)
    rows = [grid.cell_of(2.02, y)[0] for y in np.arange(-0.975, 1.0, 0.05)]
    cells[rows, grid.cell_of(2.02, 0.0)[1]] = OCCUPIED
    laser, angles = [gtsam.Pose2(0.0, 0.0, 0.0)], np.radians(np.arange(-45.0, 45.01, 0.25))
    accuracy = map_accuracy(grid, [near, behind, side, far], laser, angles, max_range_m=2.5)
    assert accuracy.recall == 1.0 and accuracy.precision == 1.0
    assert map_accuracy(grid, [near, behind, side, far], laser, angles, max_range_m=2.0).wall_cells == 0  # beyond reach
    wide = np.radians(np.arange(-120.0, 120.01, 0.25))  # now the side wall is in view, and not in the map
    assert map_accuracy(grid, [near, behind, side, far], laser, wide, max_range_m=2.5).recall < 0.9


def test_the_slam_corrects_the_odometry_on_a_short_tour_of_the_hall(indoor):
    """3 m ahead and a quarter turn in the hall, on an odometry 5 % long in distance and turn: the
    SLAM's pose at the end is nearer the truth than the odometry's, its heading within 1 deg."""
    slam = ScanMatchingSlam(SlamSettings(), SENSOR)
    poses = [(0.05 * index, 0.0, 0.0) for index in range(61)] + [(3.0, 0.0, 0.05 * index) for index in range(1, 32)]
    odometry, previous = gtsam.Pose2(), None
    settings = indoor.laser.settings
    for index, (x, y, yaw) in enumerate(poses):
        true = gtsam.Pose2(x, y, yaw)
        if previous is not None:
            step = previous.between(true)
            odometry = odometry.compose(gtsam.Pose2(1.05 * step.x(), step.y(), 1.05 * step.theta()))
        previous = true
        slam.add_scan(0.1 * index, odometry, settings.angle_min_rad, settings.angle_increment_rad,
                      indoor.at(x, y, yaw, index * 100_000_000))
    estimate, truth = slam.robot_in_map(odometry), previous
    slam_error = math.hypot(estimate.x() - truth.x(), estimate.y() - truth.y())
    odometry_error = math.hypot(odometry.x() - truth.x(), odometry.y() - truth.y())
    assert slam_error < 0.7 * odometry_error
    assert abs(math.degrees(estimate.theta() - truth.theta())) < 1.0 < abs(math.degrees(odometry.theta() - truth.theta()))
    assert slam.counts.keyframes > 20 and slam.counts.registrations_rejected == 0
    occupancy = slam.occupancy()
    assert np.count_nonzero(occupancy.cells == OCCUPIED) > 200
    assert beam_angles(settings).size == len(slam.keyframes[0].ranges)


def test_a_scan_takes_the_odometrys_pose_interpolated_at_its_time_and_none_outside_it():
    from clhero_mapping.scan_feed import OdometryHistory
    history = OdometryHistory(keep_s=1.0)
    history.add(1_000_000_000, gtsam.Pose2(0.0, 0.0, 0.0))
    history.add(1_100_000_000, gtsam.Pose2(0.1, 0.0, 0.2))
    history.add(1_100_000_000, gtsam.Pose2(9.0, 9.0, 0.0))  # a repeat of a stamp: not newer, ignored
    middle = history.at(1_050_000_000)
    assert (middle.x(), middle.y(), middle.theta()) == pytest.approx((0.05, 0.0, 0.1), abs=1e-12)
    assert history.at(1_100_000_000).x() == 0.1
    assert history.at(999_999_999) is None and history.at(1_100_000_001) is None
    history.add(3_900_000_000, gtsam.Pose2(0.9, 0.0, 0.0))
    history.add(5_000_000_000, gtsam.Pose2(1.0, 0.0, 0.0))
    history.forget_before(1_050_000_000)  # a scan of 1.05 s still waits: its poses stay, however old
    assert history.at(1_050_000_000) is not None
    history.forget_before(1_100_000_000)  # the pose just before a scan's time goes once it is not needed
    assert history.at(1_050_000_000) is None and history.at(1_100_000_000).x() == 0.1
    history.forget_before(None)  # none waiting: keep_s before the newest (and the pose just before that)
    assert history.at(1_100_000_000) is None and history.at(3_950_000_000) is not None


def test_the_map_message_carries_the_grid_as_it_is():
    from clhero_mapping.slam_node import occupancy_message, occupancy_of
    occupancy = build_map([wall_scan(2.0)] * 3, resolution_m=0.05, max_range_m=5.5)
    message = occupancy_message(occupancy, "map", 5_000_000_000)
    assert message.header.frame_id == "map" and message.header.stamp.sec == 5
    assert (message.info.width, message.info.height) == (occupancy.cells.shape[1], occupancy.cells.shape[0])
    back = occupancy_of(message)
    assert np.array_equal(back.cells, occupancy.cells) and back.origin_xy_m == pytest.approx(occupancy.origin_xy_m)


class RecordingSlam:
    """A stand-in SLAM that keeps what the feed gives it."""

    def __init__(self) -> None:
        self.added = []

    def add_scan(self, stamp_s, odometry, angle_min_rad, angle_increment_rad, ranges):
        self.added.append((stamp_s, odometry.x(), angle_min_rad, angle_increment_rad, list(ranges)))

    @property
    def map_from_odom(self):
        return gtsam.Pose2(float(len(self.added)), 0.0, 0.0)  # the correction after the n-th scan: x = n


def test_the_feed_hands_each_scan_over_once_the_odometry_passed_it_in_order_with_its_pose():
    from clhero_mapping.scan_feed import Scan, ScanFeed
    slam = RecordingSlam()
    feed = ScanFeed(slam, odometry_keep_s=1.0)
    feed.odometry(1_000_000_000, gtsam.Pose2(0.0, 0.0, 0.0))
    feed.scan(Scan(900_000_000, -1.0, 0.01, [1.0]))  # before any odometry: dropped, counted
    feed.scan(Scan(1_050_000_000, -1.0, 0.01, [2.0]))
    feed.scan(Scan(1_100_000_000, -1.0, 0.01, [3.0]))
    worked = feed.work()
    assert [(w.stamp_ns, w.mapped) for w in worked] == [(900_000_000, False)]  # the others wait
    assert feed.dropped == 1 and feed.waiting == 2 and slam.added == [] and feed.latest_stamp_ns is None
    assert worked[0].map_from_odom is None
    feed.odometry(1_100_000_000, gtsam.Pose2(0.2, 0.0, 0.0))  # exactly at the second scan's time
    worked = feed.work()
    assert [(w.stamp_ns, w.mapped) for w in worked] == [(1_050_000_000, True), (1_100_000_000, True)]
    assert [w.map_from_odom.x() for w in worked] == [1.0, 2.0]  # each scan's own correction, not the last's
    assert feed.latest_stamp_ns == 1_100_000_000
    assert [(a[0], a[1]) for a in slam.added] == [pytest.approx((1.05, 0.1)), pytest.approx((1.1, 0.2))]
    assert [a[4] for a in slam.added] == [[2.0], [3.0]]
    assert slam.added[0][2:4] == (-1.0, 0.01) and feed.waiting == 0 and feed.work() == []


def test_a_scan_heard_again_is_worked_once_however_often_it_comes():
    """A lockstep simulation publishes its first outputs again until its first tick is answered
    (as often as that takes on wall time): the SLAM takes each scan once."""
    from clhero_mapping.scan_feed import Scan, ScanFeed
    slam = RecordingSlam()
    feed = ScanFeed(slam, odometry_keep_s=1.0)
    feed.odometry(1_000_000_000, gtsam.Pose2(0.0, 0.0, 0.0))
    for _ in range(3):
        feed.scan(Scan(1_000_000_000, -1.0, 0.01, [1.0]))
    feed.scan(Scan(999_999_999, -1.0, 0.01, [9.0]))  # older than one taken: out of order, left out too
    feed.scan(Scan(1_000_000_001, -1.0, 0.01, [2.0]))  # a nanosecond newer: a scan of its own
    feed.odometry(1_100_000_000, gtsam.Pose2(0.1, 0.0, 0.0))
    worked = feed.work()
    assert [w.stamp_ns for w in worked] == [1_000_000_000, 1_000_000_001]
    assert [a[4] for a in slam.added] == [[1.0], [2.0]] and feed.repeats == 3


def test_the_node_s_parameters_set_the_slam_s_settings_and_the_laser_s_pose():
    from clhero_mapping.slam import settings_from_parameters
    settings, sensor = settings_from_parameters({"min_range_m": 0.4, "max_range_m": 4.0, "keyframe_distance_m": 0.3,
                                                 "keyframe_angle_rad": 0.2, "loop_search_radius_m": 2.0,
                                                 "map_resolution_m": 0.1, "laser_x_m": 0.3, "laser_y_m": -0.1,
                                                 "laser_yaw_rad": 0.5, "map_frame": "map"})
    assert (settings.registration.min_range_m, settings.registration.max_range_m) == (0.4, 4.0)
    assert (settings.keyframe_distance_m, settings.keyframe_angle_rad, settings.loop_search_radius_m,
            settings.map_resolution_m) == (0.3, 0.2, 2.0, 0.1)
    assert (sensor.x(), sensor.y(), sensor.theta()) == pytest.approx((0.3, -0.1, 0.5))
    defaults, mount = settings_from_parameters({})
    assert defaults == SlamSettings()
    assert (mount.x(), mount.y(), mount.theta()) == (LASER_MOUNT_POSITION_M[0], LASER_MOUNT_POSITION_M[1], 0.0)
