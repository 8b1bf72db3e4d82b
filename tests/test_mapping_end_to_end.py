"""`clhero_bringup sim --world indoor --slam` on real DDS (docs/mapping.md): the robot walks in
the hall, the SLAM publishes the map and map -> odom, map_saver writes map_server's pair of it,
and the map's walls are where the world's are."""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path
from typing import Optional

import gtsam
import numpy as np
import pytest
import rclpy
from nav_msgs.msg import OccupancyGrid
from tf2_msgs.msg import TFMessage

from clhero_core.robot_geometry import LASER_MOUNT_POSITION_M
from clhero_core.ros.messages import stamp_ns
from clhero_core.ros.qos import LATCHED_QOS
from clhero_harness.cpu_load import a_busy_core
from clhero_harness.mapping_tour import world_footprints
from clhero_harness.sim_session import SimulatedRobot
from clhero_mapping.map_accuracy import map_accuracy
from clhero_mapping.occupancy_grid import OCCUPIED, load_map
from clhero_mapping.slam_node import occupancy_of
from clhero_sim_control.laser import LaserSettings, beam_angles
from clhero_sim_control.terrain import IndoorWorld

pytestmark = pytest.mark.slow


def test_the_slam_maps_the_hall_while_the_robot_walks_and_the_map_saver_writes_it(tmp_path):
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        with SimulatedRobot(real_time_factor=0.0, context=context, log_dir=tmp_path / "logs", slam=True,
                            overrides=["sim_control_interface.world=indoor", "slam.map_period_s=1.0"]) as robot:
            node = robot.observer.node
            maps, corrections = [], []
            node.create_subscription(OccupancyGrid, "map", maps.append, LATCHED_QOS)
            node.create_subscription(TFMessage, "/tf", lambda message: corrections.extend(
                t for t in message.transforms if (t.header.frame_id, t.child_frame_id) == ("map", "odom")), 100)
            robot.stand_up()
            walk = robot.walk(8)
            assert walk.distance_m > 1.0
            stop = robot.sim_time()
            # the tick held: the SLAM works through the scans so far, its map comes on wall time
            deadline = time.monotonic() + 60.0
            while not (maps and stamp_ns(maps[-1].header.stamp) * 1e-9 > stop - 0.15) and time.monotonic() < deadline:
                time.sleep(0.1)
            assert maps and stamp_ns(maps[-1].header.stamp) * 1e-9 > stop - 0.15, "no map of the whole walk"
            poses = [(pose.x, pose.y, pose.yaw) for pose in robot.observer.poses]
            saved = subprocess.run([sys.executable, "-m", "clhero_mapping.map_saver", "-f", str(tmp_path / "hall"),
                                    "--timeout", "20"], capture_output=True, text=True, timeout=60)
    finally:
        rclpy.shutdown(context=context)
    assert saved.returncode == 0, saved.stderr
    assert corrections and all(math.isfinite(t.transform.translation.x) for t in corrections)
    latest = maps[-1]
    assert latest.header.frame_id == "map" and latest.info.resolution == pytest.approx(0.05)
    occupancy = occupancy_of(latest)
    loaded = load_map(tmp_path / "hall.yaml")
    assert loaded.resolution_m == pytest.approx(0.05) and np.count_nonzero(loaded.cells == OCCUPIED) > 300
    laser = [gtsam.Pose2(x, y, yaw).compose(gtsam.Pose2(LASER_MOUNT_POSITION_M[0], LASER_MOUNT_POSITION_M[1], 0.0))
             for x, y, yaw in poses[::25]]
    angles = beam_angles(LaserSettings())
    accuracy = map_accuracy(occupancy, world_footprints(IndoorWorld()), laser, angles, max_range_m=5.5)
    assert np.count_nonzero(occupancy.cells == OCCUPIED) > 300
    assert accuracy.precision > 0.9, accuracy


DETERMINISM_CYCLES = 4
#: The map of the walk's last scans: stamped within this of the held tick [s of sim time] (the
#: scans come every 0.1 s and the last one waits for the odometry to pass it).
LAST_SCANS_S = 0.15
#: How long the SLAM may take to work the walk's last scans while the tick is held [s].
LAST_MAP_TIMEOUT_S = 60.0


