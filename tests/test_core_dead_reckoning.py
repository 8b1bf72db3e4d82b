"""Dead reckoning on a scripted body velocity (clhero_odom.dead_reckoning): the world frame's
rotation of a sideways velocity, each variance's growth with its documented figure, the gyro's
fusion and its freshness edge, the gap edge, the counters and the refused sizes. The velocity
method is a stand-in that returns what the test scripts, so that each number is the integrator's."""

from __future__ import annotations

import math

import pytest

from clhero_odom.dead_reckoning import (DROP_WRONG_SIZE, GAP_BRIDGED, LegOdometry, Pose2D, Uncertainty,
                                        fuse_yaw_rates)
from clhero_odom.leg_odometry import BodyVelocity

SIX = [0.0] * 6


class Scripted:
    """A velocity method returning a fixed body velocity."""

    name = "scripted"

    def __init__(self, vx: float = 0.0, vy: float = 0.0, wz: float = 0.0, residual: float = 0.0) -> None:
        self.velocity = BodyVelocity(vx, vy, wz, (1.0,) * 6, residual, True)

    def estimate(self, stamp_s, positions, velocities) -> BodyVelocity:
        return self.velocity

    def reset(self) -> None:
        pass


def run(odometry: LegOdometry, seconds: float, step: float = 0.01):
    estimate = None
    for index in range(int(round(seconds / step)) + 1):
        estimate = odometry.update(index * step, SIX, SIX)
    return estimate


@pytest.mark.parametrize("yaw, world", [(0.0, (0.0, 0.1)), (math.pi / 2.0, (-0.1, 0.0)),
                                        (math.pi, (0.0, -0.1))])
def test_a_sideways_velocity_turns_into_the_world_frame_with_the_heading(yaw, world):
    odometry = LegOdometry(Scripted(vy=0.1))
    odometry.reset(Pose2D(0.0, 0.0, yaw))
    estimate = run(odometry, 1.0)
    assert (estimate.pose.x, estimate.pose.y) == pytest.approx(world, abs=1e-9)


def test_the_variances_grow_by_their_documented_figures():
    straight = run(LegOdometry(Scripted(vx=0.5)), 2.0)  # 1 m
    assert straight.distance_m == pytest.approx(1.0)
    assert math.sqrt(straight.position_variance) == pytest.approx(0.01)  # 1 cm after 1 m
    assert straight.yaw_variance == pytest.approx(1e-4)  # per m travelled
    assert (straight.linear_velocity_variance, straight.angular_velocity_variance) == pytest.approx((1e-4, 1e-3))
    turning = run(LegOdometry(Scripted(wz=0.5)), 2.0)  # 1 rad in place
    assert turning.yaw_variance == pytest.approx(1e-3) and turning.position_variance == pytest.approx(0.0)
    assert turning.pose.yaw == pytest.approx(1.0)


def test_leg_disagreement_grows_the_variances_faster():
    residual = 0.02  # the scale: twice as fast
    estimate = run(LegOdometry(Scripted(vx=0.5, residual=residual)), 2.0)
    assert estimate.position_variance == pytest.approx(2.0 * 1e-4)
    assert estimate.linear_velocity_variance == pytest.approx(1e-4 + residual ** 2)
    assert estimate.angular_velocity_variance == pytest.approx(1e-3 * 2.0 ** 2)
    other = run(LegOdometry(Scripted(vx=0.5, residual=0.04)), 2.0)
    assert other.angular_velocity_variance == pytest.approx(1e-3 * 3.0 ** 2)
    assert other.linear_velocity_variance == pytest.approx(1e-4 + 0.04 ** 2)
    assert Uncertainty(position_variance_per_m=2e-4).position_variance_per_m == 2e-4
    assert estimate.yaw_variance == pytest.approx(2.0 * 1e-4) and other.yaw_variance == pytest.approx(3.0 * 1e-4)
    half = run(LegOdometry(Scripted(vx=0.5, residual=0.01)), 2.0)  # half the scale: 1.5 times as fast
    assert half.position_variance == pytest.approx(1.5 * 1e-4) and half.yaw_variance == pytest.approx(1.5 * 1e-4)


def test_two_yaw_rates_fuse_by_their_inverse_variances():
    assert fuse_yaw_rates(1.0, 1.0, 3.0, 1.0) == pytest.approx((2.0, 0.5))
    assert fuse_yaw_rates(1.0, 3.0, 5.0, 1.0) == pytest.approx((4.0, 0.75))


@pytest.mark.parametrize("gyro_stamp, used", [(0.4, True), (0.3999, False), (0.6, True), (0.6001, False)])
def test_a_gyro_sample_is_fused_up_to_its_timeout_away_and_not_beyond(gyro_stamp, used):
    odometry = LegOdometry(Scripted(wz=0.0))
    odometry.update(0.45, SIX, SIX)
    odometry.gyro(gyro_stamp, 1.0)
    estimate = odometry.update(0.5, SIX, SIX)  # 0.5 - 0.4 is 0.1 (to the last bit: within the 0.1 s timeout)
    assert estimate.gyro_used == used
    if used:  # the gyro's variance 1e-4 against the legs' floor 1e-3
        assert estimate.velocity.wz == pytest.approx((1.0 / 1e-4) / (1.0 / 1e-4 + 1.0 / 1e-3))
        assert estimate.angular_velocity_variance == pytest.approx(1.0 / (1.0 / 1e-4 + 1.0 / 1e-3))


@pytest.mark.parametrize("gap, bridged", [(0.1, False), (0.1001, True)])
def test_a_gap_longer_than_the_largest_step_is_bridged_and_not_integrated(gap, bridged):
    odometry = LegOdometry(Scripted(vx=1.0))
    odometry.update(0.0, SIX, SIX)
    estimate = odometry.update(gap, SIX, SIX)
    assert (odometry.dropped[GAP_BRIDGED] == 1) == bridged
    assert estimate.pose.x == pytest.approx(0.0 if bridged else gap)


@pytest.mark.parametrize("positions, velocities", [(SIX[:5], SIX), (SIX + [0.0], SIX), (SIX, SIX[:5]),
                                                   (SIX, SIX + [0.0])])
def test_a_state_of_the_wrong_size_is_dropped_and_counted(positions, velocities):
    odometry = LegOdometry(Scripted())
    assert odometry.accepted == 0
    assert odometry.update(0.0, positions, velocities) is None
    assert odometry.dropped[DROP_WRONG_SIZE] == 1 and odometry.accepted == 0
    odometry.update(0.0, SIX, SIX)
    odometry.update(0.01, SIX, SIX)
    assert odometry.accepted == 2


def test_a_gyro_sample_exactly_its_timeout_away_is_still_fused():
    odometry = LegOdometry(Scripted(), gyro_timeout_s=0.125)  # binary-exact: the edge itself
    odometry.update(0.2, SIX, SIX)
    odometry.gyro(0.125, 1.0)
    assert odometry.update(0.25, SIX, SIX).gyro_used
