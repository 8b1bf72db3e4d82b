"""cmd_vel to gaits without ROS: the steered and backward tripod phases, the calibrated speed
formulas, widening the sweep, clamping, and the limits table."""

from __future__ import annotations

import math

import pytest

from clhero_core.leg_geometry import geometric_half_step
from clhero_core.robot_geometry import LEFT_LEGS, LEG_SHAPES, RIGHT_LEGS, TRIPOD_1, TRIPOD_2
from clhero_gait_controller.gait_math import MAX_STEERING, TripodPhases, walking_senses
from clhero_gait_controller.pattern_args import ArgError, ArgSet
from clhero_gait_controller.patterns.tripod import WALKING_ARGS, WALKING_CONSTRAINTS
from clhero_gait_controller.response_codes import ControlAnswer
from clhero_teleop.vel_interface import args_changed
from clhero_teleop.velocity_mapping import (IDLE_PATTERN, TURN_PATTERN, WALK_PATTERN, GaitCalibration,
    MappingSettings, air_velocity, ground_velocity_for, limits_table, max_steering, plan, side_speed)

SETTINGS = MappingSettings()


# ----------------------------------------------------------------- the gait's phases
def test_steering_gives_each_side_its_sweep_in_the_same_phase_time():
    gait = TripodPhases(math.radians(60.0), 1.0, steering=0.25)
    for leg in LEFT_LEGS:
        assert gait.side(leg).ground_angle == pytest.approx(math.radians(45.0))
    for leg in RIGHT_LEGS:
        assert gait.side(leg).ground_angle == pytest.approx(math.radians(75.0))
    times = {gait.side(leg).half_period for leg in range(1, 7)}
    assert max(times) == pytest.approx(min(times))
    moves = gait.half_step(TRIPOD_2, TRIPOD_1)
    assert moves[3] == pytest.approx((math.radians(22.5), 0.75))  # left, on the ground: take-off at +22.5 deg
    assert moves[6] == pytest.approx((math.radians(37.5), 1.25))  # right
    narrow_air = moves[1][1]  # left leg 1 aerial: the larger aerial angle in the same time
    assert narrow_air == pytest.approx(air_velocity(math.radians(60.0), 1.0, 0.25)) and narrow_air > moves[4][1]
    with pytest.raises(ValueError):
        TripodPhases(math.radians(60.0), 1.0, steering=MAX_STEERING + 0.01)


def test_walking_backward_mirrors_every_leg_s_phases():
    gait = TripodPhases(math.radians(60.0), 1.0)
    moves = gait.half_step(TRIPOD_2, TRIPOD_1, walking_senses("backward"))
    for leg in TRIPOD_2:  # on the ground from +30 deg back to -30 deg
        assert moves[leg] == pytest.approx((math.radians(330.0), -1.0))
    for leg in TRIPOD_1:  # aerial, backwards round to +30 deg
        assert moves[leg] == pytest.approx((math.radians(30.0), -5.0))
    assert gait.take_off_for(1, -1.0) == pytest.approx(math.radians(330.0))
    assert gait.landing_for(1, -1.0) == pytest.approx(math.radians(30.0))
    with pytest.raises(ValueError):
        walking_senses("sideways")


def test_the_walking_args_refuse_a_steering_that_the_motor_or_the_window_cannot_follow():
    args = ArgSet.from_specs(WALKING_ARGS, WALKING_CONSTRAINTS)
    assert args.validate("steering: 0.3, direction: backward") == {"steering": 0.3, "direction": "backward"}
    with pytest.raises(ArgError) as wide:
        args.validate("ground_angle: 2.5, steering: 0.5")  # the wide side would sweep 3.75 rad
    assert wide.value.code == ControlAnswer.CONSTRAINT_VIOLATED and "wide_side_sweep" in wide.value.message
    with pytest.raises(ArgError) as fast:
        args.validate("ground_angle: 0.3, ground_velocity: 2.0, steering: 0.6")
    assert "air_velocity" in fast.value.message


# ----------------------------------------------------------------- the speed formulas
def test_the_ground_velocity_inverts_the_calibrated_speed():
    for speed in (0.02, 0.05, 0.1, 0.15, 0.2):
        velocity = ground_velocity_for(SETTINGS, speed, math.radians(60.0))
        assert side_speed(SETTINGS, math.radians(60.0), velocity) == pytest.approx(speed, rel=1e-9)
    nominal = MappingSettings(calibration=GaitCalibration(step_efficiency=1.0, slow_step_rad_per_s=0.0))
    velocity = ground_velocity_for(nominal, 0.15, math.radians(60.0))  # eq. 9.13 with the geometric step
    assert velocity == pytest.approx(0.15 * math.radians(60.0) / geometric_half_step(LEG_SHAPES["c160"],
                                                                                     math.radians(60.0)))
    assert ground_velocity_for(SETTINGS, 50.0, math.radians(60.0)) is None
    fastest = side_speed(SETTINGS, math.radians(60.0), SETTINGS.max_ground_velocity)
    assert ground_velocity_for(SETTINGS, 0.999 * fastest, math.radians(60.0)) is not None  # just inside
    assert ground_velocity_for(SETTINGS, 1.001 * fastest, math.radians(60.0)) is None  # just outside


