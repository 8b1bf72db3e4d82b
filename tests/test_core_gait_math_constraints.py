"""Gait maths of the patterns and the derived-quantity constraints on their args."""

from __future__ import annotations

import math

import pytest

from clhero_core.robot_geometry import LEFT_LEGS, MAX_LEG_VELOCITY, RIGHT_LEGS
from clhero_gait_controller.gait_manager import GaitManager
from clhero_gait_controller.gait_math import (MAX_GROUND_ANGLE, TripodPhases, max_ground_velocity, stand_up_moves,
    turning_senses)
from clhero_gait_controller.pattern_args import ArgConstraint, ArgError, ArgSet
from clhero_gait_controller.patterns.tripod import TRIPOD_ARGS, TRIPOD_CONSTRAINTS
from clhero_gait_controller.response_codes import ControlAnswer, RegisterAnswer


def test_tripod_phases_follow_the_thesis():
    gait = TripodPhases(ground_angle=math.radians(60), ground_velocity=1.0)
    assert gait.air_velocity == pytest.approx(5.0)
    assert gait.take_off_angle == pytest.approx(math.radians(30))
    assert gait.landing_angle == pytest.approx(math.radians(330))
    assert gait.half_period == pytest.approx(math.radians(60))
    assert gait.phase_command(on_ground=True, sense=+1) == pytest.approx((math.radians(30), 1.0))
    assert gait.phase_command(on_ground=False, sense=+1) == pytest.approx((math.radians(330), 5.0))
    # running backwards: lands at g/2, takes off at 2*pi - g/2
    assert gait.phase_command(on_ground=True, sense=-1) == pytest.approx((math.radians(330), -1.0))
    assert gait.phase_command(on_ground=False, sense=-1) == pytest.approx((math.radians(30), -5.0))
    with pytest.raises(ValueError):
        TripodPhases(0.0, 1.0)
    with pytest.raises(ValueError):
        TripodPhases(1.0, -1.0)


def test_turning_reverses_the_inner_side():
    left = turning_senses("left")
    assert all(left[leg] < 0 for leg in LEFT_LEGS) and all(left[leg] > 0 for leg in RIGHT_LEGS)
    right = turning_senses("right")
    assert all(right[leg] > 0 for leg in LEFT_LEGS) and all(right[leg] < 0 for leg in RIGHT_LEGS)
    with pytest.raises(ValueError):
        turning_senses("up")


def test_stand_up_commands_every_leg_the_sensible_way():
    positions = [math.pi, math.radians(200), math.radians(90), math.radians(1.0), math.radians(359.0), 0.0]
    moves = stand_up_moves(positions, 2.0, math.radians(2.0))
    assert set(moves) == {1, 2, 3, 4, 5, 6}
    assert moves[1] == 2.0 and moves[2] == 2.0  # from up high: forward, landing in front (thesis)
    assert moves[3] == pytest.approx(-1.6)  # short of 160 deg: back, at 0.8 of the speed
    assert moves[4] < 0 < moves[5]  # already near 0: the nearer way
    assert moves[6] > 0


def test_air_velocity_constraint_refuses_what_the_motor_cannot_do():
    arg_set = ArgSet.from_specs(TRIPOD_ARGS, TRIPOD_CONSTRAINTS)
    assert MAX_LEG_VELOCITY == pytest.approx(38.008, abs=1e-3)  # 12000 rpm through the 529:16 gear
    fastest = max_ground_velocity(0.5)
    assert fastest == pytest.approx(3.2861, abs=1e-3)  # 38.008 rad/s * 0.5 / (2 pi - 0.5)
    assert arg_set.validate(f"ground_angle: 0.5, ground_velocity: {fastest * 0.99}")
    with pytest.raises(ArgError) as refused:
        arg_set.validate(f"ground_angle: 0.5, ground_velocity: {fastest * 1.01}")
    assert refused.value.code == ControlAnswer.CONSTRAINT_VIOLATED
    assert "air_velocity" in refused.value.message and "motor limit" in refused.value.message
    # the merge with current values counts: a narrow sweep alone at the current speed is refused too
    with pytest.raises(ArgError):
        arg_set.validate("ground_angle: 0.15")
    assert arg_set.values["ground_angle"] == 1.047  # nothing changed
    assert MAX_GROUND_ANGLE == pytest.approx(3.6208, abs=1e-4)  # twice the thesis' 103.7287 deg take-off limit


