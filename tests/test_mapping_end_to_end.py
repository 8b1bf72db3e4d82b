"""`clhero_bringup sim --world indoor --slam` on real DDS (docs/mapping.md): the robot walks in
the hall, the SLAM publishes the map and map -> odom, map_saver writes map_server's pair of it,
and the map's walls are where the world's are."""

from __future__ import annotations

import math
import subprocess
import sys
import time

import numpy as np
import pytest
import rclpy
from nav_msgs.msg import OccupancyGrid
from tf2_msgs.msg import TFMessage

from clhero_core.ros.messages import stamp_ns
from clhero_core.ros.qos import LATCHED_QOS
from clhero_harness.mapping_tour import world_footprints
from clhero_harness.sim_session import SimulatedRobot
from clhero_mapping.map_accuracy import map_accuracy
from clhero_mapping.occupancy_grid import OCCUPIED, load_map
from clhero_mapping.slam_node import occupancy_of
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
            trajectory = np.array([[pose.x, pose.y] for pose in robot.observer.poses])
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
    accuracy = map_accuracy(occupancy, world_footprints(IndoorWorld()), trajectory, reach_m=5.5)
    assert np.count_nonzero(occupancy.cells == OCCUPIED) > 300
    assert accuracy.precision > 0.9, accuracy
