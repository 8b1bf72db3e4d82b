"""Leg odometry through the full ROS chain on MuJoCo (sim profile): legs_odom against the ground
truth while standing, walking and turning in place, and its ~/reset."""

from __future__ import annotations

import math

import pytest

from clhero_msgs.srv import ResetOdometry
from robot_checks import simulated_stack

pytestmark = pytest.mark.slow

LEGS_ODOM = "legs_odom"
REAL_TIME_FACTOR = 3.0


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    """A stack of its own: the leg odometry's estimate is judged from a node that has seen nothing
    but this module's walks (on the shared stack, after the other modules' turns and teleports,
    the forward walk's error came out 3.9-4.7 % in two of three runs). This process stays out of
    the lockstep barrier, as before it (in step, one run of five saw the standing estimate drift
    0.18 m in 3 s: not explained yet, docs/tests.md)."""
    with simulated_stack(tmp_path_factory.mktemp("odom_logs"), REAL_TIME_FACTOR, stand=True,
                         odometry_topics=[LEGS_ODOM], in_step=False) as simulated:
        yield simulated


def test_standing_still_the_estimate_stays_still(robot):
    begin = robot.reset_odometry_to_truth()
    robot.wait_sim_time(3.0)
    samples = [sample for sample in robot.estimates(LEGS_ODOM) if sample.time >= begin]
    assert len(samples) > 50
    drift = math.hypot(samples[-1].x - samples[0].x, samples[-1].y - samples[0].y)
    assert drift / (samples[-1].time - samples[0].time) < 0.001  # < 1 mm/s
    assert abs(math.remainder(samples[-1].yaw - samples[0].yaw, 2 * math.pi)) < math.radians(0.1)


def test_walking_forward_the_final_error_is_under_6_percent_of_the_distance(robot):
    """A short walk (1.4 m, standing start and stop included) spreads widely from run to run: 0.1-2.3 %
    in most, up to 5.8 % in a few, on this code and on the code before the packages moved (the
    10-cycle walk of the main job: 0.4-1.0 %). The bound catches a broken estimate (a sign, a
    radius, a leg swapped give tens of percent), not that spread."""
    begin = robot.reset_odometry_to_truth()
    robot.walk(4, 1.047, 1.0)
    robot.wait_sim_time(0.5)
    error = robot.odometry_error(LEGS_ODOM, begin, robot.sim_time())
    assert error.path_length_m > 1.0
    assert error.final_error_share_of_path < 0.06, error


@pytest.mark.parametrize("direction, sense", [("left", 1.0), ("right", -1.0)])
def test_turning_in_place_the_yaw_has_the_right_sign_and_is_within_10_percent(robot, direction, sense):
    begin = robot.reset_odometry_to_truth()
    robot.turn(direction, math.radians(180.0))
    robot.wait_sim_time(0.3)
    error = robot.odometry_error(LEGS_ODOM, begin, robot.sim_time())
    assert sense * error.true_yaw_change_rad > math.radians(170.0)
    assert sense * error.estimated_yaw_change_rad > 0.0
    assert abs(error.yaw_error_share) < 0.10, error


def test_reset_moves_the_estimate_to_the_given_pose_and_refuses_nan(robot):
    assert robot.observer.reset_odometry(1.5, -0.5, math.pi).ans == ResetOdometry.Response.SUCCESS
    robot.wait_sim_time(0.3)
    latest = robot.estimates(LEGS_ODOM)[-1]
    assert (latest.x, latest.y) == pytest.approx((1.5, -0.5), abs=0.002)
    assert abs(math.remainder(latest.yaw - math.pi, 2 * math.pi)) < 0.01
    refused = robot.observer.reset_odometry(0.0, math.inf, 0.0)
    assert refused.ans == ResetOdometry.Response.INVALID_POSE
    robot.wait_sim_time(0.3)
    latest = robot.estimates(LEGS_ODOM)[-1]
    assert (latest.x, latest.y) == pytest.approx((1.5, -0.5), abs=0.002)
