"""RobotSimulation (MuJoCo + drives, no ROS): poses, commands, state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clhero_gait_controller.robot_geometry import HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M
from clhero_sim_control.simulation import RobotSimulation


def test_lying_start_then_standing_up_on_the_drives():
    simulation = RobotSimulation()
    simulation.step(200)
    assert simulation.chassis_on_floor()
    assert simulation.base_state().position[2] == pytest.approx(HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M, abs=0.002)
    simulation.command([0.0] * 6, [2.0] * 6, [1200.0] * 6, [1200.0] * 6, [True] * 6, [True] * 6)
    simulation.step(3000)
    assert np.all(np.abs((simulation.leg_positions() + math.pi) % (2 * math.pi) - math.pi) < math.radians(1.0))
    assert simulation.base_state().position[2] == pytest.approx(0.158, abs=0.004)  # 2 R minus the leg sag
    assert not simulation.chassis_on_floor()
    assert np.all(np.abs(simulation.leg_efforts()) < 3.0)
    imu = simulation.imu()
    assert imu.linear_acceleration[2] == pytest.approx(9.81, abs=0.2)  # at rest: the IMU feels gravity


def test_set_pose_and_reset():
    simulation = RobotSimulation(initial_pose="standing")
    simulation.set_pose(1.0, -0.5, math.pi / 2)
    state = simulation.base_state()
    assert state.position[:2] == pytest.approx((1.0, -0.5)) and state.yaw == pytest.approx(math.pi / 2)
    with pytest.raises(ValueError):
        simulation.set_pose(math.nan, 0.0, 0.0)
    with pytest.raises(ValueError):
        simulation.set_pose(0.0, 0.0, 0.0, leg_angles=[0.0] * 5)
    simulation.step(100)
    simulation.reset()
    assert simulation.time == 0.0 and simulation.base_state().position[:2] == pytest.approx((0.0, 0.0))
    with pytest.raises(ValueError):
        RobotSimulation(initial_pose="flying")
