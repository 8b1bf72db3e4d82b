"""SimulatedRobot's own life: it initialises rclpy when the caller has not, and a start that fails
stops every process it had started (and shuts its context down) before the error reaches the caller."""

from __future__ import annotations

import pytest
import rclpy

from clhero_harness.sim_session import SimulatedRobot

pytestmark = pytest.mark.slow


def test_a_failed_start_stops_what_it_started(tmp_path):
    assert not rclpy.ok()  # no rclpy.init() by the caller: the session makes a context of its own
    robot = SimulatedRobot(real_time_factor=1.0, patterns=["no_such_pattern"], log_dir=tmp_path)
    with pytest.raises(RuntimeError, match="no_such_pattern"):
        robot.start(timeout=8.0)
    processes = robot.bringup.processes
    assert set(processes) == {"sim_control_interface", "gait_pattern_interface", "command_interface",
                              "gait_patterns", "legs_odometry", "clhero_vel_interface"}
    assert not any(process.alive() for process in processes.values())
    assert robot.context is None and robot.observer is None and robot.orders is None
    assert not rclpy.ok()
