"""The tripod's phases as plain maths (clhero_gait_controller.gait_math; thesis 7.4, 7.5): every
angle, speed and sense of each side, the steered sides both ways, and every limit of a gait just
inside and just outside. Expected values are written from the thesis' definitions (the ground
phase from 2 pi - g/2 through 0 to g/2, equal phase times), not read back from the code."""

from __future__ import annotations

import math

import pytest

from clhero_core.robot_geometry import LEFT_LEGS, LEG_IDS, MAX_LEG_VELOCITY, RIGHT_LEGS, THESIS_MAX_TAKE_OFF_RAD
from clhero_gait_controller.gait_math import (MAX_GROUND_ANGLE, MAX_STEERING, STAND_UP_BACKWARD_FACTOR,
                                              STAND_UP_REVERSE_BELOW_RAD, STEERED_AIR_VELOCITY_EXPRESSION,
                                              TripodPhases, air_velocity, air_velocity_expression,
                                              max_ground_velocity, stand_up_moves, turning_senses, walking_senses)

TWO_PI = 2.0 * math.pi
G = 1.0  # ground sweep angle [rad]
W = 2.0  # ground velocity [rad/s]
EPS = 1e-9


def test_the_widest_sweep_reaches_the_thesis_take_off_on_both_ends():
    assert MAX_GROUND_ANGLE == pytest.approx(2.0 * math.radians(103.7287))
    assert MAX_GROUND_ANGLE == 2.0 * THESIS_MAX_TAKE_OFF_RAD


def test_each_phase_angle_and_speed_of_an_unsteered_tripod():
    phases = TripodPhases(G, W)
    assert phases.air_angle == pytest.approx(TWO_PI - G)
    assert phases.take_off_angle == pytest.approx(G / 2.0)
    assert phases.landing_angle == pytest.approx(TWO_PI - G / 2.0)
    assert phases.half_period == pytest.approx(G / W)
    assert phases.air_velocity == pytest.approx(W * (TWO_PI - G) / G)
    # both phases last the same time (thesis 7.4)
    assert phases.air_angle / phases.air_velocity == pytest.approx(phases.half_period)


@pytest.mark.parametrize("on_ground, sense, target, velocity", [
    (True, +1.0, G / 2.0, +W),                                       # stance forward: to take-off
    (True, -1.0, TWO_PI - G / 2.0, -W),                              # stance backwards: mirrored
    (False, +1.0, TWO_PI - G / 2.0, +W * (TWO_PI - G) / G),          # flight forward: to landing
    (False, -1.0, G / 2.0, -W * (TWO_PI - G) / G),                   # flight backwards: mirrored
])
def test_a_phase_command_in_both_senses(on_ground, sense, target, velocity):
    got_target, got_velocity = TripodPhases(G, W).phase_command(on_ground, sense)
    assert got_target == pytest.approx(target)
    assert got_velocity == pytest.approx(velocity)


@pytest.mark.parametrize("steering", [+0.5, -0.5])
def test_steering_gives_each_side_its_own_sweep_both_ways(steering):
    phases = TripodPhases(G, W, steering)
    for leg in LEFT_LEGS:
        left = phases.side(leg)
        assert (left.ground_angle, left.ground_velocity) == pytest.approx((G * (1 - steering), W * (1 - steering)))
        assert left.steering == 0.0
    for leg in RIGHT_LEGS:
        right = phases.side(leg)
        assert (right.ground_angle, right.ground_velocity) == pytest.approx((G * (1 + steering), W * (1 + steering)))
    # the same phase time on both sides, so the tripods stay in step
    assert phases.side(1).half_period == pytest.approx(phases.side(2).half_period) == pytest.approx(G / W)


def test_an_unsteered_side_is_the_gait_itself():
    phases = TripodPhases(G, W)
    assert all(phases.side(leg) is phases for leg in LEG_IDS)


