"""cmd_vel through clhero_vel_interface and the full chain on MuJoCo (sim profile): the robot walks
forward and backward at the commanded speed, turns at the commanded rate, walks on an arc, stops
on silence, and ignores malformed commands."""

from __future__ import annotations

import math

import pytest
from robot_checks import assert_halted, simulated_stack

from clhero_harness.sim_session import CmdVelStream, SimulatedRobot, unwrap_yaw_change

pytestmark = pytest.mark.slow

REAL_TIME_FACTOR = 1.5
TIMEOUT_S = 120.0


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    """A stack of its own: the speeds are judged on a cmd_vel interface that has seen nothing but
    this module's twists (on the shared stack a 0.15 m/s walk once came out at 0.10). The twists
    come on wall time, as a navigation stack's: this process stays out of the lockstep barrier."""
    with simulated_stack(tmp_path_factory.mktemp("vel_logs"), REAL_TIME_FACTOR, stand=True, in_step=False) as robot:
        source = CmdVelStream(robot.context)
        yield robot, source
        source.close()


def idle(robot: SimulatedRobot, source: CmdVelStream) -> None:
    """A zero twist: the interface stands the robot up and goes quiet."""
    source.drive(0.0, 0.0)
    assert robot.orders.wait_for_status(lambda s: s.active_pattern == "stand_up", 20.0)
    robot.wait_until(lambda: robot.legs_near(0.0, math.radians(5.0)), TIMEOUT_S)
    source.silence()


@pytest.mark.parametrize("speed, cycles", [(0.05, 1), (0.10, 2), (0.15, 2), (-0.10, 2)])
def test_the_robot_walks_at_the_commanded_speed(stack, speed, cycles):
    robot, source = stack
    since = robot.sim_time()
    source.drive(speed, 0.0)
    begin, end, _ = robot.whole_cycles("alternating_tripod", cycles, since)
    along, across = begin.moved_to(end)
    measured = along / (end.time - begin.time)
    idle(robot, source)
    assert measured == pytest.approx(speed, rel=0.10), f"commanded {speed} m/s, walked {measured:.4f} m/s"
    assert abs(across) < 0.1 * abs(along)


@pytest.mark.parametrize("yaw_rate", [0.3, -0.3])
def test_the_robot_turns_at_the_commanded_rate(stack, yaw_rate):
    robot, source = stack
    since = robot.sim_time()
    source.drive(0.0, yaw_rate)
    begin, end, poses = robot.whole_cycles("turn", 1, since)
    measured = unwrap_yaw_change(poses) / (end.time - begin.time)
    idle(robot, source)
    assert measured == pytest.approx(yaw_rate, rel=0.20), f"commanded {yaw_rate} rad/s, turned {measured:.4f}"


def test_an_arc_command_walks_the_commanded_curvature(stack):
    robot, source = stack
    speed, yaw_rate = 0.10, 0.10  # a 1 m radius to the left
    since = robot.sim_time()
    source.drive(speed, yaw_rate)
    begin, end, poses = robot.whole_cycles("alternating_tripod", 2, since)
    idle(robot, source)
    path = sum(math.hypot(b.x - a.x, b.y - a.y) for a, b in zip(poses[::25], poses[25::25] + [poses[-1]]))
    curvature = unwrap_yaw_change(poses) / path
    assert curvature == pytest.approx(yaw_rate / speed, rel=0.25), f"curvature {curvature:.3f} 1/m"


def test_silence_stops_the_walk_within_1_s_of_sim_time(stack):
    robot, source = stack
    since = robot.sim_time()
    source.drive(0.10, 0.0)
    robot.wait_for_state_entries("alternating_tripod", 3, 2, since=since, timeout=TIMEOUT_S)
    source.silence()
    silent_from = robot.sim_time()
    status = robot.orders.wait_for_status(lambda s: s.active_pattern == "stand_up", 20.0)
    assert status is not None
    assert robot.sim_time() - silent_from < 1.0 + 0.2  # the order, within 1 s (+ this observer's lag)
    assert robot.wait_until(lambda: robot.legs_near(0.0, math.radians(5.0)) and robot.legs_still(0.05), TIMEOUT_S)
    assert_halted(robot, since=robot.sim_time(), within=0.2)


def test_malformed_twists_are_dropped_and_do_not_move_the_robot(stack):
    robot, source = stack
    idle(robot, source)
    for linear, angular in ((math.nan, 0.0), (0.0, math.inf), (-math.inf, math.nan)):
        source.drive(linear, angular)
        robot.wait_sim_time(0.3)
    source.silence()
    status = robot.orders.status()
    assert status.active_pattern in ("", "stand_up")
    assert_halted(robot, since=robot.sim_time() - 0.9, within=0.0)
    source.drive(1e9, -1e9)  # huge: clamped to what the robot can do, with one warning
    assert robot.orders.wait_for_status(lambda s: s.active_pattern == "alternating_tripod", 20.0)
    idle(robot, source)
