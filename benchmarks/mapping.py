"""Mapping the indoor world (docs/mapping.md "Measured"): the SLAM against mapping on the leg
odometry alone, both against the world's own geometry.

`clhero_bringup sim --world indoor --slam` in lockstep, as fast as it computes: the robot stands
up, walks down the long corridor, turns round, walks back into the hall, turns round again and
walks a loop through the hall.
The benchmark listens to the scans, the leg odometry, the SLAM's map -> odom and the ground
truth. It prints, each beside its target:
  - the SLAM's map and the odometry-only map (the same keyframes' scans at the leg odometry's
    poses: what gmapping had to correct): wall precision and recall at 5 cm cells;
  - the final position error of the SLAM and of the odometry against MuJoCo's ground truth;
  - the SLAM's CPU share (its process' CPU time over the run's wall time) and its lag (the scans
    it had not worked on when the walk ended);
  - the laser's cost against the physics' (in-process: a scan's casting time ten times a second
    against a second's physics steps of the standing robot in the same world).
Writes mapping.json and mapping.png (both maps over the true floor plan) to the output folder.
"""

from __future__ import annotations

import math
import pathlib
import sys
import threading
import time

import gtsam
import mujoco
import numpy as np
import rclpy
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan
from tf2_msgs.msg import TFMessage

from clhero_core.angles import yaw_from_quaternion
from clhero_core.atomic_files import write_figure_atomically, write_json_atomically
from clhero_core.robot_geometry import LASER_MOUNT_POSITION_M
from clhero_core.ros.messages import stamp_ns
from clhero_core.ros.qos import LATCHED_QOS, MEASUREMENT_QOS
from clhero_harness.mapping_tour import world_footprints
from clhero_harness.sim_session import SimulatedRobot
from clhero_mapping.map_accuracy import map_accuracy
from clhero_mapping.occupancy_grid import OCCUPIED, build_map
from clhero_mapping.scan_registration import beam_angles
from clhero_mapping.slam import SlamSettings, moved_enough
from clhero_mapping.slam_node import occupancy_of
from clhero_sim_control.laser import SimulatedLaser
from clhero_sim_control.robot_model import load_model
from clhero_sim_control.terrain import IndoorWorld

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from gait_controller_chain import fresh_recording, start_simulation_benchmark  # noqa: E402

#: The tour: tripod cycles down the corridor (about 0.33 m each) and back, then a loop through the
#: hall (its sides, each followed by a quarter turn left).
CORRIDOR_CYCLES = 50
HALL_LOOP_CYCLES = (9, 6, 9, 6)
#: The walls the laser saw are cast from every this many scans' true poses (map_accuracy).
ACCURACY_SCAN_STEP = 5
#: Targets (docs/mapping.md).
WALL_TARGET, FINAL_ERROR_TARGET_M, LASER_SHARE_TARGET = 0.95, 0.10, 0.10
SENSOR = gtsam.Pose2(LASER_MOUNT_POSITION_M[0], LASER_MOUNT_POSITION_M[1], 0.0)


class Listener:
    """What the benchmark hears: scans, odometry, map -> odom, maps."""

    def __init__(self, node) -> None:
        self.lock = threading.Lock()
        self.scans, self.odometry, self.corrections, self.maps = [], [], [], []
        node.create_subscription(LaserScan, "scan", lambda m: self._add(self.scans, m), MEASUREMENT_QOS)
        node.create_subscription(Odometry, "legs_odom", lambda m: self._add(self.odometry, (
            stamp_ns(m.header.stamp), m.pose.pose.position.x, m.pose.pose.position.y,
            yaw_from_quaternion(m.pose.pose.orientation.w, m.pose.pose.orientation.x, m.pose.pose.orientation.y,
                                m.pose.pose.orientation.z))), MEASUREMENT_QOS)
        node.create_subscription(TFMessage, "/tf", self._on_tf, 100)
        node.create_subscription(OccupancyGrid, "map", lambda m: self._add(self.maps, m), LATCHED_QOS)

    def _add(self, store: list, item) -> None:
        with self.lock:
            store.append(item)

    def _on_tf(self, message: TFMessage) -> None:
        for transform in message.transforms:
            if (transform.header.frame_id, transform.child_frame_id) == ("map", "odom"):
                rotation = transform.transform.rotation
                self._add(self.corrections, (stamp_ns(transform.header.stamp), gtsam.Pose2(
                    transform.transform.translation.x, transform.transform.translation.y,
                    yaw_from_quaternion(rotation.w, rotation.x, rotation.y, rotation.z))))