@pytest.mark.parametrize("steering", [+0.5, -0.5])
@pytest.mark.parametrize("sense", [+1.0, -1.0])
def test_take_off_and_landing_per_leg_follow_its_side_and_sense(steering, sense):
    phases = TripodPhases(G, W, steering)
    for leg in LEG_IDS:
        sweep = G * (1 - steering if leg in LEFT_LEGS else 1 + steering)
        take_off, landing = sweep / 2.0, TWO_PI - sweep / 2.0
        if sense < 0:
            take_off, landing = landing, take_off
        assert phases.take_off_for(leg, sense) == pytest.approx(take_off)
        assert phases.landing_for(leg, sense) == pytest.approx(landing)


@pytest.mark.parametrize("steering", [+0.4, -0.4, 0.0])
def test_a_half_step_moves_each_tripod_on_its_side(steering):
    phases = TripodPhases(G, W, steering)
    ground, air = (1, 4, 5), (2, 3, 6)
    moves = phases.half_step(ground, air)
    assert set(moves) == set(LEG_IDS)
    for leg in ground:
        assert moves[leg] == pytest.approx(phases.side(leg).phase_command(True, +1.0))
    for leg in air:
        assert moves[leg] == pytest.approx(phases.side(leg).phase_command(False, +1.0))
    backwards = phases.half_step(ground, air, walking_senses("backward"))
    for leg in LEG_IDS:
        assert backwards[leg][1] == pytest.approx(-moves[leg][1])
    narrow = 1 if steering > 0 else 2  # the narrow side flies fastest
    wide = 2 if steering > 0 else 1
    if steering:
        assert phases.side(narrow).air_velocity > phases.side(wide).air_velocity
        assert phases.side(narrow).air_velocity == pytest.approx(air_velocity(G, W, steering))


@pytest.mark.parametrize("ground_angle, ok", [(EPS, True), (0.0, False), (-EPS, False),
                                              (TWO_PI - EPS, True), (TWO_PI, False), (TWO_PI + 0.1, False)])
def test_the_ground_angle_limits(ground_angle, ok):
    if ok:
        TripodPhases(ground_angle, W)
    else:
        with pytest.raises(ValueError, match="ground_angle"):
            TripodPhases(ground_angle, W)


@pytest.mark.parametrize("ground_velocity, ok", [(EPS, True), (0.0, False), (-W, False)])
def test_the_ground_velocity_limit(ground_velocity, ok):
    if ok:
        TripodPhases(G, ground_velocity)
    else:
        with pytest.raises(ValueError, match="ground_velocity"):
            TripodPhases(G, ground_velocity)


@pytest.mark.parametrize("steering, ok", [(MAX_STEERING, True), (-MAX_STEERING, True),
                                          (MAX_STEERING + EPS, False), (-MAX_STEERING - EPS, False)])
def test_the_steering_limit_both_ways(steering, ok):
    if ok:
        TripodPhases(G, W, steering)
    else:
        with pytest.raises(ValueError, match="steering"):
            TripodPhases(G, W, steering)


@pytest.mark.parametrize("steering", [+0.5, -0.5])
def test_the_wide_side_must_fit_in_a_turn_both_ways(steering):
    just_fits = TWO_PI / 1.5 - 1e-6
    TripodPhases(just_fits, W, steering)
    too_wide = TWO_PI / 1.5 + 1e-6
    with pytest.raises(ValueError, match=f"the wide side's sweep {too_wide * 1.5}"):
        TripodPhases(too_wide, W, steering)
    exactly = 4.0 * math.pi / 3.0  # x 1.5 = 2 pi in floating point too: a whole turn is not a sweep
    assert exactly * 1.5 == TWO_PI
    with pytest.raises(ValueError, match="wide side"):
        TripodPhases(exactly, W, steering)


def test_the_steering_limit_leaves_the_narrow_side_a_fifth_and_its_constraint_is_steered():
    assert 1.0 - MAX_STEERING == pytest.approx(0.2)
    assert STEERED_AIR_VELOCITY_EXPRESSION == air_velocity_expression(steered=True)
    assert "steering" in STEERED_AIR_VELOCITY_EXPRESSION


def test_directions_read_as_words_whatever_string_object_carries_them():
    forward, left = "".join(["for", "ward"]), "".join(["le", "ft"])  # built at run time, as parsed args are
    assert walking_senses(forward) == walking_senses("forward")
    assert turning_senses(left) == turning_senses("left")


