"""Every shipped gait pattern on the ideal legs (real nodes, in-process): each state's targets and senses.

The ideal legs do exactly what they are told, so these tests see the patterns' own commands: the
sequence of distinct tables a pattern puts on legs_command, state after state. Expected values
are written from the thesis' definitions (tripod phases of 7.4, the turn of 7.5, check_mode of
6.8), not from the patterns' code.
"""

from __future__ import annotations

import math

import pytest

from chain_helpers import Chain, wait_until
from clhero_gait_controller.patterns import alternating_tripod, check_mode, lay_down, stand_up, step_climb, turn

PI = math.pi
LYING = [PI] * 6
G = 1.047  # ground sweep angle [rad]
W_GROUND = 6.0  # ground velocity [rad/s], fast so that the tests are short
W_AIR = W_GROUND * (2.0 * PI - G) / G  # both phases last g / w_ground (thesis 7.4)
TAKE_OFF, LANDING = G / 2.0, 2.0 * PI - G / 2.0
STAND_SPEED = 6.0
FORWARD, BACKWARD = +1.0, -1.0


def run_pattern(ros_context, module, args: str, tables: int, initial=LYING, timeout: float = 20.0):
    """Start a pattern on ideal legs at `initial`; the first `tables` distinct commanded tables as
    [(pos, vel)] per leg, position commands only."""
    chain = Chain(ros_context, actuator_overrides={"initial_positions": list(initial)})
    try:
        chain.add_patterns(module.build(context=ros_context))
        assert chain.commander.wait_for_patterns([module.PATTERN_NAME], 15.0)
        result = chain.commander.start(module.PATTERN_NAME, args)
        assert result.ok, result.message

        def distinct() -> list:
            found = []
            for _, message in list(chain.recorder.commands):
                if message.source_pattern != module.PATTERN_NAME:
                    continue
                assert all(message.position_command), "the shipped patterns command positions only"
                table = [(round(p, 6), round(v, 6)) for p, v in zip(message.pos, message.vel)]
                if not found or found[-1] != table:
                    found.append(table)
            return found

        assert wait_until(lambda: len(distinct()) >= tables, timeout), distinct()
        return distinct()[:tables]
    finally:
        chain.close()


def expect(moves: dict) -> list:
    """{legs: (target, signed velocity)} -> the table of six (pos, vel)."""
    table = [None] * 6
    for legs, (target, velocity) in moves.items():
        for leg in legs:
            table[leg - 1] = (pytest.approx(target % (2 * PI), abs=1e-6), pytest.approx(velocity, abs=1e-6))
    assert None not in table
    return table


def test_stand_up_states(ros_context):
    start = [PI, PI, PI, math.radians(100.0), PI, math.radians(200.0)]
    tables = run_pattern(ros_context, stand_up, "velocity: 5.0", 1, initial=start)
    # from lying the legs turn forward to 0; a leg short of 160 deg turns back at 0.8 of the speed
    assert tables[0] == expect({(1, 2, 3, 5, 6): (0.0, 5.0 * FORWARD), (4,): (0.0, 0.8 * 5.0 * BACKWARD)})


def test_lay_down_turns_every_leg_backwards_to_the_rest_angle(ros_context):
    tables = run_pattern(ros_context, lay_down, "velocity: 4.0, rest_angle: 3.0", 1, initial=[0.0] * 6)
    assert tables[0] == expect({(1, 2, 3, 4, 5, 6): (3.0, 4.0 * BACKWARD)})


def test_check_mode_goes_forward_to_90_then_backwards_to_270(ros_context):
    tables = run_pattern(ros_context, check_mode, "velocity: 6.0", 3, initial=[0.0] * 6)
    assert tables[0] == expect({(1, 2, 3, 4, 5, 6): (PI / 2, 6.0 * FORWARD)})
    assert tables[1] == expect({(1, 2, 3, 4, 5, 6): (3 * PI / 2, 6.0 * BACKWARD)})
    assert tables[2] == tables[0]


TRIPOD_ARGS = f"ground_angle: {G}, ground_velocity: {W_GROUND}, stand_up_velocity: {STAND_SPEED}"