def odometry_at(odometry: list, stamp: int):
    times = [item[0] for item in odometry]
    index = min(range(len(times)), key=lambda i: abs(times[i] - stamp))
    _, x, y, yaw = odometry[index]
    return gtsam.Pose2(x, y, yaw)


def odometry_only_map(scans: list, odometry: list):
    """The scans at the leg odometry's poses, one at each keyframe the SLAM's rule would take."""
    settings = SlamSettings()
    chosen, last = [], None
    for scan in scans:
        pose = odometry_at(odometry, stamp_ns(scan.header.stamp))
        if last is not None and not moved_enough(last, pose, settings):
            continue
        last = pose
        ranges = np.asarray(scan.ranges, dtype=np.float64)
        ranges[ranges < settings.registration.min_range_m] = np.nan
        chosen.append((pose.compose(SENSOR), beam_angles_of(scan), ranges))
    return build_map(chosen, settings.map_resolution_m, settings.registration.max_range_m)


def beam_angles_of(scan: LaserScan) -> np.ndarray:
    return beam_angles(scan.angle_min, scan.angle_increment, len(scan.ranges))


def true_laser_poses(scans: list, truth: list) -> list:
    """The laser's true pose at every ACCURACY_SCAN_STEP-th scan (the ground truth nearest its stamp)."""
    times = np.array([item[0] for item in truth])
    poses = []
    for scan in scans[::ACCURACY_SCAN_STEP]:
        _, x, y, yaw = truth[int(np.argmin(np.abs(times - stamp_ns(scan.header.stamp) * 1e-9)))]
        poses.append(gtsam.Pose2(x, y, yaw).compose(SENSOR))
    return poses