@pytest.mark.parametrize("expression", ["__import__('os')", "ground_angle.real", "open('x')", "[1, 2]",
                                        "lambda: 1", "ground_angle if 1 else 2", "'text'", "True + 1"])
def test_constraint_expressions_are_arithmetic_only(expression):
    with pytest.raises(ValueError):
        ArgConstraint("bad", expression, maximum=1.0)


def test_constraint_declarations_are_checked():
    with pytest.raises(ValueError, match="undeclared"):
        ArgSet.from_specs(TRIPOD_ARGS, [ArgConstraint("x", "speed * 2", maximum=1.0)])
    with pytest.raises(ValueError, match="default arguments violate"):
        ArgSet.from_specs(TRIPOD_ARGS, [ArgConstraint("x", "ground_velocity * 10", maximum=1.0)])
    zero = ArgConstraint("ratio", "1 / (ground_velocity - ground_velocity)", maximum=1.0)
    assert math.isnan(zero.evaluate({"ground_velocity": 1.0}))  # division by zero: refused, not raised
    assert ArgConstraint("m", "max(2, abs(-3)) ** 2 - pi", maximum=10).evaluate({}) == pytest.approx(9 - math.pi)


def test_the_manager_refuses_a_violating_start_and_changes_nothing():
    orders = []
    manager = GaitManager(lambda name, done: done(True, ""), lambda *order: orders.append(order), clock=lambda: 0.0)
    assert manager.register("alternating_tripod", "/n", [1, 2, 3, 4], TRIPOD_ARGS,
                            TRIPOD_CONSTRAINTS).code == RegisterAnswer.SUCCESS
    answer = manager.handle("alternating_tripod", "start", "ground_angle: 0.2, ground_velocity: 2.0")
    assert answer.code == ControlAnswer.CONSTRAINT_VIOLATED
    assert manager.active_pattern == "" and not orders
    assert manager.handle("alternating_tripod", "start", "ground_angle: 0.8").ok
    answer = manager.handle("alternating_tripod", "update_args", "ground_velocity: 6.0")  # air 41 rad/s
    assert answer.code == ControlAnswer.CONSTRAINT_VIOLATED
    assert manager.patterns["alternating_tripod"].args.values["ground_velocity"] == 1.0


@pytest.mark.parametrize("steering, share", [(0.0, 1.0), (0.4, 1.0), (-0.4, 1.0), (0.0, 0.5)])
def test_the_flight_speed_has_one_formula_and_its_constraint_text_says_the_same(steering, share):
    from clhero_gait_controller.gait_math import air_velocity, air_velocity_expression

    constraint = ArgConstraint("air_velocity", air_velocity_expression(steered=True, flight_time_share=share))
    for angle in (0.3, 1.0472, 1.7):
        for velocity in (0.1, 1.0, 2.5):
            expected = air_velocity(angle, velocity, steering, share)
            values = {"ground_angle": angle, "ground_velocity": velocity, "steering": steering}
            assert constraint.evaluate(values) == pytest.approx(expected, rel=1e-12)
    # the tripod's: equal phases, 2 pi - g in the time g takes; step_climb's pairs: in half of it
    assert air_velocity(math.pi / 3, 1.0) == pytest.approx(5.0)
    assert air_velocity(math.pi / 3, 1.0, flight_time_share=0.5) == pytest.approx(10.0)
    assert air_velocity(math.pi / 3, 1.0, steering=0.5) == pytest.approx((2 * math.pi - math.pi / 6) / (math.pi / 3))