def test_alternating_tripod_states(ros_context):
    tables = run_pattern(ros_context, alternating_tripod, TRIPOD_ARGS, 5)
    tripod_1, tripod_2 = (1, 4, 5), (2, 3, 6)
    # 1 stand up (forward from lying)
    assert tables[0] == expect({tripod_1 + tripod_2: (0.0, STAND_SPEED * FORWARD)})
    # 2 positioning: tripod 1 forward to its take-off angle, tripod 2 backwards to its landing angle
    assert tables[1] == expect({tripod_1: (TAKE_OFF, W_GROUND * FORWARD), tripod_2: (LANDING, 2 * W_GROUND * BACKWARD)})
    # 3 tripod 1 aerial (forward, round the top to landing), tripod 2 on the ground (forward to take-off)
    assert tables[2] == expect({tripod_1: (LANDING, W_AIR * FORWARD), tripod_2: (TAKE_OFF, W_GROUND * FORWARD)})
    # 4 the swap, and 3 again
    assert tables[3] == expect({tripod_2: (LANDING, W_AIR * FORWARD), tripod_1: (TAKE_OFF, W_GROUND * FORWARD)})
    assert tables[4] == tables[2]


@pytest.mark.parametrize("direction", ["left", "right"])
def test_turn_runs_the_inner_side_backwards(ros_context, direction):
    tables = run_pattern(ros_context, turn, f"direction: {direction}, " + TRIPOD_ARGS, 5)
    left, right = (1, 3, 5), (2, 4, 6)
    inner, outer = (left, right) if direction == "left" else (right, left)
    tripod_1, tripod_2 = (1, 4, 5), (2, 3, 6)
    assert tables[0] == expect({tripod_1 + tripod_2: (0.0, STAND_SPEED * FORWARD)})
    # 2: tripod 1 keeps standing at 0, tripod 2 swings forward up to pi
    assert tables[1] == expect({tripod_1: (0.0, STAND_SPEED * FORWARD), tripod_2: (PI, 2 * STAND_SPEED * FORWARD)})

    def phase(on_ground, aerial):
        moves = {}
        for leg in on_ground:  # ground phase: forward to take-off, backwards to landing
            moves[(leg,)] = (TAKE_OFF, W_GROUND) if leg in outer else (LANDING, -W_GROUND)
        for leg in aerial:  # aerial phase: forward round to landing, backwards round to take-off
            moves[(leg,)] = (LANDING, W_AIR) if leg in outer else (TAKE_OFF, -W_AIR)
        return expect(moves)

    assert inner and tables[2] == phase(on_ground=tripod_1, aerial=tripod_2)  # 3: tripod 2 swings first
    assert tables[3] == phase(on_ground=tripod_2, aerial=tripod_1)
    assert tables[4] == tables[2]


def test_step_climb_swings_one_side_pair_at_a_time_front_first(ros_context):
    w_ground = 3.0  # the swing is twice as fast as the tripod's: 30 rad/s, within the motor's 38
    args = f"ground_angle: {G}, ground_velocity: {w_ground}, stand_up_velocity: {STAND_SPEED}"
    tables = run_pattern(ros_context, step_climb, args, 6)
    front, middle, rear = (5, 6), (3, 4), (1, 2)
    w_air = 2.0 * w_ground * (2.0 * PI - G) / G  # the rest of the circle while the ground pairs sweep g/2
    assert tables[0] == expect({front + middle + rear: (0.0, STAND_SPEED * FORWARD)})
    # 2: front pair forward to its take-off angle, middle standing, rear pair back to its landing angle
    assert tables[1] == expect({front: (TAKE_OFF, w_ground), middle: (0.0, w_ground), rear: (LANDING, -2 * w_ground)})
    # 3: the front pair swings; the rear pair (landed) rolls to 0, the middle pair on to take-off
    assert tables[2] == expect({front: (LANDING, w_air), rear: (0.0, w_ground), middle: (TAKE_OFF, w_ground)})
    # 4: the middle pair swings; the front pair to 0, the rear pair on to take-off
    assert tables[3] == expect({middle: (LANDING, w_air), front: (0.0, w_ground), rear: (TAKE_OFF, w_ground)})
    # 5: the rear pair swings; the middle pair to 0, the front pair on to take-off; then 3 again
    assert tables[4] == expect({rear: (LANDING, w_air), middle: (0.0, w_ground), front: (TAKE_OFF, w_ground)})
    assert tables[5] == tables[2]