def test_walking_senses_both_directions_and_a_refusal():
    assert walking_senses("forward") == {leg: 1.0 for leg in LEG_IDS}
    assert walking_senses("backward") == {leg: -1.0 for leg in LEG_IDS}
    with pytest.raises(ValueError, match="'sideways'"):
        walking_senses("sideways")


def test_turning_senses_reverse_the_inner_side_both_ways():
    left = turning_senses("left")
    assert [left[leg] for leg in LEFT_LEGS] == [-1.0] * 3 and [left[leg] for leg in RIGHT_LEGS] == [1.0] * 3
    right = turning_senses("right")
    assert [right[leg] for leg in LEFT_LEGS] == [1.0] * 3 and [right[leg] for leg in RIGHT_LEGS] == [-1.0] * 3
    with pytest.raises(ValueError, match="'forward'"):
        turning_senses("forward")


STAND_SPEED = 3.0
TOLERANCE = 0.05


@pytest.mark.parametrize("position, velocity", [
    (STAND_UP_REVERSE_BELOW_RAD, +STAND_SPEED),                            # at 160 deg: forward
    (STAND_UP_REVERSE_BELOW_RAD - 1e-6, -STAND_UP_BACKWARD_FACTOR * STAND_SPEED),  # just short: back
    (math.pi, +STAND_SPEED),
    (TWO_PI + 3.0, +STAND_SPEED),                                            # wrapped: 3 rad, forward
    (1.0, -STAND_UP_BACKWARD_FACTOR * STAND_SPEED),
    (TOLERANCE + 1e-6, -STAND_UP_BACKWARD_FACTOR * STAND_SPEED),            # just outside the tolerance
    (TOLERANCE - 1e-6, -STAND_UP_BACKWARD_FACTOR * STAND_SPEED),            # near, ahead of 0: back
    (-TOLERANCE + 1e-6, +STAND_UP_BACKWARD_FACTOR * STAND_SPEED),           # near, behind 0: forward
    (0.0, +STAND_UP_BACKWARD_FACTOR * STAND_SPEED),
])
def test_stand_up_turns_each_leg_the_sensible_way_at_each_edge(position, velocity):
    for speed in (STAND_SPEED, -STAND_SPEED):  # the sense comes from the position, not the speed's sign
        moves = stand_up_moves([position] * 6, speed, TOLERANCE)
        assert moves == pytest.approx({leg: velocity for leg in LEG_IDS})
    assert STAND_UP_REVERSE_BELOW_RAD == pytest.approx(math.radians(160.0))
    assert STAND_UP_BACKWARD_FACTOR == 0.8


def test_the_fastest_ground_velocity_puts_the_flight_at_the_limit():
    for ground_angle in (0.6, G, 2.0):
        fastest = max_ground_velocity(ground_angle)
        assert air_velocity(ground_angle, fastest) == pytest.approx(MAX_LEG_VELOCITY)
        assert max_ground_velocity(ground_angle, 10.0) == pytest.approx(10.0 * ground_angle / (TWO_PI - ground_angle))


@pytest.mark.parametrize("steering", [+0.5, -0.5])
def test_the_flight_speed_of_the_narrow_side_and_of_shared_phases(steering):
    narrow = G * (1 - abs(steering))
    assert air_velocity(G, W, steering) == pytest.approx(W * (TWO_PI - narrow) / G)
    assert air_velocity(G, W, 0.0, 0.5) == pytest.approx(W * (TWO_PI - G) / (0.5 * G))


# ------------------------------------------------------------- flight velocity and stance centre
EQUAL_PHASES_AIR = W * (TWO_PI - G) / G


@pytest.mark.parametrize("flight, expected", [
    (0.0, EQUAL_PHASES_AIR),                       # 0: the thesis' equal phases
    (EQUAL_PHASES_AIR - 0.5, EQUAL_PHASES_AIR),    # slower than the equal phases: the phase would wait for it
    (EQUAL_PHASES_AIR + 0.5, EQUAL_PHASES_AIR + 0.5),  # faster: lands early, both tripods stand together
])
def test_the_flight_velocity_is_a_floor_on_the_aerial_speed(flight, expected):
    phases = TripodPhases(G, W, flight_velocity=flight)
    assert phases.air_velocity == pytest.approx(expected)
    assert phases.phase_command(False, +1.0)[1] == pytest.approx(expected)
    assert phases.phase_command(False, -1.0)[1] == pytest.approx(-expected)
    assert phases.phase_command(True, +1.0)[1] == pytest.approx(W)  # the stance keeps its speed
    assert phases.half_period == pytest.approx(G / W)