def laser_share(repeats: int = 3) -> tuple[float, float]:
    """(a second's scans [s], a second's physics [s]) of the standing robot in the indoor world:
    each the fastest of `repeats` timings after a warm-up (the first calls pay for caches)."""
    model = load_model(world=IndoorWorld())
    data = mujoco.MjData(model)
    data.qpos[2] = 0.16
    laser = SimulatedLaser(model)
    mujoco.mj_forward(model, data)
    steps = int(round(1.0 / model.opt.timestep))
    mujoco.mj_step(model, data, nstep=steps // 10)
    laser.scan(data, 0)
    physics, scans = [], []
    for _ in range(repeats):
        started = time.perf_counter()
        mujoco.mj_step(model, data, nstep=steps)
        physics.append(time.perf_counter() - started)
        started = time.perf_counter()
        for index in range(100):
            laser.scan(data, index)
        scans.append((time.perf_counter() - started) / 10.0)
    return min(scans), min(physics)


def cpu_seconds(pid: int) -> float:
    fields = pathlib.Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / 100.0  # utime + stime, clock ticks of 1/100 s


def main() -> None:
    options, output = start_simulation_benchmark(__doc__, "mapping", 0.0, "output/mapping")
    world = IndoorWorld()
    with SimulatedRobot(real_time_factor=options.real_time_factor, slam=True, log_dir=output / "logs",
                        recording=fresh_recording(output, "tour"),
                        overrides=["sim_control_interface.world=indoor", "slam.map_period_s=1.0"]) as robot:
        listener = Listener(robot.observer.node)
        slam_pid = robot.bringup.processes["slam"].pid
        cpu_before, wall_before = cpu_seconds(slam_pid), time.monotonic()
        robot.stand_up()
        robot.walk(CORRIDOR_CYCLES)
        robot.turn("left", math.pi)
        robot.walk(CORRIDOR_CYCLES)
        robot.turn("left", math.pi)
        for cycles in HALL_LOOP_CYCLES:  # a loop through the hall, left turns
            robot.walk(cycles)
            robot.turn("left", math.pi / 2.0)
        end = robot.sim_time()
        wall = time.monotonic() - wall_before
        cpu = cpu_seconds(slam_pid) - cpu_before
        with listener.lock:
            waiting = sum(1 for scan in listener.scans if stamp_ns(scan.header.stamp) >
                          (listener.corrections[-1][0] if listener.corrections else 0))
        # the tick held: the SLAM works through the scans so far, its map comes on wall time
        caught_up_after = time.monotonic()
        deadline = caught_up_after + 120.0
        while time.monotonic() < deadline and not (listener.maps and stamp_ns(listener.maps[-1].header.stamp) * 1e-9
                                                  > end - 0.15):
            time.sleep(0.1)
        caught_up_after = time.monotonic() - caught_up_after
        truth = [(p.time, p.x, p.y, p.yaw) for p in robot.observer.poses]
    rclpy.shutdown()
    with listener.lock:
        scans, odometry, corrections, maps = (list(listener.scans), list(listener.odometry),
                                               list(listener.corrections), list(listener.maps))
    trajectory = np.array([[x, y] for _, x, y, _ in truth])
    footprints = world_footprints(world)
    slam_map, odometry_map = occupancy_of(maps[-1]), odometry_only_map(scans, odometry)
    seen_from, angles, reach = true_laser_poses(scans, truth), beam_angles_of(scans[0]), SlamSettings().registration.max_range_m
    slam_accuracy = map_accuracy(slam_map, footprints, seen_from, angles, reach)
    odometry_accuracy = map_accuracy(odometry_map, footprints, seen_from, angles, reach)
    final_stamp, correction = corrections[-1]
    final_odometry = odometry_at(odometry, final_stamp)
    final_slam = correction.compose(final_odometry)
    true = min(truth, key=lambda item: abs(item[0] - final_stamp * 1e-9))
    slam_error = math.hypot(final_slam.x() - true[1], final_slam.y() - true[2])
    odometry_error = math.hypot(final_odometry.x() - true[1], final_odometry.y() - true[2])
    scan_cost, physics_cost = laser_share()
    path = float(np.sum(np.linalg.norm(np.diff(trajectory, axis=0), axis=1)))
    figures = {
        "sim_time_s": end, "wall_time_s": wall, "path_m": path, "scans": len(scans),
        "slam": {"precision": slam_accuracy.precision, "recall": slam_accuracy.recall, "final_error_m": slam_error},
        "odometry_only": {"precision": odometry_accuracy.precision, "recall": odometry_accuracy.recall,
                          "final_error_m": odometry_error},
        "slam_cpu_share": cpu / wall, "real_time_factor": end / wall, "slam_scans_waiting_at_the_end": waiting,
        "map_of_every_scan_after_the_walk_s": caught_up_after,
        "laser_cost_per_sim_second_s": scan_cost, "physics_per_sim_second_s": physics_cost,
    }
    print(f"tour: {path:.1f} m in {end:.0f} s of sim time ({wall:.0f} s wall), {len(scans)} scans")
    print(f"{'':24s}{'SLAM':>10s}{'odometry':>10s}{'target':>10s}")
    print(f"{'wall precision':24s}{slam_accuracy.precision:10.1%}{odometry_accuracy.precision:10.1%}{WALL_TARGET:>10.0%}")
    print(f"{'wall recall':24s}{slam_accuracy.recall:10.1%}{odometry_accuracy.recall:10.1%}{WALL_TARGET:>10.0%}")
    print(f"{'final error [m]':24s}{slam_error:10.3f}{odometry_error:10.3f}{FINAL_ERROR_TARGET_M:>10.2f}")
    print(f"SLAM: {cpu / wall:.1%} of a core over the run, which went at {end / wall:.1f}x real time with the SLAM "
          f"in step; {waiting} scans not yet worked on when the walk ended; the map of every scan "
          f"{caught_up_after:.1f} s of wall time after it")
    print(f"laser: {scan_cost * 1e3:.2f} ms of casting per second of sim time against {physics_cost * 1e3:.1f} ms of "
          f"physics: {scan_cost / physics_cost:.1%} (target under {LASER_SHARE_TARGET:.0%})")
    write_json_atomically(output / "mapping.json", figures)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figure, axes = plt.subplots(2, 1, figsize=(12, 9))
    for axis, (name, occupancy) in zip(axes, (("SLAM", slam_map), ("leg odometry alone", odometry_map))):
        occupied = occupancy.centres(OCCUPIED)
        for footprint in footprints:
            cos, sin = math.cos(footprint.yaw_rad), math.sin(footprint.yaw_rad)
            hx, hy = footprint.half_size
            corners = [(footprint.centre[0] + cos * a - sin * b, footprint.centre[1] + sin * a + cos * b)
                       for a, b in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy))]
            axis.plot(*zip(*corners), color="0.6", linewidth=0.8)
        axis.scatter(occupied[:, 0], occupied[:, 1], s=0.3, color="black")
        axis.plot(trajectory[:, 0], trajectory[:, 1], color="tab:blue", linewidth=0.8)
        axis.set_title(f"{name} (black) over the true floor plan (grey), the true path (blue)")
        axis.set_aspect("equal")
    write_figure_atomically(figure, output / "mapping.png", dpi=90)


if __name__ == "__main__":
    main()
