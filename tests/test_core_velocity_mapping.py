"""The cmd_vel mapping's numbers (clhero_teleop.velocity_mapping; thesis 9.3, eqs. 9.13-9.15):
the limits it reports, the edges of its search, the refusals' texts with their figures, written
from the formulas and the calibration measured on the MuJoCo robot (docs/design-notes.md §10)."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from clhero_teleop.velocity_mapping import (IDLE_PATTERN, TURN_PATTERN, WALK_PATTERN, GaitCalibration, GaitPlan,
                                            MappingSettings, _feasible, ground_velocity_for, limits_table,
                                            max_speed, max_steering, plan, side_speed, velocity_limits)

SETTINGS = MappingSettings()
G = math.radians(60.0)
MEASURED_TRACK_M, MEASURED_ARC_TRACK_M, MEASURED_ARC_LOSS = 0.73, 0.88, 0.8


def test_the_reported_limits_follow_from_the_fastest_walk_and_the_widest_steering():
    limits = velocity_limits(SETTINGS)
    fastest = max_speed(SETTINGS)
    assert limits.max_forward_speed == fastest
    assert limits.max_yaw_rate == pytest.approx(2.0 * fastest / MEASURED_TRACK_M)
    assert limits.min_turn_radius == pytest.approx(MEASURED_ARC_TRACK_M / (2.0 * max_steering(SETTINGS)))
    assert limits.min_forward_speed == pytest.approx(side_speed(SETTINGS, G, 0.01))
    assert max_speed(SETTINGS) == max_speed(SETTINGS, 0.0)  # straight unless told


def test_the_widest_steering_is_the_pattern_s_or_where_the_wide_side_reaches_the_widest_sweep():
    assert max_steering(SETTINGS) == pytest.approx(100.0 / 60.0 - 1.0)
    narrow_start = replace(SETTINGS, ground_angle=math.radians(40.0))  # 100/40 - 1 = 1.5: the pattern's 0.8
    assert max_steering(narrow_start) == 0.8
    nearly = replace(SETTINGS, ground_angle=math.radians(100.0 / 1.75))
    assert max_steering(nearly) == pytest.approx(0.75)


def test_the_limits_table_has_a_row_per_leg_from_zero_yaw_rate():
    table = limits_table(SETTINGS).splitlines()
    assert table[0].split()[0] == "leg"
    c160 = next(line for line in table if line.startswith("c160"))
    assert f"{0.0:>12.3f} .. " in c160 and f"{velocity_limits(SETTINGS).max_yaw_rate:<10.3f}" in c160


#: A flight speed limit that binds before the ground velocity's: fast commands widen the sweep.
SLOW_FLIGHT = replace(SETTINGS, max_air_velocity=6.0, max_ground_velocity=5.0)


def test_a_slow_command_starts_from_the_60_degree_sweep_and_a_fast_one_widens_in_5_degree_steps():
    assert plan(SLOW_FLIGHT, 0.05, 0.0).args["ground_angle"] == pytest.approx(G)
    angles = sorted({round(math.degrees(plan(SLOW_FLIGHT, speed, 0.0).args["ground_angle"]), 6)
                     for speed in [0.05 + 0.005 * step for step in range(60)]})
    assert angles[:3] == [60.0, 65.0, 70.0]


def test_the_widening_stops_at_the_widest_sweep_for_the_wide_side():
    straight = _feasible(SLOW_FLIGHT, max_speed(SLOW_FLIGHT), 0.0)
    assert straight[0] == pytest.approx(math.radians(100.0))
    steered = _feasible(SLOW_FLIGHT, max_speed(SLOW_FLIGHT, 0.25), 0.25)
    assert steered[0] == pytest.approx(math.radians(80.0))  # 60 + 4 x 5; 85 x 1.25 would pass 100
    assert _feasible(SLOW_FLIGHT, max_speed(SLOW_FLIGHT) * 1.01, 0.0) is None


@pytest.mark.parametrize("speed", [0.02, 0.05, 0.1, 0.2])
def test_the_ground_velocity_walks_the_asked_speed_on_both_sides_of_the_efficiency_cap(speed):
    velocity = ground_velocity_for(SETTINGS, speed, G)
    assert side_speed(SETTINGS, G, velocity) == pytest.approx(speed)


def test_the_ground_velocity_s_floor_and_its_ceiling_exactly():
    assert ground_velocity_for(SETTINGS, 0.0005, G) == 0.01  # below the args' floor: the floor
    speed = side_speed(SETTINGS, G, 1.5)
    exact = ground_velocity_for(SETTINGS, speed, G)
    assert ground_velocity_for(replace(SETTINGS, max_ground_velocity=exact), speed, G) == exact  # at the ceiling
    assert ground_velocity_for(replace(SETTINGS, max_ground_velocity=exact * (1 - 1e-9)), speed, G) is None
    assert ground_velocity_for(SETTINGS, side_speed(SETTINGS, G, 1.6) * 1.001, G) is None  # the calibrated 1.6


@pytest.mark.parametrize("efficiency", [0.0, -0.1])
def test_a_calibration_without_step_efficiency_reaches_nothing(efficiency):
    settings = replace(SETTINGS, calibration=replace(GaitCalibration(), step_efficiency=efficiency))
    assert ground_velocity_for(settings, 0.1, G) is None


def test_turning_in_place_each_side_walks_half_the_measured_track_per_radian():
    turn = plan(SETTINGS, 0.0, 0.5)
    assert turn.pattern == TURN_PATTERN and turn.expected_speed == 0.0
    each_side = side_speed(SETTINGS, turn.args["ground_angle"], turn.args["ground_velocity"])
    assert each_side == pytest.approx(0.5 * MEASURED_TRACK_M / 2.0, rel=1e-6)
    assert turn.expected_yaw_rate == pytest.approx(0.5, rel=1e-6)


@pytest.mark.parametrize("angular", [+0.1, -0.1])
def test_on_an_arc_the_gait_walks_faster_by_the_measured_arc_loss(angular):
    walk = plan(SETTINGS, 0.1, angular)
    steering = angular * MEASURED_ARC_TRACK_M / (2.0 * 0.1)
    assert walk.args["steering"] == pytest.approx(steering)
    gait_speed = side_speed(SETTINGS, walk.args["ground_angle"], walk.args["ground_velocity"])
    assert gait_speed == pytest.approx(0.1 / (1.0 - MEASURED_ARC_LOSS * steering ** 2), rel=1e-6)
    assert walk.expected_speed == pytest.approx(0.1, rel=1e-6)
    assert walk.expected_yaw_rate == pytest.approx(angular, rel=1e-6)


def test_no_negative_zero_reaches_the_args():
    walk = plan(SETTINGS, 0.1, -0.0)
    assert math.copysign(1.0, walk.args["steering"]) == 1.0


def test_idle_has_no_expected_motion_and_args_print_as_the_terminal_shows_them():
    idle = plan(SETTINGS, 0.0, 0.0)
    assert (idle.pattern, idle.args, idle.expected_speed, idle.expected_yaw_rate) == (IDLE_PATTERN, {}, 0.0, 0.0)
    assert GaitPlan(WALK_PATTERN, {"ground_angle": 0.5, "direction": "left", "steps": 3}).args_text() == \
        "ground_angle: 0.5000, direction: left, steps: 3"


def test_the_refusals_say_what_was_asked_and_what_is_done_instead():
    fastest = max_speed(SETTINGS)
    turn = plan(SETTINGS, 0.0, 5.0)
    assert turn.clamped == (f"yaw rate +5.000 rad/s is beyond reach: turning at "
                            f"{2.0 * fastest / MEASURED_TRACK_M:+.3f} rad/s")
    widest = max_steering(SETTINGS)
    tight = plan(SETTINGS, 0.05, 1.0)
    assert tight.clamped == f"an arc of radius {0.05 / 1.0:.3f} m is too tight: steering at {widest:+.2f}"
    both = plan(SETTINGS, -1.0, -10.0)  # backwards turning right: the left side wide, steering > 0
    arc_factor = 1.0 - MEASURED_ARC_LOSS * widest ** 2
    walked = max_speed(SETTINGS, widest) * arc_factor
    assert both.clamped == (f"an arc of radius {0.1:.3f} m is too tight: steering at {widest:+.2f}; "
                            f"speed -1.000 m/s is beyond reach: walking at {-walked:+.3f} m/s")
    assert both.expected_speed == pytest.approx(-walked, rel=1e-6)


def test_with_thresholds_of_zero_zero_is_still_no_walk_and_no_turn_in_either_sense():
    exact = replace(SETTINGS, min_linear_speed=0.0, min_angular_speed=0.0)  # the parameters' lower bound
    assert plan(exact, 0.0, 0.0).pattern == IDLE_PATTERN
    assert plan(exact, 0.0, 0.5).args["direction"] == "left" and plan(exact, 0.0, 0.5).pattern == TURN_PATTERN
    assert plan(exact, 0.0, -0.5).args["direction"] == "right"
    forward, backward = plan(exact, 0.1, 0.0), plan(exact, -0.1, 0.0)
    assert forward.pattern == backward.pattern == WALK_PATTERN
    assert forward.args["direction"] == "forward" and backward.args["direction"] == "backward"
    assert forward.args["steering"] == backward.args["steering"] == 0.0


@pytest.mark.parametrize("sense", [1.0, -1.0])
def test_an_arc_at_exactly_the_widest_steering_is_not_reduced_and_one_just_tighter_is(sense):
    track = MEASURED_ARC_TRACK_M
    linear = track / 2.0  # steering = angular * track / (2 linear) = angular
    widest = max_steering(SETTINGS)
    at_limit = plan(SETTINGS, linear, sense * widest)
    assert at_limit.args["steering"] == sense * widest, "the test needs the steering exactly at its limit"
    assert at_limit.clamped is None or "too tight" not in at_limit.clamped
    tighter = plan(SETTINGS, linear, sense * widest * (1.0 + 1e-9))
    assert "too tight" in tighter.clamped and tighter.args["steering"] == sense * widest


def test_a_sweep_whose_aerial_speed_is_exactly_the_limit_is_taken_and_one_just_over_is_widened():
    from clhero_gait_controller.gait_math import air_velocity

    speed = 0.05
    velocity = ground_velocity_for(SETTINGS, speed, G)
    exactly = replace(SETTINGS, max_air_velocity=air_velocity(G, velocity, 0.0))
    assert _feasible(exactly, speed, 0.0) == (G, velocity)
    just_under = replace(SETTINGS, max_air_velocity=air_velocity(G, velocity, 0.0) * (1.0 - 1e-9))
    angle, _ = _feasible(just_under, speed, 0.0)
    assert angle == pytest.approx(G + SETTINGS.ground_angle_step)


def test_the_tightest_arc_s_radius_follows_the_widest_steering_wherever_it_lies():
    half = replace(SETTINGS, max_ground_angle=1.5 * G)  # widest steering 0.5, not the default 2/3
    assert max_steering(half) == pytest.approx(0.5)
    assert velocity_limits(half).min_turn_radius == pytest.approx(MEASURED_ARC_TRACK_M / (2.0 * 0.5))