def test_slow_steps_walk_further_as_measured_in_lockstep():
    """docs/design-notes.md §10: walked / geometric half-step at 60 deg, measured 1.086 at 0.3 rad/s,
    1.032 at 0.6, 1.000 at 1.0, 0.981 at 1.5 (lockstep: the same on every run)."""
    calibration = GaitCalibration()
    for velocity, measured in ((0.3, 1.0862), (0.6, 1.0323), (1.0, 0.9995), (1.5, 0.9808)):
        assert calibration.efficiency(velocity) == pytest.approx(measured, abs=0.01)
    assert calibration.efficiency(0.3) > calibration.efficiency(1.5)
    assert calibration.efficiency(0.16) == calibration.max_step_efficiency  # capped below 0.3 rad/s
    for speed in (0.01, 0.03, 0.0545):  # the inverse on both sides of the cap
        velocity = ground_velocity_for(SETTINGS, speed, math.radians(60.0))
        assert side_speed(SETTINGS, math.radians(60.0), velocity) == pytest.approx(speed, rel=1e-9)

def test_forward_backward_turning_and_arcs_pick_their_gaits():
    forward = plan(SETTINGS, 0.1, 0.0)
    assert (forward.pattern, forward.args["direction"], forward.args["steering"]) == (WALK_PATTERN, "forward", 0.0)
    assert forward.expected_speed == pytest.approx(0.1)
    backward = plan(SETTINGS, -0.1, 0.0)
    assert backward.args["direction"] == "backward" and backward.expected_speed == pytest.approx(-0.1)
    assert backward.args["ground_velocity"] == pytest.approx(forward.args["ground_velocity"])
    left, right = plan(SETTINGS, 0.0, 0.3), plan(SETTINGS, 0.0, -0.3)
    assert (left.pattern, left.args["direction"], right.args["direction"]) == (TURN_PATTERN, "left", "right")
    assert left.expected_yaw_rate == pytest.approx(0.3) and right.expected_yaw_rate == pytest.approx(-0.3)
    arc = plan(SETTINGS, 0.1, 0.1)
    assert arc.pattern == WALK_PATTERN and arc.args["steering"] > 0.0  # a left arc: the right side sweeps more
    assert arc.expected_speed == pytest.approx(0.1) and arc.expected_yaw_rate == pytest.approx(0.1)
    assert plan(SETTINGS, -0.1, 0.1).args["steering"] < 0.0  # backwards, the left arc needs the other side
    assert plan(SETTINGS, 0.005, -0.005).pattern == IDLE_PATTERN
    assert not any(plan(SETTINGS, v, w).clamped for v, w in ((0.1, 0.0), (0.0, 0.3), (0.1, 0.1)))


def test_a_fast_command_widens_the_sweep_and_recomputes_the_ground_velocity():
    settings = MappingSettings(max_air_velocity=6.0)
    fast = plan(settings, 0.19, 0.0)  # 1.23 rad/s at 60 deg: an aerial 6.1 rad/s
    assert fast.args["ground_angle"] > settings.ground_angle
    assert air_velocity(fast.args["ground_angle"], fast.args["ground_velocity"]) <= settings.max_air_velocity
    assert fast.expected_speed == pytest.approx(0.19) and fast.clamped is None
    assert plan(settings, 0.12, 0.0).args["ground_angle"] == settings.ground_angle  # slow enough: as it was
    narrow = MappingSettings(max_ground_velocity=1.0)
    beyond = plan(narrow, 0.16, 0.0)  # 1.03 rad/s at 60 deg, more at any wider sweep: clamped
    assert beyond.args["ground_velocity"] <= narrow.max_ground_velocity and "beyond reach" in beyond.clamped


def test_what_no_sweep_reaches_is_clamped_and_said():
    too_fast = plan(SETTINGS, 2.0, 0.0)
    assert too_fast.clamped and "beyond reach" in too_fast.clamped
    assert 0.2 < too_fast.expected_speed < 2.0
    assert too_fast.args["ground_angle"] <= SETTINGS.max_ground_angle + 1e-9
    assert air_velocity(too_fast.args["ground_angle"], too_fast.args["ground_velocity"]) \
        <= SETTINGS.max_air_velocity + 1e-9
    limit = max_steering(SETTINGS)
    for linear, angular, sense in ((0.05, 1.0, 1.0), (0.05, -1.0, -1.0), (-0.05, 1.0, -1.0), (-0.05, -1.0, 1.0)):
        tight = plan(SETTINGS, linear, angular)  # every turning sense, forwards and backwards
        assert "too tight" in tight.clamped and tight.args["steering"] == pytest.approx(sense * limit), \
            (linear, angular)
    # the clamp's limit itself, just inside and just outside, in both senses
    track = SETTINGS.calibration.effective_arc_track_m
    for sense in (1.0, -1.0):
        at_limit = sense * limit * 2.0 * 0.1 / track  # the yaw rate that asks for exactly the limit at 0.1 m/s
        inside = plan(SETTINGS, 0.1, at_limit * 0.999)
        assert inside.clamped is None or "too tight" not in inside.clamped
        assert inside.args["steering"] == pytest.approx(sense * limit * 0.999)
        outside = plan(SETTINGS, 0.1, at_limit * 1.001)
        assert "too tight" in outside.clamped and outside.args["steering"] == pytest.approx(sense * limit)
    spin = plan(SETTINGS, 0.0, -10.0)
    assert spin.clamped and spin.expected_yaw_rate < 0.0


def test_the_limits_table_names_every_leg_shape():
    table = limits_table(SETTINGS)
    assert "c160" in table and "c200" in table
    assert len(table.splitlines()) == 1 + len(LEG_SHAPES)


def test_args_are_resent_only_when_they_change_beyond_jitter():
    sent = {"direction": "forward", "ground_angle": 1.047, "ground_velocity": 0.66, "steering": 0.0}
    assert not args_changed(sent, {**sent, "ground_velocity": 0.661})
    assert args_changed(sent, {**sent, "ground_velocity": 0.7})
    assert args_changed(sent, {**sent, "steering": 0.1})
    assert args_changed(sent, {**sent, "direction": "backward"})
