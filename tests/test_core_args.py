import math

import pytest

from clhero_gait_controller.pattern_args import ArgError, ArgSet, ArgSpec, split_args_text
from clhero_gait_controller.response_codes import ControlAnswer


def make_args() -> ArgSet:
    return ArgSet.from_specs([
        ArgSpec("ground_angle", "float", 1.047, minimum=0.1, maximum=3.6, unit="rad"),
        ArgSpec("steps", "int", 10, minimum=1, maximum=100),
        ArgSpec("direction", "choice", "left", choices=("left", "right")),
        ArgSpec("closed_loop", "bool", True),
        ArgSpec("label", "string", "none"),
    ])


def test_split_thesis_syntax_without_trailing_commas():
    assert split_args_text("giro : izquierda , velocidad :2") == {"giro": "izquierda", "velocidad": "2"}
    assert split_args_text("a: 1, b: 2, c: 3") == {"a": "1", "b": "2", "c": "3"}
    assert split_args_text("   ") == {}


@pytest.mark.parametrize("text", ["a", "a: 1, b", ": 1", "a:", "a: 1: 2", "a: 1, a: 2", "1a: 3", "x" * 5000])
def test_bad_syntax_is_refused(text):
    with pytest.raises(ArgError) as error:
        split_args_text(text)
    assert error.value.code == ControlAnswer.INVALID_ARGS_SYNTAX


@pytest.mark.parametrize("text, code", [
    ("speed: 2", ControlAnswer.UNKNOWN_ARG),
    ("ground_angle: fast", ControlAnswer.INVALID_ARG_VALUE),
    ("ground_angle: nan", ControlAnswer.INVALID_ARG_VALUE),
    ("ground_angle: inf", ControlAnswer.INVALID_ARG_VALUE),
    ("ground_angle: 1e308000", ControlAnswer.INVALID_ARG_VALUE),
    ("ground_angle: 9", ControlAnswer.ARG_OUT_OF_RANGE),
    ("steps: 2.5", ControlAnswer.INVALID_ARG_VALUE),
    ("direction: up", ControlAnswer.ARG_OUT_OF_RANGE),
    ("closed_loop: maybe", ControlAnswer.INVALID_ARG_VALUE),
])
def test_invalid_updates_are_refused_and_change_nothing(text, code):
    args = make_args()
    before = dict(args.values)
    with pytest.raises(ArgError) as error:
        args.update("label: walk, " + text)
    assert error.value.code == code
    assert args.values == before


@pytest.mark.parametrize("text, accepted", [
    ("ground_angle: 0.1", True), ("ground_angle: 3.6", True),  # equal to the limits: inside
    ("ground_angle: 0.0999999", False), ("ground_angle: 3.6000001", False),
    ("steps: 1", True), ("steps: 100", True), ("steps: 0", False), ("steps: 101", False),
])
def test_range_limits_are_inclusive(text, accepted):
    args = make_args()
    if accepted:
        name, value = text.split(": ")
        assert args.update(text) == {name: type(args.values[name])(value)}
        return
    with pytest.raises(ArgError) as error:
        args.update(text)
    assert error.value.code == ControlAnswer.ARG_OUT_OF_RANGE and text.split(":")[0] in error.value.message


def test_update_keeps_keys_not_named_and_round_trips():
    args = make_args()
    assert args.update("ground_angle: 0.8, direction: right") == {"ground_angle": 0.8, "direction": "right"}
    assert args.values == {"ground_angle": 0.8, "steps": 10, "direction": "right", "closed_loop": True,
                           "label": "none"}
    again = make_args()
    again.update(args.format())
    assert again.values == args.values


def test_declarations_are_checked():
    with pytest.raises(ValueError):
        ArgSpec("bad name", "float", 1.0)
    with pytest.raises(ValueError):
        ArgSpec("x", "complex", 1.0)
    with pytest.raises(ValueError):
        ArgSpec("x", "float", 5.0, minimum=0.0, maximum=1.0)
    with pytest.raises(ValueError):
        ArgSet.from_specs([ArgSpec("x", "float", 0.0), ArgSpec("x", "int", 0)])
    spec = ArgSpec.from_text("v", "float", "2.5", minimum=0.0, maximum=math.inf, unit="rad/s")
    assert spec.default == 2.5 and spec.unit == "rad/s"
    with pytest.raises(ValueError):
        ArgSpec.from_text("v", "float", "abc")
