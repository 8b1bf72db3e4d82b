"""The pad's logic without ROS: triggers, press / release / continue, the enable button, a silent
or unplugged pad, malformed readings, sticks, and the shipped RumblePad 2 mapping."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from clhero_teleop.pad_mapping import CONTINUE, PAUSE, START, Order, PadMapping, PadReading, PadTeleop, Trigger

RUMBLEPAD = yaml.safe_load((Path(__file__).resolve().parents[1] / "clhero_teleop" / "config" /
                            "pad_rumblepad2.yaml").read_text())
ENABLE = RUMBLEPAD["enable_button"]


def pad(axes=None, pressed=(), now=0.0, enable=True) -> PadReading:
    axes = axes or {}
    buttons = [0] * 12
    for index in list(pressed) + ([ENABLE] if enable else []):
        buttons[index] = 1
    return PadReading([axes.get(index, 0.0) for index in range(6)], buttons, now)


@pytest.fixture
def teleop() -> PadTeleop:
    return PadTeleop(PadMapping.from_mapping(RUMBLEPAD), timeout_s=0.5)


def test_press_starts_release_pauses_press_again_continues(teleop):
    assert teleop.update(pad({5: 1.0}), 0.0, "", False) == \
        [Order(START, "alternating_tripod", "direction: forward, steering: 0.0")]
    assert teleop.update(pad({5: 1.0}, now=0.05), 0.05, "alternating_tripod", False) == []  # held: nothing new
    assert teleop.update(pad(now=0.1), 0.1, "alternating_tripod", False) == [Order(PAUSE, "alternating_tripod")]
    assert teleop.update(pad({5: 1.0}, now=0.2), 0.2, "alternating_tripod", True) == \
        [Order(CONTINUE, "alternating_tripod")]


def test_another_action_on_the_same_pattern_starts_it_anew(teleop):
    teleop.update(pad({5: 1.0}), 0.0, "", False)
    teleop.update(pad(now=0.1), 0.1, "alternating_tripod", False)
    backward = teleop.update(pad({5: -1.0}, now=0.2), 0.2, "alternating_tripod", True)
    assert backward == [Order(START, "alternating_tripod", "direction: backward, steering: 0.0")]


def test_axes_need_the_threshold_and_the_sense_not_equality(teleop):
    assert teleop.update(pad({4: 0.3}), 0.0, "", False) == []
    assert teleop.update(pad({4: 0.7}, now=0.05), 0.05, "", False) == [Order(START, "turn", "direction: left")]
    teleop = PadTeleop(PadMapping.from_mapping(RUMBLEPAD))
    assert teleop.update(pad({4: -0.99}), 0.0, "", False) == [Order(START, "turn", "direction: right")]


def test_nothing_moves_without_the_enable_button(teleop):
    assert teleop.update(pad({5: 1.0}, enable=False), 0.0, "", False) == []
    teleop.update(pad({5: 1.0}), 0.1, "", False)
    assert teleop.update(pad({5: 1.0}, enable=False, now=0.2), 0.2, "alternating_tripod", False) == \
        [Order(PAUSE, "alternating_tripod")]  # letting go of the enable button is a release


def test_a_pad_that_falls_silent_while_held_pauses_the_walk(teleop):
    teleop.update(pad({5: 1.0}), 0.0, "", False)
    assert teleop.update(pad({5: 1.0}), 0.4, "alternating_tripod", False) == []
    assert teleop.update(pad({5: 1.0}), 0.6, "alternating_tripod", False) == [Order(PAUSE, "alternating_tripod")]


def test_a_pad_back_from_silence_with_the_button_still_held_orders_nothing_until_released(teleop):
    teleop.update(pad({5: 1.0}), 0.0, "", False)
    assert teleop.update(pad({5: 1.0}), 0.6, "alternating_tripod", False) == [Order(PAUSE, "alternating_tripod")]
    # the link returns, the button (or a stuck one) still held: nothing
    assert teleop.update(pad({5: 1.0}, now=1.0), 1.0, "alternating_tripod", True) == []
    assert teleop.update(pad({5: 1.0}, now=1.1), 1.1, "alternating_tripod", True) == []
    assert teleop.update(pad(now=1.2), 1.2, "alternating_tripod", True) == []  # the enable still held
    assert teleop.update(pad(enable=False, now=1.25), 1.25, "alternating_tripod", True) == []  # all let go
    assert teleop.update(pad({5: 1.0}, now=1.3), 1.3, "alternating_tripod", True) == \
        [Order(CONTINUE, "alternating_tripod")]  # the next press orders again
    # the same for the sticks: back from silence still pushed, nothing until they and the enable are let go
    assert teleop.stick_velocity(pad({1: 1.0}, now=1.3), 1.3) != (0.0, 0.0)
    assert teleop.stick_velocity(pad({1: 1.0}, now=1.3), 2.0) == (0.0, 0.0)  # silent
    assert teleop.stick_velocity(pad({1: 1.0}, now=2.1), 2.1) == (0.0, 0.0)  # back, still pushed
    assert teleop.stick_velocity(pad(enable=False, now=2.2), 2.2) == (0.0, 0.0)  # let go
    assert teleop.stick_velocity(pad({1: 1.0}, now=2.3), 2.3) != (0.0, 0.0)


@pytest.mark.parametrize("reading", [
    PadReading([], [], 0.0),  # unplugged: empty arrays
    PadReading([math.nan] * 6, [0] * 12, 0.0),
    PadReading([0.0, 0.0, 0.0, 0.0, math.inf, 1e9], [1] * 3, 0.0),  # too few buttons: no enable button
])
def test_malformed_readings_move_nothing(teleop, reading):
    assert teleop.update(reading, 0.0, "", False) == []
    assert teleop.stick_velocity(reading, 0.0) == (0.0, 0.0)


def test_the_four_front_buttons_together_start_the_offset_mode_not_their_single_actions(teleop):
    orders = teleop.update(pad(pressed=[4, 5, 6, 7]), 0.0, "", False)
    assert orders == [Order(START, "offset_setting", "")]


def test_a_release_does_not_pause_a_pattern_someone_else_started(teleop):
    teleop.update(pad(pressed=[3]), 0.0, "", False)
    assert teleop.update(pad(now=0.1), 0.1, "lay_down", False) == []  # the terminal started lay_down meanwhile


def test_the_sticks_give_a_velocity_beyond_the_dead_zone():
    teleop = PadTeleop(PadMapping.from_mapping(RUMBLEPAD))
    sticks = teleop.mapping.sticks
    assert teleop.stick_velocity(pad({1: 0.1}), 0.0) == (0.0, 0.0)
    linear, angular = teleop.stick_velocity(pad({1: 1.0, 2: -0.5}), 0.0)
    assert linear == pytest.approx(sticks.max_linear)
    assert angular == pytest.approx(-sticks.max_angular * (0.5 - sticks.dead_zone) / (1 - sticks.dead_zone))
    assert teleop.stick_velocity(pad({1: 1.0}, enable=False), 0.0) == (0.0, 0.0)
    assert teleop.stick_velocity(pad({1: 1.0}), 1.0) == (0.0, 0.0)  # silent


def test_a_combination_outranks_the_single_buttons_it_contains():
    mapping = PadMapping.from_mapping({"actions": {
        "stand": {"pattern": "stand_up", "trigger": {"button": 4}},
        "home": {"pattern": "offset_setting", "trigger": {"buttons": [4, 5]}}}})
    teleop = PadTeleop(mapping)
    assert teleop.update(PadReading([], [0, 0, 0, 0, 1, 1], 0.0), 0.0, "", False) == [Order(START, "offset_setting")]
    assert PadTeleop(mapping).update(PadReading([], [0, 0, 0, 0, 1, 0], 0.0), 0.0, "", False) == \
        [Order(START, "stand_up")]


def test_a_negative_index_never_reads_the_end_of_an_array():
    assert not PadReading([1.0], [1], 0.0).button(-1) and PadReading([1.0], [1], 0.0).axis(-1) == 0.0


@pytest.mark.parametrize("data", [
    {"axis": 1, "button": 2}, {}, {"axis": 1, "sense": 0.5}, {"axis": 1, "threshold": 0.0}, {"key": 1},
    {"button": -1}, {"buttons": [4, -5]}, {"axis": 1.5},
])
def test_bad_triggers_are_refused(data):
    with pytest.raises(ValueError):
        Trigger.from_mapping(data)
