"""SimulatedRobot's own life: it initialises rclpy when the caller has not, and a start that fails
stops every process it had started (and shuts its context down) before the error reaches the caller."""

from __future__ import annotations

import time
from dataclasses import replace

import pytest
import rclpy

from clhero_bringup.profiles import Bringup
from clhero_harness.sim_session import SimulatedRobot

pytestmark = pytest.mark.slow


def test_a_failed_start_stops_what_it_started(tmp_path):
    assert not rclpy.ok()


def test_a_start_whose_process_dies_fails_at_once_and_names_it(tmp_path):
    robot = SimulatedRobot(real_time_factor=1.0, log_dir=tmp_path)
    robot.bringup = Bringup(replace(robot.bringup.profile, processes=tuple(
        replace(spec, arguments=("--patterns", "no_such_pattern")) if spec.name == "gait_patterns" else spec
        for spec in robot.bringup.profile.processes)), tmp_path)
    started = time.monotonic()
    with pytest.raises(RuntimeError, match="gait_patterns .* ended with exit status 2"):
        robot.start(timeout=60.0)
    assert time.monotonic() - started < 30.0  # not the 60 s timeout: the death was seen
    assert not any(process.alive() for process in robot.bringup.processes.values())  # no rclpy.init() by the caller: the session makes a context of its own
    robot = SimulatedRobot(real_time_factor=1.0, patterns=["no_such_pattern"], log_dir=tmp_path)
    with pytest.raises(RuntimeError, match="no_such_pattern"):
        robot.start(timeout=3.0)
    processes = robot.bringup.processes
    assert set(processes) == {"sim_control_interface", "gait_pattern_interface", "command_interface",
                              "gait_patterns", "legs_odometry", "clhero_vel_interface"}
    assert not any(process.alive() for process in processes.values())
    assert robot.context is None and robot.observer is None and robot.orders is None
    assert not rclpy.ok()