def final_map(maps: list, stop_s: float) -> Optional[OccupancyGrid]:
    """The SLAM's map once it has worked every scan it will while the tick is held at stop_s: a
    map of the last scans, published again with the same stamp (the map thread publishes every
    map_period_s; a first map of the last scans may still lack the very last one)."""
    deadline = time.monotonic() + LAST_MAP_TIMEOUT_S
    while time.monotonic() < deadline:
        if len(maps) >= 2 and stamp_ns(maps[-1].header.stamp) == stamp_ns(maps[-2].header.stamp) \
                and stamp_ns(maps[-1].header.stamp) * 1e-9 > stop_s - LAST_SCANS_S:
            return maps[-1]
        time.sleep(0.05)
    return None


def map_a_walk(tmp_path: Path, name: str, real_time_factor: float) -> bytes:
    """Stand up and walk in the hall with the SLAM; the map of every scan."""
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        with SimulatedRobot(real_time_factor=real_time_factor, context=context, log_dir=tmp_path / name, slam=True,
                            overrides=["sim_control_interface.world=indoor", "slam.map_period_s=0.5"]) as robot:
            maps = []
            robot.observer.node.create_subscription(OccupancyGrid, "map", maps.append, LATCHED_QOS)
            robot.stand_up()
            robot.walk(DETERMINISM_CYCLES)
            final = final_map(maps, robot.sim_time())
            assert final is not None, "no map of the whole walk"
            return bytes(np.asarray(final.data, dtype=np.int8))
    finally:
        rclpy.shutdown(context=context)


def test_the_same_walk_gives_the_same_map_fast_and_loaded_or_slow(tmp_path):
    """In lockstep the SLAM maps every scan from the first with its own pose: the map is the same
    to the cell at full speed beside a busy core and at 2x."""
    with a_busy_core():
        loaded = map_a_walk(tmp_path, "loaded", 0.0)
    slow = map_a_walk(tmp_path, "slow", 2.0)
    assert np.count_nonzero(np.frombuffer(loaded, dtype=np.int8) == OCCUPIED) > 200
    assert loaded == slow, "the two maps differ"


def test_slam_replay_maps_a_recorded_tour_again_to_the_same_map(tmp_path):
    """A lockstep walk recorded with its scans, odometry and maps: slam_replay over the recording
    gives the node's last map cell for cell, and writes it as map_saver does."""
    from clhero_core.recording.reader import read_recording
    from clhero_mapping.slam_replay import cells_differing, last_recorded_map, recorded_parameters, replay
    recording = tmp_path / "tour.mcap"
    context = rclpy.context.Context()
    rclpy.init(context=context)
    try:
        with SimulatedRobot(real_time_factor=0.0, context=context, log_dir=tmp_path / "logs", slam=True,
                            recording=recording, overrides=["sim_control_interface.world=indoor",
                                                            "slam.map_period_s=0.5"]) as robot:
            maps = []
            robot.observer.node.create_subscription(OccupancyGrid, "map", maps.append, LATCHED_QOS)
            robot.stand_up()
            robot.walk(DETERMINISM_CYCLES)
            stop = robot.sim_time()
            assert final_map(maps, stop) is not None, "no map of the whole walk"
            time.sleep(1.5)  # the recorder's writer takes it too
    finally:
        rclpy.shutdown(context=context)
    recorded = read_recording(recording)
    assert {"/scan", "/legs_odom", "/map", "/tf", "/tf_static"} <= set(recorded.topics)
    parameters = recorded_parameters(recorded)
    assert parameters and parameters["lockstep"] in ("True", "true")
    stamp, node_map = last_recorded_map(recorded)
    assert stamp * 1e-9 > stop - LAST_SCANS_S
    replayed = replay(recorded, parameters, until_ns=stamp)
    assert replayed.keyframes > 5 and replayed.dropped == 0
    assert cells_differing(replayed.occupancy, node_map) == 0
    changed = replay(recorded, {**parameters, "keyframe_distance_m": "0.5"}, until_ns=stamp)
    assert changed.keyframes < replayed.keyframes
    written = subprocess.run([sys.executable, "-m", "clhero_mapping.slam_replay", str(recording), "-f",
                              str(tmp_path / "again"), "--until", f"{stamp * 1e-9:.9f}"],
                             capture_output=True, text=True, timeout=120)
    assert written.returncode == 0, written.stderr
    assert " 0 of " in written.stdout, written.stdout
    assert np.array_equal(load_map(tmp_path / "again.yaml").cells, node_map.cells)