@pytest.mark.parametrize("centre", [0.3, -0.3])
def test_the_stance_centre_shifts_both_ends_of_the_sweep_both_ways(centre):
    phases = TripodPhases(G, W, stance_centre=centre)
    assert phases.take_off_angle == pytest.approx((centre + G / 2.0) % TWO_PI)
    assert phases.landing_angle == pytest.approx((centre - G / 2.0) % TWO_PI)
    assert phases.phase_command(True, +1.0)[0] == pytest.approx((centre + G / 2.0) % TWO_PI)  # forward: take-off
    assert phases.phase_command(True, -1.0)[0] == pytest.approx((centre - G / 2.0) % TWO_PI)  # backward: landing
    # the ground sweep keeps its width
    assert (phases.take_off_angle - phases.landing_angle) % TWO_PI == pytest.approx(G)


def test_the_defaults_are_the_thesis_gait_to_the_bit():
    thesis, shifted = TripodPhases(G, W), TripodPhases(G, W, flight_velocity=0.0, stance_centre=0.0)
    assert (thesis.take_off_angle, thesis.landing_angle, thesis.air_velocity) == \
           (G / 2.0, TWO_PI - G / 2.0, air_velocity(G, W))
    assert (shifted.take_off_angle, shifted.landing_angle) == (thesis.take_off_angle, thesis.landing_angle)


def test_a_steered_side_keeps_the_flight_velocity_and_the_stance_centre():
    phases = TripodPhases(G, W, 0.5, flight_velocity=30.0, stance_centre=0.1)
    for leg in LEG_IDS:
        side = phases.side(leg)
        assert (side.flight_velocity, side.stance_centre) == (30.0, 0.1)


def test_the_flight_velocity_and_stance_centre_limits():
    from clhero_gait_controller.gait_math import MAX_STANCE_CENTRE

    TripodPhases(G, W, flight_velocity=0.0)
    TripodPhases(G, W, stance_centre=MAX_STANCE_CENTRE)
    TripodPhases(G, W, stance_centre=-MAX_STANCE_CENTRE)
    with pytest.raises(ValueError, match="flight_velocity"):
        TripodPhases(G, W, flight_velocity=-EPS)
    with pytest.raises(ValueError, match="stance_centre"):
        TripodPhases(G, W, stance_centre=MAX_STANCE_CENTRE + EPS)
    with pytest.raises(ValueError, match="stance_centre"):
        TripodPhases(G, W, stance_centre=-MAX_STANCE_CENTRE - EPS)


def test_the_walking_gait_refuses_a_flight_over_the_motor_and_a_stance_beyond_the_window():
    from clhero_gait_controller.pattern_args import ArgError, ArgSet
    from clhero_gait_controller.patterns.tripod import WALKING_ARGS, WALKING_CONSTRAINTS

    args = ArgSet.from_specs(WALKING_ARGS, WALKING_CONSTRAINTS)
    args.validate(f"flight_velocity: {MAX_LEG_VELOCITY}")
    with pytest.raises(ArgError, match="flight_velocity"):
        args.validate(f"flight_velocity: {MAX_LEG_VELOCITY + 1e-6}")
    reach = 0.5 * MAX_GROUND_ANGLE  # either end of the stance at most this far from under the hip
    args.validate(f"ground_angle: 2.4, stance_centre: {reach - 1.2 - 1e-6}")
    args.validate(f"ground_angle: 2.4, stance_centre: {-(reach - 1.2 - 1e-6)}")
    with pytest.raises(ArgError, match="wide_side_sweep"):
        args.validate(f"ground_angle: 2.4, stance_centre: {reach - 1.2 + 1e-6}")
    with pytest.raises(ArgError, match="wide_side_sweep"):
        args.validate(f"ground_angle: 2.4, stance_centre: {-(reach - 1.2 + 1e-6)}")
