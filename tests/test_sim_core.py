"""RobotSimulation (MuJoCo + drives, no ROS): poses, commands, state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from clhero_core.leg_commands import LegCommandSet
from clhero_core.robot_geometry import HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M
from clhero_sim_control.simulation import RealTimePacer, RobotSimulation

STAND_UP = LegCommandSet(pos=[0.0] * 6, vel=[2.0] * 6, acel=[1200.0] * 6, decel=[1200.0] * 6,
                         new_acel_profile=[True] * 6, position_command=[True] * 6)


def step_with_keep_alive(simulation: RobotSimulation, command: LegCommandSet, steps: int, period_steps: int = 50):
    """Step while re-sending the command every period_steps (the command interface's 20 Hz keep-alive)."""
    for _ in range(steps // period_steps):
        simulation.take_command(command)
        simulation.step(period_steps)


def test_lying_start_then_standing_up_on_the_drives():
    simulation = RobotSimulation()
    simulation.step(200)
    assert simulation.chassis_on_floor()
    assert simulation.base_state().position[2] == pytest.approx(HIP_HEIGHT_ABOVE_CHASSIS_BOTTOM_M, abs=0.002)
    step_with_keep_alive(simulation, STAND_UP, 3000)
    assert simulation.command_timeouts == 0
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


def spin_at(velocity: float) -> LegCommandSet:
    return LegCommandSet(vel=[velocity] * 6)


def test_command_watchdog_halts_the_legs_on_silence_and_obeys_the_next_command():
    simulation = RobotSimulation(initial_pose="standing", command_timeout=0.25)
    simulation.set_pose(0.0, 0.0, 0.0, z=30.0)  # falling freely for the whole test: the legs turn freely
    assert simulation.take_command(spin_at(2.0))
    assert not simulation.take_command(spin_at(2.0))  # a re-send changes nothing
    simulation.step(200)
    assert np.all(simulation.leg_velocities() > 1.5)
    step_with_keep_alive(simulation, spin_at(2.0), 1000)  # a steady 20 Hz stream never trips it
    assert simulation.command_timeouts == 0 and np.all(simulation.leg_velocities() > 1.5)
    silent_from = simulation.command_watchdog.last_fed  # the last keep-alive
    while simulation.command_timeouts == 0 and simulation.time < silent_from + 1.0:
        simulation.step(1)
    halted_after = simulation.time - silent_from
    control_period = simulation.control_steps * simulation.timestep
    assert 0.25 < halted_after <= 0.25 + control_period + 1e-9
    simulation.step(500)  # the default deceleration stops the legs, and they stay stopped
    assert simulation.command_timeouts == 1
    assert np.all(np.abs(simulation.leg_velocities()) < 0.05)
    assert simulation.take_command(spin_at(2.0))  # the same command after a timeout is obeyed again
    simulation.step(200)
    assert np.all(simulation.leg_velocities() > 1.5)


def test_no_command_ever_trips_nothing_and_the_pacer_keeps_the_factor():
    simulation = RobotSimulation(command_timeout=0.05)
    simulation.step(500)
    assert simulation.command_timeouts == 0
    pacer = RealTimePacer(2.0, max_lag=0.1)
    pacer.anchor(10.0, 0.0)
    assert pacer.sleep_needed(10.0, 1.0) == pytest.approx(0.5)  # 1 s of sim time = 0.5 s at 2x
    assert pacer.sleep_needed(10.6, 1.0) == 0.0  # behind, within the lag: catch up
    assert pacer.sleep_needed(11.0, 1.0) == 0.0  # far behind: re-anchored at (11, 1)
    assert pacer.sleep_needed(11.0, 1.2) == pytest.approx(0.1)
    assert RealTimePacer(0.0).sleep_needed(0.0, 100.0) == 0.0


def test_relay_throttle_holds_the_simulation_back_only_while_the_relay_lags():
    from clhero_sim_control.simulation import RelayThrottle

    throttle = RelayThrottle(max_lag=0.05, stale_after=0.5)
    assert not throttle.must_wait(10.0, 1.0)  # no relay seen yet (no command interface): run free
    throttle.relayed(9.96, wall_time=1.0)
    assert not throttle.must_wait(10.0, 1.0)  # 40 ms behind: within the lag
    assert not throttle.must_wait(10.01, 1.0)  # 50 ms: still within
    assert throttle.must_wait(10.02, 1.0)  # 60 ms: wait
    throttle.relayed(9.95, wall_time=1.1)  # an older stamp arriving late does not move the newest back
    assert not throttle.must_wait(10.0, 1.1)
    assert throttle.must_wait(10.02, 1.59)
    assert not throttle.must_wait(10.02, 1.61)  # the relay went silent 0.5 s ago: nothing to wait for
    off = RelayThrottle(max_lag=0.0)
    off.relayed(0.0, 0.0)
    assert not off.enabled and not off.must_wait(100.0, 0.0)


@pytest.mark.slow
def test_the_simulations_time_stays_on_the_nanosecond_grid_of_its_steps_past_181_s():
    """MuJoCo's own sum of 1 ms timesteps is 1 ns off its step count from 180.965 s on: a leg
    state stamped there falls off the lockstep's tick grid and the run leaves lockstep. The
    simulation counts its steps instead (200 s here, every control period checked)."""
    from clhero_core.lockstep import stamp_ns_of

    simulation = RobotSimulation()
    assert simulation.timestep_ns == 1_000_000
    off = []
    for _ in range(200_000 // simulation.control_steps):
        simulation.step(simulation.control_steps)
        if stamp_ns_of(simulation.time) != simulation.time_ns:
            off.append(simulation.time_ns)
    assert simulation.time_ns == 200 * 10**9 and simulation.time == 200.0
    assert not off, f"{len(off)} control periods off the grid, the first at {off[0] * 1e-9:.3f} s"
    simulation.reset()
    assert simulation.time == 0.0 and simulation.time_ns == 0


def test_an_output_schedule_stays_on_its_nanosecond_grid_over_an_hour_of_sim_time():
    """200 Hz from 1 ms steps for an hour: due at every 5 ms and never between (a float sum of
    periods drifts a step off, and the stream leaves the lockstep's grid); a stream that falls
    behind is due once, then on its grid again; rate 0 is due once."""
    from clhero_sim_control.simulation import OutputSchedule

    schedule = OutputSchedule(200.0)
    due_at = [step for step in range(3_600_000) if schedule.due(step / 1000)]
    assert len(due_at) == 720_000 and all(step % 5 == 0 for step in due_at)
    late = OutputSchedule(200.0)  # its grid: 0, 5, 10, 15 ... ms
    assert late.due(0.0) and not late.due(0.004) and late.due(0.012)  # 5 and 10 ms missed: once
    assert not late.due(0.013) and not late.due(0.014) and late.due(0.015) and not late.due(0.016)
    assert late.due(0.020)
    once = OutputSchedule(0.0)
    assert once.due(0.0) and not once.due(1.0)
